//! The policy with no model (`--moves shortest-path`): each agent proposes a move its
//! heuristic planes mark, at its own cell, as one step closer to its goal, ties broken
//! by a hash of the step and the lane (so a run replays exactly, whatever the thread
//! count), and a wait where none is marked (on its goal, or cut off from it). What the
//! levers then do to these logits they do to the DT's.

use super::policy::{Policy, Seen};
use crate::env::{HEURISTIC_PLANES, ObsKind, StepEvent};
use crate::model::ACTIONS;
use dtzoo_mapf::Action;

/// A marked move's logit (plus a tie-break below 1), a wait's, an unmarked move's.
const MARKED: f32 = 2.0;
const WAIT: f32 = 1.0;
const UNMARKED: f32 = 0.0;

#[derive(Debug, Default)]
pub struct ShortestPath {
    /// Each lane's number when its wave began: the tie-break's key, kept across
    /// [`Policy::retain`].
    ids: Vec<u64>,
    t: u64,
}

impl ShortestPath {
    pub fn new() -> ShortestPath {
        ShortestPath::default()
    }
}

/// A number in [0, 1) from `key` (SplitMix64's finaliser).
fn unit(key: u64) -> f32 {
    let mut z = key.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
}

impl Policy for ShortestPath {
    fn observation(&self) -> ObsKind {
        ObsKind::Heuristic
    }

    fn reset(&mut self, targets: &[f32]) {
        self.ids = (0..targets.len() as u64).collect();
        self.t = 0;
    }

    fn lanes(&self) -> usize {
        self.ids.len()
    }

    fn logits(&mut self, observations: &[Seen<'_>]) -> Vec<f32> {
        let mut out = Vec::with_capacity(self.ids.len() * ACTIONS);
        let mut lane = 0;
        for o in observations {
            let f = o.planes.size();
            let c = (f - 1) / 2;
            for i in 0..o.planes.agents() {
                let rows = &o.heuristic[i * HEURISTIC_PLANES * f..(i + 1) * HEURISTIC_PLANES * f];
                let key = (self.t << 32 | self.ids[lane]) * 8;
                out.push(WAIT);
                for m in 0..Action::MOVES.len() {
                    let marked = rows[m * f + c] >> c & 1 == 1;
                    out.push(if marked {
                        MARKED + unit(key + m as u64)
                    } else {
                        UNMARKED
                    });
                }
                lane += 1;
            }
        }
        assert_eq!(
            lane,
            self.ids.len(),
            "reset() with one target per agent first"
        );
        out
    }

    fn record(&mut self, _: &[Action]) {}

    fn set_return(&mut self, _: usize, _: f32) {}

    fn observe(&mut self, _: &[StepEvent]) {
        self.t += 1;
    }

    fn retain(&mut self, keep: &[bool]) {
        let mut k = keep.iter();
        self.ids.retain(|_| k.next().copied().unwrap_or(false));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{Descent, Observations, Observer, OnTarget, World};
    use dtzoo_mapf::format::json::parse_instance;

    /// The proposed move is the shortest path's, a wait once on the goal; the ties
    /// between two marked moves do not always go the same way.
    #[test]
    fn agents_follow_their_shortest_paths_and_wait_on_their_goals() {
        let text = r#"{"name": "s", "grid": ["......", ".####.", "......"], "starts": [[0, 0], [2, 5]], "goals": [[2, 0], [2, 5]], "max_steps": 16}"#;
        let inst = parse_instance(text, "s").unwrap();
        let mut world = World::new(&inst, OnTarget::Nothing);
        let mut observer = Observer::new(inst.grid(), 10).unwrap();
        let mut obs = Observations::new(2, 10);
        let descents: Vec<Descent> = inst
            .goals()
            .iter()
            .map(|&g| Descent::new(inst.grid(), g))
            .collect();
        let mut policy = ShortestPath::new();
        policy.reset(&[0.0, 0.0]);
        let mut events = vec![StepEvent::default(); 2];
        let mut steps = 0;
        while !world.is_done() {
            observer.observe_all(&world, &mut obs);
            let mut heuristic = vec![0u64; 2 * HEURISTIC_PLANES * 10];
            for (i, d) in descents.iter().enumerate() {
                let rows = &mut heuristic[i * 40..(i + 1) * 40];
                d.write(world.positions()[i], 10, rows);
            }
            let logits = policy.logits(&[Seen {
                planes: &obs,
                heuristic: &heuristic,
                intent: &[],
            }]);
            let joint: Vec<Action> = (0..2)
                .map(|a| {
                    let l = &logits[a * ACTIONS..(a + 1) * ACTIONS];
                    let best = (0..ACTIONS).max_by(|&x, &y| l[x].total_cmp(&l[y])).unwrap();
                    Action::ALL[best]
                })
                .collect();
            assert_eq!(joint[1], Action::Wait, "agent 1 stands on its goal");
            world.step(&joint, &mut events).unwrap();
            policy.observe(&events);
            steps += 1;
        }
        assert_eq!(steps, 2, "agent 0's shortest path is two moves down");
        // Two marked moves: over many keys the tie-break goes both ways.
        let ups = (0..64).filter(|&t| unit(t * 8) > unit(t * 8 + 1)).count();
        assert!(ups > 8 && ups < 56, "{ups}");
    }
}
