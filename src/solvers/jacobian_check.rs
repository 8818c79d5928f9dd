//! Finite-difference check of an assembled Jacobian and mass matrix.
//!
//! K_ij = dr_i/dq_j and C_ij = dr_i/d(dq_j/dt) are compared with central
//! differences (steps eps (1 + |q_j|), and sqrt(eps) (1 + |dq_j/dt|) for the
//! rates, in which r is affine) of the assembled residual, column by
//! column (all columns for n <= `max_columns`, otherwise an even sample plus
//! every column of the smaller fields). The error of a block (row field, col
//! field) is max |K_ij - K^FD_ij| / max |K^FD| over the block (or over the
//! whole matrix when the block is zero).

use crate::assembly::{Assembled, Want};
use crate::error::Result;
use crate::system::System;
use serde::Serialize;

/// Error of one (row field, column field) block.
#[derive(Debug, Clone, Serialize)]
pub struct BlockError {
    pub rows: String,
    pub cols: String,
    pub jacobian_error: f64,
    pub mass_error: f64,
    pub jacobian_scale: f64,
    pub mass_scale: f64,
}

/// Result of a check.
#[derive(Debug, Clone, Serialize)]
pub struct JacobianCheck {
    pub columns_checked: usize,
    pub n: usize,
    pub blocks: Vec<BlockError>,
    pub worst_jacobian: f64,
    pub worst_mass: f64,
}

/// Compare K, C of `sys` at (q, qdot) with finite differences.
pub fn check(sys: &dyn System, t: f64, q: &[f64], qdot: &[f64], eps: f64, max_columns: usize) -> Result<JacobianCheck> {
    let n = sys.n_dofs();
    let mut a = Assembled::default();
    sys.assemble(t, q, qdot, Want::ALL, &mut a)?;
    let pat = sys.pattern();
    let cp = pat.col_ptr();
    let ri = pat.row_idx();
    let names = sys.field_names();
    let nf = names.len();
    let field: Vec<usize> = (0..n).map(|j| sys.dof_field(j)).collect();
    // columns to check
    let mut cols: Vec<usize> = if n <= max_columns {
        (0..n).collect()
    } else {
        let mut counts = vec![0usize; nf];
        for &f in &field {
            counts[f] += 1;
        }
        let mut c: Vec<usize> = (0..n).filter(|&j| counts[field[j]] <= max_columns / 4).collect();
        let stride = (n / (max_columns / 2).max(1)).max(1);
        c.extend((0..n).step_by(stride));
        c.sort_unstable();
        c.dedup();
        c
    };
    cols.sort_unstable();
    let mut kerr = vec![0.0f64; nf * nf];
    let mut cerr = vec![0.0f64; nf * nf];
    let mut kscale = vec![0.0f64; nf * nf];
    let mut cscale = vec![0.0f64; nf * nf];
    let mut qp = q.to_vec();
    let mut vp = qdot.to_vec();
    let mut rp = Assembled::default();
    let mut rm = Assembled::default();
    let mut dense_k = vec![0.0; n];
    let mut dense_c = vec![0.0; n];
    for &j in &cols {
        for (dst, vals) in [(&mut dense_k, &a.k), (&mut dense_c, &a.c)] {
            dst.iter_mut().for_each(|x| *x = 0.0);
            for k in cp[j]..cp[j + 1] {
                dst[ri[k]] += vals[k];
            }
        }
        let h = eps * (1.0 + q[j].abs());
        qp[j] = q[j] + h;
        sys.assemble(t, &qp, qdot, Want::RESIDUAL, &mut rp)?;
        qp[j] = q[j] - h;
        sys.assemble(t, &qp, qdot, Want::RESIDUAL, &mut rm)?;
        qp[j] = q[j];
        let fj = field[j];
        for i in 0..n {
            let fd = (rp.r[i] - rm.r[i]) / (2.0 * h);
            let b = field[i] * nf + fj;
            kerr[b] = kerr[b].max((fd - dense_k[i]).abs());
            kscale[b] = kscale[b].max(fd.abs()).max(dense_k[i].abs());
        }
        // r is affine in dq/dt in every velum kernel, so the difference in the
        // rates is exact up to round-off at any step: sqrt(eps) keeps round-off small
        let h = eps.sqrt() * (1.0 + qdot[j].abs());
        vp[j] = qdot[j] + h;
        sys.assemble(t, q, &vp, Want::RESIDUAL, &mut rp)?;
        vp[j] = qdot[j] - h;
        sys.assemble(t, q, &vp, Want::RESIDUAL, &mut rm)?;
        vp[j] = qdot[j];
        for i in 0..n {
            let fd = (rp.r[i] - rm.r[i]) / (2.0 * h);
            let b = field[i] * nf + fj;
            cerr[b] = cerr[b].max((fd - dense_c[i]).abs());
            cscale[b] = cscale[b].max(fd.abs()).max(dense_c[i].abs());
        }
    }
    let kmax = kscale.iter().cloned().fold(0.0, f64::max).max(1e-300);
    let cmax = cscale.iter().cloned().fold(0.0, f64::max).max(1e-300);
    let mut blocks = Vec::new();
    let (mut wk, mut wc) = (0.0f64, 0.0f64);
    for r in 0..nf {
        for c in 0..nf {
            let b = r * nf + c;
            let ks = if kscale[b] > 1e-12 * kmax { kscale[b] } else { kmax };
            let cs = if cscale[b] > 1e-12 * cmax { cscale[b] } else { cmax };
            let ke = kerr[b] / ks;
            let ce = cerr[b] / cs;
            wk = wk.max(ke);
            wc = wc.max(ce);
            blocks.push(BlockError {
                rows: names[r].to_string(),
                cols: names[c].to_string(),
                jacobian_error: ke,
                mass_error: ce,
                jacobian_scale: kscale[b],
                mass_scale: cscale[b],
            });
        }
    }
    Ok(JacobianCheck { columns_checked: cols.len(), n, blocks, worst_jacobian: wk, worst_mass: wc })
}

/// Deterministic perturbation in [-1, 1].
pub fn wiggle(i: usize, seed: u64) -> f64 {
    let mut s = (i as u64).wrapping_mul(0x9E3779B97F4A7C15) ^ seed.wrapping_mul(0xBF58476D1CE4E5B9);
    s ^= s >> 31;
    s = s.wrapping_mul(0x94D049BB133111EB);
    s ^= s >> 29;
    (s >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

/// How the finite-difference error of a block behaves with the step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorBehaviour {
    /// Below the tolerance at every step: the entries agree to round-off.
    Exact,
    /// Falls like eps^2 at the large steps: the truncation error of the
    /// central difference (a correct entry).
    Truncation,
    /// Grows as the step shrinks: round-off of the difference (a correct entry).
    RoundOff,
    /// Independent of the step and above the tolerance: a wrong entry.
    Plateau,
}

/// The errors of one block over a scan of steps.
#[derive(Debug, Clone, Serialize)]
pub struct BlockScan {
    pub rows: String,
    pub cols: String,
    /// Relative errors of K and C at each step of the scan.
    pub jacobian: Vec<f64>,
    pub mass: Vec<f64>,
    pub jacobian_min: f64,
    pub mass_min: f64,
    pub jacobian_behaviour: ErrorBehaviour,
    pub mass_behaviour: ErrorBehaviour,
    /// Both minima below the tolerance.
    pub pass: bool,
}

/// A check at several steps with a verdict.
#[derive(Debug, Clone, Serialize)]
pub struct JacobianScan {
    pub eps: Vec<f64>,
    pub tol: f64,
    pub columns_checked: usize,
    pub n: usize,
    pub blocks: Vec<BlockScan>,
    pub worst_jacobian: f64,
    pub worst_mass: f64,
    pub pass: bool,
}

/// Behaviour of errors e(eps) for decreasing steps eps (sorted large to small).
pub(crate) fn behaviour(eps: &[f64], e: &[f64], tol: f64) -> ErrorBehaviour {
    if e.iter().all(|&x| x <= tol) {
        return ErrorBehaviour::Exact;
    }
    let slope = |i: usize| {
        let (a, b) = (e[i].max(1e-300), e[i + 1].max(1e-300));
        (a / b).ln() / (eps[i] / eps[i + 1]).ln()
    };
    let n = e.len();
    if n < 2 {
        return ErrorBehaviour::Plateau;
    }
    let slopes: Vec<f64> = (0..n - 1).map(slope).collect();
    let min = e.iter().cloned().fold(f64::INFINITY, f64::min);
    if min <= tol {
        // a V: truncation at large steps, round-off at small ones, correct in between
        return if slopes[0] > 0.0 { ErrorBehaviour::Truncation } else { ErrorBehaviour::RoundOff };
    }
    if slopes.iter().any(|&s| s > 1.5) {
        ErrorBehaviour::Truncation
    } else if slopes.iter().all(|&s| s < -0.5) {
        ErrorBehaviour::RoundOff
    } else {
        ErrorBehaviour::Plateau
    }
}

/// [`check`] at every step of `eps` (any order; scanned from large to small),
/// per block the errors, their minimum and behaviour, and a verdict: a block
/// passes when its smallest error over the steps is below `tol` (a wrong entry
/// shows as an error independent of the step).
pub fn check_scan(sys: &dyn System, t: f64, q: &[f64], qdot: &[f64], eps: &[f64], tol: f64, max_columns: usize) -> Result<JacobianScan> {
    let mut steps = eps.to_vec();
    steps.sort_by(|a, b| b.total_cmp(a));
    let runs: Vec<JacobianCheck> = steps.iter().map(|&e| check(sys, t, q, qdot, e, max_columns)).collect::<Result<_>>()?;
    let nb = runs.first().map(|r| r.blocks.len()).unwrap_or(0);
    let mut blocks = Vec::with_capacity(nb);
    for b in 0..nb {
        let jac: Vec<f64> = runs.iter().map(|r| r.blocks[b].jacobian_error).collect();
        let mass: Vec<f64> = runs.iter().map(|r| r.blocks[b].mass_error).collect();
        let jm = jac.iter().cloned().fold(f64::INFINITY, f64::min);
        let mm = mass.iter().cloned().fold(f64::INFINITY, f64::min);
        blocks.push(BlockScan {
            rows: runs[0].blocks[b].rows.clone(),
            cols: runs[0].blocks[b].cols.clone(),
            jacobian_behaviour: behaviour(&steps, &jac, tol),
            mass_behaviour: behaviour(&steps, &mass, tol),
            jacobian: jac,
            mass,
            jacobian_min: jm,
            mass_min: mm,
            pass: jm <= tol && mm <= tol,
        });
    }
    let worst_jacobian = blocks.iter().map(|b| b.jacobian_min).fold(0.0, f64::max);
    let worst_mass = blocks.iter().map(|b| b.mass_min).fold(0.0, f64::max);
    Ok(JacobianScan {
        eps: steps,
        tol,
        columns_checked: runs.first().map(|r| r.columns_checked).unwrap_or(0),
        n: sys.n_dofs(),
        pass: blocks.iter().all(|b| b.pass),
        blocks,
        worst_jacobian,
        worst_mass,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn behaviours_of_synthetic_error_curves() {
        let eps = [1e-4, 1e-5, 1e-6, 1e-7];
        // truncation then round-off, minimum below tol: a correct entry
        assert_eq!(behaviour(&eps, &[1e-4, 1e-6, 1e-7, 1e-6], 1e-5), ErrorBehaviour::Truncation);
        // pure round-off growth
        assert_eq!(behaviour(&eps, &[1e-4, 1e-3, 1e-2, 1e-1], 1e-5), ErrorBehaviour::RoundOff);
        // a wrong entry: the same error at every step
        assert_eq!(behaviour(&eps, &[3e-2, 3e-2, 3.1e-2, 3e-2], 1e-5), ErrorBehaviour::Plateau);
        assert_eq!(behaviour(&eps, &[1e-9, 1e-10, 1e-9, 1e-8], 1e-5), ErrorBehaviour::Exact);
    }
}
