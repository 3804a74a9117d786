//! How an agent's logits become its action: the most likely one, or one sampled at a
//! temperature, among the actions its window allows; and what its window tells the
//! levers (an agent in the way, a resting agent crowded).

use crate::env::{Observation, Plane};
use crate::model::ACTIONS;
use dtzoo_mapf::Action;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// How one agent picks this step: the levers' `shape` sets it before any decides.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pick {
    /// Never a move into an obstacle the agent sees (the paper's agents may).
    pub mask_walls: bool,
    /// Sample from softmax(logits / temperature) instead of taking the most likely.
    pub temperature: Option<f32>,
}

impl Pick {
    /// The most likely action, walls masked as `mask_walls` says.
    pub fn greedy(&self, logits: &[f32], view: &Observation<'_>) -> Action {
        Action::ALL
            .into_iter()
            .filter(|&a| !self.mask_walls || is_free(view, a))
            .max_by(|x, y| logits[x.index() as usize].total_cmp(&logits[y.index() as usize]))
            .unwrap_or(Action::Wait)
    }

    /// The agent's action: greedy, or sampled with `rng` when a temperature is set.
    pub fn pick(&self, logits: &[f32], view: &Observation<'_>, rng: &mut ChaCha8Rng) -> Action {
        let allowed = |a: Action| !self.mask_walls || is_free(view, a);
        match self.temperature {
            None => self.greedy(logits, view),
            Some(t) => sample(logits, t, rng, allowed),
        }
    }

    /// Whether the agent is off its goal and its most likely move (walls masked as
    /// `mask_walls` says) leads into a cell where it sees an agent.
    pub fn is_blocked(&self, logits: &[f32], view: &Observation<'_>) -> bool {
        let c = (view.size() - 1) / 2;
        if view.get(Plane::OwnGoal, c, c) {
            return false;
        }
        let wanted = self.greedy(logits, view);
        wanted != Action::Wait && is_taken(view, wanted)
    }
}

/// The move of an agent stepping aside: sampled from the model's distribution at
/// `temperature` over the moves into cells without obstacles or agents it sees; a
/// wait where there is none.
pub fn aside(
    logits: &[f32],
    view: &Observation<'_>,
    temperature: f32,
    rng: &mut ChaCha8Rng,
) -> Action {
    sample(logits, temperature, rng, |a| {
        a != Action::Wait && is_free(view, a) && !is_taken(view, a)
    })
}

/// Samples among the `allowed` actions from softmax(logits / temperature); a wait
/// where none is allowed.
fn sample(
    logits: &[f32],
    temperature: f32,
    rng: &mut ChaCha8Rng,
    allowed: impl Fn(Action) -> bool,
) -> Action {
    let temp = temperature.max(1e-3);
    let top = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut weights = [0.0f32; ACTIONS];
    for a in Action::ALL {
        if allowed(a) {
            weights[a.index() as usize] = ((logits[a.index() as usize] - top) / temp).exp();
        }
    }
    let total: f32 = weights.iter().sum();
    if total <= 0.0 {
        return Action::Wait;
    }
    let mut u = rng.random::<f32>() * total;
    for a in Action::ALL {
        u -= weights[a.index() as usize];
        if u < 0.0 {
            return a;
        }
    }
    // Rounding left u at the top: a wait, or where it is not allowed the last move that is.
    if allowed(Action::Wait) {
        return Action::Wait;
    }
    Action::ALL
        .into_iter()
        .rev()
        .find(|&a| allowed(a))
        .unwrap_or(Action::Wait)
}

/// The window cell `action` leads the agent to, where that cell is inside its window.
fn target_cell(view: &Observation<'_>, action: Action) -> Option<(usize, usize)> {
    let c = (view.size() - 1) / 2;
    let (dr, dc) = action.delta();
    let (r, col) = (c as i32 + dr, c as i32 + dc);
    let inside = r >= 0 && col >= 0 && (r as usize) < view.size() && (col as usize) < view.size();
    inside.then_some((r as usize, col as usize))
}

/// Whether `action` keeps clear of the obstacles in the agent's window (waiting always
/// does; cells off the map are obstacles there).
pub fn is_free(view: &Observation<'_>, action: Action) -> bool {
    target_cell(view, action).is_none_or(|(r, c)| !view.get(Plane::Obstacles, r, c))
}

/// Whether the cell `action` leads to holds an agent the agent sees.
pub fn is_taken(view: &Observation<'_>, action: Action) -> bool {
    target_cell(view, action).is_some_and(|(r, c)| view.get(Plane::Agents, r, c))
}

/// Whether the agent stands on its own goal with another agent beside it (one of the
/// four cells it can step to) that stands on no goal the agent sees, so is off its own:
/// the situation in which a resting agent may be in someone's way.
pub fn is_crowded(view: &Observation<'_>) -> bool {
    let c = (view.size() - 1) / 2;
    view.get(Plane::OwnGoal, c, c)
        && [Action::Up, Action::Down, Action::Left, Action::Right]
            .into_iter()
            .any(|a| {
                target_cell(view, a).is_some_and(|(r, c)| {
                    view.get(Plane::Agents, r, c) && !view.get(Plane::OtherGoals, r, c)
                })
            })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{Observations, Observer, OnTarget, World};
    use dtzoo_mapf::Instance;
    use rand::SeedableRng;

    /// Agent 0 rests on its goal in a corridor; agent 1 stands beside it on a cell that
    /// is nobody's goal. One open row above agent 0's cell at `(0, 2)` when `up` is set.
    fn corridor(up: bool, second_goal: &str) -> (Instance, Observations) {
        let top = if up { "@@.@@" } else { "@@@@@" };
        let text = format!(
            r#"{{"name": "c", "grid": ["{top}", ".....", "@@@@@"], "starts": [[1, 2], [1, 1]], "goals": [[1, 2], {second_goal}], "max_steps": 16}}"#
        );
        let instance = dtzoo_mapf::format::json::parse_instance(&text, "c").unwrap();
        let world = World::new(&instance, OnTarget::Nothing);
        let mut obs = Observations::new(2, 10);
        Observer::new(instance.grid(), 10)
            .unwrap()
            .observe_all(&world, &mut obs);
        (instance, obs)
    }

    #[test]
    fn a_resting_agent_is_crowded_by_a_neighbour_off_every_goal_it_sees() {
        let (_, obs) = corridor(false, "[1, 4]");
        assert!(is_crowded(&obs.agent(0)));
        // Agent 1 is off its goal itself, so never crowded.
        assert!(!is_crowded(&obs.agent(1)));
        // A neighbour standing on a goal may be resting there: not crowded.
        let (_, obs) = corridor(false, "[1, 1]");
        assert!(!is_crowded(&obs.agent(0)));
    }

    /// An agent off its goal whose most likely move leads into an agent it sees is
    /// blocked; one on its goal, or whose move leads into a free cell, or that waits,
    /// is not.
    #[test]
    fn an_agent_pushing_into_another_is_blocked() {
        let c = Pick {
            mask_walls: true,
            temperature: None,
        };
        let (_, obs) = corridor(false, "[1, 4]");
        // Wait, up, down, left, right: agent 1 (at (1, 1)) wants right, into agent 0.
        let push_right = [0.0, 0.0, 0.0, 0.0, 4.0];
        assert!(c.is_blocked(&push_right, &obs.agent(1)));
        // Agent 0 rests on its goal: the yield rule's case, not this one.
        let push_left = [0.0, 0.0, 0.0, 4.0, 0.0];
        assert!(!c.is_blocked(&push_left, &obs.agent(0)));
        assert!(
            !c.is_blocked(&push_left, &obs.agent(1)),
            "left of agent 1 is free"
        );
        assert!(
            !c.is_blocked(&[4.0, 0.0, 0.0, 0.0, 0.0], &obs.agent(1)),
            "a wait"
        );
        // Up is a wall: masked, agent 1's most likely move is then the push right.
        let up_then_right = [0.0, 6.0, 0.0, 0.0, 4.0];
        assert!(c.is_blocked(&up_then_right, &obs.agent(1)));
        let unmasked = Pick {
            mask_walls: false,
            ..c
        };
        assert!(!unmasked.is_blocked(&up_then_right, &obs.agent(1)));
    }

    /// Stepping aside never waits, never walks into a wall or an agent it sees, and
    /// samples among the moves left, whatever the model prefers.
    #[test]
    fn stepping_aside_moves_into_free_cells_only() {
        // The model wants to wait, then to push into agent 1 on the left.
        let logits = [9.0, 0.0, 0.0, 5.0, -3.0];
        let (_, obs) = corridor(false, "[1, 4]");
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for _ in 0..50 {
            assert_eq!(aside(&logits, &obs.agent(0), 2.0, &mut rng), Action::Right);
        }
        let (_, obs) = corridor(true, "[1, 4]");
        let picks: Vec<Action> = (0..200)
            .map(|_| aside(&logits, &obs.agent(0), 2.0, &mut rng))
            .collect();
        assert!(
            picks
                .iter()
                .all(|a| matches!(a, Action::Up | Action::Right))
        );
        assert!(picks.contains(&Action::Up) && picks.contains(&Action::Right));
        // Walled in on every side but the agent's: it waits.
        let text = r#"{"name": "w", "grid": ["@@@", "@..", "@@@"], "starts": [[1, 1], [1, 2]], "goals": [[1, 1], [1, 2]], "max_steps": 4}"#;
        let instance = dtzoo_mapf::format::json::parse_instance(text, "w").unwrap();
        let mut obs = Observations::new(2, 10);
        Observer::new(instance.grid(), 10)
            .unwrap()
            .observe_all(&World::new(&instance, OnTarget::Nothing), &mut obs);
        assert_eq!(aside(&logits, &obs.agent(0), 2.0, &mut rng), Action::Wait);
    }
}
