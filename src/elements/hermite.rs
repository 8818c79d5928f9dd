//! Cubic Hermite shape functions and Gauss-Legendre quadrature.
//!
//! On an element xi in [xi_a, xi_a + l_e], s = (xi - xi_a)/l_e in [0, 1]:
//!   psi_0 = 1 - 3s^2 + 2s^3        (value at a)
//!   psi_1 = l_e (s - 2s^2 + s^3)   (slope d/dxi at a)
//!   psi_2 = 3s^2 - 2s^3            (value at b)
//!   psi_3 = l_e (-s^2 + s^3)       (slope at b)
//! so that f(xi) = sum_m psi_m d_m with d = (f_a, f'_a, f_b, f'_b).

/// Values, first and second xi-derivatives of the four Hermite functions.
#[derive(Debug, Clone, Copy)]
pub struct Hermite {
    pub psi: [f64; 4],
    pub dpsi: [f64; 4],
    pub d2psi: [f64; 4],
}

/// Hermite functions at local coordinate s for an element of length `le`.
pub(crate) fn hermite(s: f64, le: f64) -> Hermite {
    let s2 = s * s;
    let s3 = s2 * s;
    let psi = [1.0 - 3.0 * s2 + 2.0 * s3, le * (s - 2.0 * s2 + s3), 3.0 * s2 - 2.0 * s3, le * (-s2 + s3)];
    let ds = [-6.0 * s + 6.0 * s2, le * (1.0 - 4.0 * s + 3.0 * s2), 6.0 * s - 6.0 * s2, le * (-2.0 * s + 3.0 * s2)];
    let d2s = [-6.0 + 12.0 * s, le * (-4.0 + 6.0 * s), 6.0 - 12.0 * s, le * (-2.0 + 6.0 * s)];
    let inv = 1.0 / le;
    Hermite {
        psi,
        dpsi: [ds[0] * inv, ds[1] * inv, ds[2] * inv, ds[3] * inv],
        d2psi: [d2s[0] * inv * inv, d2s[1] * inv * inv, d2s[2] * inv * inv, d2s[3] * inv * inv],
    }
}

/// Gauss-Legendre points and weights on [0, 1] (n points, exact to degree 2n-1).
pub(crate) fn gauss01(n: usize) -> (Vec<f64>, Vec<f64>) {
    let (x, w) = gauss_legendre(n);
    (x.iter().map(|x| 0.5 * (x + 1.0)).collect(), w.iter().map(|w| 0.5 * w).collect())
}

/// Gauss-Legendre points and weights on [-1, 1], by Newton on P_n.
pub(crate) fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let mut p0 = 1.0;
            let mut p1 = z;
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            let pn = if n == 0 {
                1.0
            } else if n == 1 {
                z
            } else {
                p1
            };
            let pnm1 = if n == 1 { 1.0 } else { p0 };
            dp = n as f64 * (z * pn - pnm1) / (z * z - 1.0);
            let dz = pn / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        x[n - 1 - i] = z;
        w[n - 1 - i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    (x, w)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn gauss_integrates_polynomials_exactly() {
        for n in 1..10 {
            let (x, w) = gauss01(n);
            for deg in 0..(2 * n) {
                let q: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(deg as i32)).sum();
                assert!((q - 1.0 / (deg as f64 + 1.0)).abs() < 1e-14, "n={n} deg={deg} q={q}");
            }
        }
    }
    #[test]
    fn hermite_interpolates_cubics() {
        let le = 0.3;
        let f = |x: f64| 1.0 + 2.0 * x - x * x + 0.5 * x * x * x;
        let df = |x: f64| 2.0 - 2.0 * x + 1.5 * x * x;
        let (a, b) = (0.2, 0.5);
        let d = [f(a), df(a), f(b), df(b)];
        for s in [0.0, 0.1, 0.37, 0.8, 1.0] {
            let h = hermite(s, le);
            let x = a + s * le;
            let v: f64 = (0..4).map(|m| h.psi[m] * d[m]).sum();
            let dv: f64 = (0..4).map(|m| h.dpsi[m] * d[m]).sum();
            let d2v: f64 = (0..4).map(|m| h.d2psi[m] * d[m]).sum();
            assert!((v - f(x)).abs() < 1e-13);
            assert!((dv - df(x)).abs() < 1e-12);
            assert!((d2v - (-2.0 + 3.0 * x)).abs() < 1e-11);
        }
    }
}
