//! Grading of element edges on an interval (one copy for every mesh).
//!
//! Geometric ([`graded`]), used by the uniform channel sequence and the other scenes:
//! `n` elements on [a, b] with sizes in geometric progression, ratio
//! g = (largest element)/(smallest element) >= 1:
//!
//! * `Fine::Start` / `Fine::End`: h_i proportional to r^i, r = g^(1/(n-1)),
//!   smallest at a (or at b);
//! * `Fine::Both`: exponents 0, 1, ..., m, ..., 1, 0 (m = floor((n-1)/2)),
//!   r = g^(1/m): small at both ends.
//!
//! x_0 = a, x_i = a + (b - a) (h_0 + ... + h_{i-1}) / sum h, x_n = b exactly.
//!
//! Power-law ([`PowerMap`], [`power_graded`]), used by the corner channel
//! sequence: a fixed map x(t) of the uniform parameter t = i/n with cores
//! x = a + rho_a (t/t_a)^p_a and x = b - rho_b ((1-t)/t_b)^p_b at the refined
//! ends and a uniform C1 middle; and exponential ([`exp_graded`]):
//! x(t) = a + (b - a)(r^t - 1)/(r - 1). Both maps are independent of n, so the
//! stations of n are among those of 2n (nested levels).

/// Element edges of `n` elements on [a, b], geometric sizes with ratio
/// (largest / smallest) g. `fine`: which end(s) carry the small elements.
pub fn graded(a: f64, b: f64, n: usize, g: f64, fine: Fine) -> Vec<f64> {
    let n = n.max(1);
    let sizes: Vec<f64> = if n == 1 || (g - 1.0).abs() < 1e-14 {
        vec![1.0; n]
    } else {
        match fine {
            Fine::Start | Fine::End => {
                let r = g.powf(1.0 / (n as f64 - 1.0));
                let mut s: Vec<f64> = (0..n).map(|i| r.powi(i as i32)).collect();
                if fine == Fine::End {
                    s.reverse();
                }
                s
            }
            Fine::Both => {
                // exponents 0, 1, ..., m, ..., 1, 0 with m = floor((n - 1)/2)
                let m = (n - 1) / 2;
                let r = if m == 0 { 1.0 } else { g.powf(1.0 / m as f64) };
                (0..n).map(|i| r.powi(i.min(n - 1 - i).min(m) as i32)).collect()
            }
        }
    };
    let tot: f64 = sizes.iter().sum();
    let mut x = Vec::with_capacity(n + 1);
    x.push(a);
    let mut acc = 0.0;
    for s in &sizes {
        acc += s;
        x.push(a + (b - a) * acc / tot);
    }
    x[n] = b;
    x
}

/// Which end of an interval is refined by [`graded`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fine {
    Start,
    End,
    Both,
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn grading_ratio_and_ends() {
        let x = graded(0.0, 2.0, 10, 4.0, Fine::Start);
        assert_eq!(x.len(), 11);
        assert_eq!(x[10], 2.0);
        let (h0, hn) = (x[1] - x[0], x[10] - x[9]);
        assert!((hn / h0 - 4.0).abs() < 1e-12);
        let y = graded(0.0, 2.0, 10, 4.0, Fine::End);
        assert!(((y[1] - y[0]) / (y[10] - y[9]) - 4.0).abs() < 1e-12);
        let u = graded(1.0, 3.0, 4, 1.0, Fine::Both);
        for (i, v) in u.iter().enumerate() {
            assert!((v - (1.0 + 0.5 * i as f64)).abs() < 1e-15);
        }
    }
}

/// Power-law refinement towards one end of a block: within `radius` of the
/// end the element edges follow x = end +- radius (t/t0)^power in the uniform
/// parameter t of the block; outside, the spacing is uniform with the slope
/// the core reaches at its edge (C1 mapping). power = 1 (or radius = 0): no
/// refinement at that end.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PowerEnd {
    pub power: f64,
    pub radius: f64,
}

impl PowerEnd {
    /// No refinement.
    pub(crate) const NONE: PowerEnd = PowerEnd { power: 1.0, radius: 0.0 };
    pub const fn new(power: f64, radius: f64) -> Self {
        PowerEnd { power, radius }
    }
}

/// Map of the uniform parameter t in [0, 1] onto [a, b] with power-law cores at
/// both ends (see [`PowerEnd`]):
///
///   x(t) = a + rho_a (t/t_a)^p_a                       t <= t_a
///        = a + rho_a + k (t - t_a)                     t_a <= t <= 1 - t_b
///        = b - rho_b ((1 - t)/t_b)^p_b                 t >= 1 - t_b
///
/// with k = (b - a) + (p_a - 1) rho_a + (p_b - 1) rho_b, t_a = p_a rho_a/k,
/// t_b = p_b rho_b/k (slopes match at the core edges). Radii are clipped to
/// the block (each to half of it when both ends are refined).
#[derive(Debug, Clone, Copy)]
pub struct PowerMap {
    a: f64,
    b: f64,
    pa: f64,
    ra: f64,
    pb: f64,
    rb: f64,
    pub(super) k: f64,
    pub(super) ta: f64,
    pub(super) tb: f64,
}

impl PowerMap {
    pub fn new(a: f64, b: f64, start: PowerEnd, end: PowerEnd) -> Self {
        let len = b - a;
        let on = |e: PowerEnd| e.power > 1.0 && e.radius > 0.0;
        let both = on(start) && on(end);
        let clip = |e: PowerEnd| if on(e) { e.radius.min(if both { 0.5 * len } else { len }) } else { 0.0 };
        let (ra, rb) = (clip(start), clip(end));
        let (pa, pb) = (if ra > 0.0 { start.power } else { 1.0 }, if rb > 0.0 { end.power } else { 1.0 });
        let k = len + (pa - 1.0) * ra + (pb - 1.0) * rb;
        PowerMap { a, b, pa, ra, pb, rb, k, ta: pa * ra / k, tb: pb * rb / k }
    }
    /// x(t), t in [0, 1].
    pub fn x(&self, t: f64) -> f64 {
        if t <= 0.0 {
            self.a
        } else if t >= 1.0 {
            self.b
        } else if self.ra > 0.0 && t < self.ta {
            self.a + self.ra * (t / self.ta).powf(self.pa)
        } else if self.rb > 0.0 && t > 1.0 - self.tb {
            self.b - self.rb * ((1.0 - t) / self.tb).powf(self.pb)
        } else {
            self.a + self.ra + self.k * (t - self.ta)
        }
    }
    /// Element edges of n elements (uniform in t).
    pub fn edges(&self, n: usize) -> Vec<f64> {
        let n = n.max(1);
        let mut x: Vec<f64> = (0..=n).map(|i| self.x(i as f64 / n as f64)).collect();
        x[0] = self.a;
        x[n] = self.b;
        x
    }
}

/// Element edges of `n` elements on [a, b] with power-law refinement at the
/// ends ([`PowerMap`]).
pub fn power_graded(a: f64, b: f64, n: usize, start: PowerEnd, end: PowerEnd) -> Vec<f64> {
    PowerMap::new(a, b, start, end).edges(n)
}

/// Element edges of `n` elements on [a, b] from the fixed exponential map
/// x(t) = a + (b - a) (r^t - 1)/(r - 1), t = i/n: sizes grow towards b, the
/// size ratio of the two ends tends to r, and the stations of n are among
/// those of 2n (unlike [`graded`], whose ratio is fixed per element count).
pub fn exp_graded(a: f64, b: f64, n: usize, r: f64) -> Vec<f64> {
    let n = n.max(1);
    let mut x: Vec<f64> = (0..=n)
        .map(|i| {
            let t = i as f64 / n as f64;
            if (r - 1.0).abs() < 1e-14 {
                a + (b - a) * t
            } else {
                a + (b - a) * (r.powf(t) - 1.0) / (r - 1.0)
            }
        })
        .collect();
    x[0] = a;
    x[n] = b;
    x
}
