//! Lever: where each agent's return-to-go starts (`--target`), and how far above its
//! shortest path's return (`--target-offset`).

use super::lever::{Aim, Lever, Stepped};
use super::pick::is_crowded;
use super::value::{finite, text_serde};
use super::{Acting, LeverOptions};
use clap::Args;
use dtzoo_mapf::Instance;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

#[derive(Debug, Clone, Copy, PartialEq, Default, Args, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TargetOptions {
    /// Each agent's starting return-to-go: a number, `auto` (what its own shortest path
    /// would earn: 20 - 0.3 (d - 1), again after a goal change), or `replan` (that,
    /// from where it stands, at every step) [paper: auto].
    #[arg(long, required = false)]
    pub target: Target,
    /// Added to every `auto` or `replan` return-to-go target of an agent off its goal
    /// (its start, every replanned step, a detour's way, a new goal's): ask for more
    /// than the shortest path earns [paper: 0].
    #[arg(long, value_name = "R", required = false, allow_negative_numbers = true, value_parser = finite)]
    pub target_offset: f32,
    /// The `replan` return-to-go of an agent on its goal: `rest` (0: it stays there for
    /// good), `crowded:R` (R while it sees an agent beside it that stands on no goal it
    /// sees, else 0), or `always:R`. In the data an agent on its goal that will leave it
    /// and come back holds what that earns (+20 − 0.3 per move: 19.7 for one step
    /// aside), so R asks the model itself to make way [paper: rest].
    #[arg(long, value_name = "WHEN", required = false)]
    pub on_goal_target: OnGoal,
}

/// The return-to-go of an agent on its goal under `replan` (`--on-goal-target`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum OnGoal {
    /// 0: the return of an agent that stays.
    #[default]
    Rest,
    /// R while the agent is crowded (an agent beside it off every goal it sees).
    Crowded(f32),
    /// R at every step on the goal.
    Always(f32),
}

impl OnGoal {
    /// The return-to-go of an agent on its goal; `crowded`: whether it is.
    fn value(self, crowded: impl FnOnce() -> bool) -> f32 {
        match self {
            OnGoal::Always(r) => r,
            OnGoal::Crowded(r) if crowded() => r,
            OnGoal::Rest | OnGoal::Crowded(_) => 0.0,
        }
    }
}

impl FromStr for OnGoal {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let unknown = || format!("on-goal target `{s}`: rest, crowded:R or always:R");
        if s == "rest" {
            return Ok(OnGoal::Rest);
        }
        let (when, value) = s.split_once(':').ok_or_else(unknown)?;
        let r = finite(value).map_err(|_| unknown())?;
        match when {
            "crowded" => Ok(OnGoal::Crowded(r)),
            "always" => Ok(OnGoal::Always(r)),
            _ => Err(unknown()),
        }
    }
}

impl fmt::Display for OnGoal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OnGoal::Rest => f.write_str("rest"),
            OnGoal::Crowded(r) => write!(f, "crowded:{r}"),
            OnGoal::Always(r) => write!(f, "always:{r}"),
        }
    }
}

text_serde!(OnGoal);

/// Where each agent's return-to-go starts.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Target {
    /// The same value for every agent.
    Fixed(f32),
    /// What the agent's own shortest path would earn under the standard scheme:
    /// +20 for the arrival, −0.3 for each of the other moves (the data's typical R̂₀).
    #[default]
    ShortestPath,
    /// [`Target::ShortestPath`] from where the agent stands, again at every step (0 on
    /// its goal): the return-to-go never drifts with the collisions and waits behind it.
    Replan,
}

impl FromStr for Target {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "auto" => Ok(Target::ShortestPath),
            "replan" => Ok(Target::Replan),
            v => finite(v)
                .map(Target::Fixed)
                .map_err(|_| format!("target `{v}`: a number, `auto` or `replan`")),
        }
    }
}

impl fmt::Display for Target {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Target::Fixed(v) => write!(f, "{v}"),
            Target::ShortestPath => f.write_str("auto"),
            Target::Replan => f.write_str("replan"),
        }
    }
}

text_serde!(Target);

pub use crate::env::{shortest_path_return, shortest_path_target};

impl Target {
    /// Each agent's starting return-to-go; `offset` is added to the shortest-path
    /// targets (see [`shortest_path_target`]), not to a fixed one.
    pub fn for_instance(self, instance: &dtzoo_mapf::Instance, offset: f32) -> Vec<f32> {
        (0..instance.agents())
            .map(|i| match self {
                Target::Fixed(v) => v,
                Target::ShortestPath | Target::Replan => {
                    let (goal, start) = (instance.goals()[i], instance.starts()[i]);
                    let field = dtzoo_mapf::distance::DistanceField::covering(
                        instance.grid(),
                        goal,
                        start,
                        0,
                        0,
                    );
                    shortest_path_target(field.get(start), offset)
                }
            })
            .collect()
    }
}

/// The rule: where each return-to-go starts, and where it is set again (every step
/// for `replan`, at a new goal for `auto`).
pub struct Aiming {
    target: Target,
    offset: f32,
    on_goal: OnGoal,
}

impl LeverOptions for TargetOptions {
    fn check(&self) -> Result<(), String> {
        if self.target_offset != 0.0 && matches!(self.target, Target::Fixed(_)) {
            return Err(
                "--target-offset raises `auto` or `replan` targets, not a fixed --target".into(),
            );
        }
        if self.on_goal_target != OnGoal::Rest && self.target != Target::Replan {
            return Err("--on-goal-target sets `replan` targets (--target replan)".into());
        }
        Ok(())
    }

    fn lever(&self, _: &Acting, _: &Instance) -> Option<Box<dyn Lever>> {

        Some(Box::new(Aiming {
            target: self.target,
            offset: self.target_offset,
            on_goal: self.on_goal_target,
        }))
    }
}

impl Lever for Aiming {
    fn begin(&mut self, instance: &dtzoo_mapf::Instance, returns: &mut [f32]) {
        returns.copy_from_slice(&self.target.for_instance(instance, self.offset));
    }

    fn aim(&mut self, ctx: &mut Aim<'_>) {
        if self.target != Target::Replan {
            return;
        }
        let s = ctx.scene;
        for i in 0..s.positions.len() {
            // A detouring agent aims at what its way round would earn.
            let d = match ctx.ways[i] {
                Some(d) => Some(d),
                None => ctx.fields.distance(s.grid, s.goals[i], s.positions[i]),
            };
            ctx.returns[i] = Some(match d {
                Some(0) => self.on_goal.value(|| is_crowded(&ctx.views.agent(i))),
                d => shortest_path_target(d, self.offset),
            });
        }
    }

    fn stepped(&mut self, ctx: &mut Stepped<'_>) {
        if self.target != Target::ShortestPath {
            return;
        }
        let s = ctx.scene;
        for (i, _) in ctx.new_goal.iter().enumerate().filter(|(_, n)| **n) {
            let d = ctx.fields.distance(s.grid, s.goals[i], s.positions[i]);
            ctx.returns[i] = Some(shortest_path_target(d, self.offset));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_parse_and_print_as_given() {
        for text in ["auto", "replan", "7", "-2.5"] {
            assert_eq!(text.parse::<Target>().unwrap().to_string(), text);
        }
        assert!("nan".parse::<Target>().is_err() && "far".parse::<Target>().is_err());
        for text in ["rest", "crowded:19.7", "always:20"] {
            assert_eq!(text.parse::<OnGoal>().unwrap().to_string(), text);
        }
        for text in ["crowded", "always:x", "often:1", "crowded:nan"] {
            assert!(text.parse::<OnGoal>().is_err(), "{text}");
        }
    }
}
