//! 2-d large-displacement solid (placeholder; see issue 3).
