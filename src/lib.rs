//! taskframe: a compiler and runner for compliant-motion robot tasks.
//!
//! Data flows one way: `SourceFile → syntax::parse → Ast → analysis →
//! CheckedTask → compile → CompiledTask → sim → Trace → verdict → Verdict →
//! batch → BatchReport`. [`driver`] is the front door every caller takes;
//! [`model`] the vocabulary and types every phase shares. See ARCHITECTURE.md.

#![warn(unreachable_pub)]
// module docs name their private parts; `cargo doc --document-private-items` resolves them
#![allow(rustdoc::private_intra_doc_links)]

pub mod analysis;
pub mod batch;
pub mod bias;
pub mod cli;
mod compile;
pub mod diagnostic;
pub mod driver;
pub mod dynamics;
pub mod export;
pub mod falsify;
mod files;
#[doc(hidden)]
pub mod fuzzing;
pub mod kernel;
pub mod lsp;
pub mod mcap;
pub mod model;
mod overrides;
mod parallel;
pub mod qp;
pub mod rules;
pub mod sarif;
pub mod sim;
pub mod source;
pub mod syntax;
mod yaml;
