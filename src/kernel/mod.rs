//! Numeric kernels shared by the phases, in the chapter's notation: the
//! constraint algebra of sections 7.1–7.3, the sampled force loop of
//! section 7.3.1, the two-link arm's closed forms (Fig. 7-3), and a URDF
//! arm's shared quantities on `crate::dynamics` (`serial`) that the
//! simulator and the lints share.

pub(crate) mod algebra;
pub mod force_loop;
pub mod serial;
pub mod two_link;
