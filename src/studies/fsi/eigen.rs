//! Eigenvalues of the monolithic FSI Jacobian about a steady base state.
//!
//! J x = lambda M x with J = dR/dq = -K, M = -dR/d(dq/dt) = C (R = -r) is solved
//! by shift-invert Krylov-Schur at several shifts (the case's `eigen.shifts`
//! and i omega_n at the first `fsi.structural_shifts` in-vacuo frequencies),
//! merged ([`crate::solvers::eigen::multi_shift`]) and completed by conjugates.
//! Each pair is labelled by the share of its kinetic energy in the structure
//! (structural when >= [`STRUCTURAL_SHARE`]), the in-vacuo mode nearest in
//! frequency and the in-vacuo mode nearest in shape ([`Fsi::shape_mode`]).

#![warn(missing_docs)]

use crate::case::Case;
use crate::error::Result;
use crate::io::Progress;
use crate::models::fsi::Fsi;
use crate::solvers::continuation::ContinuationReport;
use crate::solvers::eigen::{EigenPair, EigenSettings};
use crate::solvers::newton::NewtonSettings;
use crate::studies::settings::OfCase;
use faer::c64;
use serde::{Serialize, Serializer};
use std::time::Instant;

use super::base::steady_base;
use crate::studies::pipeline::labelled_scan;

/// A pair is labelled structural when the structure holds at least this share
/// of its kinetic energy (fluid modes of the coupled system move the plate by
/// round-off; structural modes drag fluid along, so their share is O(0.1-1)).
pub const STRUCTURAL_SHARE: f64 = 0.02;

/// What kind of mode a pair is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PairLabel {
    /// Less than [`STRUCTURAL_SHARE`] of the kinetic energy in the structure.
    Fluid,
    /// An oscillating structural mode, nearest in frequency to in-vacuo mode k.
    Structure(usize),
    /// A non-oscillating structural mode (omega = 0) near in-vacuo mode k.
    StructureStatic(usize),
}

impl std::fmt::Display for PairLabel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PairLabel::Fluid => write!(f, "fluid"),
            PairLabel::Structure(k) => write!(f, "structure mode {k}"),
            PairLabel::StructureStatic(k) => write!(f, "structure (static, near mode {k})"),
        }
    }
}

impl Serialize for PairLabel {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// Stability of one eigenvalue, with a tolerance that its accuracy sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stability {
    /// sigma < -tol.
    Stable,
    /// |sigma| <= tol: indistinguishable from neutral at the solver's accuracy.
    Neutral,
    /// sigma > tol.
    Unstable,
}

/// The tolerance on sigma below which a pair counts as neutral: the
/// shift-invert error of lambda, tol_nu |lambda - s| (Krylov-Schur converges nu
/// = 1/(lambda - s) to tol_nu |nu|, so lambda to tol_nu |lambda - s|), at least
/// 1e-10 |lambda| (round-off of the eigen solve).
pub fn neutral_tolerance(p: &EigenPair, tol_nu: f64) -> f64 {
    let s = c64::new(p.shift[0], p.shift[1]);
    (10.0 * tol_nu * (p.lambda() - s).norm()).max(1e-10 * p.lambda().norm())
}

/// Stable, neutral or unstable by [`neutral_tolerance`].
pub fn stability(p: &EigenPair, tol_nu: f64) -> Stability {
    let t = neutral_tolerance(p, tol_nu);
    if p.re > t {
        Stability::Unstable
    } else if p.re < -t {
        Stability::Stable
    } else {
        Stability::Neutral
    }
}

/// A labelled FSI eigenpair: the solver's pair and what it is.
#[derive(Debug, Clone, Serialize)]
pub struct FsiPair {
    /// The solver's eigenpair (lambda, residual, vector).
    #[serde(flatten)]
    pub pair: EigenPair,
    /// Share of the kinetic energy in the structure.
    pub structure_share: f64,
    /// Nearest in-vacuo mode (by frequency) for structural modes.
    pub invacuo_mode: Option<usize>,
    /// omega / omega_n (in vacuo, linear) of that mode.
    pub omega_over_invacuo: Option<f64>,
    /// In-vacuo mode whose shape the structural part of the eigenvector is
    /// closest to ([`Fsi::shape_mode`]) and its overlap in [0, 1].
    pub shape_mode: Option<usize>,
    /// The overlap with that mode's shape.
    pub shape_overlap: Option<f64>,
    /// Structural or fluid, and the mode.
    pub label: PairLabel,
    /// Unstable / neutral / stable at the solver's accuracy ([`stability`]).
    pub stability: Stability,
    /// |sigma| below this counts as neutral.
    pub neutral_tolerance: f64,
}

impl std::ops::Deref for FsiPair {
    type Target = EigenPair;
    fn deref(&self) -> &EigenPair {
        &self.pair
    }
}

impl FsiPair {
    /// Structural with omega > 0 (one of each conjugate pair).
    pub fn is_structural(&self) -> bool {
        self.structure_share >= STRUCTURAL_SHARE
    }
}

/// Shifts: the case's plus i omega_n at the first `fsi.structural_shifts` in-vacuo frequencies.
pub fn fsi_shifts(m: &Fsi, case: &Case) -> Vec<c64> {
    let mut s: Vec<c64> = case.eigen.shifts.iter().map(|v| c64::new(v[0], v[1])).collect();
    let n = case.fsi.as_ref().map(|f| f.structural_shifts).unwrap_or(3);
    for k in 1..=n {
        s.push(c64::new(0.0, m.invacuo_omega(k)));
    }
    s
}

/// A warning when the frequency label of a structural pair and the shape of
/// its eigenvector disagree (strong fluid loading moves the frequencies far
/// from the in-vacuo ones): the label is then not a mode identification.
pub fn label_warning(p: &FsiPair) -> Option<String> {
    match (p.invacuo_mode, p.shape_mode, p.shape_overlap) {
        (Some(k), Some(ks), Some(o)) if k != ks => Some(format!(
            "flutter pair {:.5}{:+.5}i is labelled mode {k} by its frequency (omega/omega_vac,{k} = {:.3}) but its shape is closest to in-vacuo mode {ks} (overlap {o:.2}): frequency labels are unreliable here",
            p.re,
            p.im,
            p.omega_over_invacuo.unwrap_or(f64::NAN)
        )),
        _ => None,
    }
}

/// Label an eigenpair by its structural share and nearest in-vacuo frequency
/// (the shape of its eigenvector is recorded beside, see [`label_warning`]);
/// its stability with the default eigen tolerance.
pub fn label_pair(m: &Fsi, q: &[f64], p: &EigenPair) -> FsiPair {
    label_pair_tol(m, q, p, EigenSettings::default().tol)
}

/// [`label_pair`] with the Krylov tolerance `tol_nu` of the solve that found the pair.
pub fn label_pair_tol(m: &Fsi, q: &[f64], p: &EigenPair, tol_nu: f64) -> FsiPair {
    let share = m.structure_share(q, &p.vector);
    let (mut mode, mut ratio) = (None, None);
    let (mut shape_mode, mut shape_overlap) = (None, None);
    let mut label = PairLabel::Fluid;
    if share >= STRUCTURAL_SHARE {
        if let Some((k, o)) = m.shape_mode(q, &p.vector) {
            (shape_mode, shape_overlap) = (Some(k), Some(o));
        }
        let w = p.im.abs();
        let (k, wk) =
            (1..=6).map(|k| (k, m.invacuo_omega(k))).min_by(|a, b| (a.1 - w).abs().total_cmp(&(b.1 - w).abs())).unwrap_or((1, 1.0));
        mode = Some(k);
        ratio = Some(w / wk);
        label = if p.im.abs() < 1e-9 * wk { PairLabel::StructureStatic(k) } else { PairLabel::Structure(k) };
    }
    FsiPair {
        pair: p.clone(),
        structure_share: share,
        invacuo_mode: mode,
        omega_over_invacuo: ratio,
        shape_mode,
        shape_overlap,
        label,
        stability: stability(p, tol_nu),
        neutral_tolerance: neutral_tolerance(p, tol_nu),
    }
}

/// Result of an FSI eigen solve.
#[derive(Debug, Clone, Serialize)]
pub struct FsiEigen {
    /// Re of the base state.
    pub re_number: f64,
    /// Every merged pair, labelled.
    pub eigenvalues: Vec<FsiPair>,
    /// The shifts [Re, Im] of the scan.
    pub shifts: Vec<[f64; 2]>,
    /// What each shift found.
    pub per_shift: Vec<ShiftSummary>,
    /// Converged pair of largest real part.
    pub leading: Option<FsiPair>,
    /// Converged structural pair (omega > 0) of largest real part: the flutter
    /// candidate, i.e. the most unstable structural pair. Among pairs whose
    /// real parts agree within their neutral tolerance, the one nearest in
    /// frequency to in-vacuo mode 2.
    pub flutter: Option<FsiPair>,
    /// Wall time of the assembly of J and M.
    pub assembly_seconds: f64,
    /// Wall time of the shift-invert solves.
    pub eigen_seconds: f64,
}

pub use crate::studies::pipeline::ShiftSummary;

/// Multi-shift eigen analysis about the state q of m.
pub fn fsi_eigen(m: &Fsi, q: &[f64], shifts: &[c64], es: &EigenSettings) -> Result<FsiEigen> {
    let sc = labelled_scan(m, q, shifts, es, |p| label_pair_tol(m, q, p, es.tol))?;
    let (eigenvalues, per_shift, assembly_seconds, eigen_seconds) = (sc.pairs, sc.per_shift, sc.assembly_seconds, sc.eigen_seconds);
    let leading = eigenvalues.iter().filter(|p| p.converged).max_by(|a, b| a.re.total_cmp(&b.re)).cloned();
    let structural: Vec<&FsiPair> = eigenvalues.iter().filter(|p| p.converged && p.is_structural() && p.im > 0.0).collect();
    let smax = structural.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max);
    let w2 = m.invacuo_omega(2);
    let flutter = structural
        .iter()
        .filter(|p| p.re >= smax - p.neutral_tolerance)
        .min_by(|a, b| (a.im - w2).abs().total_cmp(&(b.im - w2).abs()))
        .map(|p| (*p).clone());
    Ok(FsiEigen {
        re_number: m.params.re,
        eigenvalues,
        shifts: shifts.iter().map(|s| [s.re, s.im]).collect(),
        per_shift,
        leading,
        flutter,
        assembly_seconds,
        eigen_seconds,
    })
}

/// The eigen study of a case: base state at `flow.re` and the multi-shift scan.
#[derive(Debug, Clone, Serialize)]
pub struct EigenStudy {
    /// The scan about the base state.
    pub eigen: FsiEigen,
    /// How the base state was reached.
    pub base_state: BaseStateInfo,
    /// Wall time of the study.
    pub total_seconds: f64,
    /// The base state q.
    #[serde(skip)]
    pub state: Vec<f64>,
}

/// How the base state was reached.
#[derive(Debug, Clone, Serialize)]
pub struct BaseStateInfo {
    /// The continuation in Re.
    pub continuation: ContinuationReport,
    /// Tip position (x, y) / H.
    pub tip: [f64; 2],
}

/// Base state and eigenvalues of the case at `flow.re`.
pub fn eigen(case: &Case, progress: &dyn Progress) -> Result<(Fsi, EigenStudy)> {
    let mut m = Fsi::from_case(case)?;
    let ns = NewtonSettings::of(case);
    let re = m.params.re;
    let t0 = Instant::now();
    progress.start("base state", 0);
    let (q, rep) = steady_base(&mut m, re, &ns, progress)?;
    progress.finish();
    let shifts = fsi_shifts(&m, case);
    let res = fsi_eigen(&m, &q, &shifts, &EigenSettings::of(case))?;
    let tip = m.tip(&q);
    Ok((
        m,
        EigenStudy {
            eigen: res,
            base_state: BaseStateInfo { continuation: rep, tip },
            total_seconds: t0.elapsed().as_secs_f64(),
            state: q,
        },
    ))
}

/// Structural centreline displacement of an eigenvector (real and imaginary
/// parts), normalised so the largest |displacement| is 1 with the phase making
/// the largest component real.
pub fn mode_shape(m: &Fsi, q: &[f64], v: &[c64]) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
    let w = m.structure_weights();
    let (ir, _) = v.iter().enumerate().fold((0, 0.0f64), |acc, (i, z)| if w[i] > 0.0 && z.norm() > acc.1 { (i, z.norm()) } else { acc });
    let ph = if v[ir].norm() > 0.0 { v[ir].conj() / v[ir].norm() } else { c64::new(1.0, 0.0) };
    let base = m.centreline(q);
    let vmax = v.iter().fold(0.0f64, |a, z| a.max(z.norm())).max(1e-300);
    let eps = 1e-6 / vmax;
    let mut parts = Vec::new();
    for k in 0..2 {
        let qp: Vec<f64> = q
            .iter()
            .zip(v)
            .map(|(b, z)| {
                let zz = z * ph;
                b + eps * if k == 0 { zz.re } else { zz.im }
            })
            .collect();
        let sh = m.centreline(&qp);
        parts.push(sh.iter().zip(&base).map(|(s, b)| [(s[1] - b[1]) / eps, (s[2] - b[2]) / eps]).collect::<Vec<_>>());
    }
    let amp = parts[0].iter().chain(parts[1].iter()).fold(0.0f64, |a, d| a.max(d[0].hypot(d[1]))).max(1e-300);
    let norm = |p: &Vec<[f64; 2]>| p.iter().map(|d| [d[0] / amp, d[1] / amp]).collect::<Vec<_>>();
    (norm(&parts[0]), norm(&parts[1]))
}
