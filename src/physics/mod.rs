//! Physics kernels: element residuals, Jacobians and mass matrices.
//!
//! A kernel maps the local values of an element's raw degrees of freedom,
//! q_e and their rates dq_e/dt, to the weak-form residual
//!
//!   r_e(q_e, dq_e/dt)                      (length n_local)
//!   K_e = d r_e / d q_e,  C_e = d r_e / d(dq_e/dt)   (n_local x n_local, row-major)
//!
//! Kernels know nothing of global numbering, constraints or solvers: the
//! assembly (`crate::assembly`) gathers q_e, calls
//! [`crate::elements::kernel::Kernel::eval`] and scatters the results. The
//! shape functions, quadrature and the kernel interface are in
//! [`crate::elements`], below both physics and assembly. Sign convention: r is the standard weak residual
//! (r = 0 is the discrete equation). The stability problem uses R = -r, so
//! J = dR/dq = -K and M = -dR/d(dq/dt) = C, and J x = lambda M x.

pub mod beam;
pub mod fluid;
pub mod loads;
pub mod solid2d;
