//! Simulator tests: hand-made collision cases, a literal reference of the contract's soft
//! procedure to compare against on random cases, observations drawn by hand, metrics.

use super::*;
use dtzoo_mapf::generate::{self, GenSpec, MapKind};
use dtzoo_mapf::{Action, AgentId, GoalChange, Grid, Instance, Pos};
use proptest::prelude::*;
use std::collections::{HashMap, HashSet};

fn p(r: u16, c: u16) -> Pos {
    Pos::new(r, c)
}

/// A world on `rows` with agents at `starts`; goals are far corners unless given.
fn world(rows: &[&str], starts: &[Pos], goals: Option<&[Pos]>) -> World {
    let grid = Grid::from_rows(rows).unwrap();
    let goals = goals.map(<[Pos]>::to_vec).unwrap_or_else(|| {
        // The last free cells, each reachable from its agent's start and not that start.
        let parts = dtzoo_mapf::Components::new(&grid);
        let mut free: Vec<Pos> = grid.free_cells().collect();
        starts
            .iter()
            .map(|&s| {
                let k = free
                    .iter()
                    .rposition(|&g| g != s && parts.connected(s, g))
                    .expect("a free cell to aim at");
                free.remove(k)
            })
            .collect()
    });
    let inst = Instance::new("t", grid, starts.to_vec(), goals, 100).unwrap();
    World::new(&inst, OnTarget::Nothing)
}

fn step(w: &mut World, actions: &[Action]) -> Vec<StepEvent> {
    let mut events = vec![StepEvent::default(); actions.len()];
    w.step(actions, &mut events).unwrap();
    events
}

use Action::{Down as D, Left as L, Right as R, Up as U, Wait as W};

#[test]
fn lower_index_wins_a_contested_cell() {
    let mut w = world(&["...", "..."], &[p(0, 0), p(0, 2)], None);
    let e = step(&mut w, &[R, L]);
    assert_eq!(w.positions(), &[p(0, 1), p(0, 2)]);
    assert_eq!(e[1].cancel(), Some(Cancel::Contested));
    let mut w = world(&["...", "..."], &[p(0, 2), p(0, 0)], None);
    step(&mut w, &[L, R]);
    assert_eq!(
        w.positions(),
        &[p(0, 1), p(0, 0)],
        "index, not position, decides"
    );
}

#[test]
fn swaps_are_cancelled() {
    let mut w = world(&["...."], &[p(0, 1), p(0, 2)], None);
    let e = step(&mut w, &[R, L]);
    assert_eq!(w.positions(), &[p(0, 1), p(0, 2)]);
    assert_eq!(
        (e[0].cancel(), e[1].cancel()),
        (Some(Cancel::Swap), Some(Cancel::Swap))
    );
    assert_eq!(w.collisions(), 2);
}

#[test]
fn a_train_moves_and_a_blocked_train_stays() {
    // 0 -> 1 -> 2 -> free: everyone moves, whatever the index order.
    let mut w = world(&["....."], &[p(0, 2), p(0, 1), p(0, 0)], None);
    step(&mut w, &[R, R, R]);
    assert_eq!(w.positions(), &[p(0, 3), p(0, 2), p(0, 1)]);
    // The head walks into the wall: the whole train is sent back.
    let mut w = world(&["....#."], &[p(0, 3), p(0, 2), p(0, 1)], None);
    let e = step(&mut w, &[R, R, R]);
    assert_eq!(w.positions(), &[p(0, 3), p(0, 2), p(0, 1)]);
    assert_eq!(e[0].cancel(), Some(Cancel::Blocked));
    assert_eq!(
        (e[1].cancel(), e[2].cancel()),
        (Some(Cancel::Cascade), Some(Cancel::Cascade))
    );
    assert_eq!(w.collisions(), 2, "walls are not collisions");
}

#[test]
fn moving_into_a_waiting_agent_fails() {
    let mut w = world(&["...", "..."], &[p(0, 0), p(0, 1)], None);
    let e = step(&mut w, &[R, W]);
    assert_eq!(w.positions(), &[p(0, 0), p(0, 1)]);
    assert_eq!(e[0].cancel(), Some(Cancel::Contested));
    assert_eq!(e[1].cancel(), None);
}

#[test]
fn a_cycle_of_four_rotates() {
    // 0 (0,0) right, 1 (0,1) down, 2 (1,1) left, 3 (1,0) up.
    let mut w = world(&["...", "..."], &[p(0, 0), p(0, 1), p(1, 1), p(1, 0)], None);
    step(&mut w, &[R, D, L, U]);
    assert_eq!(w.positions(), &[p(0, 1), p(1, 1), p(1, 0), p(0, 0)]);
}

#[test]
fn blocked_by_an_agent_that_is_blocked() {
    // 2 moves into 1's cell, 1 moves into 0's cell, 0 moves into a swap with 3.
    let mut w = world(&["......"], &[p(0, 2), p(0, 1), p(0, 0), p(0, 3)], None);
    let e = step(&mut w, &[R, R, R, L]);
    assert_eq!(w.positions(), &[p(0, 2), p(0, 1), p(0, 0), p(0, 3)]);
    assert_eq!(e[0].cancel(), Some(Cancel::Swap));
    assert_eq!(e[3].cancel(), Some(Cancel::Swap));
    assert_eq!(e[1].cancel(), Some(Cancel::Cascade));
    assert_eq!(e[2].cancel(), Some(Cancel::Cascade));
}

#[test]
fn a_loser_sends_its_follower_back() {
    // 0 and 1 both want (0,2); 1 loses; 2, moving into 1's cell, is sent back.
    let mut w = world(&["...", "...", ".#."], &[p(0, 1), p(1, 2), p(2, 2)], None);
    let e = step(&mut w, &[R, U, U]);
    assert_eq!(w.positions(), &[p(0, 2), p(1, 2), p(2, 2)]);
    assert_eq!(e[1].cancel(), Some(Cancel::Contested));
    assert_eq!(e[2].cancel(), Some(Cancel::Cascade));
}

#[test]
fn off_the_map_is_blocked() {
    let mut w = world(&[".."], &[p(0, 0)], Some(&[p(0, 1)]));
    let e = step(&mut w, &[U]);
    assert_eq!(w.positions(), &[p(0, 0)]);
    assert_eq!(e[0].cancel(), Some(Cancel::Blocked));
    assert_eq!(RewardScheme::Standard.step_reward(e[0]), -5.0);
}

/// the contract's procedure, transcribed with maps and lists, for comparison.
fn reference_step(grid: &Grid, positions: &[Pos], actions: &[Action]) -> Vec<Pos> {
    type Cell = (i32, i32);
    let n = positions.len();
    let pos: Vec<Cell> = positions
        .iter()
        .map(|q| (i32::from(q.row), i32::from(q.col)))
        .collect();
    let mut act: Vec<Action> = actions.to_vec();
    let tgt = |i: usize, a: Action| {
        let (dr, dc) = a.delta();
        (pos[i].0 + dr, pos[i].1 + dc)
    };
    let blocked = |c: Cell| {
        !grid.contains_signed(i64::from(c.0), i64::from(c.1))
            || grid.is_blocked(Pos::new(c.0 as u16, c.1 as u16))
    };
    let mut claims: HashMap<Cell, Vec<usize>> = HashMap::new();
    let mut edges: HashMap<(Cell, Cell), Vec<usize>> = HashMap::new();
    for i in 0..n {
        let t = tgt(i, act[i]);
        claims.entry(t).or_default().push(i);
        edges.insert((pos[i], t), vec![i]);
        if act[i] != Action::Wait {
            edges.entry((t, pos[i])).or_default().push(i);
        }
    }
    for i in 0..n {
        let t = tgt(i, act[i]);
        if edges[&(pos[i], t)].len() > 1 {
            claims.get_mut(&t).unwrap().retain(|&a| a != i);
            claims.entry(pos[i]).or_default().push(i);
            act[i] = Action::Wait;
        }
    }
    fn revert(
        i: usize,
        cell: Cell,
        pos: &[Cell],
        act: &mut [Action],
        claims: &mut HashMap<Cell, Vec<usize>>,
    ) {
        act[i] = Action::Wait;
        let list = claims.get_mut(&cell).unwrap();
        let k = list.iter().position(|&a| a == i).unwrap();
        list.remove(k);
        let home = claims.entry(pos[i]).or_default();
        if home.is_empty() {
            home.push(i);
        } else {
            home.push(i);
            let first = home[0];
            revert(first, pos[i], pos, act, claims);
        }
    }
    for i in (0..n).rev() {
        let t = tgt(i, act[i]);
        if claims[&t].len() > 1 || blocked(t) {
            revert(i, t, &pos, &mut act, &mut claims);
        }
    }
    (0..n)
        .map(|i| {
            let t = tgt(i, act[i]);
            Pos::new(t.0 as u16, t.1 as u16)
        })
        .collect()
}

fn random_instance(size: u16, density: f64, agents: usize, seed: u64) -> Option<Instance> {
    let spec = GenSpec {
        kind: MapKind::Random,
        width: size,
        height: size,
        density,
        agents,
        seed,
        max_steps: 1000,
    };
    generate::instance(&spec, "prop").ok()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// The fast resolver equals the literal procedure, and never puts two agents on a cell.
    #[test]
    fn soft_step_matches_the_reference(
        size in 3u16..9, density in 0.0f64..0.35, agents in 1usize..24, seed in 0u64..1000,
        actions in proptest::collection::vec(proptest::collection::vec(0u8..5, 24), 1..20),
    ) {
        let Some(inst) = random_instance(size, density, agents, seed) else {
            return Err(TestCaseError::reject("the agents do not fit"));
        };
        let mut w = World::new(&inst, OnTarget::Nothing);
        let mut events = vec![StepEvent::default(); agents];
        for joint in &actions {
            if w.is_done() { break; }
            let joint: Vec<Action> = joint[..agents].iter().map(|&a| Action::from_index(a).unwrap()).collect();
            let before = w.positions().to_vec();
            let want = reference_step(w.grid(), &before, &joint);
            w.step(&joint, &mut events).unwrap();
            prop_assert_eq!(w.positions(), &want[..]);
            let distinct: HashSet<Pos> = w.positions().iter().copied().collect();
            prop_assert_eq!(distinct.len(), agents, "two agents share a cell");
            for (i, e) in events.iter().enumerate() {
                prop_assert_eq!(e.moved(), want[i] != before[i], "events agree with moves");
                prop_assert_eq!(e.cancel().is_some(), !e.moved() && joint[i] != Action::Wait);
            }
        }
    }
}

#[test]
fn metrics_follow_pogema() {
    // Agent 0 reaches its goal at step 2; agent 1 starts on its goal, leaves, returns at 4.
    let grid = Grid::from_rows(&["....", "...."]).unwrap();
    let inst = Instance::new(
        "m",
        grid,
        vec![p(0, 0), p(1, 3)],
        vec![p(0, 2), p(1, 3)],
        10,
    )
    .unwrap();
    let mut w = World::new(&inst, OnTarget::Nothing);
    let mut e = vec![StepEvent::default(); 2];
    assert!(!w.step(&[R, U], &mut e).unwrap());
    assert!(!w.step(&[R, W], &mut e).unwrap());
    assert!(!w.step(&[W, W], &mut e).unwrap());
    assert!(
        w.step(&[W, D], &mut e).unwrap(),
        "all on goal ends the episode"
    );
    assert!(e[1].arrived());
    let m = w.metrics();
    assert_eq!(
        (m.csr, m.isr, m.soc, m.makespan, m.ep_length),
        (1.0, 1.0, 2 + 4, 4, 4)
    );
    assert_eq!(w.step(&[W, W], &mut e), Err(StepError::Over));
}

#[test]
fn an_agent_that_starts_on_its_goal_counts_one() {
    let grid = Grid::from_rows(&["..."]).unwrap();
    let inst = Instance::new("m", grid, vec![p(0, 0), p(0, 2)], vec![p(0, 0), p(0, 1)], 5).unwrap();
    let mut w = World::new(&inst, OnTarget::Nothing);
    let mut e = vec![StepEvent::default(); 2];
    assert!(w.step(&[W, L], &mut e).unwrap());
    let m = w.metrics();
    assert_eq!((m.soc, m.makespan, m.ep_length), (2, 1, 1));
}

#[test]
fn failed_episodes_charge_ep_length() {
    let grid = Grid::from_rows(&["....."]).unwrap();
    let inst = Instance::new("m", grid, vec![p(0, 0), p(0, 4)], vec![p(0, 1), p(0, 0)], 3).unwrap();
    let mut w = World::new(&inst, OnTarget::Nothing);
    let mut e = vec![StepEvent::default(); 2];
    w.step(&[R, W], &mut e).unwrap();
    w.step(&[W, W], &mut e).unwrap();
    assert!(w.step(&[W, W], &mut e).unwrap(), "max_steps ends it");
    let m = w.metrics();
    assert_eq!((m.csr, m.isr, m.soc, m.makespan), (0.0, 0.5, 1 + 3, 3));
    assert_eq!(m.collision_rate, None);
}

#[test]
fn finish_removes_agents_from_the_grid() {
    let grid = Grid::from_rows(&["...."]).unwrap();
    let inst = Instance::new(
        "f",
        grid,
        vec![p(0, 0), p(0, 2)],
        vec![p(0, 1), p(0, 0)],
        10,
    )
    .unwrap();
    let mut w = World::new(&inst, OnTarget::Finish);
    let mut e = vec![StepEvent::default(); 2];
    w.step(&[R, W], &mut e).unwrap();
    assert_eq!(w.active(), &[false, true]);
    // Agent 1 walks through the cell agent 0 left the grid from.
    w.step(&[W, L], &mut e).unwrap();
    assert!(e[0].gone());
    assert_eq!(w.positions()[1], p(0, 1));
    assert!(w.step(&[W, L], &mut e).unwrap());
    let m = w.metrics();
    assert_eq!((m.csr, m.soc, m.makespan, m.ep_length), (1.0, 1 + 3, 3, 3));
}

#[test]
fn goal_changes_keep_the_episode_going() {
    let grid = Grid::from_rows(&["....."]).unwrap();
    let change = GoalChange {
        step: 2,
        agent: AgentId(0),
        goal: p(0, 4),
    };
    let inst =
        Instance::with_goal_changes("g", grid, vec![p(0, 0)], vec![p(0, 1)], 20, vec![change])
            .unwrap();
    let mut w = World::new(&inst, OnTarget::Nothing);
    let mut e = vec![StepEvent::default(); 1];
    assert!(
        !w.step(&[R], &mut e).unwrap(),
        "on goal, but a change is pending"
    );
    assert!(!w.step(&[W], &mut e).unwrap());
    assert_eq!(w.goals(), &[p(0, 4)]);
    assert!(!w.step(&[R], &mut e).unwrap());
    assert!(!w.step(&[R], &mut e).unwrap());
    assert!(w.step(&[R], &mut e).unwrap());
    assert_eq!(w.metrics().soc, 5);
}

/// Draws an observation plane as text, for comparison with hand-drawn windows.
fn planes(w: &World, agent: usize, size: usize) -> [Vec<String>; 4] {
    let mut observer = Observer::new(w.grid(), size).unwrap();
    let mut obs = Observations::new(w.agents(), size);
    observer.observe_all(w, &mut obs);
    let o = obs.agent(agent);
    Plane::ALL.map(|plane| o.draw(plane))
}

#[test]
fn observation_near_the_corner_matches_a_drawing() {
    // 6x7 map; agent 0 at (1, 1), goal (3, 5); agent 1 at (2, 3), goal (0, 0).
    let rows = [
        "......#", ".......", "..#....", ".......", ".#.....", ".......",
    ];
    let w = world(&rows, &[p(1, 1), p(2, 3)], Some(&[p(3, 5), p(0, 0)]));
    let [agents, own, others, obstacles] = planes(&w, 0, 10);
    // Window rows -3..=6 of the map (offsets -4..+5), columns -3..=6.
    #[rustfmt::skip]
    let want_obstacles = [
        "##########",
        "##########",
        "##########",
        "###......#",
        "###.......",
        "###..#....",
        "###.......",
        "###.#.....",
        "###.......",
        "##########",
    ];
    assert_eq!(obstacles, want_obstacles);
    let mut want_agents = vec![".........."; 10];
    want_agents[5] = "......#...";
    assert_eq!(agents, want_agents);
    let mut want_own = vec![".........."; 10];
    want_own[6] = "........#.";
    assert_eq!(own, want_own);
    let mut want_others = vec![".........."; 10];
    want_others[3] = "...#......";
    assert_eq!(others, want_others);
}

#[test]
fn a_far_goal_is_projected_onto_the_border() {
    let rows = vec![".".repeat(30); 30];
    let rows: Vec<&str> = rows.iter().map(String::as_str).collect();
    let cases = [
        (p(29, 29), (9, 9)), // far below right: the corner
        (p(0, 15), (0, 5)),  // far up, a little right: the top row
        (p(15, 0), (5, 0)),  // far left, a little down: the left column
        (p(14, 20), (4, 9)), // straight right
        (p(16, 13), (6, 3)), // inside the window: drawn where it is
    ];
    for (goal, (r, c)) in cases {
        let w = world(&rows, &[p(14, 14)], Some(&[goal]));
        let [_, own, others, _] = planes(&w, 0, 10);
        let mut want = vec![".........."; 10]
            .into_iter()
            .map(String::from)
            .collect::<Vec<_>>();
        want[r].replace_range(c..c + 1, "#");
        assert_eq!(own, want, "goal {goal}");
        assert!(
            others.iter().all(|row| !row.contains('#')),
            "own goal is not another's"
        );
    }
}

#[test]
fn odd_sizes_centre_the_agent() {
    let rows = [".....", ".....", "....."];
    let w = world(&rows, &[p(1, 2)], Some(&[p(1, 3)]));
    let [_, own, _, obstacles] = planes(&w, 0, 3);
    assert_eq!(obstacles, ["...", "...", "..."]);
    assert_eq!(own, ["...", "..#", "..."]);
    let [_, _, _, obstacles] = planes(&w, 0, 1);
    assert_eq!(obstacles, ["."]);
    assert!(Observer::new(w.grid(), 0).is_err());
    assert!(Observer::new(w.grid(), 64).is_err());
}

#[test]
fn finished_agents_vanish_from_observations() {
    let grid = Grid::from_rows(&["....", "...."]).unwrap();
    let inst = Instance::new(
        "f",
        grid,
        vec![p(0, 0), p(0, 2)],
        vec![p(0, 1), p(1, 3)],
        10,
    )
    .unwrap();
    let mut w = World::new(&inst, OnTarget::Finish);
    let mut e = vec![StepEvent::default(); 2];
    w.step(&[R, W], &mut e).unwrap();
    let [agents, _, others, _] = planes(&w, 1, 10);
    assert!(agents.iter().chain(&others).all(|r| !r.contains('#')));
    let [agents, own, _, _] = planes(&w, 0, 10);
    assert!(
        agents.iter().chain(&own).all(|r| !r.contains('#')),
        "a gone agent sees nothing"
    );
}

#[test]
fn observations_as_floats() {
    let w = world(&["..", ".."], &[p(0, 0)], Some(&[p(1, 1)]));
    let mut observer = Observer::new(w.grid(), 2).unwrap();
    let mut obs = Observations::new(1, 2);
    observer.observe_all(&w, &mut obs);
    let mut f = vec![0.0; 16];
    obs.agent(0).write_f32(&mut f);
    // F = 2: the agent is at (0, 0) of the window, which shows rows 0..=1, cols 0..=1.
    assert_eq!(
        f,
        [
            0., 0., 0., 0., /* own goal */ 0., 0., 0., 1., 0., 0., 0., 0.,
            /* obstacles */ 0., 0., 0., 0.
        ]
    );
}

#[test]
fn leaving_the_goal_in_the_last_step_keeps_the_solve_time() {
    // POGEMA's quirk: agent 0 is home from step 1, leaves in step 3 (the last), and
    // is charged 1, not 3; ISR still sees it off its goal.
    let grid = Grid::from_rows(&["...."]).unwrap();
    let inst = Instance::new("q", grid, vec![p(0, 0), p(0, 3)], vec![p(0, 1), p(0, 2)], 3).unwrap();
    let mut w = World::new(&inst, OnTarget::Nothing);
    let mut e = vec![StepEvent::default(); 2];
    w.step(&[R, W], &mut e).unwrap();
    w.step(&[W, W], &mut e).unwrap();
    assert!(w.step(&[L, W], &mut e).unwrap());
    let m = w.metrics();
    assert_eq!((m.isr, m.soc, m.makespan), (0.0, 1 + 3, 3));
}

#[test]
fn packed_observations_unpack_to_the_same_floats() {
    let rows = [
        "......#", ".......", "..#....", ".......", ".#.....", ".......",
    ];
    let w = world(&rows, &[p(1, 1), p(2, 3)], Some(&[p(3, 5), p(0, 0)]));
    for size in [1, 3, 10, 11] {
        let mut observer = Observer::new(w.grid(), size).unwrap();
        let mut obs = Observations::new(2, size);
        observer.observe_all(&w, &mut obs);
        for agent in 0..2 {
            let mut packed = Vec::new();
            obs.agent(agent).pack_into(&mut packed);
            assert_eq!(packed.len(), Observation::packed_len(size));
            let (mut direct, mut unpacked) =
                (vec![0.0; 4 * size * size], vec![0.0; 4 * size * size]);
            obs.agent(agent).write_f32(&mut direct);
            unpack_f32(&packed, size, &mut unpacked);
            assert_eq!(direct, unpacked, "size {size}, agent {agent}");
        }
    }
}
