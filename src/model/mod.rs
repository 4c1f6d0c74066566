//! The shared model: the vocabulary every phase speaks and the types that
//! flow between them. Architecture Invariant: `model` imports no phase
//! (syntax, analysis, compile, bias, sim, batch, cli); every phase imports it.

pub mod axis;
pub mod text;
pub mod units;
