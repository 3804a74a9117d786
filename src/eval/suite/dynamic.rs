//! The paper's dynamic protocol (its Table 2): 20×20, 40×40 and 80×80 random maps
//! (densities 0, 0.1, 0.2), 8, 16, 32 and 64 agents; a quarter or a half of the agents
//! (drawn by the seed) get a new goal at step 15, 30 or 50 (by map size), drawn among
//! the free cells of the map's largest component that are nobody's goal. Twenty maps
//! per combination, the paper's 720 environments for each fraction (`dynamic:4`: four,
//! 288 episodes in all); budgets 128, 256 and 512 steps.

use super::SuiteSpec;
use dtzoo_mapf::distance::Components;
use dtzoo_mapf::generate::{self, GenSpec, MapKind};
use dtzoo_mapf::{AgentId, GoalChange, Instance, Pos};
use rand::seq::SliceRandom;

/// Maps per combination, as in the paper.
pub const MAPS: usize = 20;
pub const AGENTS: [usize; 4] = [8, 16, 32, 64];

pub fn instances(spec: &SuiteSpec) -> Vec<Instance> {
    let maps = spec.maps.unwrap_or(MAPS) as u64;
    let mut out = Vec::new();
    for (size, change_at, steps) in [(20u16, 15u32, 128u32), (40, 30, 256), (80, 50, 512)] {
        for density in [0.0, 0.1, 0.2] {
            for agents in spec.counts(&AGENTS) {
                for (quarters, label) in [(1usize, "q1-4"), (2, "q1-2")] {
                    for m in 0..maps {
                        let seed = 1000 * u64::from(size) + 100 * (density * 10.0) as u64 + m;
                        let gen_spec = GenSpec {
                            kind: MapKind::Random,
                            width: size,
                            height: size,
                            density,
                            agents,
                            seed,
                            max_steps: steps,
                        };
                        let name = format!("dynamic-{size}-d{density}-a{agents}-{label}-m{m}");
                        let Ok(base) = generate::instance(&gen_spec, name) else {
                            continue;
                        };
                        let changed = agents * quarters / 4;
                        if let Some(i) = with_changes(&base, changed, change_at, seed) {
                            out.push(i);
                        }
                    }
                }
            }
        }
    }
    out
}

/// `base` with `changed` agents (drawn by `seed`) given new goals at step `at`.
fn with_changes(base: &Instance, changed: usize, at: u32, seed: u64) -> Option<Instance> {
    let grid = base.grid();
    let components = Components::new(grid);
    let home = components.of(base.starts()[0]);
    let mut rng = generate::rng(seed, 2);
    let mut who: Vec<usize> = (0..base.agents()).collect();
    who.shuffle(&mut rng);
    who.truncate(changed);
    who.sort_unstable();
    let mut taken: Vec<Pos> = base.goals().to_vec();
    let mut cells: Vec<Pos> = grid
        .free_cells()
        .filter(|&p| components.of(p) == home && !taken.contains(&p))
        .collect();
    cells.shuffle(&mut rng);
    let mut changes = Vec::with_capacity(changed);
    for &a in &who {
        let goal = cells.pop()?;
        taken.push(goal);
        changes.push(GoalChange {
            step: at,
            agent: AgentId(a as u32),
            goal,
        });
    }
    Instance::with_goal_changes(
        base.name(),
        grid.clone(),
        base.starts().to_vec(),
        base.goals().to_vec(),
        base.max_steps(),
        changes,
    )
    .ok()
}
