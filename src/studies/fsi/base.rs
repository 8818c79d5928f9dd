//! Steady base states of the FSI model by natural continuation in Re.
//!
//! r(q, 0; Re) = 0 is solved by Newton at Re_0 = min(1, Re) from the
//! undeformed plate in fluid at rest (Stokes-like, one or two iterations),
//! then continued to the target Re with the secant predictor and step
//! halving of [`crate::solvers::continuation`]; Q and Lambda^2 move with Re
//! along the case's path (`fsi.path`).
//!
//! On a finer level of a nested mesh sequence the base state at Re is found
//! instead by Newton at Re from the coarser level's state at the same Re,
//! interpolated onto the finer mesh ([`prolongated_state`]: the coarse Q9
//! velocity and plate displacement, Q4 pressure at the fine nodes,
//! [`crate::mesh::prolong`]); continuation from Re_0 is the fallback.

#![warn(missing_docs)]

use crate::case::Case;
use crate::error::Result;
use crate::io::Progress;
use crate::mesh::plate::PlateMesh;
use crate::mesh::prolong::{q4_value, q9_value, ChannelLocator};
use crate::models::channel::pressure_drop as channel_pressure_drop;
use crate::models::fsi::Fsi;
use crate::models::fsi::Structure;
use crate::solvers::continuation::{solve_and_continue, solve_here, ContinuationReport, ContinuationSettings, ContinuationStep};
use crate::solvers::linear::{SparseLu, SymbolicFactor};
use crate::solvers::newton::NewtonSettings;
use crate::studies::pipeline::continuation_message;
use crate::studies::settings::OfCase;
use crate::system::System;
use serde::Serialize;
use std::time::Instant;

/// Re from which continuation starts (Stokes-like flow, one or two Newton steps).
pub const RE_START: f64 = 1.0;

/// Continuation settings used for base states up to `target`.
pub fn continuation_settings(target: f64) -> ContinuationSettings {
    ContinuationSettings {
        initial_step: (0.25 * target).max(1.0),
        min_step: 1e-4 * target.max(1.0),
        max_step: (0.5 * target).max(5.0),
        grow: 1.5,
        easy_iterations: 5,
    }
}

/// Steady base state at `re` by natural continuation from Re = min(1, re).
pub fn steady_base(m: &mut Fsi, re: f64, ns: &NewtonSettings, progress: &dyn Progress) -> Result<(Vec<f64>, ContinuationReport)> {
    let sym = SymbolicFactor::with_kind(m.pattern(), ns.lu)?;
    let re0 = RE_START.min(re);
    m.set_re(re0);
    let mut q = m.initial_state();
    let t0 = Instant::now();
    let done = solve_and_continue(m, &mut q, re0, re, &continuation_settings(re), ns, &sym, false, continuation_message(progress, re))?;
    let mut rep = done.merged(re0, "start");
    rep.seconds = t0.elapsed().as_secs_f64();
    Ok((q, rep))
}

/// The raw vector `rf` of `fine` interpolated from the raw vector `rc` of
/// `coarse` (the same scene on a coarser level of a nested sequence): fluid
/// velocity and mesh positions (Q9) and pressure (Q4) from the coarse fluid
/// element containing each fine node's reference position, the node update's
/// control points from the coarse mesh positions at their reference points
/// (their velocities from the nearest coarse control point on the same face),
/// the 2-d plate's [X, Y, VX, VY] (Q9) from the coarse plate element. None
/// when an unknown has no counterpart (a 1-d beam, or a point outside the
/// coarse mesh).
pub fn prolongate_raw(coarse: &Fsi, rc: &[f64], fine: &Fsi, rf: &mut [f64]) -> Option<()> {
    let (Structure::Solid { mesh: pc, .. }, Structure::Solid { mesh: pf, .. }) = (&coarse.structure, &fine.structure) else {
        return None;
    };
    let (lc, lf) = (&coarse.lay, &fine.lay);
    let loc = ChannelLocator::new(&coarse.mesh);
    let (cm, fm) = (&coarse.mesh.fluid, &fine.mesh.fluid);
    // fluid nodes: velocity and mesh position (Q9), pressure on the corners (Q4)
    for n in 0..fm.n_nodes() {
        let (e, xi, eta) = loc.locate(fm.nodes[n])?;
        let el = &cm.elems[e];
        for k in 0..2 {
            rf[lf.vel(n, k)] = q9_value(el, xi, eta, |a| rc[lc.vel(a, k)]);
            rf[lf.pos(n, k)] = q9_value(el, xi, eta, |a| rc[lc.pos(a, k)]);
        }
    }
    for (m, &n) in fm.pressure_nodes().iter().enumerate() {
        let (e, xi, eta) = loc.locate(fm.nodes[n])?;
        let el = &cm.elems[e];
        if [0, 2, 6, 8].iter().any(|&c| cm.pressure_index(el[c]).is_none()) {
            return None;
        }
        rf[lf.pres(m)] = q4_value(el, xi, eta, |a| cm.pressure_index(a).map(|p| rc[lc.pres(p)]).unwrap_or(0.0));
    }
    // control points of the node update
    let (cc, fc) = (coarse.mesh.control_points(), fine.mesh.control_points());
    let dist = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    for (c, p) in fc.iter().enumerate() {
        let (e, xi, eta) = loc.locate(p.reference)?;
        let el = &cm.elems[e];
        let near = cc
            .iter()
            .enumerate()
            .filter(|(_, q)| q.face == p.face)
            .min_by(|a, b| dist(a.1.reference, p.reference).total_cmp(&dist(b.1.reference, p.reference)))
            .map(|(i, _)| i)?;
        for k in 0..2 {
            rf[lf.ctrl_pos(c, k)] = q9_value(el, xi, eta, |a| rc[lc.pos(a, k)]);
            rf[lf.ctrl_vel(c, k)] = rc[lc.ctrl_vel(near, k)];
        }
    }
    // the plate: [X, Y, VX, VY] per node (Q9 on the coarse plate's stations)
    let (xs, ys) = (&pc.x_stations, &pc.y_stations);
    let inside = |v: f64, s: &[f64]| {
        let tol = 1e-12 * (s[s.len() - 1] - s[0]).abs();
        v >= s[0] - tol && v <= s[s.len() - 1] + tol
    };
    for n in 0..pf.n_nodes() {
        let r = pf.nodes[n];
        if !(inside(r[0], xs) && inside(r[1], ys)) {
            return None;
        }
        let (e, xi, eta) = pc.locate(r[0], r[1]);
        let el = &pc.elements[e];
        for k in 0..crate::physics::solid2d::DOFS_PER_NODE {
            rf[PlateMesh::raw_dof(fine.base, n, k)] = q9_value(el, xi, eta, |a| rc[PlateMesh::raw_dof(coarse.base, a, k)]);
        }
    }
    Some(())
}

/// The free state of `fine` interpolated from the state `qc` of `coarse`
/// ([`prolongate_raw`] of the expanded state; the fine constraints' values
/// from its own offsets).
pub fn prolongated_state(coarse: &Fsi, qc: &[f64], fine: &Fsi) -> Option<Vec<f64>> {
    if qc.len() != coarse.n_dofs() {
        return None;
    }
    let rc = coarse.raw(0.0, qc);
    let mut rf = fine.raw(0.0, &fine.initial_state());
    prolongate_raw(coarse, &rc, fine, &mut rf)?;
    let q = fine.asm.map.restrict(&rf);
    q.iter().all(|v| v.is_finite()).then_some(q)
}

/// A perturbation (eigenvector) of `coarse` interpolated onto `fine`
/// (real and imaginary parts expanded without offsets, [`prolongate_raw`]).
pub fn prolongated_vector(coarse: &Fsi, xc: &[faer::c64], fine: &Fsi) -> Option<Vec<faer::c64>> {
    if xc.len() != coarse.n_dofs() {
        return None;
    }
    let n_raw = fine.asm.map.n_raw;
    let zeros = vec![0.0; coarse.asm.map.n_raw];
    let mut parts = Vec::with_capacity(2);
    for part in [|z: &faer::c64| z.re, |z: &faer::c64| z.im] {
        let x: Vec<f64> = xc.iter().map(part).collect();
        let rc = coarse.asm.map.expand(&x, Some(&zeros));
        let mut rf = vec![0.0; n_raw];
        prolongate_raw(coarse, &rc, fine, &mut rf)?;
        parts.push(fine.asm.map.restrict(&rf));
    }
    let v: Vec<faer::c64> = parts[0].iter().zip(&parts[1]).map(|(&a, &b)| faer::c64::new(a, b)).collect();
    v.iter().all(|z| z.re.is_finite() && z.im.is_finite()).then_some(v)
}

/// Newton steps until the step is at round-off (||dq||_inf <= 1e-13
/// max(||q||_inf, 1)), at most [`POLISH_STEPS`]: Newton's residual test is on
/// the max-norm of F, which the stiff plate rows dominate, so from an already
/// close start (an interpolated state) it can stop at its round-off floor with
/// the fluid's error still near the interpolation error (measured: Re_c of the
/// main command 2.8e-8 off without these steps, 1e-10 with them). Returns the
/// steps taken.
fn polish(sys: &dyn System, q: &mut [f64], lu: &mut SparseLu<f64>) -> Result<usize> {
    use crate::solvers::newton::Nonlinear;
    let prob = crate::solvers::time::SteadyProblem { sys, t: 0.0 };
    let (mut r, mut jac) = (Vec::new(), Vec::new());
    let inf = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for k in 0..POLISH_STEPS {
        prob.residual_and_jacobian(q, &mut r, &mut jac)?;
        lu.factor(&jac)?;
        let mut dq: Vec<f64> = r.iter().map(|x| -x).collect();
        if !(lu.checked_solve(&mut dq)? < 1e-6) {
            return Ok(k);
        }
        q.iter_mut().zip(&dq).for_each(|(a, d)| *a += d);
        if inf(&dq) <= 1e-13 * inf(q).max(1.0) {
            return Ok(k + 1);
        }
    }
    Ok(POLISH_STEPS)
}

/// Largest number of steps of [`polish`].
pub const POLISH_STEPS: usize = 3;

/// The steady base state of `m` at `re`: Newton at `re` from the state `qc`
/// of the coarser level `coarse` at the same Re, interpolated
/// ([`prolongated_state`]); if that is not possible or Newton fails from it,
/// continuation from Re_0 ([`steady_base`]).
pub fn steady_base_from(
    m: &mut Fsi,
    coarse: &Fsi,
    qc: &[f64],
    re: f64,
    ns: &NewtonSettings,
    progress: &dyn Progress,
) -> Result<(Vec<f64>, ContinuationReport)> {
    let t0 = Instant::now();
    if let Some(mut q) = prolongated_state(coarse, qc, m) {
        m.set_re(re);
        let sym = SymbolicFactor::with_kind(m.pattern(), ns.lu)?;
        let mut lu = SparseLu::new(&sym);
        progress.message(&format!("Re {re:.3}: Newton from the coarser level's state"));
        if let Ok(its0) = solve_here(&*m, &mut q, ns, &sym, &mut lu) {
            let its = its0 + polish(&*m, &mut q, &mut lu)?;
            let mut rep = ContinuationReport::default();
            rep.steps.push(ContinuationStep {
                parameter: re,
                accepted: true,
                newton_iterations: its,
                note: "from the coarser level's state, interpolated".into(),
            });
            rep.newton_iterations = its;
            rep.seconds = t0.elapsed().as_secs_f64();
            return Ok((q, rep));
        }
    }
    let (q, mut rep) = steady_base(m, re, ns, progress)?;
    rep.seconds = t0.elapsed().as_secs_f64();
    Ok((q, rep))
}

/// Result of a steady FSI solve (`velum steady`).
#[derive(Debug, Clone, Serialize)]
pub struct FsiSteady {
    /// Re of the steady state.
    pub re_number: f64,
    /// Tip position (x, y) / H.
    pub tip: [f64; 2],
    /// Tip position minus its undeformed position, / H.
    pub tip_deflection: [f64; 2],
    /// The continuation in Re that reached it.
    pub continuation: ContinuationReport,
    /// Inlet-average minus outlet-average pressure (line averages of the
    /// bilinear pressure, [`crate::models::channel::pressure_drop`]).
    pub pressure_drop: f64,
    /// The state q (free unknowns).
    #[serde(skip)]
    pub state: Vec<f64>,
}

/// The case's steady base state at `flow.re`.
pub fn steady(case: &Case, progress: &dyn Progress) -> Result<(Fsi, FsiSteady)> {
    let mut m = Fsi::from_case(case)?;
    let re = m.params.re;
    let ns = NewtonSettings::of(case);
    let (q, rep) = steady_base(&mut m, re, &ns, progress)?;
    let tip0 = m.tip(&m.initial_state());
    let tip = m.tip(&q);
    let raw = m.raw(0.0, &q);
    let dp = channel_pressure_drop(&m.mesh, &m.lay, &raw);
    let res = FsiSteady {
        re_number: re,
        tip,
        tip_deflection: [tip[0] - tip0[0], tip[1] - tip0[1]],
        continuation: rep,
        pressure_drop: dp,
        state: q,
    };
    Ok((m, res))
}
