//! dtzoo-mapf: the MAPF core every dtzoo crate and expert shares.
//!
//! - [`Pos`], [`Action`], [`AgentId`]: value types (`[row, col]`, POGEMA's action order).
//! - [`Grid`]: a 4-connected map with obstacles as a bitset.
//! - [`Instance`]: a valid MAPF problem (only valid ones can be built).
//! - [`Solution`] and [`validate`]: plans and an independent checker.
//! - [`format`]: dtzoo JSON, MovingAI `.map`/`.scen`, POGEMA `maps.yaml`.
//! - [`generate`]: deterministic random and maze instances.

pub mod distance;
pub mod format;
pub mod generate;
pub mod grid;
pub mod instance;
pub mod pos;
pub mod solution;
pub mod validate;

pub use distance::{Components, DistanceField};
pub use grid::{Grid, GridError};
pub use instance::{GoalChange, Instance, InstanceError};
pub use pos::{Action, AgentId, Pos};
pub use solution::{Costs, Solution};
pub use validate::{ValidationError, validate};
