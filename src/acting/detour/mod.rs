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
use dtzoo_mapf::{Instance, Pos};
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
    /// Per cell: the agent standing there, plus one (0: none), this step.
    occupant: Vec<u32>,
    /// Where the agents stood when `occupant` was filled.
    marked: Vec<Pos>,
    /// Scratch: the agents in one window, and where they stand.
    seen: Vec<usize>,
    seen_at: Vec<Pos>,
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
            occupant: vec![0; instance.grid().cells()],
            marked: Vec::new(),
            seen: Vec::new(),
            seen_at: Vec::new(),
        }))
    }
}

impl Detouring {
    /// Fills `occupant` with where `positions` stand.
    fn mark(&mut self, grid: &dtzoo_mapf::Grid, positions: &[Pos]) {
        for (j, &p) in positions.iter().enumerate() {
            self.occupant[grid.index(p)] = j as u32 + 1;
        }
        self.marked.extend_from_slice(positions);
    }

    /// Empties `occupant` again.
    fn unmark(&mut self, grid: &dtzoo_mapf::Grid) {
        for &p in &self.marked {
            self.occupant[grid.index(p)] = 0;
        }
        self.marked.clear();
    }

    /// The agents in the window around `from` into `seen` (ascending) and `seen_at`.
    fn look_round(&mut self, grid: &dtzoo_mapf::Grid, from: Pos, size: usize) {
        self.seen.clear();
        for q in crate::env::window_cells(from, size, grid) {
            if let Some(j) = self.occupant[grid.index(q)].checked_sub(1) {
                self.seen.push(j as usize);
            }
        }
        self.seen.sort_unstable();
        self.seen_at.clear();
        self.seen_at.extend(self.seen.iter().map(|&j| self.marked[j]));
    }
}

impl Lever for Detouring {
    fn prepare(&mut self, ctx: &mut Prepare<'_>) {
        let h = crate::env::HEURISTIC_PLANES * ctx.obs_size;
        let (positions, goals) = (ctx.scene.positions, ctx.scene.goals);
        self.unmark(ctx.scene.grid);
        for i in 0..positions.len() {
            let (p, g) = (positions[i], goals[i]);
            if p == g || ctx.scene.stalled[i] < self.after {
                continue;
            }
            if self.marked.is_empty() {
                self.mark(ctx.scene.grid, positions);
            }
            self.look_round(ctx.scene.grid, p, ctx.obs_size);
            let remembered = match self.memory.as_mut() {
                Some(r) => {
                    let occupant = &self.occupant;
                    let grid = ctx.scene.grid;
                    let occupied = |q: Pos| occupant[grid.index(q)] != 0;
                    r.look_among(i, positions, &self.seen, occupied, ctx.obs_size);
                    r.cells(i)
                }
                None => &[],
            };
            let Some(d) = self.way.plan(g, p, &self.seen_at, remembered, ctx.obs_size) else {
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
