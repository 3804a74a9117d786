//! Acting option `--shield pibt`: the joint action the agents chose passes through
//! PIBT (priority inheritance with backtracking, Okumura et al., 2022) before it is
//! played, as CS-PIBT (Veerapaneni et al., ICAPS 2024) does for learnt policies.
//!
//! Each agent ranks its five actions ([`Ranked`]): the one it chose first, then the
//! others by its logits (CS-PIBT's); or by its logits bent towards its shortest path;
//! or by that path alone, without the model (the ablation). Agents decide in priority order, the longest off their goals first (an agent
//! on its goal has the lowest). An agent that wants a cell where another stands lends
//! it its priority: the other must move first, to a cell of its own ranking, and may
//! neither stay nor swap into the cell being left. If it cannot, the first agent tries
//! its next action. The joint action has no vertex or swap conflict, so the simulator
//! cancels no move.
//!
//! A push is a message from an agent to its neighbour, so a chain of pushes is a chain
//! of messages between neighbours: shielded agents communicate (as SCRIMP's do), which
//! the paper's decentralised agents do not. Runs with the shield are labelled so.

pub use crate::acting::{Ranked, Shield};
use dtzoo_mapf::{Action, Grid, Pos};

const NONE: u32 = u32::MAX;

/// One agent's actions, best first.
pub type Ranking = [Action; 5];

/// `chosen` first, then the other actions by `logits`, highest first (ties in action
/// order).
pub fn ranking(chosen: Action, logits: &[f32]) -> Ranking {
    let mut r = Action::ALL;
    r.sort_by(|a, b| {
        let key = |x: &Action| (*x != chosen, -logits[x.index() as usize]);
        let (ka, kb) = (key(a), key(b));
        ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
    });
    r
}

/// The actions of an agent at `at` by the distance `dist` they leave it from its goal
/// (an obstacle or the map's edge last), ties in the order of `noise`.
pub fn distance_ranking(
    grid: &Grid,
    at: Pos,
    dist: impl Fn(Pos) -> u32,
    noise: [f32; 5],
) -> Ranking {
    let key = |a: Action| {
        let to = grid.step(at, a); // a wait stays: agents stand on free cells
        (to.map_or(u32::MAX, &dist), noise[a.index() as usize])
    };
    let mut r = Action::ALL;
    r.sort_by(|&a, &b| {
        let (ka, kb) = (key(a), key(b));
        ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
    });
    r
}

/// The actions of an agent at `at` by their logits less `w` times the steps each adds
/// to its distance `dist` from its goal (an obstacle or the map's edge last; ties in
/// action order).
pub fn blended_ranking(
    grid: &Grid,
    at: Pos,
    dist: impl Fn(Pos) -> u32,
    logits: &[f32],
    w: f32,
) -> Ranking {
    let here = dist(at) as f32;
    let score = |a: Action| {
        grid.step(at, a).map_or(f32::NEG_INFINITY, |c| {
            logits[a.index() as usize] - w * (dist(c) as f32 - here)
        })
    };
    let mut r = Action::ALL;
    r.sort_by(|&a, &b| score(b).total_cmp(&score(a)));
    r
}

/// PIBT over the agents' rankings, for one episode; its buffers are reused step after
/// step.
#[derive(Debug, Clone)]
pub struct Pibt {
    /// Per cell: the agent standing there now, the agent that will stand there next.
    now: Vec<u32>,
    next_at: Vec<u32>,
    /// Per agent: the cell it will stand on next.
    next: Vec<u32>,
    /// Per agent: its priority (its steps off its goal, plus a tie-break below 1).
    priority: Vec<f32>,
    order: Vec<u32>,
    /// Cells written in this step, to clear `now` and `next_at` cheaply.
    touched: Vec<u32>,
    swap: bool,
    away: bool,
}

impl Pibt {
    /// The shield for `agents` agents on `grid`, with the swap operation and
    /// out-of-the-way pushes as `swap` and `away` say ([`Shield::Pibt`]).
    pub fn new(grid: &Grid, agents: usize, swap: bool, away: bool) -> Pibt {
        Pibt {
            swap,
            away,
            now: vec![NONE; grid.cells()],
            next_at: vec![NONE; grid.cells()],
            next: vec![NONE; agents],
            priority: (0..agents).map(|i| tie_break(i, agents)).collect(),
            order: (0..agents as u32).collect(),
            touched: Vec::with_capacity(2 * agents),
        }
    }

    /// Ages the priorities (an agent off its goal gains 1, one on it goes back to its
    /// tie-break), then rewrites `joint` (each agent's chosen action, `rankings[i][0]`)
    /// into actions without vertex or swap conflicts, deciding in priority order.
    /// `dist(i, cell)` is agent i's distance from `cell` to its goal.
    pub fn resolve(
        &mut self,
        grid: &Grid,
        positions: &[Pos],
        goals: &[Pos],
        rankings: &[Ranking],
        dist: &impl Fn(usize, Pos) -> u32,
        joint: &mut [Action],
    ) {
        let n = positions.len();
        for i in 0..n {
            self.priority[i] = if positions[i] == goals[i] {
                tie_break(i, n)
            } else {
                self.priority[i] + 1.0
            };
        }
        for &c in &self.touched {
            self.now[c as usize] = NONE;
            self.next_at[c as usize] = NONE;
        }
        self.touched.clear();
        for (i, &p) in positions.iter().enumerate() {
            let c = grid.index(p) as u32;
            self.now[c as usize] = i as u32;
            self.touched.push(c);
        }
        self.next.fill(NONE);
        let priority = &self.priority;
        // Priorities are distinct (their fractions are), so an unstable sort is
        // deterministic, and it allocates nothing.
        self.order
            .sort_unstable_by(|&a, &b| priority[b as usize].total_cmp(&priority[a as usize]));
        let view = View {
            grid,
            positions,
            goals,
            rankings,
            dist,
        };
        for k in 0..n {
            let i = self.order[k];
            if self.next[i as usize] == NONE {
                self.plan(i, None, &view);
            }
        }
        for i in 0..n {
            let to = grid.pos(self.next[i] as usize);
            joint[i] = positions[i].action_to(to).unwrap_or(Action::Wait);
        }
    }

    fn reserve(&mut self, agent: u32, cell: u32) {
        self.next[agent as usize] = cell;
        self.next_at[cell as usize] = agent;
        self.touched.push(cell);
    }

    /// Agent `i` (pushed by `pusher`, if any) takes the best cell it can; false when it
    /// has to stay where it is.
    fn plan<D: Fn(usize, Pos) -> u32>(
        &mut self,
        i: u32,
        pusher: Option<u32>,
        v: &View<'_, D>,
    ) -> bool {
        let here_pos = v.positions[i as usize];
        let here = v.grid.index(here_pos) as u32;
        let mut cells = [here_pos; 5];
        let mut k = 0;
        for a in v.rankings[i as usize] {
            if let Some(to) = v.grid.step(here_pos, a) {
                cells[k] = to;
                k += 1;
            }
        }
        let cells = &mut cells[..k];
        // Pushed: out of the pusher's way first (cells no closer to its goal).
        if let (Some(p), true) = (pusher, self.away) {
            let d = |c: Pos| (v.dist)(p as usize, c);
            let base = d(here_pos);
            cells.sort_by_key(|&c| d(c) < base);
        }
        let swapper = if self.swap {
            self.swap_partner(i, cells[0], v)
        } else {
            NONE
        };
        if swapper != NONE {
            // Back off, the farthest from the goal first, and pull the partner along.
            cells.sort_by_key(|&c| std::cmp::Reverse((v.dist)(i as usize, c)));
        }
        for (idx, &to) in cells.iter().enumerate() {
            let u = v.grid.index(to) as u32;
            if self.next_at[u as usize] != NONE {
                continue; // taken for the next step
            }
            let j = self.now[u as usize];
            if j != NONE && j != i && self.next[j as usize] == here {
                continue; // a swap with j
            }
            self.reserve(i, u);
            // j stands where i goes and has not decided: it moves first, or i tries on.
            if j != NONE && j != i && self.next[j as usize] == NONE && !self.plan(j, Some(i), v) {
                continue;
            }
            if idx == 0
                && swapper != NONE
                && self.next[swapper as usize] == NONE
                && self.next_at[here as usize] == NONE
            {
                self.reserve(swapper, here);
            }
            return true;
        }
        // Nothing left: i stays (a pusher that reserved this cell tries on).
        self.reserve(i, here);
        false
    }

    /// The agent that `i` should swap with (LaCAM3's swap operation), if a swap is
    /// both needed and possible, when `i` wants `best`.
    fn swap_partner<D: Fn(usize, Pos) -> u32>(&self, i: u32, best: Pos, v: &View<'_, D>) -> u32 {
        let here = v.positions[i as usize];
        if best == here {
            return NONE;
        }
        let j = self.now[v.grid.index(best)];
        if j != NONE
            && self.next[j as usize] == NONE
            && self.swap_required(i, j, here, best, v)
            && self.swap_possible(best, here, v)
        {
            return j;
        }
        // i is in the way of a neighbour that wants to come through: clear it.
        for u in v.grid.neighbours(here) {
            let k = self.now[v.grid.index(u)];
            if k == NONE || best == v.positions[k as usize] {
                continue;
            }
            if self.swap_required(k, i, here, best, v) && self.swap_possible(best, here, v) {
                return k;
            }
        }
        NONE
    }

    /// The one way on from `at` coming from `prev` in a corridor, not counting dead ends
    /// held by agents resting on their goals: `Ok(next)` if there is exactly one,
    /// `Err(count)` otherwise.
    fn corridor_exit<D>(&self, at: Pos, prev: Pos, v: &View<'_, D>) -> Result<Pos, usize> {
        let mut count = 0;
        let mut exit = at;
        for u in v.grid.neighbours(at) {
            let a = self.now[v.grid.index(u)];
            let parked = a != NONE && v.goals[a as usize] == u && v.grid.neighbours(u).count() == 1;
            if u != prev && !parked {
                count += 1;
                exit = u;
            }
        }
        if count == 1 { Ok(exit) } else { Err(count) }
    }

    /// Pushing `puller` (at `v_puller`) ahead of `pusher` (at `v_pusher`) down the
    /// corridor never lets the pusher through: they must swap.
    fn swap_required<D: Fn(usize, Pos) -> u32>(
        &self,
        pusher: u32,
        puller: u32,
        v_pusher: Pos,
        v_puller: Pos,
        v: &View<'_, D>,
    ) -> bool {
        let d = |agent: u32, c: Pos| (v.dist)(agent as usize, c);
        let (mut a, mut b) = (v_pusher, v_puller);
        while d(pusher, b) < d(pusher, a) {
            match self.corridor_exit(b, a, v) {
                Ok(next) => {
                    a = b;
                    b = next;
                }
                Err(0) => break,
                Err(_) => return false,
            }
        }
        d(puller, a) < d(puller, b) && (d(pusher, a) == 0 || d(pusher, b) < d(pusher, a))
    }

    /// Somewhere down the corridor from `v_puller` away from `v_pusher` there is room to
    /// turn round.
    fn swap_possible<D>(&self, v_pusher: Pos, v_puller: Pos, v: &View<'_, D>) -> bool {
        let (start, mut a, mut b) = (v_pusher, v_pusher, v_puller);
        while b != start {
            match self.corridor_exit(b, a, v) {
                Ok(next) => {
                    a = b;
                    b = next;
                }
                Err(0) => return false,
                Err(_) => return true,
            }
        }
        false
    }
}

/// What one step's decisions read.
struct View<'a, D> {
    grid: &'a Grid,
    positions: &'a [Pos],
    goals: &'a [Pos],
    rankings: &'a [Ranking],
    dist: &'a D,
}

/// Agent i's priority on its goal: distinct, below 1, the lower index higher.
fn tie_break(i: usize, agents: usize) -> f32 {
    (agents - i) as f32 / (agents + 1) as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use dtzoo_mapf::DistanceField;

    fn grid(rows: &[&str]) -> Grid {
        Grid::from_rows(rows).unwrap()
    }

    fn pos(r: u16, c: u16) -> Pos {
        Pos::new(r, c)
    }

    fn fields(g: &Grid, goals: &[Pos]) -> Vec<DistanceField> {
        goals
            .iter()
            .map(|&goal| DistanceField::new(g, goal))
            .collect()
    }

    /// Every agent's ranking by the distance each action leaves it from its goal: what
    /// a perfectly imitating agent that ignores the others would choose.
    fn greedy(g: &Grid, at: &[Pos], fields: &[DistanceField]) -> Vec<Ranking> {
        at.iter()
            .zip(fields)
            .map(|(&p, f)| {
                let mut r = Action::ALL;
                r.sort_by_key(|&a| g.step(p, a).and_then(|q| f.get(q)).unwrap_or(u32::MAX));
                r
            })
            .collect()
    }

    /// The cells after `joint`, checking that it is conflict free: no obstacle, no two
    /// agents on one cell, no two swapping.
    fn play(g: &Grid, positions: &[Pos], joint: &[Action]) -> Vec<Pos> {
        let next: Vec<Pos> = positions
            .iter()
            .zip(joint)
            .map(|(&p, &a)| g.step(p, a).expect("no move into an obstacle"))
            .collect();
        for i in 0..next.len() {
            for j in i + 1..next.len() {
                assert_ne!(next[i], next[j], "agents {i} and {j} meet");
                assert!(
                    !(next[i] == positions[j] && next[j] == positions[i]),
                    "agents {i} and {j} swap"
                );
            }
        }
        next
    }

    /// Plays greedy agents through `shield` for at most `steps` steps; the step at which
    /// all stood on their goals, if they did.
    fn solve(shield: Shield, g: &Grid, starts: &[Pos], goals: &[Pos], steps: u32) -> Option<u32> {
        let Shield::Pibt { swap, away } = shield else {
            panic!("a PIBT shield");
        };
        let fields = fields(g, goals);
        let dist = |i: usize, c: Pos| fields[i].get(c).unwrap_or(u32::MAX / 2);
        let mut pibt = Pibt::new(g, starts.len(), swap, away);
        let mut at = starts.to_vec();
        for t in 0..steps {
            if at == goals {
                return Some(t);
            }
            let rankings = greedy(g, &at, &fields);
            let mut joint: Vec<Action> = rankings.iter().map(|r| r[0]).collect();
            pibt.resolve(g, &at, goals, &rankings, &dist, &mut joint);
            at = play(g, &at, &joint);
        }
        (at == goals).then_some(steps)
    }

    const PLAIN: Shield = Shield::Pibt {
        swap: false,
        away: false,
    };
    const FULL: Shield = Shield::Pibt {
        swap: true,
        away: true,
    };

    #[test]
    fn rankings_put_the_choice_first_then_the_logits() {
        let logits = [0.5, 2.0, -1.0, 3.0, 0.0];
        assert_eq!(
            ranking(Action::Down, &logits),
            [
                Action::Down,
                Action::Left,
                Action::Up,
                Action::Wait,
                Action::Right
            ]
        );
        assert_eq!(ranking(Action::Left, &logits)[0], Action::Left);
    }

    #[test]
    fn blended_rankings_bend_the_logits_towards_the_goal() {
        // The goal is two cells right of the agent; the model likes waiting most.
        let g = grid(&[".....", "....."]);
        let f = DistanceField::new(&g, pos(0, 3));
        let dist = |c: Pos| f.get(c).unwrap_or(u32::MAX / 2);
        let logits = [2.0, 0.5, 0.0, 1.0, 1.2];
        // Weight 0: the logits alone; up, off the map, is last.
        let r = blended_ranking(&g, pos(0, 1), dist, &logits, 0.0);
        assert_eq!(
            r,
            [
                Action::Wait,
                Action::Right,
                Action::Left,
                Action::Down,
                Action::Up
            ]
        );
        // Weight 1: right (1.2 + 1) beats waiting (2.0); left (1.0 − 1) and down
        // (0.0 − 1) lose a step each.
        let r = blended_ranking(&g, pos(0, 1), dist, &logits, 1.0);
        assert_eq!(
            r,
            [
                Action::Right,
                Action::Wait,
                Action::Left,
                Action::Down,
                Action::Up
            ]
        );
        // The distance ranking: closer first, off the map last, whatever the noise.
        let d = distance_ranking(&g, pos(0, 1), dist, [0.9, 0.1, 0.5, 0.3, 0.7]);
        assert_eq!(d[0], Action::Right);
        assert_eq!(d[1], Action::Wait);
        assert_eq!(d[4], Action::Up);
    }

    #[test]
    fn rankings_parse_and_print_as_given() {
        for s in ["policy", "distance", "blend:1", "blend:0.5", "blend:0"] {
            assert_eq!(s.parse::<Ranked>().unwrap().to_string(), s);
        }
        assert_eq!("blend:2.0".parse::<Ranked>(), Ok(Ranked::Blend(2.0)));
        for bad in [
            "blend",
            "blend:",
            "blend:-1",
            "blend:NaN",
            "blend:inf",
            "logits",
        ] {
            assert!(bad.parse::<Ranked>().is_err(), "{bad}");
        }
    }

    #[test]
    fn shields_parse_and_print_as_given() {
        for s in ["none", "pibt", "pibt+swap", "pibt+away", "pibt+swap+away"] {
            assert_eq!(s.parse::<Shield>().unwrap().to_string(), s);
        }
        assert_eq!("pibt+away+swap".parse::<Shield>(), Ok(FULL));
        assert_eq!("pibt".parse::<Shield>(), Ok(PLAIN));
        for bad in ["cs-pibt", "pibt+swap+swap", "none+swap", "pibt+", ""] {
            assert!(bad.parse::<Shield>().is_err(), "{bad}");
        }
    }

    #[test]
    fn free_choices_are_played_as_chosen() {
        let g = grid(&["....", "....", "...."]);
        let positions = [pos(0, 0), pos(2, 3)];
        let goals = [pos(0, 3), pos(2, 0)];
        let f = fields(&g, &goals);
        let dist = |i: usize, c: Pos| f[i].get(c).unwrap_or(u32::MAX / 2);
        for shield in [PLAIN, FULL] {
            let Shield::Pibt { swap, away } = shield else {
                unreachable!()
            };
            // Each chose a move the ranking by logits puts last.
            let rankings = [
                ranking(Action::Down, &[0.0, 0.0, -1.0, 0.0, 1.0]),
                ranking(Action::Up, &[0.0, -1.0, 0.0, 1.0, 0.0]),
            ];
            let mut joint = [Action::Down, Action::Up];
            Pibt::new(&g, 2, swap, away)
                .resolve(&g, &positions, &goals, &rankings, &dist, &mut joint);
            assert_eq!(joint, [Action::Down, Action::Up], "{shield}");
        }
    }

    #[test]
    fn of_two_agents_after_one_cell_the_longer_off_its_goal_wins() {
        let g = grid(&["...", "...", "..."]);
        let positions = [pos(0, 1), pos(1, 0)];
        let goals = [pos(2, 1), pos(1, 2)];
        let f = fields(&g, &goals);
        let dist = |i: usize, c: Pos| f[i].get(c).unwrap_or(u32::MAX / 2);
        let rankings = [
            [
                Action::Down,
                Action::Wait,
                Action::Left,
                Action::Right,
                Action::Up,
            ],
            [
                Action::Right,
                Action::Wait,
                Action::Up,
                Action::Down,
                Action::Left,
            ],
        ];
        let mut shield = Pibt::new(&g, 2, false, false);
        shield.priority = vec![3.2, 5.1];
        let mut joint = [Action::Down, Action::Right];
        shield.resolve(&g, &positions, &goals, &rankings, &dist, &mut joint);
        assert_eq!(joint, [Action::Wait, Action::Right]);
        play(&g, &positions, &joint);
    }

    #[test]
    fn an_agent_resting_on_its_goal_is_pushed_aside_to_let_another_through() {
        // Agent 0 rests on its goal at a junction; agent 1 comes up the corridor below
        // and pushes it aside (to the left, its next choice) rather than waiting.
        let g = grid(&["#.#", "...", "#.#", "#.#"]);
        let (starts, goals) = ([pos(1, 1), pos(3, 1)], [pos(1, 1), pos(0, 1)]);
        let f = fields(&g, &goals);
        let dist = |i: usize, c: Pos| f[i].get(c).unwrap_or(u32::MAX / 2);
        let rankings = [
            [
                Action::Wait,
                Action::Left,
                Action::Right,
                Action::Up,
                Action::Down,
            ],
            [
                Action::Up,
                Action::Wait,
                Action::Left,
                Action::Right,
                Action::Down,
            ],
        ];
        let mut shield = Pibt::new(&g, 2, false, false);
        let mut at = starts.to_vec();
        for _ in 0..3 {
            let mut joint = [Action::Wait, Action::Up];
            shield.resolve(&g, &at, &goals, &rankings, &dist, &mut joint);
            at = play(&g, &at, &joint);
        }
        assert_eq!(at, [pos(1, 0), goals[1]]);
    }

    #[test]
    fn with_away_a_pushed_agent_steps_out_of_the_way_not_ahead() {
        // As above, but agent 0 ranks its moves by distance alone, up first: plain PIBT
        // pushes it up onto agent 1's goal, where it can go no further; with away it
        // steps aside (and comes back).
        let g = grid(&["#.#", "...", "#.#", "#.#"]);
        let (starts, goals) = ([pos(1, 1), pos(3, 1)], [pos(1, 1), pos(0, 1)]);
        assert_eq!(solve(PLAIN, &g, &starts, &goals, 64), None);
        let away = Shield::Pibt {
            swap: false,
            away: true,
        };
        let t = solve(away, &g, &starts, &goals, 64).expect("solved with away");
        assert!(t <= 8, "{t} steps");
    }

    #[test]
    fn a_pushed_agent_never_swaps_into_the_pushers_cell() {
        // A dead end: agent 0 at its end, agent 1 pushing into it. 0 cannot move on and
        // may not swap, so both stay.
        let g = grid(&["##.##", "##.##"]);
        let positions = [pos(0, 2), pos(1, 2)];
        let goals = [pos(0, 2), pos(0, 2)];
        let f = fields(&g, &goals);
        let dist = |i: usize, c: Pos| f[i].get(c).unwrap_or(u32::MAX / 2);
        let rankings = greedy(&g, &positions, &f);
        let mut joint = [Action::Wait, Action::Up];
        Pibt::new(&g, 2, false, false)
            .resolve(&g, &positions, &goals, &rankings, &dist, &mut joint);
        assert_eq!(joint, [Action::Wait, Action::Wait]);
    }

    #[test]
    fn a_goal_behind_a_resting_agent_in_a_dead_end_needs_the_swap() {
        // Agent 0 rests on its goal in the mouth of a dead end; agent 1's goal is at the
        // end. PIBT pushes 0 deeper and then cannot get 1 past it (the swap is refused),
        // for ever; backing off and pulling 0 out solves it.
        let g = grid(&["#.#", "#.#", "...", "..."]);
        let (starts, goals) = ([pos(1, 1), pos(3, 1)], [pos(1, 1), pos(0, 1)]);
        let (swap, away) = (
            Shield::Pibt {
                swap: true,
                away: false,
            },
            Shield::Pibt {
                swap: false,
                away: true,
            },
        );
        assert_eq!(solve(PLAIN, &g, &starts, &goals, 64), None);
        assert_eq!(solve(away, &g, &starts, &goals, 64), None);
        let t = solve(swap, &g, &starts, &goals, 64).expect("solved with the swap");
        assert!(t <= 8, "{t} steps");
        assert!(solve(FULL, &g, &starts, &goals, 64).is_some());
    }

    #[test]
    fn two_agents_facing_each_other_in_a_corridor_pass_with_the_swap() {
        // A dead-end corridor with one pocket near its mouth, behind agent 0: pushing
        // agent 1 ahead down the corridor never lets 0 through, so they must swap.
        let g = grid(&["......", "#.####"]);
        let (starts, goals) = ([pos(0, 2), pos(0, 5)], [pos(0, 5), pos(0, 2)]);
        assert_eq!(solve(PLAIN, &g, &starts, &goals, 64), None);
        let t = solve(FULL, &g, &starts, &goals, 64).expect("solved with the swap");
        assert!(t <= 12, "{t} steps");
    }

    #[test]
    fn crowds_never_conflict() {
        // Every agent on a small open map ranks its actions at random; every shield's
        // joint action is conflict free, step after step.
        use rand::{Rng, SeedableRng};
        let g = grid(&["....#", ".#...", ".....", "..#..", "....."]);
        let free: Vec<Pos> = (0..g.cells())
            .map(|i| g.pos(i))
            .filter(|&p| g.is_free(p))
            .collect();
        let n = 12;
        let goals: Vec<Pos> = free[free.len() - n..].to_vec();
        let f = fields(&g, &goals);
        let dist = |i: usize, c: Pos| f[i].get(c).unwrap_or(u32::MAX / 2);
        for (swap, away) in [(false, false), (true, false), (false, true), (true, true)] {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
            let mut at: Vec<Pos> = free[..n].to_vec();
            let mut shield = Pibt::new(&g, n, swap, away);
            for _ in 0..200 {
                let rankings: Vec<Ranking> = (0..n)
                    .map(|_| {
                        let logits: Vec<f32> = (0..5).map(|_| rng.random::<f32>()).collect();
                        ranking(Action::ALL[rng.random_range(0..5)], &logits)
                    })
                    .collect();
                let mut joint: Vec<Action> = rankings.iter().map(|r| r[0]).collect();
                shield.resolve(&g, &at, &goals, &rankings, &dist, &mut joint);
                at = play(&g, &at, &joint);
            }
        }
    }
}
