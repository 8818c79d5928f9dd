//! Structured meshes of the scene: the beam line, the plate block and the
//! channel blocks, with their algebraic node updates, and the multi-block Q9
//! builder (`blocks`) of the Turek-Hron mesh.

pub(crate) mod blocks;
pub mod channel;
pub mod grading;
pub mod node_update;
pub mod plate;
pub mod prolong;
pub mod rect;
pub mod turek_hron;

/// The nine-node elements of an nx x ny structured grid, element (ei, ej) in
/// row order (ei fastest), local node 3 b + a at grid node `id(2 ei + a, 2 ej + b)`.
pub(crate) fn q9_grid(nx: usize, ny: usize, id: impl Fn(usize, usize) -> usize) -> Vec<[usize; 9]> {
    let mut elems = Vec::with_capacity(nx * ny);
    for ej in 0..ny {
        for ei in 0..nx {
            let mut el = [0usize; 9];
            for b in 0..3 {
                for a in 0..3 {
                    el[3 * b + a] = id(2 * ei + a, 2 * ej + b);
                }
            }
            elems.push(el);
        }
    }
    elems
}
