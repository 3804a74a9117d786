//! Reward schemes: pure functions from an agent's step events to its rewards, so that
//! one store of events serves every scheme.

use super::events::StepEvent;
use std::fmt;
use std::str::FromStr;

/// The paper's schemes (the contract: book/src/architecture.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RewardScheme {
    /// Move −0.3; wait 0 on the goal, −0.5 off it; collision (with an agent or a wall)
    /// −5 instead; +20 instead of the move for the arrival from which the agent stays.
    #[default]
    Standard,
    /// `Standard`, plus +20 to every agent at the last step of a successful episode.
    Bonus,
}

impl RewardScheme {
    pub const MOVE: f32 = -0.3;
    pub const WAIT_ON_GOAL: f32 = 0.0;
    pub const WAIT_OFF_GOAL: f32 = -0.5;
    pub const COLLISION: f32 = -5.0;
    pub const ARRIVAL: f32 = 20.0;
    pub const SUCCESS_BONUS: f32 = 20.0;

    /// The reward of one step seen on its own: an arrival counts +20 when it happens.
    /// This is what a rollout lowers its return-to-go target by.
    pub fn step_reward(self, event: StepEvent) -> f32 {
        if event.gone() {
            0.0
        } else if event.cancel().is_some() {
            Self::COLLISION
        } else if event.arrived() {
            Self::ARRIVAL
        } else if event.moved() {
            Self::MOVE
        } else if event.on_goal() {
            Self::WAIT_ON_GOAL
        } else {
            Self::WAIT_OFF_GOAL
        }
    }

    /// Rewards of one agent's whole trajectory (`events[t]` is its step t+1) into `out`.
    /// Only the final arrival, the one after which the agent stays on its goal (or
    /// leaves the grid), earns +20; earlier arrivals count as moves.
    /// `success`: whether the episode ended with every agent on its goal.
    pub fn rewards(self, events: &[StepEvent], success: bool, out: &mut [f32]) {
        assert_eq!(events.len(), out.len(), "one reward per event");
        let final_arrival = final_arrival(events);
        for (t, (&e, r)) in events.iter().zip(out.iter_mut()).enumerate() {
            *r = self.step_reward(e);
            if e.arrived() && Some(t) != final_arrival {
                *r = Self::MOVE;
            }
        }
        if self == RewardScheme::Bonus
            && success
            && let Some(last) = out.last_mut()
        {
            *last += Self::SUCCESS_BONUS;
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            RewardScheme::Standard => "standard",
            RewardScheme::Bonus => "bonus",
        }
    }
}

/// The step at which the agent arrived for good, if it did.
fn final_arrival(events: &[StepEvent]) -> Option<usize> {
    let stays = |e: &StepEvent| e.on_goal() || e.gone();
    let first_of_run = events.len() - events.iter().rev().take_while(|e| stays(e)).count();
    events
        .get(first_of_run)
        .filter(|e| e.arrived())
        .map(|_| first_of_run)
}

/// Return-to-go: `out[t]` = Σ rewards[t..].
pub fn returns_to_go(rewards: &[f32], out: &mut [f32]) {
    assert_eq!(rewards.len(), out.len(), "one return per reward");
    let mut acc = 0.0;
    for (r, g) in rewards.iter().zip(out.iter_mut()).rev() {
        acc += r;
        *g = acc;
    }
}

/// What the returns-to-go a model learns from say while the agent stands on its goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OnGoalReturn {
    /// What the agent goes on to earn: more than 0 when it will leave and come back, so
    /// the return tells it whether to make way.
    #[default]
    Earned,
    /// 0, as `--target replan` says at acting time: whether to make way is learnt from
    /// what the agent sees, not read from its return.
    Rest,
}

impl OnGoalReturn {
    /// Applies the convention to one trajectory's returns-to-go (`events[t]` is step
    /// t+1). At step 0 the agent counts as on its goal if it waited there.
    pub fn apply(self, events: &[StepEvent], rtg: &mut [f32]) {
        if self == OnGoalReturn::Earned {
            return;
        }
        for (t, g) in rtg.iter_mut().enumerate() {
            let on_goal = match t {
                0 => events.first().is_some_and(|e| e.on_goal() && !e.moved()),
                t => events[t - 1].on_goal(),
            };
            if on_goal {
                *g = 0.0;
            }
        }
    }
}

/// What the returns-to-go a model learns from say while the agent is off its goal.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OffGoalReturn {
    /// What the agent goes on to earn: its waits, detours and steps aside included.
    #[default]
    Earned,
    /// What `--target replan --target-offset R` tells it at acting time: its shortest
    /// path's return from where it stands, plus R. The return then says nothing the
    /// window does not, so the model learns what was done under the return it will be
    /// given (a rule's step aside included) instead of reading it from a lower return.
    Replan(f32),
}

impl OffGoalReturn {
    /// Applies the convention to one trajectory's returns-to-go. `distances[t]`: the
    /// agent's distance to its goal at the start of step t (`None` once it is gone).
    pub fn apply(self, distances: &[Option<u32>], rtg: &mut [f32]) {
        let OffGoalReturn::Replan(offset) = self else {
            return;
        };
        for (&d, g) in distances.iter().zip(rtg) {
            if d.is_some_and(|d| d > 0) {
                *g = shortest_path_target(d, offset);
            }
        }
    }
}

/// What an agent `d` steps from its goal earns by walking there: +20 for the arrival,
/// −0.3 for each of the other moves; 0 on its goal (or with no way there).
pub fn shortest_path_return(d: Option<u32>) -> f32 {
    match d {
        Some(0) | None => 0.0,
        Some(d) => RewardScheme::ARRIVAL + RewardScheme::MOVE * (d - 1) as f32,
    }
}

/// A shortest-path target for an agent `d` steps from its goal (`--target replan`):
/// what the path earns, plus `offset` for an agent off its goal (`--target-offset`);
/// 0 on its goal.
pub fn shortest_path_target(d: Option<u32>, offset: f32) -> f32 {
    match d {
        Some(0) | None => 0.0,
        d => shortest_path_return(d) + offset,
    }
}

impl FromStr for RewardScheme {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "standard" => Ok(RewardScheme::Standard),
            "bonus" => Ok(RewardScheme::Bonus),
            _ => Err(format!("unknown reward scheme {s:?} (standard, bonus)")),
        }
    }
}

impl fmt::Display for RewardScheme {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::events::Cancel;

    fn mv() -> StepEvent {
        StepEvent::new(true, false, None)
    }
    fn arrive() -> StepEvent {
        StepEvent::new(true, true, None)
    }
    fn stay_on() -> StepEvent {
        StepEvent::new(false, true, None)
    }
    fn stay_off() -> StepEvent {
        StepEvent::new(false, false, None)
    }
    fn bump() -> StepEvent {
        StepEvent::new(false, false, Some(Cancel::Contested))
    }

    #[test]
    fn resting_returns_are_zero_on_the_goal_and_earned_elsewhere() {
        // Starts on its goal, steps aside, comes back, waits there.
        let events = [mv(), arrive(), stay_on()];
        let mut rewards = [0.0; 3];
        RewardScheme::Standard.rewards(&events, true, &mut rewards);
        let mut earned = [0.0; 3];
        returns_to_go(&rewards, &mut earned);
        assert_eq!(earned, [19.7, 20.0, 0.0]);
        let mut rest = earned;
        OnGoalReturn::Rest.apply(&events, &mut rest);
        // Step 0: it moved at once, so whether it stood on its goal is not known.
        assert_eq!(rest, [19.7, 20.0, 0.0]);
        let events = [stay_on(), mv(), arrive(), stay_on()];
        let mut rewards = [0.0; 4];
        RewardScheme::Standard.rewards(&events, true, &mut rewards);
        let mut rtg = [0.0; 4];
        returns_to_go(&rewards, &mut rtg);
        assert_eq!(rtg, [19.7, 19.7, 20.0, 0.0]);
        OnGoalReturn::Rest.apply(&events, &mut rtg);
        assert_eq!(rtg, [0.0, 0.0, 20.0, 0.0]);
        let mut same = earned;
        OnGoalReturn::Earned.apply(&[mv(), arrive(), stay_on()], &mut same);
        assert_eq!(same, earned);
    }

    fn close(a: &[f32], b: &[f32]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5)
    }

    #[test]
    fn replanned_returns_are_the_shortest_path_s_off_the_goal() {
        // Steps aside from its goal (distance 0 → 1), waits, comes back.
        let events = [mv(), stay_off(), arrive(), stay_on()];
        let mut rewards = [0.0; 4];
        RewardScheme::Standard.rewards(&events, true, &mut rewards);
        let mut rtg = [0.0; 4];
        returns_to_go(&rewards, &mut rtg);
        let distances = [Some(0), Some(1), Some(1), Some(0)];
        let mut earned = rtg;
        OffGoalReturn::Earned.apply(&distances, &mut earned);
        assert_eq!(earned, rtg);
        OffGoalReturn::Replan(5.0).apply(&distances, &mut rtg);
        let want = [19.2, 25.0, 25.0, 0.0];
        assert!(
            close(&rtg, &want),
            "{rtg:?}: on the goal the return is left"
        );
        // Three cells away: 20 − 0.3 · 2, plus the offset; gone, left as it was.
        let mut far = [1.0, 2.0];
        OffGoalReturn::Replan(0.5).apply(&[Some(3), None], &mut far);
        assert!(close(&far, &[19.9, 2.0]), "{far:?}");
    }

    #[test]
    fn standard_rewards_only_the_final_arrival() {
        let events = [
            mv(),
            arrive(),
            mv(),
            bump(),
            stay_off(),
            arrive(),
            stay_on(),
        ];
        let mut r = [0.0; 7];
        RewardScheme::Standard.rewards(&events, true, &mut r);
        assert_eq!(r, [-0.3, -0.3, -0.3, -5.0, -0.5, 20.0, 0.0]);
        let mut g = [0.0; 7];
        returns_to_go(&r, &mut g);
        assert!((g[0] - 13.6).abs() < 1e-5, "{g:?}");
        assert_eq!(g[6], 0.0);
    }

    #[test]
    fn bonus_adds_twenty_at_the_end_of_a_success() {
        let events = [mv(), arrive(), stay_on()];
        let mut r = [0.0; 3];
        RewardScheme::Bonus.rewards(&events, true, &mut r);
        assert_eq!(r, [-0.3, 20.0, 20.0]);
        RewardScheme::Bonus.rewards(&events, false, &mut r);
        assert_eq!(r, [-0.3, 20.0, 0.0]);
    }

    #[test]
    fn leaving_the_goal_loses_the_arrival() {
        let events = [arrive(), mv(), stay_off()];
        let mut r = [0.0; 3];
        RewardScheme::Standard.rewards(&events, false, &mut r);
        assert_eq!(r, [-0.3, -0.3, -0.5]);
        let finish = [mv(), arrive(), StepEvent::left_grid()];
        RewardScheme::Standard.rewards(&finish, true, &mut r);
        assert_eq!(r, [-0.3, 20.0, 0.0]);
    }
}
