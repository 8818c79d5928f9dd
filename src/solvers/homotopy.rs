//! One eigenpair followed along a homotopy of the system from s = 1 to s = 0.
//!
//! The caller's `set(sys, s)` moves the system along the homotopy (for an FSI
//! scene, s = Q_eff / Q scales the fluid traction on the structure: at s = 0
//! the structure feels no fluid). Each step s -> s_n = s - ds (s_n = 0 once
//! s - ds < [`HomotopySettings::snap`]):
//!
//! * the steady state is continued by Newton from the state at s;
//! * the pair is re-found by inverse iteration from the previous eigenvector
//!   ([`crate::solvers::eigen::tracked_pair`]) at the extrapolated eigenvalue
//!     lambda_pred = lambda(s) + (lambda(s) - lambda(s_prev)) (s_n - s) / (s - s_prev)
//!   (lambda(s) itself on the first step);
//! * the step is accepted when the pair converged with the eigenvector overlap
//!   o = |x_prev^H x| / (||x_prev|| ||x||) >= `min_overlap` (all unknowns
//!   weighted 1); then ds grows by `grow` (at most `max_step`) when o > `grow_above`.
//!   Otherwise (Newton failed, no pair, or a smaller overlap) ds is halved;
//!   below `min_step` the path stops with a warning.
//!
//! The system is left at s = 1 (`set(sys, 1)`) on return.

#![warn(missing_docs)]

use super::continuation::solve_here;
use super::eigen::{tracked_pair, EigenPair, EigenSettings};
use super::linear::{SparseLu, SymbolicFactor};
use super::newton::NewtonSettings;
use crate::assembly::{Assembled, Want};
use crate::error::Result;
use crate::system::System;
use faer::c64;

/// Step control of [`follow_pair`].
#[derive(Debug, Clone, Copy)]
pub struct HomotopySettings {
    /// The homotopy's name in warnings ("coupling homotopy").
    pub what: &'static str,
    /// Accepted steps keep at least this eigenvector overlap.
    pub min_overlap: f64,
    /// The first step in s.
    pub initial_step: f64,
    /// The largest step.
    pub max_step: f64,
    /// The factor a step grows by ...
    pub grow: f64,
    /// ... after a step whose overlap is above this.
    pub grow_above: f64,
    /// The path stops (with a warning) when the step falls below this.
    pub min_step: f64,
    /// A step that would end closer to 0 than this ends at 0.
    pub snap: f64,
    /// At most this many attempts (accepted steps plus halvings).
    pub max_attempts: usize,
}

impl HomotopySettings {
    /// The step control of the mode origin: steps from 0.05 up to 0.1, grown
    /// by 1.5 after a step of overlap above 0.97, halved down to 1e-5; a step
    /// ending within 1e-3 of 0 ends at 0; at most 400 attempts.
    pub fn standard(what: &'static str, min_overlap: f64) -> Self {
        HomotopySettings {
            what,
            min_overlap,
            initial_step: 0.05,
            max_step: 0.1,
            grow: 1.5,
            grow_above: 0.97,
            min_step: 1e-5,
            snap: 1e-3,
            max_attempts: 400,
        }
    }
}

/// The pair along the path.
#[derive(Debug, Clone)]
pub struct PairPath {
    /// (s, sigma, omega) of the accepted points, s = 1 first.
    pub path: Vec<[f64; 3]>,
    /// The s where the path ended (0 when complete) ...
    pub s_end: f64,
    /// ... the pair's eigenvalue there ...
    pub lambda: c64,
    /// ... its right eigenvector ...
    pub vector: Vec<c64>,
    /// ... and the steady state at it.
    pub state: Vec<f64>,
    /// Smallest overlap between successive accepted points.
    pub min_overlap: f64,
    /// Accepted steps.
    pub steps: usize,
    /// Step halvings.
    pub halvings: usize,
    /// Why the path stopped before s = 0, if it did.
    pub warnings: Vec<String>,
}

/// Follow the pair `p` of `sys` at its steady state `q` (at s = 1) to s = 0 (module docs).
pub fn follow_pair<S: System>(
    sys: &mut S,
    set: &dyn Fn(&mut S, f64),
    q: &[f64],
    p: &EigenPair,
    hs: &HomotopySettings,
    es: &EigenSettings,
    ns: &NewtonSettings,
) -> Result<PairPath> {
    let sym = SymbolicFactor::with_kind(sys.pattern(), ns.lu)?;
    let mut lu = SparseLu::new(&sym);
    let w = vec![1.0; q.len()];
    let (mut s, mut ds) = (1.0f64, hs.initial_step);
    let (mut lam, mut x, mut qs) = (p.lambda(), p.vector.clone(), q.to_vec());
    let mut prev: Option<(f64, c64)> = None;
    let mut path = vec![[1.0, p.re, p.im]];
    let (mut min_ov, mut steps, mut halvings) = (1.0f64, 0usize, 0usize);
    let mut warnings = Vec::new();
    let mut result = Ok(());
    while s > 0.0 && steps + halvings < hs.max_attempts {
        let sn = if s - ds < hs.snap { 0.0 } else { s - ds };
        set(sys, sn);
        let mut qn = qs.clone();
        let step = (|| -> Result<Option<(c64, Vec<c64>, f64)>> {
            if solve_here(&*sys, &mut qn, ns, &sym, &mut lu).is_err() {
                return Ok(None);
            }
            let pred = match prev {
                Some((sp, lp)) => lam + (lam - lp) * ((sn - s) / (s - sp)),
                None => lam,
            };
            let mut a = Assembled::default();
            sys.assemble(0.0, &qn, &vec![0.0; qn.len()], Want::MATRICES, &mut a)?;
            match tracked_pair(&sym, &a.k, &a.c, pred, Some(&x), &w, hs.min_overlap, es, None) {
                Ok(tp) if tp.pair.converged && tp.overlap >= hs.min_overlap => Ok(Some((tp.pair.lambda(), tp.pair.vector, tp.overlap))),
                _ => Ok(None),
            }
        })();
        match step {
            Ok(Some((l, v, ov))) => {
                prev = Some((s, lam));
                (s, lam, x, qs) = (sn, l, v, qn);
                path.push([s, lam.re, lam.im]);
                min_ov = min_ov.min(ov);
                steps += 1;
                if ov > hs.grow_above {
                    ds = (hs.grow * ds).min(hs.max_step);
                }
            }
            Ok(None) => {
                halvings += 1;
                ds *= 0.5;
                if ds < hs.min_step {
                    warnings.push(format!(
                        "{} stopped at s = {s}: no step of at least {:e} keeps the pair (overlap < {})",
                        hs.what, hs.min_step, hs.min_overlap
                    ));
                    break;
                }
            }
            Err(e) => {
                result = Err(e);
                break;
            }
        }
    }
    set(sys, 1.0);
    result?;
    Ok(PairPath { path, s_end: s, lambda: lam, vector: x, state: qs, min_overlap: min_ov, steps, halvings, warnings })
}
