//! Intent planes, what MAPF-GPT's observation carries beyond the paper's: the values of
//! the agent's cost-to-go over its window, and for every other agent in view which of
//! its moves lead it home, where its goal lies and how it last moved.
//!
//! Eleven float planes of F×F, the window placed as [`super::Observer`] places it:
//! - 0: the cost-to-go of each cell minus the agent's own, clipped to ±[`COST_CLIP`] and
//!   divided by it; cells off the map, blocked or cut off from the goal read 1;
//! - 1–4: at each other agent's cell, its moves (up, down, left, right) one step closer
//!   to its own goal;
//! - 5–6: there, the rows and columns from it to its goal, clipped and scaled as plane 0;
//! - 7–10: there, the move that brought it to its cell at the last step (none after a
//!   wait, a cancelled move or at the first step).
//!
//! Everything is drawn from positions, goals and distances ([`IntentSource`]), so the
//! same planes come from a live world when acting and from a store's trajectories when
//! training.

use super::World;
use super::heuristic::descending;
use dtzoo_mapf::{Action, Grid, Pos};

/// Number of intent planes.
pub const INTENT_PLANES: usize = 11;
/// The largest cost-to-go difference and goal offset told apart (MAPF-GPT's clip).
pub const COST_CLIP: i32 = 20;

const COST: usize = 0;
const GREEDY: usize = 1;
const GOAL: usize = 5;
const LAST_MOVE: usize = 7;

/// What one step's intent planes are drawn from.
pub trait IntentSource {
    fn grid(&self) -> &Grid;
    /// Where `agent` stands now.
    fn position(&self, agent: usize) -> Pos;
    /// Where it stood one step before (its position now at the first step).
    fn previous(&self, agent: usize) -> Pos;
    fn goal(&self, agent: usize) -> Pos;
    /// The agent standing in `p`, if any.
    fn occupant(&self, p: Pos) -> Option<usize>;
    /// The number of moves from `p` to `agent`'s goal; `None` where it cannot get there.
    fn distance(&self, agent: usize, p: Pos) -> Option<u32>;
}

/// A running world as the intent planes read it: where its agents stood a step before,
/// and each agent's distances to its goal.
pub struct InWorld<'a, D> {
    pub world: &'a World,
    pub previous: &'a [Pos],
    /// `distance(agent, p)`: moves from `p` to `agent`'s current goal.
    pub distance: D,
}

impl<D: Fn(usize, Pos) -> Option<u32>> IntentSource for InWorld<'_, D> {
    fn grid(&self) -> &Grid {
        self.world.grid()
    }
    fn position(&self, agent: usize) -> Pos {
        self.world.positions()[agent]
    }
    fn previous(&self, agent: usize) -> Pos {
        self.previous[agent]
    }
    fn goal(&self, agent: usize) -> Pos {
        self.world.goals()[agent]
    }
    fn occupant(&self, p: Pos) -> Option<usize> {
        self.world.agent_at(p)
    }
    fn distance(&self, agent: usize, p: Pos) -> Option<u32> {
        (self.distance)(agent, p)
    }
}

/// Writes agent `me`'s intent planes (`INTENT_PLANES × F × F` floats) into `out`.
pub fn write_intent(source: &impl IntentSource, me: usize, size: usize, out: &mut [f32]) {
    let cells = size * size;
    assert_eq!(out.len(), INTENT_PLANES * cells, "an [11, F, F] buffer");
    out.fill(0.0);
    let at = source.position(me);
    let own = source.distance(me, at);
    let lo = -((size as i32 - 1) / 2);
    let grid = source.grid();
    for r in 0..size {
        for c in 0..size {
            let k = r * size + c;
            let cell = offset(grid, at, lo + r as i32, lo + c as i32);
            out[COST * cells + k] = match (cell.and_then(|p| source.distance(me, p)), own) {
                (Some(d), Some(o)) => scaled(d as i32 - o as i32),
                _ => 1.0,
            };
            let Some(j) = cell.and_then(|p| source.occupant(p)).filter(|&j| j != me) else {
                continue;
            };
            let (p, goal) = (source.position(j), source.goal(j));
            let greedy = descending(grid, p, |q| source.distance(j, q));
            for m in 0..4 {
                out[(GREEDY + m) * cells + k] = f32::from(greedy >> m & 1);
            }
            out[GOAL * cells + k] = scaled(i32::from(goal.row) - i32::from(p.row));
            out[(GOAL + 1) * cells + k] = scaled(i32::from(goal.col) - i32::from(p.col));
            if let Some(m) = last_move(source.previous(j), p) {
                out[(LAST_MOVE + m) * cells + k] = 1.0;
            }
        }
    }
}

/// A difference in moves, clipped to ±[`COST_CLIP`] and scaled to −1..=1.
fn scaled(moves: i32) -> f32 {
    moves.clamp(-COST_CLIP, COST_CLIP) as f32 / COST_CLIP as f32
}

/// The free cell `dr` rows and `dc` columns from `p`, if on the map.
fn offset(grid: &Grid, p: Pos, dr: i32, dc: i32) -> Option<Pos> {
    let (r, c) = (i32::from(p.row) + dr, i32::from(p.col) + dc);
    let on_map =
        (0..i32::from(grid.height())).contains(&r) && (0..i32::from(grid.width())).contains(&c);
    let q = Pos::new(r as u16, c as u16);
    (on_map && !grid.is_blocked(q)).then_some(q)
}

/// The index in `Action::MOVES` of the move from `from` to `to`, if they are adjacent.
fn last_move(from: Pos, to: Pos) -> Option<usize> {
    from.action_to(to)
        .and_then(|a| Action::MOVES.into_iter().position(|m| m == a))
}

#[cfg(test)]
mod tests {
    use super::*;
    use dtzoo_mapf::DistanceField;

    /// A still picture: agents at `now`, a step before at `before`, goals `goals`.
    struct Picture {
        grid: Grid,
        now: Vec<Pos>,
        before: Vec<Pos>,
        goals: Vec<Pos>,
        fields: Vec<DistanceField>,
    }

    impl Picture {
        fn new(
            rows: &[&str],
            now: &[(u16, u16)],
            before: &[(u16, u16)],
            goals: &[(u16, u16)],
        ) -> Picture {
            let grid = Grid::from_rows(rows).unwrap();
            let pos = |v: &[(u16, u16)]| v.iter().map(|&(r, c)| Pos::new(r, c)).collect::<Vec<_>>();
            let goals = pos(goals);
            let fields = goals
                .iter()
                .map(|&g| DistanceField::new(&grid, g))
                .collect();
            Picture {
                grid,
                now: pos(now),
                before: pos(before),
                goals,
                fields,
            }
        }

        fn planes(&self, me: usize, size: usize) -> Vec<f32> {
            let mut out = vec![f32::NAN; INTENT_PLANES * size * size];
            write_intent(self, me, size, &mut out);
            out
        }
    }

    impl IntentSource for Picture {
        fn grid(&self) -> &Grid {
            &self.grid
        }
        fn position(&self, agent: usize) -> Pos {
            self.now[agent]
        }
        fn previous(&self, agent: usize) -> Pos {
            self.before[agent]
        }
        fn goal(&self, agent: usize) -> Pos {
            self.goals[agent]
        }
        fn occupant(&self, p: Pos) -> Option<usize> {
            self.now.iter().position(|&q| q == p)
        }
        fn distance(&self, agent: usize, p: Pos) -> Option<u32> {
            self.fields[agent].get(p)
        }
    }

    fn plane(planes: &[f32], k: usize, size: usize) -> &[f32] {
        &planes[k * size * size..(k + 1) * size * size]
    }

    #[test]
    fn the_cost_plane_holds_each_cells_moves_home_against_the_agents_own() {
        // Agent 0 at (1, 1), goal (1, 4); a wall at (0, 2). 3×3 window: rows 0..=2,
        // cols 0..=2 of the map.
        let pic = Picture::new(
            &["..#..", ".....", "....."],
            &[(1, 1)],
            &[(1, 1)],
            &[(1, 4)],
        );
        let cost = pic.planes(0, 3);
        let cost = plane(&cost, COST, 3);
        let s = |m: i32| m as f32 / COST_CLIP as f32;
        // Own distance 3. Row 0: (0,0) 5, (0,1) 4, (0,2) wall.
        assert_eq!(cost[0..3], [s(2), s(1), 1.0]);
        // Row 1: 4, 3, 2. Row 2: 5, 4, 3.
        assert_eq!(cost[3..6], [s(1), s(0), s(-1)]);
        assert_eq!(cost[6..9], [s(2), s(1), s(0)]);
    }

    #[test]
    fn cells_off_the_map_and_far_differences_saturate() {
        let row = ".".repeat(30);
        let pic = Picture::new(&[&row], &[(0, 0)], &[(0, 0)], &[(0, 29)]);
        let p = pic.planes(0, 3);
        let cost = plane(&p, COST, 3);
        assert!(
            cost[0..3].iter().all(|&x| x == 1.0),
            "the row above is off the map"
        );
        assert_eq!(cost[3], 1.0, "the column left is off the map");
        assert_eq!(cost[5], -1.0 / COST_CLIP as f32);
        let far = Picture::new(&[&row], &[(0, 25)], &[(0, 25)], &[(0, 0)]);
        assert_eq!(
            plane(&far.planes(0, 63), COST, 63)[31 * 63 + 6],
            -1.0,
            "clipped at -20"
        );
    }

    #[test]
    fn another_agent_in_view_shows_its_way_home_its_goal_and_its_last_move() {
        // Agent 1 came down from (0, 2) to (1, 2); its goal is (2, 0).
        let pic = Picture::new(
            &["...", "...", "..."],
            &[(1, 1), (1, 2)],
            &[(1, 1), (0, 2)],
            &[(0, 0), (2, 0)],
        );
        let p = pic.planes(0, 3);
        // Agent 1 is at window cell (1, 2): index 5.
        let at = |k: usize| plane(&p, k, 3)[5];
        // From (1, 2) to (2, 0): down and left both descend; up and right do not.
        assert_eq!([at(1), at(2), at(3), at(4)], [0.0, 1.0, 1.0, 0.0]);
        let s = |m: i32| m as f32 / COST_CLIP as f32;
        assert_eq!([at(5), at(6)], [s(1), s(-2)]);
        // It moved down.
        let down = Action::MOVES
            .iter()
            .position(|&m| m == Action::Down)
            .unwrap();
        for m in 0..4 {
            assert_eq!(at(LAST_MOVE + m), f32::from(u8::from(m == down)));
        }
        // Nothing is drawn for the agent itself or at empty cells.
        for k in GREEDY..INTENT_PLANES {
            let pl = plane(&p, k, 3);
            assert!(
                pl.iter().enumerate().all(|(i, &x)| i == 5 || x == 0.0),
                "plane {k}"
            );
        }
    }

    #[test]
    fn an_agent_on_its_goal_has_no_way_home_and_a_waiting_one_no_last_move() {
        let pic = Picture::new(
            &["...."],
            &[(0, 0), (0, 1)],
            &[(0, 0), (0, 1)],
            &[(0, 3), (0, 1)],
        );
        let p = pic.planes(0, 3);
        // Agent 1 at window cell (1, 2): index 5.
        for k in GREEDY..INTENT_PLANES {
            assert_eq!(plane(&p, k, 3)[5], 0.0, "plane {k}");
        }
    }
}
