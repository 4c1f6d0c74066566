//! taskframe: a compiler and runner for compliant-motion robot tasks.
//!
//! Data flows one way: `SourceFile → syntax::parse → Ast → analysis →
//! CheckedTask → compile → CompiledTask`. See ARCHITECTURE.md.

pub mod analysis;
pub mod batch;
pub mod bias;
pub mod cli;
pub mod compile;
pub mod diagnostic;
pub mod driver;
pub mod files;
pub mod kernel;
pub mod model;
pub mod overrides;
pub mod qp;
pub mod rules;
pub mod sim;
pub mod source;
pub mod syntax;
pub mod yaml;
