//! Soft or hard flutter: the Hopf normal form at an FSI onset
//! ([`crate::solvers::normal_form`]) mapped to the plate tip.
//!
//! At the onset (Re_c, i omega_c) with right eigenvector v (||v||_W = 1, W the
//! structure weights) and left w (w^H M v = 1), the normal form
//! dz/dt = z (alpha (Re - Re_c) + i omega_c + c1 |z|^2) describes the
//! perturbation u = z v + c.c. + O(|z|^2). The transverse tip displacement
//! is then y_tip - y_tip,base = 2 Re(z v_tip) + O(|z|^2), v_tip the transverse
//! tip component of v, so the tip amplitude is A = 2 |v_tip| |z| and, in terms
//! of A,
//!
//!   dA/dt = A (Re alpha (Re - Re_c) + Re c1_tip A^2),  c1_tip = c1 / (4 |v_tip|^2),
//!
//! (c1_tip is c1 for the eigenvector scaled to |v_tip| = 1/2, which makes A = |z|).
//! Sign convention: Re c1 < 0 supercritical (soft onset: a stable cycle of
//! A^2 = -Re alpha (Re - Re_c) / Re c1_tip past the onset), Re c1 > 0
//! subcritical (hard onset: an unstable cycle of that amplitude before it, a
//! jump to a large oscillation past it). The cycle's frequency is
//! omega_c + (Re - Re_c) (Im alpha - Im c1 Re alpha / Re c1). alpha = dlambda/dRe
//! comes from the onset Newton's last iterate (or [`crate::solvers::onset::eigen_derivative`]
//! when the onset was refined otherwise), w from its left solve (or one inverse
//! iteration on a new factorisation when it is not available).

#![warn(missing_docs)]

use crate::case::Case;
use crate::error::{Result, VelumError};
use crate::models::fsi::Fsi;
use crate::solvers::eigen::{tracked_pair, EigenSettings};
use crate::solvers::linear::{SparseLu, SymbolicFactor};
use crate::solvers::newton::NewtonSettings;
use crate::solvers::normal_form::{hopf_normal_form, Criticality, HopfPoint, NormalForm, NormalFormSettings, Onset, PositiveOnset};
use crate::solvers::onset::{eigen_derivative, state_sensitivity};
use crate::studies::settings::OfCase;
use crate::system::Parametric;
use crate::system::System;
use faer::c64;
use serde::Serialize;
use std::time::Instant;

/// The sign convention, as summary.json states it.
pub const SIGN_CONVENTION: &str = "dz/dt = z (alpha (Re - Re_c) + i omega_c + c1 |z|^2); Re c1 < 0: supercritical (soft onset, stable cycle past Re_c), Re c1 > 0: subcritical (hard onset, unstable cycle before Re_c); l1 = Re c1 / omega_c";

/// The normal form of an FSI onset.
#[derive(Debug, Clone, Serialize)]
pub struct FsiCriticality {
    /// Re at which it was computed (the onset Newton's last iterate).
    pub re: f64,
    /// Supercritical (l1 < 0), subcritical (l1 > 0) or not decisive.
    pub criticality: Criticality,
    /// c1 and l1 in the normalisation ||v||_W = 1 (W the structure weights), w^H M v = 1.
    pub c1: [f64; 2],
    /// The first Lyapunov coefficient Re c1 / omega in that normalisation.
    pub l1: f64,
    /// The transverse tip displacement of v (complex).
    pub v_tip: [f64; 2],
    /// c1 for the tip amplitude A (|v_tip| = 1/2): dA/dt = A (Re alpha (Re - Re_c) + Re c1_tip A^2).
    pub c1_tip: [f64; 2],
    /// Re c1_tip / omega.
    pub l1_tip: f64,
    /// alpha = dlambda/dRe at the onset.
    pub alpha: [f64; 2],
    /// A^2 / (Re - Re_c) of the cycle (positive: it lies past the onset; negative: before it).
    pub tip_amplitude_sq_per_re: Option<f64>,
    /// d omega / dRe along the cycle (the frequency shift with amplitude included).
    pub omega_per_re_on_cycle: Option<f64>,
    /// The frequency's change with A^2: Im c1_tip.
    pub omega_per_tip_amplitude_sq: f64,
    /// The sign convention of c1 and l1 ([`SIGN_CONVENTION`]).
    pub sign_convention: &'static str,
    /// Where w and alpha came from.
    pub left_from_onset: bool,
    /// Whether alpha came from the onset Newton's derivative.
    pub alpha_from_onset: bool,
    /// The normal form in the solver's normalisation.
    pub normal_form: NormalForm,
    /// Wall time of the normal form.
    pub seconds: f64,
}

impl FsiCriticality {
    /// "supercritical (l1 = ...)" for result lines.
    pub fn brief(&self) -> String {
        format!(
            "{}, c1 = {:.4e}{:+.4e}i (tip-normalised), {}",
            self.criticality.as_str(),
            self.c1_tip[0],
            self.c1_tip[1],
            self.normal_form.derivative_note()
        )
    }
}

/// The transverse tip displacement of a (complex) perturbation at q.
fn tip_of(m: &Fsi, q: &[f64], v: &[c64]) -> c64 {
    let tb = m.tip(q)[1];
    let part = |f: &dyn Fn(&c64) -> f64| {
        let d: Vec<f64> = v.iter().map(f).collect();
        let s = 1e-6 / d.iter().fold(0.0f64, |a, x| a.max(x.abs())).max(1e-300);
        let p: Vec<f64> = q.iter().zip(&d).map(|(a, b)| a + s * b).collect();
        (m.tip(&p)[1] - tb) / s
    };
    c64::new(part(&|z| z.re), part(&|z| z.im))
}

/// The normal form at the onset of `m` (at its current Re, steady state q,
/// eigenvalue i omega with right eigenvector v; w and alpha if the onset
/// Newton gave them). The model's Re is unchanged on return.
pub fn criticality_at(m: &mut Fsi, case: &Case, at: &Onset) -> Result<FsiCriticality> {
    let t0 = Instant::now();
    // the normal form is written for the eigenvalue +i omega
    let PositiveOnset { omega, right: v, left, alpha } = at.positive();
    let (q, v, left) = (at.q, &v[..], left.as_deref());
    let re = m.parameter();
    let weights = m.structure_weights();
    let ns = NewtonSettings::of(case);
    let sym = SymbolicFactor::with_kind(m.pattern(), ns.lu)?;
    let es = EigenSettings::of(case);
    let (left_from_onset, w) = match left {
        Some(w) if w.len() == v.len() => (true, w.to_vec()),
        _ => {
            let mut a = crate::assembly::Assembled::default();
            m.assemble(0.0, q, &vec![0.0; q.len()], crate::assembly::Want::MATRICES, &mut a)?;
            let tp = tracked_pair(&sym, &a.k, &a.c, c64::new(0.0, omega), Some(v), &weights, 0.5, &es, None)?;
            (false, tp.left)
        }
    };
    let (alpha_from_onset, alpha) = match alpha {
        Some(a) if a.re.is_finite() && a.im.is_finite() => (true, a),
        _ => {
            let mut lu = SparseLu::new(&sym);
            let qp = state_sensitivity(m, q, &sym, &mut lu)?;
            let d = eigen_derivative(m, q, &qp, c64::new(0.0, omega), v, &w)?;
            (false, d.total)
        }
    };
    m.set_parameter(re);
    let st = NormalFormSettings::of(case);
    let pt = HopfPoint { q, omega, right: v, left: &w, alpha: Some(alpha), weights: &weights };
    let nf = hopf_normal_form(&*m, &pt, &st)?;
    let vt = tip_of(m, q, &nf.v);
    if !(vt.norm() > 0.0) {
        return Err(VelumError::solver("criticality", "the onset eigenvector does not move the tip"));
    }
    let s = 1.0 / (2.0 * vt.norm());
    let c1t = nf.c1_scaled(s);
    let decisive = nf.criticality != Criticality::NotDecisive;
    Ok(FsiCriticality {
        re,
        criticality: nf.criticality,
        c1: nf.c1,
        l1: nf.l1,
        v_tip: [vt.re, vt.im],
        c1_tip: [c1t.re, c1t.im],
        l1_tip: c1t.re / omega,
        alpha: [alpha.re, alpha.im],
        tip_amplitude_sq_per_re: if decisive { Some(-alpha.re / c1t.re) } else { None },
        omega_per_re_on_cycle: nf.omega_per_p_on_cycle,
        omega_per_tip_amplitude_sq: c1t.im,
        sign_convention: SIGN_CONVENTION,
        left_from_onset,
        alpha_from_onset,
        normal_form: nf,
        seconds: t0.elapsed().as_secs_f64(),
    })
}
