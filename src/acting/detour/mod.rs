//! Lever: an agent that has stalled reads its way round the agents it sees
//! (`--detour-after`, with `--detour-penalty`, `--detour-narrow` and `--detour-memory`).

mod memory;
mod way;

pub use memory::Resting;
pub use way::{DEFAULT_PENALTY, Detour};

use super::lever::{Lever, Prepare, Stepped};
use super::value::After;
use super::{Acting, LeverOptions};
use clap::Args;
use dtzoo_mapf::Instance;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Args, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DetourOptions {
    /// An agent off its goal that has not come closer to it for N steps reads its
    /// heuristic planes (and --target replan its return-to-go) from its cheapest way to
    /// its goal when each agent it sees costs --detour-penalty moves more; `off`
    /// [paper: off].
    #[arg(long, value_name = "N", required = false)]
    pub detour_after: After,
    /// The moves more that an agent in the way costs a detouring agent [default: 8].
    #[arg(long, value_name = "P", required = false)]
    pub detour_penalty: u32,
    /// With --detour-after: an agent seen on a cell with at most two free neighbours (a
    /// corridor, a dead end: it cannot step aside) costs M times --detour-penalty; `off`
    /// [paper: off].
    #[arg(long, value_name = "M", required = false)]
    pub detour_narrow: After,
    /// With --detour-after: a detouring agent remembers the cells where it saw an agent
    /// stand still for K steps, and goes round them out of sight too, until it sees
    /// such a cell empty or comes closer to its goal; `off` [paper: off].
    #[arg(long, value_name = "K", required = false)]
    pub detour_memory: After,
}

impl Default for DetourOptions {
    fn default() -> Self {
        DetourOptions {
            detour_after: After::OFF,
            detour_penalty: DEFAULT_PENALTY,
            detour_narrow: After::OFF,
            detour_memory: After::OFF,
        }
    }
}

/// The rule: an agent that has stalled for `after` steps reads its way round what it
/// sees (and, with a memory, remembers) into its heuristic planes, and tells the
/// target lever the way's length.
pub struct Detouring {
    after: u32,
    way: Detour,
    memory: Option<Resting>,
}

impl LeverOptions for DetourOptions {
    fn check(&self) -> Result<(), String> {
        if !self.detour_after.is_on() && (self.detour_narrow.is_on() || self.detour_memory.is_on())
        {
            return Err("--detour-narrow and --detour-memory refine --detour-after".into());
        }
        Ok(())
    }

    fn canonical(&self) -> Self {
        if self.detour_after.is_on() {
            *self
        } else {
            Self::default()
        }
    }

    fn lever(&self, _: &Acting, instance: &Instance) -> Option<Box<dyn Lever>> {

        let after = self.detour_after.get()?;
        Some(Box::new(Detouring {
            after,
            way: Detour::new(
                instance.grid(),
                self.detour_penalty,
                self.detour_narrow.get(),
            ),
            memory: self
                .detour_memory
                .get()
                .map(|k| Resting::new(instance.starts(), k)),
        }))
    }
}

impl Lever for Detouring {
    fn prepare(&mut self, ctx: &mut Prepare<'_>) {
        let h = crate::env::HEURISTIC_PLANES * ctx.obs_size;
        let (positions, goals) = (ctx.scene.positions, ctx.scene.goals);
        for i in 0..positions.len() {
            let (p, g) = (positions[i], goals[i]);
            if p == g || ctx.scene.stalled[i] < self.after {
                continue;
            }
            let remembered = match self.memory.as_mut() {
                Some(r) => {
                    r.look(i, positions, ctx.obs_size);
                    r.cells(i)
                }
                None => &[],
            };
            let Some(d) = self.way.plan(g, p, positions, remembered, ctx.obs_size) else {
                continue;
            };
            if !ctx.heuristic.is_empty() {
                self.way
                    .write(p, ctx.obs_size, &mut ctx.heuristic[i * h..(i + 1) * h]);
            }
            ctx.ways[i] = Some(d);
        }
    }

    fn stepped(&mut self, ctx: &mut Stepped<'_>) {
        if let Some(r) = self.memory.as_mut() {
            // Closer to its goal (or a new one): what it remembered is behind it.
            for (i, &s) in ctx.scene.stalled.iter().enumerate() {
                if s == 0 {
                    r.forget(i);
                }
            }
            r.track(ctx.scene.positions);
        }
    }
}
