//! Post-processing and reference solutions: fits of transient traces, analytic
//! solutions used for verification, mode classification.

pub mod fit;
pub mod reference;
