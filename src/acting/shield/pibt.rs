//! Acting option `--shield pibt`: the joint action the agents chose passes through
//! PIBT (priority inheritance with backtracking, Okumura et al., 2022) before it is
//! played, as CS-PIBT (Veerapaneni et al., ICAPS 2024) does for learnt policies.
//!
//! Each agent ranks its five actions ([`super::Ranked`]): the one it chose first, then the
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

use dtzoo_mapf::pibt::{self, Ask, Preferences};
use dtzoo_mapf::{Action, CellGraph, Grid, Pos};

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
    graph: CellGraph,
    step: pibt::Pibt,
    /// Per agent: its cell now, its priority (its steps off its goal, plus a tie-break
    /// below 1).
    from: Vec<u32>,
    priority: Vec<f32>,
    order: Vec<u32>,
    away: bool,
}

impl Pibt {
    /// The shield for `agents` agents on `grid`, with the swap operation and
    /// out-of-the-way pushes as `swap` and `away` say ([`super::Shield::Pibt`]).
    pub fn new(grid: &Grid, agents: usize, swap: bool, away: bool) -> Pibt {
        let graph = CellGraph::new(grid);
        Pibt {
            step: pibt::Pibt::new(graph.len(), agents, swap),
            graph,
            from: vec![0; agents],
            priority: (0..agents).map(|i| tie_break(i, agents)).collect(),
            order: (0..agents as u32).collect(),
            away,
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
            // Agents stand on free cells, every one of which is in the graph.
            self.from[i] = self.graph.id(positions[i]).unwrap_or(0);
        }
        let priority = &self.priority;
        // Priorities are distinct (their fractions are), so an unstable sort is
        // deterministic, and it allocates nothing.
        self.order
            .sort_unstable_by(|&a, &b| priority[b as usize].total_cmp(&priority[a as usize]));
        self.step.begin(&self.from);
        let mut prefs = ByRanking {
            grid,
            graph: &self.graph,
            goals,
            rankings,
            dist,
            away: self.away,
        };
        for k in 0..n {
            let i = self.order[k];
            if !self.step.is_decided(i) {
                self.step.plan(&self.graph, i, &self.from, &mut prefs);
            }
        }
        for i in 0..n {
            let to = self.graph.pos(self.step.next()[i]);
            joint[i] = positions[i].action_to(to).unwrap_or(Action::Wait);
        }
    }
}

/// The shield's preferences: each agent's ranking of its actions; a pushed agent out
/// of its pusher's way first (`away`); backing off, the farthest from its goal first.
struct ByRanking<'a, D> {
    grid: &'a Grid,
    graph: &'a CellGraph,
    goals: &'a [Pos],
    rankings: &'a [Ranking],
    dist: &'a D,
    away: bool,
}

impl<D: Fn(usize, Pos) -> u32> Preferences for ByRanking<'_, D> {
    #[inline]
    fn candidates(&mut self, graph: &CellGraph, ask: Ask, out: &mut [u32; 5]) -> usize {
        let (i, here) = (ask.agent, ask.here);
        let at = graph.pos(here);
        let mut k = 0;
        for a in self.rankings[i as usize] {
            if let Some(c) = self.grid.step(at, a).and_then(|to| graph.id(to)) {
                out[k] = c;
                k += 1;
            }
        }
        if let (Some(p), true) = (ask.pusher, self.away) {
            let base = self.dist(p, here);
            out[..k].sort_by_key(|&c| self.dist(p, c) < base);
        }
        k
    }

    #[inline]
    fn back_off(&self, i: u32, candidates: &mut [u32]) {
        candidates.sort_by_key(|&c| std::cmp::Reverse(self.dist(i, c)));
    }

    #[inline]
    fn dist(&self, i: u32, cell: u32) -> u32 {
        (self.dist)(i as usize, self.graph.pos(cell))
    }

    #[inline]
    fn goal(&self, i: u32) -> u32 {
        self.graph.id(self.goals[i as usize]).unwrap_or(u32::MAX)
    }
}

/// Agent i's priority on its goal: distinct, below 1, the lower index higher.
fn tie_break(i: usize, agents: usize) -> f32 {
    (agents - i) as f32 / (agents + 1) as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::acting::{Ranked, Shield};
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
