//! dtzoo-mapf: the MAPF core every dtzoo crate and expert shares.
//!
//! - [`Pos`], [`Action`], [`AgentId`]: value types (`[row, col]`, POGEMA's action order).
//! - [`Grid`]: a 4-connected map with obstacles as a bitset.
//! - [`Instance`]: a valid MAPF problem (only valid ones can be built).
//! - [`Solution`] and [`validate`]: plans and an independent checker.
//! - [`format`]: dtzoo JSON, MovingAI `.map`/`.scen`, POGEMA `maps.yaml`.
//! - [`generate`]: deterministic random and maze instances.
//! - [`Expert`]: the interface every solver implements; [`CellGraph`] and
//!   [`hash`]: what solvers share.

/// Re-exported so that expert crates draw random numbers the same way without a
/// dependency of their own.
pub use rand;
pub use rand_chacha;

pub mod distance;
pub mod expert;
pub mod format;
pub mod generate;
pub mod graph;
pub mod grid;
pub mod hash;
pub mod instance;
pub mod options;
pub mod pibt;
pub mod pos;
pub mod solution;
pub mod validate;

pub use distance::{Components, DistanceField};
pub use expert::{Budget, Clock, Expert, Guarantee, SolveError};
pub use graph::{CellGraph, Problem};
pub use grid::{Grid, GridError};
pub use instance::{GoalChange, Instance, InstanceError};
pub use options::{Configure, OptionError};
pub use pos::{Action, AgentId, Pos};
pub use solution::{Costs, Solution};
pub use validate::{ValidationError, validate};
