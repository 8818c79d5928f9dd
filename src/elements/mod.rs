//! Elements: what physics kernels and meshes share below both of them.
//!
//! * [`shape`]: Lagrange functions of the nine-node quadrilateral,
//!   N_a(s, t) = l_i(s) l_j(t), the bilinear corner functions, and the
//!   isoparametric map x = sum_a x_a N_a with det J and dN_a/dx;
//! * [`hermite`]: cubic Hermite functions psi_m(s; l_e) of the beam and
//!   Gauss-Legendre points and weights (exact to degree 2n - 1);
//! * [`kernel`]: the element kernel interface r_e(q_e, dq_e/dt), K_e, C_e
//!   that physics implements and assembly calls;
//! * [`jet`]: the number type kernels are generic over (f64, and Taylor jets
//!   that give exact second and third directional derivatives of r_e);
//! * [`SOLID_DOFS_PER_NODE`]: the raw dof layout [X, Y, VX, VY] of a solid
//!   node, which the plate mesh numbers and the solid kernel reads.

pub mod hermite;
pub mod jet;
pub mod kernel;
pub mod shape;

/// Number of raw dofs per node of the 2-d solid: [X, Y, VX, VY].
pub(crate) const SOLID_DOFS_PER_NODE: usize = 4;
