//! Block mesh of the channel with the plate, and its algebraic node update (issue 4). Placeholder.
