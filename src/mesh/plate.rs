//! Structured mesh of the 2-d plate (issue 3). Placeholder.
