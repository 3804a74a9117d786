//! Where an episode's agent-steps go (`dtzoo runs --steps`): resting on goals, moving
//! closer, moving away, waiting with the way free or taken, and moves the simulator
//! cancelled, by why. Replayed from a run's action log, so any run can be read this way.

use crate::env::{Cancel, OnTarget, StepEvent, World};
use dtzoo_mapf::{Action, DistanceField, Instance, Pos};
use serde::Serialize;
use std::collections::HashMap;

/// What one agent did with one step, judged by its shortest-path distance to its goal
/// (on the map, other agents ignored) before and after.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StepUse {
    /// On its goal before and after the step.
    Resting,
    /// It stepped off its goal.
    LeftGoal,
    /// Off its goal, it moved one step closer.
    Closer,
    /// Off its goal, it moved one step farther.
    Away,
    /// Off its goal, it waited while a neighbouring cell closer to the goal held no agent.
    WaitedFree,
    /// Off its goal, it waited and every neighbouring cell closer to the goal held an
    /// agent (or there was none).
    WaitedTaken,
    /// Its move was cancelled: a swap.
    Swap,
    /// Its move was cancelled: another agent won the cell or stayed in it.
    Contested,
    /// Its move was cancelled: sent back down a chain.
    Cascade,
    /// Its move was into an obstacle or off the map.
    Blocked,
}

impl StepUse {
    pub const ALL: [StepUse; 10] = [
        StepUse::Resting,
        StepUse::LeftGoal,
        StepUse::Closer,
        StepUse::Away,
        StepUse::WaitedFree,
        StepUse::WaitedTaken,
        StepUse::Swap,
        StepUse::Contested,
        StepUse::Cascade,
        StepUse::Blocked,
    ];

    pub fn name(self) -> &'static str {
        match self {
            StepUse::Resting => "resting",
            StepUse::LeftGoal => "left goal",
            StepUse::Closer => "closer",
            StepUse::Away => "away",
            StepUse::WaitedFree => "waited, way free",
            StepUse::WaitedTaken => "waited, way taken",
            StepUse::Swap => "swap",
            StepUse::Contested => "contested",
            StepUse::Cascade => "cascade",
            StepUse::Blocked => "into a wall",
        }
    }

    /// Its key in JSON.
    pub fn key(self) -> &'static str {
        match self {
            StepUse::Resting => "resting",
            StepUse::LeftGoal => "left_goal",
            StepUse::Closer => "closer",
            StepUse::Away => "away",
            StepUse::WaitedFree => "waited_free",
            StepUse::WaitedTaken => "waited_taken",
            StepUse::Swap => "swap",
            StepUse::Contested => "contested",
            StepUse::Cascade => "cascade",
            StepUse::Blocked => "blocked",
        }
    }

    /// Its place in [`StepUse::ALL`], which lists the uses in declaration order.
    fn index(self) -> usize {
        self as usize
    }
}

/// Agent-steps counted by [`StepUse`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StepTally {
    counts: [u64; StepUse::ALL.len()],
}

impl StepTally {
    pub fn add(&mut self, other: &StepTally) {
        for (a, b) in self.counts.iter_mut().zip(other.counts) {
            *a += b;
        }
    }

    pub fn count(&self, what: StepUse) -> u64 {
        self.counts[what.index()]
    }

    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// The share of all agent-steps (0 when there are none).
    pub fn share(&self, what: StepUse) -> f64 {
        match self.total() {
            0 => 0.0,
            t => self.count(what) as f64 / t as f64,
        }
    }

    fn bump(&mut self, what: StepUse) {
        self.counts[what.index()] += 1;
    }
}

impl Serialize for StepTally {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = s.serialize_map(Some(StepUse::ALL.len() + 1))?;
        map.serialize_entry("agent_steps", &self.total())?;
        for u in StepUse::ALL {
            map.serialize_entry(u.key(), &self.count(u))?;
        }
        map.end()
    }
}

/// Replays one episode's action log (one row of actions per step) and counts what
/// every agent did with every step (goal changes included: each step is judged
/// against the goal the agent had at its start).
pub fn tally_episode(instance: &Instance, actions: &[Vec<u8>]) -> Result<StepTally, String> {
    let grid = instance.grid();
    let n = instance.agents();
    let mut world = World::new(instance, OnTarget::Nothing);
    let mut events = vec![StepEvent::default(); n];
    let mut fields: HashMap<Pos, DistanceField> = HashMap::new();
    let mut joint = Vec::with_capacity(n);
    let mut before: Vec<Pos> = Vec::with_capacity(n);
    let mut goals: Vec<Pos> = Vec::with_capacity(n);
    let mut tally = StepTally::default();
    for (t, step) in actions.iter().enumerate() {
        if world.is_done() {
            break;
        }
        joint.clear();
        for &a in step {
            joint.push(Action::from_index(a).ok_or_else(|| format!("step {t}: action {a}"))?);
        }
        before.clear();
        before.extend_from_slice(world.positions());
        goals.clear();
        goals.extend_from_slice(world.goals());
        world
            .step(&joint, &mut events)
            .map_err(|e| format!("step {t}: {e}"))?;
        for i in 0..n {
            let (from, goal, e) = (before[i], goals[i], events[i]);
            let field = fields
                .entry(goal)
                .or_insert_with(|| DistanceField::new(grid, goal));
            let what = if from == goal {
                if e.moved() {
                    StepUse::LeftGoal
                } else {
                    StepUse::Resting
                }
            } else if let Some(c) = e.cancel() {
                match c {
                    Cancel::Swap => StepUse::Swap,
                    Cancel::Contested => StepUse::Contested,
                    Cancel::Cascade => StepUse::Cascade,
                    Cancel::Blocked => StepUse::Blocked,
                }
            } else if e.moved() {
                let to = world.positions()[i];
                match (field.get(from), field.get(to)) {
                    (Some(a), Some(b)) if b < a => StepUse::Closer,
                    _ => StepUse::Away,
                }
            } else {
                let here = field.get(from);
                let free_closer = grid.neighbours(from).any(|p| {
                    matches!((field.get(p), here), (Some(d), Some(h)) if d < h)
                        && !before.contains(&p)
                });
                if free_closer {
                    StepUse::WaitedFree
                } else {
                    StepUse::WaitedTaken
                }
            };
            tally.bump(what);
        }
    }
    Ok(tally)
}

/// A run's tallies for the episodes of one agent count that failed or succeeded.
#[derive(Debug, Clone, Serialize)]
pub struct StepRow {
    pub agents: usize,
    pub solved: bool,
    pub episodes: usize,
    #[serde(flatten)]
    pub tally: StepTally,
}

/// Adds one episode (its agent count, whether it succeeded, its tally) to `rows`,
/// kept in order of agent count, failed before solved.
pub fn add_to_rows(rows: &mut Vec<StepRow>, agents: usize, solved: bool, tally: &StepTally) {
    let key = (agents, solved);
    match rows.binary_search_by_key(&key, |r| (r.agents, r.solved)) {
        Ok(i) => {
            rows[i].episodes += 1;
            rows[i].tally.add(tally);
        }
        Err(i) => rows.insert(
            i,
            StepRow {
                agents,
                solved,
                episodes: 1,
                tally: *tally,
            },
        ),
    }
}

/// The rows as a table: each use's share of the agent-steps, in per cent.
pub fn table(rows: &[StepRow], markdown: bool) -> String {
    let mut header = vec!["agents", "episodes", "agent-steps"];
    header.extend(StepUse::ALL.iter().map(|u| u.name()));
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let mut row = vec![
                r.agents.to_string(),
                format!(
                    "{} {}",
                    r.episodes,
                    if r.solved { "solved" } else { "failed" }
                ),
                r.tally.total().to_string(),
            ];
            row.extend(
                StepUse::ALL
                    .iter()
                    .map(|&u| format!("{:.1}", 100.0 * r.tally.share(u))),
            );
            row
        })
        .collect();
    super::report::table(&header, &body, markdown)
}

#[cfg(test)]
mod tests {
    use super::*;
    use dtzoo_mapf::format::json::parse_instance;

    fn corridor() -> Instance {
        // Two agents head-on in a corridor with a free cell above its middle.
        let text = serde_json::json!({
            "name": "c", "grid": ["##.##", ".....", "#####"],
            "starts": [[1, 0], [1, 4]], "goals": [[1, 4], [1, 0]], "max_steps": 16,
        });
        parse_instance(&text.to_string(), "test").expect("instance")
    }

    #[test]
    fn every_agent_step_is_counted_once_by_what_it_did() {
        let inst = corridor();
        let (r, l, w, d) = (
            Action::Right.index(),
            Action::Left.index(),
            Action::Wait.index(),
            Action::Down.index(),
        );
        let steps = vec![
            vec![r, l], // both closer: (1,1) and (1,3)
            vec![r, w], // 0 closer to (1,2); 1 waits with (1,2) free
            vec![r, l], // 0 into (1,3) and 1 into (1,2): a swap for both
            vec![d, w], // 0 into a wall; 1 waits, its way (1,2) taken by 0
            vec![w, w], // both wait, each way taken by the other
        ];
        let t = tally_episode(&inst, &steps).expect("replays");
        assert_eq!(t.total(), 10);
        assert_eq!(t.count(StepUse::Closer), 3);
        assert_eq!(t.count(StepUse::Swap), 2);
        assert_eq!(t.count(StepUse::Blocked), 1);
        assert_eq!(t.count(StepUse::WaitedFree), 1);
        assert_eq!(t.count(StepUse::WaitedTaken), 3);
        assert_eq!(t.count(StepUse::Away), 0);
        assert!((t.share(StepUse::Closer) - 0.3).abs() < 1e-12);
    }

    #[test]
    fn resting_leaving_and_moving_away_are_told_apart() {
        let inst = parse_instance(
            r#"{"name":"o","grid":["...","..."],"starts":[[0,0],[1,2]],
                "goals":[[0,0],[0,2]],"max_steps":8}"#,
            "test",
        )
        .expect("instance");
        let (d, w, u, r) = (
            Action::Down.index(),
            Action::Wait.index(),
            Action::Up.index(),
            Action::Right.index(),
        );
        // 0 rests, then leaves its goal; 1 moves away (left), then comes back and up.
        let steps = vec![vec![w, Action::Left.index()], vec![d, r], vec![u, u]];
        let t = tally_episode(&inst, &steps).expect("replays");
        assert_eq!(t.count(StepUse::Resting), 1);
        assert_eq!(t.count(StepUse::LeftGoal), 1);
        assert_eq!(t.count(StepUse::Away), 1);
        assert_eq!(t.count(StepUse::Closer), 3);
        assert_eq!(t.total(), 6);
    }

    #[test]
    fn rows_group_by_agent_count_failed_first() {
        let t = tally_episode(&corridor(), &[vec![3, 4]]).expect("replays");
        let mut rows = Vec::new();
        for (agents, solved) in [(8, true), (2, false), (8, false), (8, true)] {
            add_to_rows(&mut rows, agents, solved, &t);
        }
        let keys: Vec<_> = rows
            .iter()
            .map(|r| (r.agents, r.solved, r.episodes))
            .collect();
        assert_eq!(keys, [(2, false, 1), (8, false, 1), (8, true, 2)]);
        assert_eq!(rows[2].tally.total(), 2 * t.total());
    }

    #[test]
    fn all_lists_the_uses_in_declaration_order() {
        for (i, u) in StepUse::ALL.into_iter().enumerate() {
            assert_eq!(u.index(), i, "{}", u.name());
        }
    }

    #[test]
    fn an_action_that_is_not_one_is_refused() {
        assert!(tally_episode(&corridor(), &[vec![9, 0]]).is_err());
    }
}
