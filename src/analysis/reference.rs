//! Analytic reference solutions used to verify velum.
//!
//! * Euler-Bernoulli cantilever: omega_n = b_n^2 sqrt(B/(m l^4)); for the beam
//!   of eq. 1 (stiffness h^2/12, inertia Lambda^2): omega_n = b_n^2 h /(l^2 sqrt(12 Lambda^2)).
//! * Inextensible elastica of a cantilever under a tip load of fixed direction
//!   perpendicular to the undeformed beam, alpha = P l^2/B. With the tip angle
//!   theta_0, k^2 = (1 + sin theta_0)/2 and sin(phi_1) = 1/(sqrt 2 k):
//!     sqrt(alpha) = K(k) - F(phi_1, k),
//!     delta/l     = 1 - 2 (E(k) - E(phi_1, k))/sqrt(alpha)   (transverse tip deflection),
//!     x_tip/l     = sqrt(2 sin(theta_0)/alpha)               (tip abscissa).
//!   Elliptic integrals by Carlson's R_F and R_D.

pub use crate::physics::loads::{cantilever_mode, cantilever_root};

/// omega_n of the in-vacuo beam (eq. 1 scales).
pub fn euler_bernoulli_omega(n: usize, h: f64, l: f64, lambda_sq: f64) -> f64 {
    let b = cantilever_root(n);
    b * b * h / (l * l * (12.0 * lambda_sq).sqrt())
}

/// Carlson's R_F(x, y, z).
pub(crate) fn carlson_rf(mut x: f64, mut y: f64, mut z: f64) -> f64 {
    for _ in 0..200 {
        let lam = (x * y).sqrt() + (y * z).sqrt() + (z * x).sqrt();
        x = 0.25 * (x + lam);
        y = 0.25 * (y + lam);
        z = 0.25 * (z + lam);
        let a = (x + y + z) / 3.0;
        let dx = 1.0 - x / a;
        let dy = 1.0 - y / a;
        let dz = 1.0 - z / a;
        if dx.abs().max(dy.abs()).max(dz.abs()) < 1e-9 {
            let e2 = dx * dy - dz * dz;
            let e3 = dx * dy * dz;
            return (1.0 - e2 / 10.0 + e3 / 14.0 + e2 * e2 / 24.0 - 3.0 * e2 * e3 / 44.0) / a.sqrt();
        }
    }
    let a = (x + y + z) / 3.0;
    1.0 / a.sqrt()
}

/// Carlson's R_D(x, y, z).
pub(crate) fn carlson_rd(mut x: f64, mut y: f64, mut z: f64) -> f64 {
    let mut sum = 0.0;
    let mut fac = 1.0;
    for _ in 0..200 {
        let lam = (x * y).sqrt() + (y * z).sqrt() + (z * x).sqrt();
        sum += fac / (z.sqrt() * (z + lam));
        fac *= 0.25;
        x = 0.25 * (x + lam);
        y = 0.25 * (y + lam);
        z = 0.25 * (z + lam);
        let a = (x + y + 3.0 * z) / 5.0;
        let dx = 1.0 - x / a;
        let dy = 1.0 - y / a;
        let dz = 1.0 - z / a;
        if dx.abs().max(dy.abs()).max(dz.abs()) < 1e-9 {
            let ea = dx * dy;
            let eb = dz * dz;
            let ec = ea - eb;
            let ed = ea - 6.0 * eb;
            let ee = ed + ec + ec;
            let s = 1.0
                + ed * (-3.0 / 14.0 + 9.0 / 88.0 * ed - 4.5 / 26.0 * dz * ee)
                + dz * (1.0 / 6.0 * ee + dz * (-9.0 / 22.0 * ec + dz * 3.0 / 26.0 * ea));
            return 3.0 * sum + fac * s / (a * a.sqrt());
        }
    }
    3.0 * sum
}

/// Incomplete elliptic integral of the first kind F(phi, k).
pub(crate) fn ellip_f(phi: f64, k: f64) -> f64 {
    let s = phi.sin();
    let c = phi.cos();
    s * carlson_rf(c * c, 1.0 - k * k * s * s, 1.0)
}

/// Incomplete elliptic integral of the second kind E(phi, k).
pub(crate) fn ellip_e(phi: f64, k: f64) -> f64 {
    let s = phi.sin();
    let c = phi.cos();
    let q = 1.0 - k * k * s * s;
    s * carlson_rf(c * c, q, 1.0) - k * k * s * s * s * carlson_rd(c * c, q, 1.0) / 3.0
}

/// Elastica of a cantilever with tip load alpha = P l^2 / B perpendicular to
/// the undeformed axis: (tip angle theta_0, transverse deflection / l, tip abscissa / l).
pub fn elastica_tip_load(alpha: f64) -> (f64, f64, f64) {
    let half_pi = std::f64::consts::FRAC_PI_2;
    let g = |th0: f64| {
        let k = ((1.0 + th0.sin()) / 2.0).sqrt();
        let phi1 = (1.0 / (std::f64::consts::SQRT_2 * k)).min(1.0).asin();
        ellip_f(half_pi, k) - ellip_f(phi1, k)
    };
    // bisection on theta_0 in (0, pi/2)
    let target = alpha.sqrt();
    let (mut lo, mut hi) = (1e-12, half_pi - 1e-12);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let th0 = 0.5 * (lo + hi);
    let k = ((1.0 + th0.sin()) / 2.0).sqrt();
    let phi1 = (1.0 / (std::f64::consts::SQRT_2 * k)).min(1.0).asin();
    let delta = 1.0 - 2.0 * (ellip_e(half_pi, k) - ellip_e(phi1, k)) / target;
    let xtip = (2.0 * th0.sin() / alpha).sqrt();
    (th0, delta, xtip)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn complete_integrals() {
        // K(k=0) = pi/2, E(k=0) = pi/2; K(1/sqrt2) = 1.854074677301372
        let hp = std::f64::consts::FRAC_PI_2;
        assert!((ellip_f(hp, 0.0) - hp).abs() < 1e-13);
        assert!((ellip_e(hp, 0.0) - hp).abs() < 1e-13);
        assert!((ellip_f(hp, std::f64::consts::FRAC_1_SQRT_2) - 1.854074677301372).abs() < 1e-12);
        assert!((ellip_e(hp, std::f64::consts::FRAC_1_SQRT_2) - 1.350643881047675).abs() < 1e-12);
    }
    #[test]
    fn elastica_small_load_is_linear() {
        // linear theory: delta = alpha/3, theta0 = alpha/2
        let a = 1e-4;
        let (th0, d, x) = elastica_tip_load(a);
        assert!((d / (a / 3.0) - 1.0).abs() < 1e-3, "{d}");
        assert!((th0 / (a / 2.0) - 1.0).abs() < 1e-3);
        assert!((x - 1.0).abs() < 1e-6);
    }
    #[test]
    fn elastica_matches_shooting() {
        // independent check: theta'' = -alpha cos(theta), theta(0)=0, theta'(1)=0 by RK4 shooting
        for &alpha in &[1.0, 2.0, 5.0, 10.0] {
            let shoot = |w0: f64| {
                let n = 4000;
                let h = 1.0 / n as f64;
                let (mut th, mut w, mut x, mut y) = (0.0f64, w0, 0.0f64, 0.0f64);
                let f = |th: f64, w: f64| (w, -alpha * th.cos(), th.cos(), th.sin());
                for _ in 0..n {
                    let k1 = f(th, w);
                    let k2 = f(th + 0.5 * h * k1.0, w + 0.5 * h * k1.1);
                    let k3 = f(th + 0.5 * h * k2.0, w + 0.5 * h * k2.1);
                    let k4 = f(th + h * k3.0, w + h * k3.1);
                    let dth = h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
                    let dw = h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
                    let dx = h / 6.0 * (k1.2 + 2.0 * k2.2 + 2.0 * k3.2 + k4.2);
                    let dy = h / 6.0 * (k1.3 + 2.0 * k2.3 + 2.0 * k3.3 + k4.3);
                    th += dth;
                    w += dw;
                    x += dx;
                    y += dy;
                }
                (w, th, x, y)
            };
            let (mut lo, mut hi) = (0.0, alpha);
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                if shoot(mid).0 > 0.0 {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            let (_, th, x, y) = shoot(0.5 * (lo + hi));
            let (th0, d, xt) = elastica_tip_load(alpha);
            assert!((th - th0).abs() < 1e-7, "alpha {alpha}: {th} vs {th0}");
            assert!((y - d).abs() < 1e-7, "alpha {alpha}: {y} vs {d}");
            assert!((x - xt).abs() < 1e-7, "alpha {alpha}: {x} vs {xt}");
        }
    }
}
