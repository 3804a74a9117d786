//! Lever: what the agents' chosen actions pass through before they are played
//! (`--shield`), and where a shielded agent's ranking of its actions comes from
//! (`--shield-ranking`). The shield itself is [`Pibt`].

use super::lever::{Lever, Resolve, Turn};
use super::value::text_serde;
use super::{Acting, LeverOptions, Setting};
mod pibt;

use clap::Args;
use dtzoo_mapf::Instance;
use dtzoo_mapf::{Action, Pos};
pub use pibt::{Pibt, Ranking, blended_ranking, distance_ranking, ranking};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

#[derive(Debug, Clone, Copy, PartialEq, Default, Args, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ShieldOptions {
    /// What the agents' chosen actions pass through before they are played: `none`
    /// (the paper's decentralised agents) or `pibt` (CS-PIBT over each agent's ranking
    /// of its actions, see --shield-ranking; agents decide by priority, the longest off
    /// their goals first, and one that wants a neighbour's cell makes the neighbour
    /// move first: neighbours communicate; no move is cancelled), with `+swap`
    /// (LaCAM3's swap operation in corridors) and/or `+away` (a pushed agent steps out
    /// of its pusher's way first), e.g. `pibt+swap+away` [paper: none].
    #[arg(long, required = false)]
    pub shield: Shield,
    /// With --shield: where an agent's ranking of its actions comes from: `policy` (its
    /// choice, then its logits), `distance` (the distance each action leaves it from
    /// its goal, ties at random, seeded by --seed: the shield without the DT, an
    /// ablation) or `blend:W` (each action's logit less W times the steps it adds to
    /// the distance from its goal) [paper: policy].
    #[arg(long, required = false)]
    pub shield_ranking: Ranked,
}

/// Which shield, if any, the agents' chosen actions pass through.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Shield {
    /// The chosen actions are played as they are (the paper's).
    #[default]
    None,
    /// PIBT over each agent's ranking ([`Pibt`]): `pibt`, with `+swap` and `+away` as
    /// written.
    Pibt {
        /// LaCAM3's swap operation: an agent that can only get past another in a
        /// corridor by swapping backs off and pulls the other along.
        swap: bool,
        /// A pushed agent takes the cells that bring its pusher no closer to its goal
        /// first (out of its way rather than ahead of it).
        away: bool,
    },
}

impl FromStr for Shield {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || format!("--shield `{s}`: none, or pibt with +swap and/or +away");
        let mut parts = s.split('+');
        match parts.next() {
            Some("none") if parts.clone().next().is_none() => return Ok(Shield::None),
            Some("pibt") => {}
            _ => return Err(bad()),
        }
        let (mut swap, mut away) = (false, false);
        for part in parts {
            let flag = match part {
                "swap" => &mut swap,
                "away" => &mut away,
                _ => return Err(bad()),
            };
            if *flag {
                return Err(bad());
            }
            *flag = true;
        }
        Ok(Shield::Pibt { swap, away })
    }
}

impl fmt::Display for Shield {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Shield::None => f.write_str("none"),
            Shield::Pibt { swap, away } => {
                f.write_str("pibt")?;
                if swap {
                    f.write_str("+swap")?;
                }
                if away {
                    f.write_str("+away")?;
                }
                Ok(())
            }
        }
    }
}

/// Where a shielded agent's ranking of its actions comes from.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Ranked {
    /// Its policy: the action it chose, then the others by its logits (CS-PIBT's).
    #[default]
    Policy,
    /// The distance each action leaves it from its goal, ties at random: the shield
    /// without the DT (an ablation: what PIBT alone does).
    Distance,
    /// Each action's logit less this weight times the steps it adds to the agent's
    /// distance from its goal (−1, 0 or +1): the DT's preferences, bent towards the
    /// shortest path ([`blended_ranking`]).
    Blend(f32),
}

impl FromStr for Ranked {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || format!("--shield-ranking `{s}`: policy, distance or blend:W (W ≥ 0)");
        match s {
            "policy" => Ok(Ranked::Policy),
            "distance" => Ok(Ranked::Distance),
            _ => {
                let w: f32 = s
                    .strip_prefix("blend:")
                    .and_then(|w| w.parse().ok())
                    .ok_or_else(bad)?;
                if w.is_finite() && w >= 0.0 {
                    Ok(Ranked::Blend(w))
                } else {
                    Err(bad())
                }
            }
        }
    }
}

impl fmt::Display for Ranked {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Ranked::Policy => f.write_str("policy"),
            Ranked::Distance => f.write_str("distance"),
            Ranked::Blend(w) => write!(f, "blend:{w}"),
        }
    }
}

text_serde!(Shield, Ranked);

/// The rule: each agent ranks its actions as it chooses, and PIBT turns the rankings
/// into a joint action without conflicts (not on a step a steerer chose).
pub struct Shielding {
    pibt: Pibt,
    ranked: Ranked,
    rankings: Vec<Ranking>,
}

impl LeverOptions for ShieldOptions {
    fn check(&self) -> Result<(), String> {
        if self.shield == Shield::None && self.shield_ranking != Ranked::Policy {
            return Err("--shield-ranking ranks for a --shield".into());
        }
        Ok(())
    }

    fn draws(&self) -> bool {
        self.shield_ranking == Ranked::Distance
    }

    /// A pushed neighbour moves first: the agents communicate.
    fn setting(&self) -> Setting {
        match self.shield {
            Shield::None => Setting::Decentralised,
            _ => Setting::Neighbours,
        }
    }

    fn lever(&self, _: &Acting, instance: &Instance) -> Option<Box<dyn Lever>> {

        let Shield::Pibt { swap, away } = self.shield else {
            return None;
        };
        let n = instance.agents();
        Some(Box::new(Shielding {
            pibt: Pibt::new(instance.grid(), n, swap, away),
            ranked: self.shield_ranking,
            rankings: vec![Action::ALL; n],
        }))
    }
}

impl Lever for Shielding {
    fn chosen(&mut self, turn: &mut Turn<'_>, action: Action) {
        let field = turn.fields.of(turn.grid, turn.goal, turn.at);
        let dist = |c: Pos| field.get(c).unwrap_or(u32::MAX / 2);
        self.rankings[turn.agent] = match self.ranked {
            Ranked::Policy => ranking(action, turn.logits),
            Ranked::Distance => {
                let noise = std::array::from_fn(|_| turn.rng.random::<f32>());
                distance_ranking(turn.grid, turn.at, dist, noise)
            }
            Ranked::Blend(w) => blended_ranking(turn.grid, turn.at, dist, turn.logits, w),
        };
    }

    fn resolve(&mut self, ctx: &mut Resolve<'_>) {
        // The steerer's steps are played as it chose them.
        if ctx.steered {
            return;
        }
        let (fields, s) = (ctx.fields, ctx.scene);
        // `chosen` made every agent's goal field this step.
        let dist = |i: usize, c: Pos| {
            fields
                .made(s.goals[i])
                .and_then(|f| f.get(c))
                .unwrap_or(u32::MAX / 2)
        };
        self.pibt.resolve(
            s.grid,
            s.positions,
            s.goals,
            &self.rankings,
            &dist,
            ctx.joint,
        );
    }
}
