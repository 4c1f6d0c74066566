//! The shared model: the vocabulary every phase speaks and the types that
//! flow between them. Architecture Invariant: `model` imports no phase
//! (syntax, analysis, compile, bias, sim, batch, cli); every phase imports it.
//!
//! - [`axis`], [`units`], [`text`]: the axis vocabulary, dimensions and units,
//!   short numbers and suggestions for messages;
//! - [`spec`]: typed plant, sensor, tool and environment specifications with
//!   their defaults;
//! - [`task`]: the checked task (analysis's output), references as indices;
//! - [`artifact`], [`bias`]: the compiled artifact the runtime executes;
//! - [`document`]: reading versioned JSON (artifact, report);
//! - [`outcome`]: how runs and batch cases end and what they must show;
//! - [`formula`]: a surface's curve;
//! - [`margin`]: robustness margins, how far a run was from failing each criterion.

pub mod artifact;
pub mod axis;
pub mod bias;
pub mod document;
pub mod finite;
pub mod formula;
pub mod margin;
pub mod outcome;
pub mod spec;
pub mod target;
pub mod task;
pub mod text;
pub mod units;
pub mod work;
