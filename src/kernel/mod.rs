//! Numeric kernels shared by the phases, in the chapter's notation: the
//! constraint algebra of sections 7.1–7.3 and the sampled force loop of
//! section 7.3.1.

pub(crate) mod algebra;
pub mod force_loop;
