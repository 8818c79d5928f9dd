//! Stability boundaries: the flutter onset Re_c(p) along the case's path
//! (`fsi.path`; Turek-Hron: the mean inflow U, Re = U D / nu_f) against any
//! numeric case parameter p (`velum boundary`).
//!
//! Symbols: p the swept value, given to every field of `params` at once (the
//! plate thickness sits in `channel.thickness` and `solid.thickness`);
//! u = ln p when every value is positive, else u = p (the predictor's
//! coordinate); Re_c(p), omega_c(p) the onset of the critical structural
//! branch, sigma_j the growth rate of another tracked branch j at Re_c.
//!
//! **Chains.** The value list (in the order given) is cut into segments of
//! `chain` consecutive values (0: one segment). In each segment the *root* is
//! the value nearest the case's own value of the first field (in u); the root
//! is computed by a full sweep ([`crate::studies::fsi::track_fsi`]: all
//! structural branches tracked over `[track]`, the earliest sign change
//! refined by the onset Newton). From the root two *arms* run outward to the
//! segment's ends; each arm point continues from the points before it on its
//! arm (and the root):
//!
//! * predict ln Re_c and ln omega_c at u by Lagrange extrapolation through the
//!   last (at most three) successful points with the same critical branch
//!   (one point: constant), and sigma_j, ln omega_j of the other branches alike;
//! * correct by the onset Newton ([`crate::solvers::onset::onset_newton`]) from
//!   the base state at the predicted Re_c, the start pair picked by Krylov-Schur
//!   near i omega_pred among the structural pairs of the critical branch's shape;
//!   it stops when the Newton update is below sqrt(`track.re_tol`) relative:
//!   the convergence is quadratic, e_{k+1} ~ C e_k^2 with C ~ 0.06 per unit Re
//!   on the plate (the onset history), so p_c = p_k + dp_k is then within
//!   about C dp_k^2, i.e. ~ `track.re_tol` relative;
//! * check every other branch j at the converged state: one shift-invert
//!   (Krylov-Schur at the predicted lambda_j, the structural pair of the branch's
//!   shape nearest the prediction). A branch far from instability is screened
//!   instead of solved: when sigma_j, extrapolated linearly in u from its last
//!   two computed values, is below -max(3 |predicted change|, [`SCREEN_MARGIN`])
//!   and its last value below -[`SCREEN_MARGIN`] (the change per step is then
//!   too small to reach zero within the step); it is solved again after at
//!   most [`MAX_SCREENED`] screened points. If sigma_j > 0, branch j went unstable at a
//!   lower Re: the point is re-solved on branch j (Newton from that pair) and
//!   marked as a corner of the boundary (critical branch i -> j); the checks
//!   are repeated at the new onset;
//! * an extrapolation beyond a factor 2 of the previous Re_c is not trusted
//!   (it goes straight to the fallback sweep);
//! * if the prediction fails (the Newton diverges, loses the branch or does not
//!   converge), the same is tried on each other branch (the least stable
//!   first) from the previous point's Re_c, and then the point falls back to a
//!   full sweep over [Re_prev/2, 2 Re_prev] (Re_prev the previous point's Re_c,
//!   `track.steps` steps) and, if that holds no onset, over `[track]` widened
//!   to [Re_pred/2, 2 Re_pred] (more steps in proportion).
//!
//! After a sweep, another branch whose interpolated sigma at Re_c is positive
//! crossed in the same sweep interval, earlier: its onset is solved by Newton
//! and kept if lower.
//!
//! A branch check that finds no structural pair of the branch near its
//! prediction (among [`CHECK_NEV`] pairs) keeps the predicted value, marked
//! `not_found`, with a warning. Each check records its source (solved,
//! interpolated from a sweep, screened, not found).
//!
//! **Scenes.** Everything above is the boundary's own; what a scene supplies
//! is the [`BoundaryScene`] trait: its model, the map between the onset
//! coordinate Re (always the case's `[track]` coordinate) and the model's
//! parameter p, the steady state at Re, the onset Newton's settings and overlap
//! weights, which pairs may be branches and their shape, the normal form at an
//! onset, an optional description of the critical mode ([`ModeInfo`]), and the
//! root sweep ([`RootSweep`]: the branches of [`crate::solvers::track`] in p and
//! the located onset). [`PlateScene`] is the channel's (kind `fsi`: p = Re,
//! [`crate::studies::fsi::track_fsi`]); `studies::turek_hron::ThBoundaryScene` is the
//! Turek-Hron scene's (p = U = Re nu_f / D). A fallback sweep keeps the case's
//! direction (a `[track]` from high to low Re sweeps downwards, from the
//! unstable side).
//!
//! A point therefore depends only on its case and on the stored results of the
//! points before it on its arm, never on which other points the process has
//! computed: shards (`K/N`: segment s belongs to shard (s mod N) + 1), resumed
//! runs and one unsharded run compute every point identically (the assembly's
//! work split follows the rayon thread count, so the shards must run with the
//! same number of threads; each point records it).
//!
//! The study keeps no files: finished points come in through `done` and go out
//! through `on_point` (the CLI stores each atomically, [`crate::io::store`]).
//!
//! A stop request ([`Progress::interrupted`], SIGTERM/SIGINT in the CLI) is
//! asked before each new point: no new point starts, the points in progress
//! finish (and are stored), and the result holds every finished point; a
//! rerun on the same store computes only the rest.

use crate::assembly::{Assembled, Want};
use crate::case::Case;
use crate::error::{Result, VelumError};
use crate::io::{Progress, Silent};
use crate::models::fsi::Fsi;
use crate::solvers::eigen::{tracked_pair, EigenPair, EigenSettings};
use crate::solvers::linear::SymbolicFactor;
use crate::solvers::newton::NewtonSettings;
use crate::solvers::normal_form::{Criticality, Onset};
use crate::solvers::onset::{onset_newton, OnsetSettings, OnsetStart};
use crate::solvers::track::TrackResult;
use crate::studies::fsi::{continuation_settings, criticality_at, fsi_shifts, label_pair, steady_base, track_fsi};
use crate::studies::settings::OfCase;
use crate::studies::validation::CaseSource;
use crate::system::{Parametric, System};
use faer::c64;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::time::Instant;

/// Pairs of the Krylov-Schur solve that checks another branch.
pub const CHECK_NEV: usize = 12;

/// A branch is screened (not solved) only when its extrapolated sigma is below
/// -max(3 |predicted change|, SCREEN_MARGIN) and its last value below -SCREEN_MARGIN.
pub const SCREEN_MARGIN: f64 = 0.1;

/// At most this many points in a row screen a branch; the next one solves it.
pub const MAX_SCREENED: usize = 2;

/// Version tag of the point format and of the algorithm (part of the store hash).
pub const ALGORITHM: &str = "velum-boundary-1";

/// The Hopf normal form at a point's onset, as the boundary records it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointCriticality {
    /// Soft or hard onset.
    pub criticality: Criticality,
    /// l1 = Re c1 / omega_c in the scene's normalisation of the eigenvector.
    pub l1: f64,
    /// c1 for the amplitude of the scene's observable (plate: tip deflection; Turek-Hron: uy(A) in m).
    pub c1_tip: [f64; 2],
}

/// A named value of the critical mode (a CSV column of the boundary).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NamedValue {
    pub name: String,
    pub value: f64,
}

/// The critical mode at the onset as the scene describes it beyond the
/// branch and shape (Turek-Hron: flag or fluid, the flag energy share, U_c, f_c).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeInfo {
    /// What kind of mode it is (Turek-Hron: "flag" or "fluid").
    pub kind: String,
    /// The scene's label of the pair at the onset.
    pub label: String,
    /// Named values, written as CSV columns in this order.
    pub values: Vec<NamedValue>,
    /// Where the mode comes from when the coupling is switched off (Turek-Hron: "flag"
    /// for an in-vacuo flag mode, "flow" for a mode of the rigid obstacle's flow), and how.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin_description: Option<String>,
}

impl ModeInfo {
    /// The value named `name`.
    pub fn value(&self, name: &str) -> Option<f64> {
        self.values.iter().find(|v| v.name == name).map(|v| v.value)
    }
}

/// A root sweep of a scene: the branches followed over `[track]` (in the
/// model's parameter), the located onset, its eigenvector and state.
pub struct RootSweep<M> {
    /// The model (its parameter wherever the sweep left it).
    pub model: M,
    /// The branches and the sweep's bracket.
    pub track: TrackResult,
    /// Index of the critical branch in `track.branches`.
    pub branch: usize,
    /// The onset in the model's parameter, omega there and sigma at the last eigen solve.
    pub p_c: f64,
    pub omega_c: f64,
    pub sigma: f64,
    pub converged: bool,
    /// |last Newton update| / p_c (NaN without a Newton refinement).
    pub last_update_rel: f64,
    pub newton_iterates: usize,
    /// The right eigenvector at the onset and the steady state it belongs to.
    pub vector: Vec<faer::c64>,
    pub state: Vec<f64>,
    /// Every complex shift-invert factorisation of the sweep (initial scan included).
    pub eigen_solves: usize,
    pub warnings: Vec<String>,
    pub criticality: Option<PointCriticality>,
}

/// What `velum boundary` needs of a scene. The boundary's onset coordinate is
/// always the case's `[track]` coordinate, Re (the plate's Re along its path;
/// Turek-Hron's Re = U D / nu_f); the scene maps it to its model's parameter.
/// The continuation, branch checks, corners, stores and shards are the
/// boundary's ([`boundary`]); a new scene implements this trait and nothing else.
pub trait BoundaryScene: Sync {
    /// The scene's model; the onset Newton moves its parameter.
    type Model: Parametric;
    /// The case's model.
    fn model(&self, case: &Case) -> Result<Self::Model>;
    /// The model's parameter at the onset coordinate `re`, and back.
    fn param_of_re(&self, m: &Self::Model, re: f64) -> f64;
    fn re_of_param(&self, m: &Self::Model, p: f64) -> f64;
    /// The steady state at `re` (the model left there).
    fn base_state(&self, m: &mut Self::Model, re: f64, ns: &NewtonSettings) -> Result<Vec<f64>>;
    /// The onset Newton's settings near `re`.
    fn onset_settings(&self, case: &Case, m: &Self::Model, re: f64) -> OnsetSettings;
    /// The weights of the eigenvector overlaps.
    fn weights(&self, m: &Self::Model) -> Vec<f64>;
    /// Whether the pair can be a branch of the boundary, and its shape (the
    /// plate: structural pairs, in-vacuo mode nearest in shape).
    fn classify(&self, m: &Self::Model, q: &[f64], p: &EigenPair) -> (bool, Option<usize>);
    /// The Hopf normal form at a converged onset (state, eigenvalue i omega,
    /// right and left eigenvectors, alpha = dlambda/dp).
    fn criticality(&self, m: &mut Self::Model, case: &Case, at: &Onset) -> Result<PointCriticality>;
    /// The critical mode at the onset p_c (model parameter), omega_c, the pair
    /// `p` at the state `q` (None: the scene adds nothing). The model is left as it was.
    fn describe(&self, _m: &mut Self::Model, _case: &Case, _q: &[f64], _p: &EigenPair, _p_c: f64, _omega_c: f64) -> Option<ModeInfo> {
        None
    }
    /// The root sweep over the case's `[track]`; an error carries the eigen solves spent.
    fn sweep(&self, case: &Case) -> std::result::Result<RootSweep<Self::Model>, (VelumError, usize)>;
}

/// The channel scene (kind `fsi`): the plate or beam in channel flow along the case's path.
pub struct PlateScene;

impl BoundaryScene for PlateScene {
    type Model = Fsi;
    fn model(&self, case: &Case) -> Result<Fsi> {
        Fsi::from_case(case)
    }
    fn param_of_re(&self, _m: &Fsi, re: f64) -> f64 {
        re
    }
    fn re_of_param(&self, _m: &Fsi, p: f64) -> f64 {
        p
    }
    fn base_state(&self, m: &mut Fsi, re: f64, ns: &NewtonSettings) -> Result<Vec<f64>> {
        Ok(steady_base(m, re, ns, &Silent)?.0)
    }
    fn onset_settings(&self, case: &Case, _m: &Fsi, re: f64) -> OnsetSettings {
        let ns = NewtonSettings::of(case);
        let mut es = EigenSettings::of(case);
        es.nev = es.nev.clamp(3, 6);
        let re_tol = case.track.as_ref().map(|t| t.re_tol).unwrap_or(1e-6);
        OnsetSettings { eigen: es, newton: ns, cont: continuation_settings(re), p_tol: re_tol.sqrt(), max_iter: 12, min_overlap: 0.5 }
    }
    fn weights(&self, m: &Fsi) -> Vec<f64> {
        m.structure_weights()
    }
    fn classify(&self, m: &Fsi, q: &[f64], p: &EigenPair) -> (bool, Option<usize>) {
        let l = label_pair(m, q, p);
        (l.is_structural(), l.shape_mode)
    }
    fn criticality(&self, m: &mut Fsi, case: &Case, at: &Onset) -> Result<PointCriticality> {
        let c = criticality_at(m, case, at)?;
        Ok(PointCriticality { criticality: c.criticality, l1: c.l1, c1_tip: c.c1_tip })
    }
    fn sweep(&self, case: &Case) -> std::result::Result<RootSweep<Fsi>, (VelumError, usize)> {
        let mut m = Fsi::from_case(case).map_err(|e| (e, 0))?;
        let t = track_fsi(&mut m, case, &Silent).map_err(|e| (e, 0))?;
        let solves = t.track.eigen_solves + fsi_shifts(&m, case).len();
        let tr = case.track.as_ref().map(|t| (t.re_start, t.re_end)).unwrap_or((0.0, 0.0));
        let on =
            t.track.onset.clone().ok_or_else(|| (VelumError::NoOnset { what: format!("the sweep Re in [{}, {}]", tr.0, tr.1) }, solves))?;
        let criticality = t.criticality.as_ref().map(|c| PointCriticality { criticality: c.criticality, l1: c.l1, c1_tip: c.c1_tip });
        Ok(RootSweep {
            model: m,
            branch: on.branch,
            p_c: on.p_c,
            omega_c: on.omega_c,
            sigma: on.sigma_at_p_c,
            converged: on.converged,
            last_update_rel: on.newton.as_ref().and_then(|h| h.last()).map(|h| h.step.abs() / on.p_c.abs()).unwrap_or(f64::NAN),
            newton_iterates: on.newton.as_ref().map(|h| h.len()).unwrap_or(0),
            vector: t.track.onset_vector.clone(),
            state: t.track.onset_state.clone(),
            eigen_solves: solves,
            warnings: t.track.warnings.clone(),
            criticality,
            track: t.track,
        })
    }
}

/// Which values one process computes: its share `k` of `n` (1-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

impl Shard {
    /// The whole boundary.
    pub const ALL: Shard = Shard { k: 1, n: 1 };

    /// Parse `K/N` (1 <= K <= N).
    pub fn parse(s: &str) -> Result<Shard> {
        let bad = |why: &str| VelumError::case("--shard", format!("`{s}`: {why} (expected K/N with 1 <= K <= N, e.g. 2/4)"));
        let (a, b) = s.split_once('/').ok_or_else(|| bad("no `/`"))?;
        let k: usize = a.trim().parse().map_err(|_| bad("K is not a positive integer"))?;
        let n: usize = b.trim().parse().map_err(|_| bad("N is not a positive integer"))?;
        if n == 0 || k == 0 || k > n {
            return Err(bad("K out of range"));
        }
        Ok(Shard { k, n })
    }
}

/// A swept case field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamField {
    /// `section.field`.
    pub field: String,
    /// The field holds an integer (the values must be integral).
    pub integer: bool,
    /// The case's own value (None when the case leaves it unset).
    pub base: Option<f64>,
}

/// What to sweep.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BoundarySpec {
    pub params: Vec<ParamField>,
    pub values: Vec<f64>,
    /// Values per continuation segment (0: all in one).
    pub chain: usize,
}

/// The `--values v1,v2,...` list.
pub fn parse_values(s: &str) -> Result<Vec<f64>> {
    let v: Vec<&str> = s.split(',').map(str::trim).collect();
    if s.trim().is_empty() {
        return Err(VelumError::case("--values", "is empty"));
    }
    v.iter()
        .map(|t| match t.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(VelumError::case("--values", format!("`{t}` is not a finite number (in `{s}`)"))),
        })
        .collect()
}

/// The `--range a:b:n` list: n values from a to b, evenly or (`log`) geometrically spaced.
pub fn parse_range(s: &str, log: bool) -> Result<Vec<f64>> {
    let bad = |why: String| VelumError::case("--range", format!("`{s}`: {why} (expected a:b:n, e.g. 20:850:20)"));
    let parts: Vec<&str> = s.split(':').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(bad("needs three parts".into()));
    }
    let num = |t: &str| t.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| bad(format!("`{t}` is not a finite number")));
    let (a, b) = (num(parts[0])?, num(parts[1])?);
    let n: usize = parts[2].parse().map_err(|_| bad(format!("`{}` is not a positive integer count", parts[2])))?;
    if n == 0 {
        return Err(bad("n must be at least 1".into()));
    }
    if n > 100_000 {
        return Err(bad("n is larger than 100000".into()));
    }
    if log && !(a > 0.0 && b > 0.0) {
        return Err(bad("--log needs a > 0 and b > 0".into()));
    }
    if n > 1 && a == b {
        return Err(bad("a equals b".into()));
    }
    Ok((0..n)
        .map(|i| {
            if n == 1 {
                return a;
            }
            let t = i as f64 / (n - 1) as f64;
            if i == n - 1 {
                b
            } else if log {
                a * (b / a).powf(t)
            } else {
                a + (b - a) * t
            }
        })
        .collect())
}

fn lookup<'a>(v: &'a serde_json::Value, field: &str) -> Option<&'a serde_json::Value> {
    field.split('.').try_fold(v, |cur, k| cur.get(k))
}

/// Check the `--param` fields against the case: each must exist and be numeric.
/// An unknown field or a non-numeric one is an input error naming it.
pub fn resolve_params(src: &dyn CaseSource, sets: &[String], fields: &[String]) -> Result<Vec<ParamField>> {
    if fields.is_empty() || fields.iter().any(|f| f.trim().is_empty()) {
        return Err(VelumError::case("--param", "give one or more case fields, e.g. --param fsi.density_ratio"));
    }
    let base = src.load(sets)?;
    let json = base.to_json();
    let mut out = Vec::new();
    for f in fields {
        let f = f.trim();
        if f.split('.').count() < 2 || f.split('.').any(|p| p.is_empty()) {
            return Err(VelumError::case(format!("--param {f}"), "must be section.field"));
        }
        let found = match lookup(&json, f) {
            Some(v) => Some(v.clone()),
            None => {
                // an optional field the case leaves unset: set it to probe that it exists and is numeric
                let mut s2 = sets.to_vec();
                s2.push(format!("{f}=1"));
                match src.load(&s2) {
                    Ok(c) => lookup(&c.to_json(), f).cloned().map(|_| serde_json::Value::Null),
                    Err(VelumError::Case { reason, .. }) if reason.contains("unknown field") || reason.contains("not used by") => {
                        return Err(VelumError::case(format!("--param {f}"), format!("unknown case field: {reason}")))
                    }
                    Err(VelumError::Case { reason, .. }) if reason.contains("invalid type") => {
                        return Err(VelumError::case(format!("--param {f}"), format!("is not a numeric field: {reason}")))
                    }
                    Err(e) => return Err(VelumError::case(format!("--param {f}"), format!("cannot be set on this case: {e}"))),
                }
            }
        };
        match found {
            None => return Err(VelumError::case(format!("--param {f}"), "unknown case field (not in the resolved case)")),
            Some(serde_json::Value::Number(n)) => out.push(ParamField { field: f.to_string(), integer: !n.is_f64(), base: n.as_f64() }),
            Some(serde_json::Value::Null) => {
                // optional, unset: integer if a probe of 1.5 is a type error
                let mut s2 = sets.to_vec();
                s2.push(format!("{f}=1.5"));
                let integer = matches!(src.load(&s2), Err(VelumError::Case { ref reason, .. }) if reason.contains("invalid type"));
                out.push(ParamField { field: f.to_string(), integer, base: None })
            }
            Some(v) => {
                let kind = match v {
                    serde_json::Value::String(_) => "a string",
                    serde_json::Value::Bool(_) => "a boolean",
                    serde_json::Value::Array(_) => "a list",
                    _ => "a section",
                };
                return Err(VelumError::case(format!("--param {f}"), format!("is not numeric (it is {kind}: {v})")));
            }
        }
    }
    Ok(out)
}

/// Check the values against the fields (integral for integer fields).
pub fn check_values(params: &[ParamField], values: &[f64]) -> Result<()> {
    if values.is_empty() {
        return Err(VelumError::case("--values", "no values"));
    }
    for p in params.iter().filter(|p| p.integer) {
        if let Some(v) = values.iter().find(|v| v.fract() != 0.0 || v.abs() > 1e15) {
            return Err(VelumError::case(format!("--param {}", p.field), format!("holds an integer; the value {v} is not one")));
        }
    }
    Ok(())
}

/// The `section.field=value` overrides of one value.
pub fn overrides(params: &[ParamField], v: f64) -> Vec<String> {
    params.iter().map(|p| if p.integer { format!("{}={}", p.field, v as i64) } else { format!("{}={v:?}", p.field) }).collect()
}

/// FNV-1a, 64 bits.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

/// The hash of a boundary: the resolved case (canonical JSON, keys sorted),
/// the fields, the values (bit patterns), the chain length and [`ALGORITHM`].
/// Points of two runs mix only when their hashes agree.
pub fn boundary_hash(case: &Case, spec: &BoundarySpec) -> String {
    let mut s = serde_json::to_string(&case.to_json()).unwrap_or_default();
    s.push('\n');
    s.push_str(ALGORITHM);
    for p in &spec.params {
        s.push_str(&format!("\n{} {}", p.field, p.integer));
    }
    for v in &spec.values {
        s.push_str(&format!("\n{:016x}", v.to_bits()));
    }
    s.push_str(&format!("\nchain {}", spec.chain));
    format!("{:016x}", fnv1a(s.as_bytes()))
}

/// One continuation segment: its root and the two arms (indices into the value list, outward).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Segment {
    pub id: usize,
    pub root: usize,
    pub arms: Vec<Vec<usize>>,
}

/// The predictor's coordinate of the values.
fn coord(values: &[f64]) -> impl Fn(f64) -> f64 {
    let log = values.iter().all(|v| *v > 0.0);
    move |v| if log { v.ln() } else { v }
}

/// Segments of `chain` consecutive values, each rooted at its value nearest `reference`.
pub fn plan(values: &[f64], reference: Option<f64>, chain: usize) -> Vec<Segment> {
    let u = coord(values);
    let n = values.len();
    let len = if chain == 0 { n.max(1) } else { chain };
    let mut out = Vec::new();
    let mut start = 0;
    while start < n {
        let end = (start + len).min(n);
        let root = match reference.filter(|r| r.is_finite() && (!values.iter().all(|v| *v > 0.0) || *r > 0.0)) {
            Some(r) => (start..end).min_by(|&a, &b| (u(values[a]) - u(r)).abs().total_cmp(&(u(values[b]) - u(r)).abs())).unwrap_or(start),
            None => start,
        };
        let down: Vec<usize> = (start..root).rev().collect();
        let up: Vec<usize> = (root + 1..end).collect();
        let arms = [down, up].into_iter().filter(|a| !a.is_empty()).collect();
        out.push(Segment { id: out.len(), root, arms });
        start = end;
    }
    out
}

/// Whether a point succeeded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PointStatus {
    Ok,
    /// The value makes the case invalid, or a solver failed.
    Failed,
    /// No sign change of sigma in the sweep.
    NoOnset,
}

/// How a point was computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// A root: full sweep.
    Sweep,
    /// Predicted from the points before it and corrected by the onset Newton.
    Continuation,
    /// The prediction failed; full sweep.
    SweepFallback,
    /// Not computed (the case is invalid at this value).
    None,
}

/// Another structural branch at the point's onset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BranchCheck {
    pub branch: String,
    pub shape_mode: Option<usize>,
    pub sigma: f64,
    pub omega: f64,
    pub source: CheckSource,
}

/// Where a branch check's eigenvalue comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CheckSource {
    /// Solved at the onset state (one shift-invert).
    Solved,
    /// Interpolated at Re_c between the sweep's points (roots).
    Interpolated,
    /// Screened: extrapolated from the solved values before it, far from zero (not solved here).
    Screened,
    /// Solved, but no structural pair of the branch was found near the prediction (the prediction is kept).
    NotFound,
}

impl CheckSource {
    /// Computed data (not a prediction).
    pub fn is_data(self) -> bool {
        matches!(self, CheckSource::Solved | CheckSource::Interpolated)
    }
}

/// One point of the boundary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoundaryPoint {
    pub index: usize,
    pub value: f64,
    pub status: PointStatus,
    pub method: Method,
    pub re_c: Option<f64>,
    pub omega_c: Option<f64>,
    /// Label of the critical branch (from the root sweep's initial scan, e.g. "structure mode 2").
    pub branch: Option<String>,
    /// In-vacuo mode nearest in shape to the critical eigenvector.
    pub shape_mode: Option<usize>,
    pub converged: bool,
    /// The critical branch changed here ("structure mode 2 -> structure mode 1").
    pub corner: Option<String>,
    pub predicted_re_c: Option<f64>,
    /// |last Newton update| / Re_c.
    pub last_update_rel: Option<f64>,
    /// Complex shift-invert factorisations (Newton iterates, branch checks, sweeps).
    pub eigen_solves: usize,
    pub newton_iterates: usize,
    pub seconds: f64,
    pub unknowns: usize,
    pub others: Vec<BranchCheck>,
    pub segment: usize,
    /// The indices the predictor used (nearest last).
    pub previous: Vec<usize>,
    pub threads: usize,
    pub warnings: Vec<String>,
    pub error: Option<String>,
    /// Soft or hard onset (the Hopf normal form at Re_c; None when it failed).
    #[serde(default)]
    pub criticality: Option<Criticality>,
    /// l1 = Re c1 / omega_c and c1 in the tip normalisation (dA/dt = A (Re alpha (Re - Re_c) + Re c1_tip A^2)).
    #[serde(default)]
    pub l1: Option<f64>,
    #[serde(default)]
    pub c1_tip: Option<[f64; 2]>,
    /// The critical mode as the scene describes it (Turek-Hron: flag or fluid, U_c, f_c; None for the plate).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode: Option<ModeInfo>,
}

impl BoundaryPoint {
    /// Equal in everything but the wall time.
    pub fn same_result(&self, o: &BoundaryPoint) -> bool {
        let mut a = self.clone();
        a.seconds = o.seconds;
        &a == o
    }
}

/// A boundary (the points of this process's share, in value order).
#[derive(Debug, Clone, Serialize)]
pub struct Boundary {
    pub params: Vec<ParamField>,
    pub values: Vec<f64>,
    pub chain: usize,
    pub shard: Shard,
    pub segments: Vec<Segment>,
    pub points: Vec<BoundaryPoint>,
    /// Points taken from the store instead of computed.
    pub resumed: usize,
}

/// Lagrange extrapolation of (x_i, y_i) to x.
fn lagrange(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let mut s = 0.0;
    for i in 0..xs.len() {
        let mut l = 1.0;
        for j in 0..xs.len() {
            if j != i {
                l *= (x - xs[j]) / (xs[i] - xs[j]);
            }
        }
        s += l * ys[i];
    }
    s
}

/// What a continued point starts from.
#[derive(Clone)]
struct Prediction {
    /// The extrapolation left [Re_prev/2, 2 Re_prev]: not trusted (a corner or
    /// a branch that stops crossing is near), the point goes to the fallback sweep.
    clamped: bool,
    re: f64,
    omega: f64,
    branch: String,
    shape_mode: Option<usize>,
    /// (label, shape mode, predicted lambda, screened: far from zero, not solved)
    others: Vec<(String, Option<usize>, c64, bool)>,
    used: Vec<usize>,
}

fn predict(prev: &[&BoundaryPoint], u: &dyn Fn(f64) -> f64, v: f64) -> Option<Prediction> {
    let last = prev.iter().rev().find(|p| p.status == PointStatus::Ok && p.re_c.is_some())?;
    let branch = last.branch.clone()?;
    let same: Vec<&&BoundaryPoint> =
        prev.iter().rev().filter(|p| p.status == PointStatus::Ok && p.branch.as_deref() == Some(&branch)).take(3).collect();
    let same: Vec<&&BoundaryPoint> = same.into_iter().rev().collect();
    let xs: Vec<f64> = same.iter().map(|p| u(p.value)).collect();
    let x = u(v);
    // Lagrange through the last three (in ln Re_c, ln omega_c against u)
    let ln = |f: &dyn Fn(&BoundaryPoint) -> Option<f64>| -> Option<f64> {
        let ys: Option<Vec<f64>> = same.iter().map(|p| f(p).filter(|y| *y > 0.0).map(f64::ln)).collect();
        ys.map(|ys| lagrange(&xs, &ys, x).exp())
    };
    let re = ln(&|p| p.re_c)?;
    let omega = ln(&|p| p.omega_c)?;
    let mut others = Vec::new();
    for o in &last.others {
        // the branch's computed values on the arm (nearest last), at most two: linear in u
        let data: Vec<(f64, &BranchCheck)> = prev
            .iter()
            .rev()
            .filter(|p| p.status == PointStatus::Ok)
            .filter_map(|p| p.others.iter().find(|b| b.branch == o.branch && b.source.is_data()).map(|b| (u(p.value), b)))
            .take(2)
            .collect();
        // screened points since the last solve
        let skipped = prev
            .iter()
            .rev()
            .filter(|p| p.status == PointStatus::Ok)
            .take_while(|p| p.others.iter().any(|b| b.branch == o.branch && b.source == CheckSource::Screened))
            .count();
        let (lam, screen) = match data.as_slice() {
            [(x1, b1), (x0, b0), ..] => {
                let t = (x - x1) / (x1 - x0);
                let sig = b1.sigma + t * (b1.sigma - b0.sigma);
                let om =
                    if b1.omega > 0.0 && b0.omega > 0.0 { (b1.omega.ln() + t * (b1.omega.ln() - b0.omega.ln())).exp() } else { b1.omega };
                let margin = (3.0 * (sig - b1.sigma).abs()).max(SCREEN_MARGIN);
                (c64::new(sig, om), sig + margin < 0.0 && b1.sigma < -SCREEN_MARGIN && skipped < MAX_SCREENED)
            }
            [(_, b1)] => (c64::new(b1.sigma, b1.omega), false),
            [] => (c64::new(o.sigma, o.omega), false),
        };
        others.push((o.branch.clone(), o.shape_mode, lam, screen));
    }
    let last_re = last.re_c.unwrap_or(re);
    Some(Prediction {
        clamped: !(re >= 0.5 * last_re && re <= 2.0 * last_re),
        re: re.clamp(0.5 * last_re, 2.0 * last_re),
        omega,
        branch,
        shape_mode: last.shape_mode,
        others,
        used: same.iter().map(|p| p.index).collect(),
    })
}

/// The interval [lo, hi] in the direction of (start, end): (hi, lo) when the case sweeps downwards.
fn oriented(start: f64, end: f64, lo: f64, hi: f64) -> (f64, f64) {
    if start > end {
        (hi, lo)
    } else {
        (lo, hi)
    }
}

/// The prediction with other branch `j` as the critical one, started at `re`.
fn retarget(pr: &Prediction, j: usize, re: f64) -> Prediction {
    let (label, shape, lam, _) = pr.others[j].clone();
    let mut others: Vec<(String, Option<usize>, c64, bool)> =
        pr.others.iter().enumerate().filter(|(i, _)| *i != j).map(|(_, o)| (o.0.clone(), o.1, o.2, false)).collect();
    others.push((pr.branch.clone(), pr.shape_mode, c64::new(0.0, pr.omega), false));
    Prediction { clamped: false, re, omega: lam.im.abs(), branch: label, shape_mode: shape, others, used: pr.used.clone() }
}

/// The branch pair (omega > 0) of shape `shape` nearest `target`, not within 1e-6 of `exclude`.
fn pick_structural<S: BoundaryScene>(
    scene: &S,
    m: &S::Model,
    q: &[f64],
    pairs: &[EigenPair],
    shape: Option<usize>,
    target: c64,
    exclude: Option<c64>,
) -> Option<usize> {
    let cands: Vec<(usize, Option<usize>, c64)> = pairs
        .iter()
        .enumerate()
        .filter(|(_, p)| p.converged && p.im > 0.0)
        .filter(|(_, p)| exclude.is_none_or(|e| (p.lambda() - e).norm() > 1e-6 * (1.0 + e.norm())))
        .map(|(i, p)| (i, scene.classify(m, q, p), p.lambda()))
        .filter(|(_, l, _)| l.0)
        .map(|(i, l, lam)| (i, l.1, lam))
        .collect();
    let nearest =
        |c: &[(usize, Option<usize>, c64)]| c.iter().min_by(|a, b| (a.2 - target).norm().total_cmp(&(b.2 - target).norm())).map(|x| x.0);
    let same: Vec<_> = cands.iter().copied().filter(|c| shape.is_none() || c.1 == shape).collect();
    nearest(&same).or_else(|| nearest(&cands))
}

struct Solved {
    re_c: f64,
    omega_c: f64,
    branch: String,
    shape_mode: Option<usize>,
    converged: bool,
    last_update_rel: f64,
    corner: Option<String>,
    others: Vec<BranchCheck>,
    eigen_solves: usize,
    newton_iterates: usize,
    unknowns: usize,
    warnings: Vec<String>,
    criticality: Option<PointCriticality>,
    mode: Option<ModeInfo>,
}

/// A continued point: prediction, onset Newton, checks of the other branches.
fn continued<S: BoundaryScene>(scene: &S, case: &Case, pred: &Prediction) -> std::result::Result<Solved, (VelumError, usize)> {
    let mut solves = 0usize;
    let r = (|| -> Result<Solved> {
        let m = scene.model(case)?;
        let mut mw = scene.model(case)?;
        let ns = NewtonSettings::of(case);
        let mut q = scene.base_state(&mut mw, pred.re, &ns)?;
        let os = scene.onset_settings(case, &m, pred.re);
        let w = scene.weights(&m);
        let mut crit = (pred.branch.clone(), pred.shape_mode, c64::new(0.0, pred.omega), None::<Vec<c64>>);
        let mut others = pred.others.clone();
        let mut corner: Option<String> = None;
        let mut newton_iterates = 0usize;
        let mut warnings = Vec::new();
        for round in 0..3 {
            let qs = q.clone();
            let (shape, target) = (crit.1, crit.2);
            let select = |pairs: &[EigenPair]| pick_structural(scene, &m, &qs, pairs, shape, target, None);
            let start = OnsetStart { lambda: crit.2, vector: crit.3.take(), select: Some(&select), bracket: None };
            // each finished iterate is one eigen solve and reports once; a failing
            // iterate (an error after its eigen solve, as a lost branch) counts as one
            let mut iterates = 0usize;
            let r = onset_newton(&mut mw, &mut q, start, &w, &os, |_| iterates += 1);
            solves += iterates + usize::from(r.is_err());
            let r = r?;
            newton_iterates += r.eigen_solves;
            warnings.extend(r.warnings.iter().cloned());
            if !r.converged {
                return Err(VelumError::not_converged("boundary onset Newton", r.warnings.join("; ")));
            }
            let lam_c = c64::new(r.sigma_last, r.history.last().map(|h| h.omega).unwrap_or(r.omega_c));
            let crit_pair = EigenPair {
                re: r.sigma_last,
                im: lam_c.im,
                residual: 0.0,
                residual_rel: 0.0,
                converged: true,
                shift: [0.0, 0.0],
                vector: r.vector.clone(),
            };
            let shape_c = scene.classify(&m, &q, &crit_pair).1;
            // the other branches at the onset state (the last iterate, within the Newton update of Re_c)
            let sym = SymbolicFactor::with_kind(mw.pattern(), ns.lu)?;
            let mut a = Assembled::default();
            mw.assemble(0.0, &q, &vec![0.0; q.len()], Want::MATRICES, &mut a)?;
            let mut checks: Vec<(BranchCheck, EigenPair)> = Vec::new();
            // a branch carried by its prediction (screened, or not found), marked unsolved
            let predicted = |label: &String, shape: Option<usize>, lam: c64, source: CheckSource| {
                let pair = EigenPair {
                    re: lam.re,
                    im: lam.im,
                    residual: 0.0,
                    residual_rel: f64::INFINITY,
                    converged: false,
                    shift: [lam.re, lam.im],
                    vector: Vec::new(),
                };
                (BranchCheck { branch: label.clone(), shape_mode: shape, sigma: lam.re, omega: lam.im, source }, pair)
            };
            for (label, shape_o, lam_o, screen) in &others {
                if *screen && round == 0 {
                    checks.push(predicted(label, *shape_o, *lam_o, CheckSource::Screened));
                    continue;
                }
                let qs = q.clone();
                let sel = |pairs: &[EigenPair]| pick_structural(scene, &m, &qs, pairs, *shape_o, *lam_o, Some(lam_c));
                // Krylov-Schur near the prediction (the fluid modes crowd the damped branches)
                let es = EigenSettings { nev: CHECK_NEV, ..os.eigen };
                solves += 1;
                match tracked_pair(&sym, &a.k, &a.c, *lam_o, None, &w, 0.5, &es, Some(&sel)) {
                    Ok(tp) => {
                        let pair = tp.pair;
                        let shape = scene.classify(&m, &q, &pair).1;
                        checks.push((
                            BranchCheck {
                                branch: label.clone(),
                                shape_mode: shape,
                                sigma: pair.re,
                                omega: pair.im,
                                source: CheckSource::Solved,
                            },
                            pair,
                        ));
                    }
                    Err(e) => {
                        warnings.push(format!("{label}: not found near {lam_o:.4} with {CHECK_NEV} pairs ({e})"));
                        checks.push(predicted(label, *shape_o, *lam_o, CheckSource::NotFound));
                    }
                }
            }
            let re_c = scene.re_of_param(&mw, r.p_c);
            let unstable = checks
                .iter()
                .enumerate()
                .filter(|(_, (c, p))| c.source == CheckSource::Solved && c.sigma > super::fsi::neutral_tolerance(p, os.eigen.tol))
                .max_by(|a, b| a.1 .0.sigma.total_cmp(&b.1 .0.sigma))
                .map(|(i, _)| i);
            match unstable {
                Some(i) if round < 2 => {
                    let (c, p) = checks.swap_remove(i);
                    corner = Some(format!("{} -> {}", crit.0, c.branch));
                    warnings.push(format!(
                        "{} has sigma = {:.3e} > 0 at Re = {:.6} (onset of {}): the critical branch changes",
                        c.branch, c.sigma, re_c, crit.0
                    ));
                    others = checks.iter().map(|(c, p)| (c.branch.clone(), c.shape_mode, p.lambda(), false)).collect();
                    others.push((crit.0.clone(), shape_c, lam_c, false));
                    crit = (c.branch.clone(), c.shape_mode, p.lambda(), Some(p.vector.clone()));
                    continue;
                }
                _ => {}
            }
            let mut oc: Vec<BranchCheck> = checks.into_iter().map(|x| x.0).collect();
            oc.sort_by(|a, b| a.branch.cmp(&b.branch));
            let alpha = r.history.last().map(|h| c64::new(h.dsigma_dp, h.domega_dp));
            let mode = scene.describe(&mut mw, case, &q, &crit_pair, r.p_c, r.omega_c);
            let criticality =
                match scene.criticality(&mut mw, case, &Onset { q: &q, omega: lam_c.im, right: &r.vector, left: Some(&r.left), alpha }) {
                    Ok(c) => Some(c),
                    Err(e) => {
                        warnings.push(format!("normal form at the onset failed: {e}"));
                        None
                    }
                };
            return Ok(Solved {
                re_c,
                omega_c: r.omega_c,
                branch: crit.0.clone(),
                shape_mode: shape_c,
                converged: r.converged,
                last_update_rel: r.last_update / r.p_c.abs(),
                corner,
                others: oc,
                eigen_solves: solves,
                newton_iterates,
                unknowns: mw.n_dofs(),
                warnings,
                criticality,
                mode,
            });
        }
        Err(VelumError::solver("boundary", "the critical branch changed three times at one point"))
    })();
    r.map_err(|e| (e, solves))
}

/// A root (or fallback): the scene's full sweep, the other branches interpolated from its loci at the onset.
/// A sweep without onset returns its eigen solves with the error.
fn swept<S: BoundaryScene>(scene: &S, case: &Case) -> std::result::Result<Solved, (VelumError, usize)> {
    let mut t = scene.sweep(case)?;
    let mode = {
        let (state, vector) = (t.state.clone(), t.vector.clone());
        let pair = EigenPair { re: t.sigma, im: t.omega_c, residual: 0.0, residual_rel: 0.0, converged: true, shift: [0.0, 0.0], vector };
        scene.describe(&mut t.model, case, &state, &pair, t.p_c, t.omega_c)
    };
    let m = &t.model;
    let pair = EigenPair {
        re: t.sigma,
        im: t.omega_c,
        residual: 0.0,
        residual_rel: 0.0,
        converged: true,
        shift: [0.0, 0.0],
        vector: t.vector.clone(),
    };
    let shape_mode = scene.classify(m, &t.state, &pair).1;
    let mut others = Vec::new();
    for (bi, b) in t.track.branches.iter().enumerate() {
        if bi == t.branch || b.points.len() < 2 {
            continue;
        }
        let mut pts = b.points.clone();
        pts.sort_by(|x, y| x.p.total_cmp(&y.p));
        let k = pts.windows(2).position(|w| w[0].p <= t.p_c && t.p_c <= w[1].p).unwrap_or(pts.len() - 2);
        let (a, c) = (&pts[k], &pts[k + 1]);
        let s = if c.p != a.p { (t.p_c - a.p) / (c.p - a.p) } else { 0.0 };
        let sm = b.vectors.last().map(|v| {
            let p = EigenPair { re: 0.0, im: 0.0, residual: 0.0, residual_rel: 0.0, converged: true, shift: [0.0; 2], vector: v.clone() };
            scene.classify(m, &t.state, &p).1
        });
        others.push(BranchCheck {
            branch: b.label.clone(),
            shape_mode: sm.flatten(),
            sigma: a.re + s * (c.re - a.re),
            omega: a.im + s * (c.im - a.im),
            source: CheckSource::Interpolated,
        });
    }
    others.sort_by(|a, b| a.branch.cmp(&b.branch));
    Ok(Solved {
        re_c: scene.re_of_param(m, t.p_c),
        omega_c: t.omega_c,
        branch: t.track.branches[t.branch].label.clone(),
        shape_mode,
        converged: t.converged,
        last_update_rel: t.last_update_rel,
        corner: None,
        others,
        eigen_solves: t.eigen_solves,
        newton_iterates: t.newton_iterates,
        unknowns: m.n_dofs(),
        warnings: t.warnings.clone(),
        criticality: t.criticality,
        mode,
    })
}

/// Compute one point from its case and the points before it on its arm.
pub fn compute_point<S: BoundaryScene>(
    scene: &S,
    src: &dyn CaseSource,
    sets: &[String],
    spec: &BoundarySpec,
    index: usize,
    seg: usize,
    prev: &[&BoundaryPoint],
) -> BoundaryPoint {
    let t0 = Instant::now();
    let v = spec.values[index];
    let u = coord(&spec.values);
    let mut p = BoundaryPoint {
        index,
        value: v,
        status: PointStatus::Failed,
        method: Method::None,
        re_c: None,
        omega_c: None,
        branch: None,
        shape_mode: None,
        converged: false,
        corner: None,
        predicted_re_c: None,
        last_update_rel: None,
        eigen_solves: 0,
        newton_iterates: 0,
        seconds: 0.0,
        unknowns: 0,
        others: Vec::new(),
        segment: seg,
        previous: Vec::new(),
        threads: rayon::current_num_threads(),
        warnings: Vec::new(),
        error: None,
        criticality: None,
        l1: None,
        c1_tip: None,
        mode: None,
    };
    let mut sets_v = sets.to_vec();
    sets_v.extend(overrides(&spec.params, v));
    let case = match src.load(&sets_v) {
        Ok(c) => c,
        Err(e) => {
            p.error = Some(e.to_string());
            p.seconds = t0.elapsed().as_secs_f64();
            return p;
        }
    };
    let pred = predict(prev, &u, v);
    let mut result: Option<Solved> = None;
    if let Some(pr) = &pred {
        p.predicted_re_c = Some(pr.re);
        p.previous = pr.used.clone();
        let tried = if pr.clamped {
            Err((VelumError::solver("boundary", format!("the extrapolated Re_c left a factor 2 of the previous {:.6}", pr.re)), 0))
        } else {
            continued(scene, &case, pr)
        };
        match tried {
            Ok(s) => {
                p.method = Method::Continuation;
                result = Some(s);
            }
            Err((e, solves)) => {
                p.eigen_solves += solves;
                p.warnings.push(format!("prediction of {} from Re_c = {:.6} failed ({e})", pr.branch, pr.re));
                // the critical branch may have stopped crossing: Newton on each other
                // branch (the least stable first) from the last onset, before a sweep
                let last_re = prev.iter().rev().find_map(|q| q.re_c).unwrap_or(pr.re);
                let mut alts: Vec<usize> = if pr.clamped { Vec::new() } else { (0..pr.others.len()).collect() };
                alts.sort_by(|&a, &b| pr.others[b].2.re.total_cmp(&pr.others[a].2.re));
                for j in alts {
                    let alt = retarget(pr, j, last_re);
                    match continued(scene, &case, &alt) {
                        Ok(s) => {
                            p.method = Method::Continuation;
                            p.warnings.push(format!("continued on {} instead", alt.branch));
                            result = Some(s);
                            break;
                        }
                        Err((e, solves)) => {
                            p.eigen_solves += solves;
                            p.warnings.push(format!("{} from Re_c = {last_re:.6} failed ({e})", alt.branch));
                        }
                    }
                }
            }
        }
    }
    let result: std::result::Result<Solved, (VelumError, usize)> = match result {
        Some(s) => Ok(s),
        None => match &pred {
            None => {
                p.method = Method::Sweep;
                swept(scene, &case)
            }
            Some(pr) => {
                // fallback sweeps: a factor 2 about the previous point's Re_c with
                // `track.steps` steps; without an onset there, [track] widened to a
                // factor 2 about the prediction (more steps in proportion)
                p.method = Method::SweepFallback;
                let last_re = prev.iter().rev().find_map(|q| q.re_c).unwrap_or(pr.re);
                let mut near = case.clone();
                if let Some(t) = near.track.as_mut() {
                    // the case's direction of sweep is kept (a sweep from the unstable side down)
                    (t.re_start, t.re_end) = oriented(t.re_start, t.re_end, 0.5 * last_re, 2.0 * last_re);
                }
                match swept(scene, &near) {
                    Err((VelumError::NoOnset { what }, near_solves)) => {
                        p.warnings.push(format!("no onset in {what}; wider sweep"));
                        let mut c = case.clone();
                        if let Some(t) = c.track.as_mut() {
                            let (lo, hi) = (t.re_start.min(t.re_end), t.re_start.max(t.re_end));
                            let (a, b) = (lo.min(0.5 * pr.re), hi.max(2.0 * pr.re));
                            let grow = ((b / a).ln() / (hi / lo).ln().max(1e-9)).max(1.0);
                            t.steps = ((t.steps as f64 * grow).ceil() as usize).min(4 * t.steps.max(1));
                            (t.re_start, t.re_end) = oriented(t.re_start, t.re_end, a, b);
                        }
                        p.eigen_solves += near_solves;
                        swept(scene, &c)
                    }
                    r => r,
                }
            }
        },
    };
    // a sweep refines the branch whose sign change comes first between sweep
    // points; another branch interpolated unstable at that Re_c crosses in the
    // same interval, earlier: Newton on it
    let result = match result {
        Ok(s) if p.method != Method::Continuation => {
            let mut best = s;
            let cands: Vec<BranchCheck> =
                best.others.iter().filter(|o| o.source == CheckSource::Interpolated && o.sigma > 0.0).cloned().collect();
            for o in cands {
                let alt = Prediction {
                    clamped: false,
                    re: best.re_c,
                    omega: o.omega.abs(),
                    branch: o.branch.clone(),
                    shape_mode: o.shape_mode,
                    others: std::iter::once((best.branch.clone(), best.shape_mode, c64::new(0.0, best.omega_c), false))
                        .chain(
                            best.others
                                .iter()
                                .filter(|x| x.branch != o.branch)
                                .map(|x| (x.branch.clone(), x.shape_mode, c64::new(x.sigma, x.omega), false)),
                        )
                        .collect(),
                    used: Vec::new(),
                };
                match continued(scene, &case, &alt) {
                    Ok(mut s2) if s2.re_c < best.re_c => {
                        p.warnings.push(format!(
                            "{} is unstable at the sweep's onset of {}: its own onset {:.8} is earlier",
                            o.branch, best.branch, s2.re_c
                        ));
                        s2.eigen_solves += best.eigen_solves;
                        s2.corner = best.corner.take();
                        best = s2;
                    }
                    Ok(s2) => {
                        p.warnings.push(format!("{} interpolated unstable at Re_c; its onset {:.8} is not earlier", o.branch, s2.re_c));
                        best.eigen_solves += s2.eigen_solves;
                    }
                    Err((e, solves)) => {
                        best.eigen_solves += solves;
                        p.warnings.push(format!("{} interpolated unstable at Re_c, Newton on it failed ({e})", o.branch));
                    }
                }
            }
            Ok(best)
        }
        r => r,
    };
    match result {
        Ok(s) => {
            p.status = PointStatus::Ok;
            p.re_c = Some(s.re_c);
            p.omega_c = Some(s.omega_c);
            p.branch = Some(s.branch);
            p.shape_mode = s.shape_mode;
            p.converged = s.converged;
            p.corner = s.corner;
            p.last_update_rel = Some(s.last_update_rel).filter(|x| x.is_finite());
            p.eigen_solves += s.eigen_solves;
            p.newton_iterates = s.newton_iterates;
            p.unknowns = s.unknowns;
            p.others = s.others;
            p.warnings.extend(s.warnings);
            p.criticality = s.criticality.as_ref().map(|c| c.criticality);
            p.l1 = s.criticality.as_ref().map(|c| c.l1);
            p.c1_tip = s.criticality.as_ref().map(|c| c.c1_tip);
            p.mode = s.mode;
        }
        Err((e, solves)) => {
            p.eigen_solves += solves;
            if matches!(e, VelumError::NoOnset { .. }) {
                p.status = PointStatus::NoOnset;
            }
            p.error = Some(e.to_string());
        }
    }
    // a change of the critical branch from the previous point on the arm is a corner too
    if p.corner.is_none() {
        if let (Some(b), Some(last)) = (&p.branch, prev.iter().rev().find(|q| q.status == PointStatus::Ok)) {
            if let Some(lb) = &last.branch {
                if lb != b {
                    p.corner = Some(format!("{lb} -> {b}"));
                }
            }
        }
    }
    p.seconds = t0.elapsed().as_secs_f64();
    p
}

/// The boundary of this process's share. `done` holds points already stored
/// (same hash); `on_point` receives each newly computed point as it completes.
#[allow(clippy::too_many_arguments)]
pub fn boundary<S: BoundaryScene>(
    scene: &S,
    src: &dyn CaseSource,
    sets: &[String],
    spec: &BoundarySpec,
    shard: Shard,
    done: &BTreeMap<usize, BoundaryPoint>,
    on_point: &(dyn Fn(&BoundaryPoint) -> Result<()> + Sync),
    progress: &dyn Progress,
) -> Result<Boundary> {
    let reference = spec.params.first().and_then(|p| p.base);
    let segments = plan(&spec.values, reference, spec.chain);
    let mine: Vec<&Segment> = segments.iter().filter(|s| s.id % shard.n == shard.k - 1).collect();
    let total: usize = mine.iter().map(|s| 1 + s.arms.iter().map(Vec::len).sum::<usize>()).sum();
    progress.start("boundary", total as u64);
    let resumed = std::sync::atomic::AtomicUsize::new(0);
    // every point of this run, for the partial result of an interrupted one
    let got = std::sync::Mutex::new(BTreeMap::<usize, BoundaryPoint>::new());
    let keep = |p: &BoundaryPoint| {
        if let Ok(mut g) = got.lock() {
            g.insert(p.index, p.clone());
        }
    };
    let get = |i: usize, seg: usize, prev: &[&BoundaryPoint]| -> Result<BoundaryPoint> {
        if let Some(p) = done.get(&i) {
            resumed.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            progress.inc(1);
            keep(p);
            return Ok(p.clone());
        }
        // a signal: no new point starts (the ones in progress finish and are stored)
        if let Some(signal) = progress.interrupted() {
            return Err(VelumError::Interrupted { signal, detail: format!("before point {i}") });
        }
        let p = compute_point(scene, src, sets, spec, i, seg, prev);
        on_point(&p)?;
        keep(&p);
        progress.inc(1);
        Ok(p)
    };
    let per_seg: Vec<Result<Vec<BoundaryPoint>>> = mine
        .par_iter()
        .map(|seg| {
            let root = get(seg.root, seg.id, &[])?;
            let arms: Vec<Result<Vec<BoundaryPoint>>> = seg
                .arms
                .par_iter()
                .map(|arm| {
                    let mut chain: Vec<BoundaryPoint> = vec![root.clone()];
                    for &i in arm {
                        let prev: Vec<&BoundaryPoint> = chain.iter().collect();
                        let p = get(i, seg.id, &prev)?;
                        chain.push(p);
                    }
                    chain.remove(0);
                    Ok(chain)
                })
                .collect();
            let mut pts = vec![root.clone()];
            for a in arms {
                pts.extend(a?);
            }
            Ok(pts)
        })
        .collect();
    let mut points = Vec::new();
    let mut interrupted = false;
    for s in per_seg {
        match s {
            Ok(p) => points.extend(p),
            Err(VelumError::Interrupted { .. }) => interrupted = true,
            Err(e) => return Err(e),
        }
    }
    if interrupted {
        // the finished points (all stored): the caller writes them and reports the signal
        points = got.into_inner().map(|g| g.into_values().collect()).unwrap_or_default();
    }
    points.sort_by_key(|p| p.index);
    progress.finish();
    Ok(Boundary {
        params: spec.params.clone(),
        values: spec.values.clone(),
        chain: spec.chain,
        shard,
        segments,
        points,
        resumed: resumed.into_inner(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_and_values_parse_or_fail_typed() {
        assert_eq!(parse_range("1:3:3", false).unwrap(), vec![1.0, 2.0, 3.0]);
        let g = parse_range("20:850:20", true).unwrap();
        assert_eq!(g.len(), 20);
        assert_eq!((g[0], g[19]), (20.0, 850.0));
        assert!((g[1] / g[0] - g[2] / g[1]).abs() < 1e-12);
        for bad in ["", "1:2", "a:2:3", "1:2:0", "1:2:x", "1:1:3", "1:inf:3"] {
            assert!(matches!(parse_range(bad, false), Err(VelumError::Case { .. })), "{bad}");
        }
        assert!(parse_range("-1:2:3", true).is_err());
        assert_eq!(parse_values("1, 2.5,3e1").unwrap(), vec![1.0, 2.5, 30.0]);
        for bad in ["", "1,,2", "1,x", "nan"] {
            assert!(parse_values(bad).is_err(), "{bad}");
        }
        assert_eq!(Shard::parse("2/4").unwrap(), Shard { k: 2, n: 4 });
        for bad in ["0/2", "3/2", "1", "a/b", "1/0", "-1/2"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn plan_roots_at_the_reference_and_covers_every_value_once() {
        let v: Vec<f64> = (0..10).map(|i| 10.0 * 1.5f64.powi(i)).collect();
        let s = plan(&v, Some(40.0), 0);
        assert_eq!(s.len(), 1);
        assert_eq!(s[0].root, 3); // 33.75 is the nearest in ln
        assert_eq!(s[0].arms, vec![vec![2, 1, 0], vec![4, 5, 6, 7, 8, 9]]);
        let s = plan(&v, Some(40.0), 4);
        assert_eq!(s.len(), 3);
        let mut all: Vec<usize> = s.iter().flat_map(|g| std::iter::once(g.root).chain(g.arms.iter().flatten().copied())).collect();
        all.sort();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
        assert_eq!(s[2].root, 8);
    }

    #[test]
    fn lagrange_extrapolates_polynomials_exactly() {
        let xs = [0.0, 1.0, 2.0];
        let ys: Vec<f64> = xs.iter().map(|x| 1.0 + 2.0 * x - 0.5 * x * x).collect();
        assert!((lagrange(&xs, &ys, 3.0) - (1.0 + 6.0 - 4.5)).abs() < 1e-12);
        assert_eq!(lagrange(&[1.0], &[4.0], 7.0), 4.0);
    }

    #[test]
    fn fallback_sweeps_keep_the_direction_of_the_case() {
        assert_eq!(oriented(6.0, 30.0, 10.0, 40.0), (10.0, 40.0));
        assert_eq!(oriented(100.0, 40.0, 10.0, 40.0), (40.0, 10.0));
    }

    #[test]
    fn fnv_is_the_reference_fnv1a() {
        assert_eq!(fnv1a(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a(b"a"), 0xaf63dc4c8601ec8c);
    }
}
