//! Post-processing and reference solutions: fits of transient traces and the
//! window they are fitted on, extrapolation of mesh sequences, analytic
//! solutions used for verification.

pub mod envelope;
pub mod extrapolation;
pub mod fit;
pub mod jumps;
pub mod periodic;
pub mod reference;
pub mod shapes;
pub mod window;
