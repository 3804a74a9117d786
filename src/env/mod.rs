//! The grid-world simulator: POGEMA's soft collision system, goal changes, the paper's
//! observation, reward events and schemes, and POGEMA's metrics.
//!
//! ```
//! use dtzoo::env::{Observations, Observer, OnTarget, StepEvent, World};
//! use dtzoo_mapf::{Action, Grid, Instance, Pos};
//!
//! let grid = Grid::from_rows(&["...", "..."]).unwrap();
//! let inst = Instance::new("demo", grid, vec![Pos::new(0, 0)], vec![Pos::new(0, 2)], 8).unwrap();
//! let mut world = World::new(&inst, OnTarget::Nothing);
//! let mut observer = Observer::new(world.grid(), 10).unwrap();
//! let mut obs = Observations::new(world.agents(), 10);
//! let mut events = vec![StepEvent::default(); world.agents()];
//! observer.observe_all(&world, &mut obs);
//! world.step(&[Action::Right], &mut events).unwrap();
//! let done = world.step(&[Action::Right], &mut events).unwrap();
//! assert!(done && events[0].arrived());
//! assert_eq!(world.metrics().soc, 2);
//! ```

// Agents are parallel arrays here (positions, targets, events): index loops read best.
#![allow(clippy::needless_range_loop)]

pub mod bench;
mod events;
mod heuristic;
mod intent;
mod metrics;
mod observation;
pub mod pogema;
pub mod replay;
mod reward;
mod soft;
mod world;

pub use events::{Cancel, StepEvent};
pub use heuristic::{Descent, HEURISTIC_PLANES, ObsKind, write_descents, write_window};
pub use intent::{COST_CLIP, INTENT_PLANES, InWorld, IntentSource, write_intent};
pub use metrics::EpisodeMetrics;
pub use observation::{
    Cell, DEFAULT_SIZE, MAX_SIZE, Observation, Observations, Observer, PLANES, POGEMA_PLANES,
    Plane, SizeError, in_window, rows_f32, unpack_f32, window_cells,
};
pub use reward::{
    OffGoalReturn, OnGoalReturn, RewardScheme, returns_to_go, shortest_path_return,
    shortest_path_target,
};
pub use world::{OnTarget, StepError, World};

#[cfg(test)]
mod tests;
