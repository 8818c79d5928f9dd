//! Eigenvalue tracking against a parameter and direct location of the onset.
//!
//! Along a sweep p_0 < p_1 < ... the base state is continued
//! (`continuation`), J = -K and M = C are assembled at it, and every tracked
//! eigenvalue is re-found by shift-invert with the shift at its linear
//! extrapolation; among the returned pairs the one with the largest
//! eigenvector overlap
//!   o = |x_prev^H W x| / (||x_prev||_W ||x||_W)   (W = diag(weights))
//! continues the branch, so that crossings and veering with other modes do not
//! switch branches. The onset is where sigma = Re(lambda) of a branch changes
//! sign: the bracket is refined by the Illinois variant of regula falsi (each
//! evaluation: continue the base state from the nearest converged one, shift at
//! the interpolated eigenvalue, match by overlap) until the bracket is below
//! `p_tol` relative.

use super::continuation::{continue_to, ContinuationSettings};
use super::eigen::{shift_invert, EigenPair, EigenSettings};
use super::linear::{SparseLu, SymbolicFactor};
use super::newton::NewtonSettings;
use super::onset::{onset_newton, OnsetSettings, OnsetStart};
use crate::assembly::{Assembled, Want};
use crate::error::Result;
use crate::system::Parametric;
use faer::c64;
use serde::{Deserialize, Serialize};

/// How `velum track` refines the bracket of the first sign change (`track.refine`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Refine {
    /// Newton on sigma(Re) = 0 with the exact eigenvalue derivative, safeguarded by the bracket.
    #[default]
    Newton,
    /// The Illinois variant of regula falsi on the bracket.
    Illinois,
}

/// Settings of a track.
#[derive(Debug, Clone, Copy)]
pub struct TrackSettings {
    /// How the onset bracket is refined.
    pub refine: Refine,
    pub eigen: EigenSettings,
    pub p_tol: f64,
    pub max_refine: usize,
    pub cont: ContinuationSettings,
    pub newton: NewtonSettings,
    /// Overlap below which a branch point is flagged as uncertain.
    pub min_overlap: f64,
}

/// One point of a branch.
#[derive(Debug, Clone, Serialize)]
pub struct ModePoint {
    pub p: f64,
    pub re: f64,
    pub im: f64,
    pub residual_rel: f64,
    pub converged: bool,
    pub overlap: f64,
}

/// A tracked eigenvalue branch.
#[derive(Debug, Clone, Serialize)]
pub struct Branch {
    pub id: usize,
    pub label: String,
    pub points: Vec<ModePoint>,
    /// Latest eigenvector.
    #[serde(skip)]
    pub vector: Vec<c64>,
    /// Eigenvector at each point (parallel to `points` during the sweep).
    #[serde(skip)]
    pub vectors: Vec<Vec<c64>>,
}

/// The located onset.
#[derive(Debug, Clone, Serialize)]
pub struct Onset {
    pub branch: usize,
    pub p_c: f64,
    pub omega_c: f64,
    pub bracket: [f64; 2],
    pub solves: usize,
    pub converged: bool,
    /// sigma at the final estimate
    pub sigma_at_p_c: f64,
    /// How the bracket was refined.
    pub refine: Refine,
    /// The Newton iterates (sigma history) when refined by Newton.
    pub newton: Option<Vec<super::onset::OnsetIterate>>,
}

/// A whole track.
#[derive(Debug, Clone, Serialize)]
pub struct TrackResult {
    pub branches: Vec<Branch>,
    pub onset: Option<Onset>,
    pub eigen_solves: usize,
    pub base_newton_iterations: usize,
    pub continuation_halvings: usize,
    pub seconds_base: f64,
    pub seconds_eigen: f64,
    pub warnings: Vec<String>,
    #[serde(skip)]
    pub onset_vector: Vec<c64>,
    /// The onset's left eigenvector (refined by Newton; empty otherwise).
    #[serde(skip)]
    pub onset_left: Vec<c64>,
    #[serde(skip)]
    pub onset_state: Vec<f64>,
}

fn overlap(a: &[c64], b: &[c64], w: &[f64]) -> f64 {
    let mut d = c64::new(0.0, 0.0);
    let mut na = 0.0;
    let mut nb = 0.0;
    for i in 0..a.len() {
        d += a[i].conj() * b[i] * w[i];
        na += a[i].norm_sqr() * w[i];
        nb += b[i].norm_sqr() * w[i];
    }
    d.norm() / (na * nb).sqrt().max(1e-300)
}

/// Eigenpairs about the shift `s` at the state q of `sys`. A shift that lands
/// on an eigenvalue (J - sM singular: typical when a branch is predicted
/// exactly) is moved by 1e-6 (1 + |s|) and retried.
pub fn eigen_at(sys: &dyn crate::system::System, sym: &SymbolicFactor, q: &[f64], s: c64, es: &EigenSettings) -> Result<Vec<EigenPair>> {
    let mut a = Assembled::default();
    sys.assemble(0.0, q, &vec![0.0; q.len()], Want::MATRICES, &mut a)?;
    let mut shift = s;
    let mut last = None;
    for attempt in 0..3 {
        match shift_invert(sym, &a.k, &a.c, shift, es) {
            Ok(r) if r.pairs.iter().any(|p| p.converged) => return Ok(r.pairs),
            Ok(r) => last = Some(Ok(r.pairs)),
            Err(e) => last = Some(Err(e)),
        }
        let d = 1e-6 * (1.0 + s.norm()) * (attempt as f64 + 1.0);
        shift = s + c64::new(0.7 * d, d);
    }
    last.unwrap()
}

/// Predict lambda at p from two points: sigma linearly, omega geometrically
/// (frequencies scale like powers of the flow speed along the Re ray) with
/// the change limited to a factor 2, so the prediction never crosses omega = 0.
pub(crate) fn predict(p0: f64, l0: c64, p1: f64, l1: c64, p: f64) -> c64 {
    let f = (p - p1) / (p1 - p0);
    let re = l1.re + f * (l1.re - l0.re);
    let im = if l0.im != 0.0 && l1.im != 0.0 && l0.im.signum() == l1.im.signum() {
        // ln(p1/p0) is negative on a decreasing sweep: guard its magnitude, not its value
        let d = (p1 / p0).ln();
        let g = if d.abs() > 1e-300 { (l1.im / l0.im).ln() / d } else { f64::NAN };
        let ratio = if p0 > 0.0 && p1 > 0.0 && p > 0.0 && g.is_finite() { (p / p1).powf(g) } else { 1.0 + f * (l1.im - l0.im) / l1.im };
        l1.im * ratio.clamp(0.5, 2.0)
    } else {
        l1.im
    };
    c64::new(re, im)
}

/// Pick the pair continuing a branch: largest overlap, ties by distance to the prediction.
fn pick(pairs: &[EigenPair], prev: &[c64], w: &[f64], pred: c64) -> Option<(EigenPair, f64)> {
    // x and conj(x) have overlap ~1 for nearly real (standing) mode shapes, so
    // the sign of the frequency is fixed by the prediction
    pairs
        .iter()
        .filter(|p| p.converged)
        .filter(|p| pred.im.abs() < 1e-12 || p.im * pred.im > 0.0)
        .map(|p| (p.clone(), overlap(prev, &p.vector, w)))
        .max_by(|a, b| {
            let sa = a.1 - 1e-3 * (a.0.lambda() - pred).norm();
            let sb = b.1 - 1e-3 * (b.0.lambda() - pred).norm();
            sa.partial_cmp(&sb).unwrap_or(std::cmp::Ordering::Equal)
        })
}

/// Track `initial` pairs (found at the current parameter of `sys`, base state
/// `q`) over `ps`, then locate the first sign change of sigma.
pub fn track(
    sys: &mut dyn Parametric,
    q: &mut Vec<f64>,
    ps: &[f64],
    initial: &[(EigenPair, String)],
    weights: &[f64],
    st: &TrackSettings,
    progress: impl FnMut(&str),
) -> Result<TrackResult> {
    track_until(sys, q, ps, initial, weights, st, progress, &|| None)
}

/// [`track`], asking `stop` before each parameter step: when it names a
/// signal the sweep ends there (a warning says where) and the points tracked
/// so far are returned without an onset search.
pub(crate) fn track_until(
    sys: &mut dyn Parametric,
    q: &mut Vec<f64>,
    ps: &[f64],
    initial: &[(EigenPair, String)],
    weights: &[f64],
    st: &TrackSettings,
    mut progress: impl FnMut(&str),
    stop: &dyn Fn() -> Option<&'static str>,
) -> Result<TrackResult> {
    let sym = SymbolicFactor::with_kind(sys.pattern(), st.newton.lu)?;
    let mut lu = SparseLu::new(&sym);
    let mut res = TrackResult {
        branches: Vec::new(),
        onset: None,
        eigen_solves: 0,
        base_newton_iterations: 0,
        continuation_halvings: 0,
        seconds_base: 0.0,
        seconds_eigen: 0.0,
        warnings: Vec::new(),
        onset_vector: Vec::new(),
        onset_left: Vec::new(),
        onset_state: Vec::new(),
    };
    let p0 = sys.parameter();
    for (i, (pair, label)) in initial.iter().enumerate() {
        res.branches.push(Branch {
            id: i,
            label: label.clone(),
            points: vec![ModePoint {
                p: p0,
                re: pair.re,
                im: pair.im,
                residual_rel: pair.residual_rel,
                converged: pair.converged,
                overlap: 1.0,
            }],
            vector: pair.vector.clone(),
            vectors: vec![pair.vector.clone()],
        });
    }
    let mut bases: Vec<(f64, Vec<f64>)> = vec![(p0, q.clone())];
    for (step, &p) in ps.iter().enumerate() {
        if (p - sys.parameter()).abs() < 1e-14 * p.abs().max(1.0) {
            continue;
        }
        if let Some(sig) = stop() {
            res.warnings.push(format!("interrupted by {sig} before {} = {p}: the sweep ends at {}", sys.parameter_name(), sys.parameter()));
            return Ok(res);
        }
        let tb = std::time::Instant::now();
        let cr = continue_to(sys, q, p, &st.cont, &st.newton, &sym, &mut lu, |_, _| {})?;
        res.base_newton_iterations += cr.newton_iterations;
        res.continuation_halvings += cr.halvings;
        res.seconds_base += tb.elapsed().as_secs_f64();
        let te = std::time::Instant::now();
        for b in res.branches.iter_mut() {
            let n = b.points.len();
            let last = &b.points[n - 1];
            let pred = if n >= 2 {
                let pr = &b.points[n - 2];
                predict(pr.p, c64::new(pr.re, pr.im), last.p, c64::new(last.re, last.im), p)
            } else {
                c64::new(last.re, last.im)
            };
            let pairs = eigen_at(&*sys, &sym, q, pred, &st.eigen)?;
            res.eigen_solves += 1;
            match pick(&pairs, &b.vector, weights, pred) {
                Some((pp, ov)) => {
                    if ov < st.min_overlap {
                        res.warnings.push(format!(
                            "branch {} at p = {p}: best eigenvector overlap {ov:.3} below {} (veering or a crossing mode)",
                            b.label, st.min_overlap
                        ));
                    }
                    b.points.push(ModePoint {
                        p,
                        re: pp.re,
                        im: pp.im,
                        residual_rel: pp.residual_rel,
                        converged: pp.converged,
                        overlap: ov,
                    });
                    b.vectors.push(pp.vector.clone());
                    b.vector = pp.vector;
                }
                None => {
                    res.warnings.push(format!("branch {} lost at p = {p}: no converged pair near {pred}", b.label));
                }
            }
        }
        res.seconds_eigen += te.elapsed().as_secs_f64();
        bases.push((p, q.clone()));
        progress(&format!("sweep {}/{}: {} = {p:.6}", step + 1, ps.len(), sys.parameter_name()));
    }
    let p_end = sys.parameter();
    // onset: first sign change of sigma on any branch (earliest in p)
    let mut best: Option<(usize, usize)> = None; // (branch, index k: sign change between k and k+1)
    for (bi, b) in res.branches.iter().enumerate() {
        for k in 0..b.points.len().saturating_sub(1) {
            if b.points[k].re.signum() != b.points[k + 1].re.signum() {
                let better = match best {
                    None => true,
                    Some((bb, kk)) => b.points[k].p < res.branches[bb].points[kk].p,
                };
                if better {
                    best = Some((bi, k));
                }
                break;
            }
        }
    }
    if let (Some((bi, k)), Refine::Newton) = (best, st.refine) {
        let pts = &res.branches[bi].points;
        let (pa, fa, pb, fb) = (pts[k].p, pts[k].re, pts[k + 1].p, pts[k + 1].re);
        // start at the sweep point nearer the interpolated zero (its base state and eigenvector are known)
        let z = pa - fa * (pb - pa) / (fb - fa);
        let idx = if (z - pa).abs() <= (z - pb).abs() { k } else { k + 1 };
        let ps = pts[idx].p;
        let lambda = c64::new(pts[idx].re, pts[idx].im);
        let vector = res.branches[bi].vectors[idx].clone();
        let (pq, qs) = bases.iter().min_by(|x, y| (x.0 - ps).abs().total_cmp(&(y.0 - ps).abs())).cloned().unwrap_or((p_end, q.clone()));
        let mut qn = qs;
        sys.set_parameter(pq);
        let os = OnsetSettings {
            eigen: st.eigen,
            newton: st.newton,
            cont: st.cont,
            p_tol: st.p_tol,
            max_iter: st.max_refine,
            min_overlap: st.min_overlap,
        };
        let start = OnsetStart { lambda, vector: Some(vector), select: None, bracket: Some([(pa, fa), (pb, fb)]) };
        let te = std::time::Instant::now();
        let on = onset_newton(sys, &mut qn, start, weights, &os, |m| progress(m))?;
        res.seconds_eigen += te.elapsed().as_secs_f64();
        res.eigen_solves += on.eigen_solves;
        for h in &on.history {
            res.branches[bi].points.push(ModePoint {
                p: h.p,
                re: h.sigma,
                im: h.omega,
                residual_rel: h.residual_rel,
                converged: h.residual_rel < st.eigen.accept_tol,
                overlap: h.overlap,
            });
        }
        res.branches[bi].points.sort_by(|x, y| x.p.total_cmp(&y.p));
        res.warnings.extend(on.warnings.iter().cloned());
        let bracket = on.bracket.unwrap_or([pa.min(pb), pa.max(pb)]);
        res.onset = Some(Onset {
            branch: bi,
            p_c: on.p_c,
            omega_c: on.omega_c,
            bracket,
            solves: on.eigen_solves,
            converged: on.converged,
            sigma_at_p_c: on.sigma_last,
            refine: Refine::Newton,
            newton: Some(on.history.clone()),
        });
        res.onset_vector = on.vector;
        res.onset_left = on.left;
        res.onset_state = on.state;
        sys.set_parameter(p_end);
        return Ok(res);
    }
    if let Some((bi, k)) = best {
        let (pa, pb) = (res.branches[bi].points[k].p, res.branches[bi].points[k + 1].p);
        let (mut a, mut fa) = (pa, res.branches[bi].points[k].re);
        let (mut b, mut fb) = (pb, res.branches[bi].points[k + 1].re);
        let (mut la, mut lb) = (c64::new(fa, res.branches[bi].points[k].im), c64::new(fb, res.branches[bi].points[k + 1].im));
        let mut solves = 0;
        let mut last_vec = res.branches[bi].vectors[k + 1].clone();
        let mut last_state = q.clone();
        let mut converged = false;
        let mut omega = lb.im;
        let mut sig = fb;
        for _ in 0..st.max_refine {
            let c = b - fb * (b - a) / (fb - fa);
            // base state from the nearest stored one (bases holds at least the start)
            let (pn, qn) = bases.iter().min_by(|x, y| (x.0 - c).abs().total_cmp(&(y.0 - c).abs())).unwrap_or(&bases[0]);
            let mut qc = qn.clone();
            sys.set_parameter(*pn);
            let tb = std::time::Instant::now();
            let cr = continue_to(sys, &mut qc, c, &st.cont, &st.newton, &sym, &mut lu, |_, _| {})?;
            res.base_newton_iterations += cr.newton_iterations;
            res.seconds_base += tb.elapsed().as_secs_f64();
            let t = (c - a) / (b - a);
            let pred = la + (lb - la) * t;
            let te = std::time::Instant::now();
            let pairs = eigen_at(&*sys, &sym, &qc, c64::new(0.0, pred.im), &st.eigen)?;
            res.eigen_solves += 1;
            res.seconds_eigen += te.elapsed().as_secs_f64();
            solves += 1;
            let Some((pp, _ov)) = pick(&pairs, &last_vec, weights, pred) else {
                res.warnings.push(format!("onset refinement lost the branch at p = {c}"));
                break;
            };
            let fc = pp.re;
            omega = pp.im;
            sig = fc;
            last_vec = pp.vector.clone();
            last_state = qc.clone();
            res.branches[bi].points.push(ModePoint {
                p: c,
                re: pp.re,
                im: pp.im,
                residual_rel: pp.residual_rel,
                converged: pp.converged,
                overlap: 1.0,
            });
            // Illinois: keep the bracket; halve the retained end's value when it repeats
            if fc.signum() != fb.signum() {
                a = b;
                fa = fb;
                la = lb;
            } else {
                fa *= 0.5;
            }
            b = c;
            fb = fc;
            lb = pp.lambda();
            if (b - a).abs() <= st.p_tol * b.abs() || fc == 0.0 {
                converged = true;
                break;
            }
        }
        res.branches[bi].points.sort_by(|x, y| x.p.total_cmp(&y.p));
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        res.onset = Some(Onset {
            branch: bi,
            p_c: b,
            omega_c: omega,
            bracket: [lo, hi],
            solves,
            converged,
            sigma_at_p_c: sig,
            refine: Refine::Illinois,
            newton: None,
        });
        res.onset_vector = last_vec;
        res.onset_state = last_state;
        if !converged {
            res.warnings.push(format!("onset bracket [{lo}, {hi}] not refined to {} relative in {} solves", st.p_tol, st.max_refine));
        }
    }
    // leave the system where `q` is: at the end of the sweep
    sys.set_parameter(p_end);
    Ok(res)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn predict_follows_a_power_law_up_and_down() {
        // omega = 2 / p (a frequency fixed in Hz, in units of U/D) and sigma linear in p
        let l = |p: f64| c64::new(0.1 * p - 0.2, 2.0 / p);
        for (p0, p1, p) in [(2.0, 1.98, 1.96), (1.0, 1.1, 1.2)] {
            let z = predict(p0, l(p0), p1, l(p1), p);
            assert!((z.im - l(p).im).abs() < 1e-12 && (z.re - l(p).re).abs() < 1e-12, "{p0} -> {p1} -> {p}: {z} vs {}", l(p));
        }
    }
}
