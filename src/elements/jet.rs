//! Taylor jets: exact second and third directional derivatives of a residual
//! along a polynomial path in a complex amplitude z (and its conjugate zb).
//!
//! A [`Jet`] is a polynomial sum_{j <= 2, k <= 1} a_jk z^j zb^k with complex
//! coefficients, truncated in the algebra C[z]/(z^3) (x) C[zb]/(zb^2): the
//! product keeps every monomial z^j zb^k with j <= 2 and k <= 1 and drops the
//! rest. Evaluating a residual r (a composition of +, -, x, /, sqrt and ln of
//! its inputs) on jet inputs
//!
//!   q(z, zb) = q0 + z v + zb vb + 1/2 z^2 h20 + z zb h11
//!
//! gives, exactly up to round-off, the Taylor coefficients of r(q(z, zb)) up
//! to z^2 zb: the coefficient of z^2 is B(v, v)/2, that of z zb is B(v, vb),
//! and that of z^2 zb is B(v, h11) + B(vb, h20)/2 + T(v, v, vb)/2 (B, T the
//! second and third derivatives of r; the Hopf normal form's combination,
//! `crate::solvers::normal_form`). No step, no truncation error: the three
//! terms of the normal form, which cancel to 1e-4 of their size on the moving
//! mesh, are summed inside the arithmetic.
//!
//! A function f of a jet x = x0 + n (n without constant part, so that n^4 = 0
//! in the algebra) is f(x0) + f'(x0) n + f''(x0) n^2 / 2 + f'''(x0) n^3 / 6.
//!
//! [`Scalar`] is what element kernels are generic over: f64 (the value) and
//! [`Jet`]. Kernels written on it evaluate their residual in both; the f64
//! instance performs the same operations in the same order as plain f64 code.

use faer::c64;
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

/// The number type of a generic residual: f64 or [`Jet`].
pub trait Scalar:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Send
    + Sync
{
    /// The constant c.
    fn cst(c: f64) -> Self;
    /// The real value (the constant part of a jet): what branches look at.
    fn value(self) -> f64;
    fn sqrt(self) -> Self;
    fn ln(self) -> Self;
}

impl Scalar for f64 {
    #[inline]
    fn cst(c: f64) -> Self {
        c
    }
    #[inline]
    fn value(self) -> f64 {
        self
    }
    #[inline]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline]
    fn ln(self) -> Self {
        f64::ln(self)
    }
}

/// Coefficient indices: a_jk at j + 3 k.
pub const Z0: usize = 0;
pub const Z1: usize = 1;
pub const Z2: usize = 2;
pub const ZB: usize = 3;
pub const Z1ZB: usize = 4;
pub const Z2ZB: usize = 5;

/// A truncated bivariate Taylor polynomial in (z, zb) (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet(pub [c64; 6]);

const ZERO: c64 = c64 { re: 0.0, im: 0.0 };

impl Default for Jet {
    fn default() -> Self {
        Jet([ZERO; 6])
    }
}

impl Jet {
    /// The jet of coefficients `a` (indices [`Z0`] ... [`Z2ZB`]).
    pub fn new(a: [c64; 6]) -> Self {
        Jet(a)
    }
    /// c0 + f1 n + f2 n^2 / 2 + f3 n^3 / 6 for n = self - self.0[Z0].
    #[inline]
    fn compose(self, f0: c64, f1: c64, f2: c64, f3: c64) -> Jet {
        let a = &self.0;
        let (n10, n20, n01, n11, n21) = (a[Z1], a[Z2], a[ZB], a[Z1ZB], a[Z2ZB]);
        Jet([
            f0,
            f1 * n10,
            f1 * n20 + f2 * 0.5 * n10 * n10,
            f1 * n01,
            f1 * n11 + f2 * n10 * n01,
            f1 * n21 + f2 * (n10 * n11 + n20 * n01) + f3 * 0.5 * n10 * n10 * n01,
        ])
    }
    /// 1 / self.
    pub fn recip(self) -> Jet {
        let x = self.0[Z0];
        let r = x.inv();
        let r2 = r * r;
        self.compose(r, -r2, r2 * r * 2.0, -r2 * r2 * 6.0)
    }
}

impl Add for Jet {
    type Output = Jet;
    #[inline]
    fn add(self, o: Jet) -> Jet {
        let mut c = self.0;
        for (x, y) in c.iter_mut().zip(o.0) {
            *x += y;
        }
        Jet(c)
    }
}
impl Sub for Jet {
    type Output = Jet;
    #[inline]
    fn sub(self, o: Jet) -> Jet {
        let mut c = self.0;
        for (x, y) in c.iter_mut().zip(o.0) {
            *x -= y;
        }
        Jet(c)
    }
}
impl Neg for Jet {
    type Output = Jet;
    #[inline]
    fn neg(self) -> Jet {
        Jet(self.0.map(|x| -x))
    }
}
impl Mul for Jet {
    type Output = Jet;
    #[inline]
    fn mul(self, o: Jet) -> Jet {
        let (a, b) = (&self.0, &o.0);
        Jet([
            a[Z0] * b[Z0],
            a[Z0] * b[Z1] + a[Z1] * b[Z0],
            a[Z0] * b[Z2] + a[Z1] * b[Z1] + a[Z2] * b[Z0],
            a[Z0] * b[ZB] + a[ZB] * b[Z0],
            a[Z0] * b[Z1ZB] + a[Z1] * b[ZB] + a[ZB] * b[Z1] + a[Z1ZB] * b[Z0],
            a[Z0] * b[Z2ZB] + a[Z1] * b[Z1ZB] + a[Z2] * b[ZB] + a[ZB] * b[Z2] + a[Z1ZB] * b[Z1] + a[Z2ZB] * b[Z0],
        ])
    }
}
impl Div for Jet {
    type Output = Jet;
    /// self times the reciprocal of o.
    #[inline]
    #[allow(clippy::suspicious_arithmetic_impl)]
    fn div(self, o: Jet) -> Jet {
        self * o.recip()
    }
}
impl AddAssign for Jet {
    #[inline]
    fn add_assign(&mut self, o: Jet) {
        *self = *self + o;
    }
}
impl SubAssign for Jet {
    #[inline]
    fn sub_assign(&mut self, o: Jet) {
        *self = *self - o;
    }
}
impl Add<f64> for Jet {
    type Output = Jet;
    #[inline]
    fn add(mut self, c: f64) -> Jet {
        self.0[Z0] += c;
        self
    }
}
impl Sub<f64> for Jet {
    type Output = Jet;
    #[inline]
    fn sub(mut self, c: f64) -> Jet {
        self.0[Z0] -= c;
        self
    }
}
impl Mul<f64> for Jet {
    type Output = Jet;
    #[inline]
    fn mul(self, c: f64) -> Jet {
        Jet(self.0.map(|x| x * c))
    }
}

impl Scalar for Jet {
    #[inline]
    fn cst(c: f64) -> Self {
        let mut j = Jet::default();
        j.0[Z0] = c64::new(c, 0.0);
        j
    }
    #[inline]
    fn value(self) -> f64 {
        self.0[Z0].re
    }
    fn sqrt(self) -> Self {
        let x = self.0[Z0];
        let s = x.sqrt();
        let d1 = s.inv() * 0.5;
        let d2 = -d1 / x * 0.5;
        let d3 = -d2 / x * 1.5;
        self.compose(s, d1, d2, d3)
    }
    fn ln(self) -> Self {
        let x = self.0[Z0];
        let r = x.inv();
        self.compose(x.ln(), r, -r * r, r * r * r * 2.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The jet of t -> x0 + z a + zb b + z^2 c + z zb d.
    fn path(x0: f64, a: c64, b: c64, c: c64, d: c64) -> Jet {
        Jet([c64::new(x0, 0.0), a, c, b, d, ZERO])
    }

    /// Taylor coefficients of g(x(z, zb)) by a 2-d Cauchy integral: g evaluated on
    /// circles |z| = rho, zb replaced by an independent w on |w| = rho.
    fn coefficients(g: impl Fn(c64) -> c64, x: &Jet) -> [c64; 6] {
        let (n, rho) = (32usize, 0.05);
        let mut out = [ZERO; 6];
        let idx = [(0, 0), (1, 0), (2, 0), (0, 1), (1, 1), (2, 1)];
        for p in 0..n {
            for s in 0..n {
                let z = c64::from_polar(rho, 2.0 * std::f64::consts::PI * p as f64 / n as f64);
                let w = c64::from_polar(rho, 2.0 * std::f64::consts::PI * s as f64 / n as f64);
                let a = &x.0;
                let xv = a[Z0] + a[Z1] * z + a[Z2] * z * z + a[ZB] * w + a[Z1ZB] * z * w;
                let gv = g(xv);
                for (m, &(j, k)) in idx.iter().enumerate() {
                    out[m] += gv / (z.powi(j) * w.powi(k)) / (n * n) as f64;
                }
            }
        }
        out
    }

    #[test]
    fn functions_of_jets_match_their_taylor_coefficients() {
        let x = path(1.7, c64::new(0.3, -0.2), c64::new(0.3, 0.2), c64::new(-0.1, 0.4), c64::new(0.25, 0.0));
        let y = path(0.6, c64::new(-0.5, 0.1), c64::new(0.2, 0.7), c64::new(0.3, 0.0), c64::new(-0.2, 0.3));
        let cases: Vec<(Jet, Box<dyn Fn(c64) -> c64>)> = vec![
            (x.sqrt(), Box::new(|t: c64| t.sqrt())),
            (x.ln(), Box::new(|t: c64| t.ln())),
            (x.recip(), Box::new(|t: c64| t.inv())),
            (x * x * x - x * 2.0 + 0.5, Box::new(|t: c64| t * t * t - t * 2.0 + 0.5)),
        ];
        for (jet, g) in &cases {
            let c = coefficients(g, &x);
            for m in 0..6 {
                assert!((jet.0[m] - c[m]).norm() < 1e-9, "coefficient {m}: {} against {}", jet.0[m], c[m]);
            }
        }
        // a product and a quotient of two different jets
        let c = coefficients(|t| t, &y);
        for m in 0..6 {
            assert!((y.0[m] - c[m]).norm() < 1e-12);
        }
        let q = x / y;
        let p = q * y;
        for m in 0..6 {
            assert!((p.0[m] - x.0[m]).norm() < 1e-13, "(x / y) y = x at {m}");
        }
    }

    #[test]
    fn the_f64_scalar_is_plain_arithmetic() {
        let a = 1.3f64;
        assert_eq!(Scalar::sqrt(a), a.sqrt());
        assert_eq!(Scalar::ln(a), a.ln());
        assert_eq!(<f64 as Scalar>::cst(2.5).value(), 2.5);
        assert_eq!(Jet::cst(2.5).value(), 2.5);
    }
}
