//! Jumps along a continuation path: the secant-predictor error check.
//!
//! Along the accepted points (p_k, y_k) of a continuation in p (y a scalar
//! observable of the state), the secant prediction of point k from k-1 and
//! k-2 is
//!   y_pred,k = y_{k-1} + (y_{k-1} - y_{k-2}) h_k / h_{k-1},  h_k = p_k - p_{k-1},
//! and its error e_k = |y_k - y_pred,k|. On a smooth path the error is second
//! order, e_k ~ |y''| h_k (h_k + h_{k-1}) / 2, so the previous error predicts it:
//!   E_k = e_{k-1} h_k (h_k + h_{k-1}) / (h_{k-1} (h_{k-1} + h_{k-2}))
//! (for k = 2, with no previous error, E_2 = |y_pred,2 - y_1|, the predicted
//! change). Step k is a jump when
//!   e_k > factor max(E_k, floor Y_k),  Y_k = max_{j <= k} |y_j|
//! ([`JumpCheck`]: factor 10, floor 0.02), i.e. the change is much larger than
//! what the previous steps predicted and a sizeable part of the quantity. A
//! repeated parameter (h_{k-1} = 0) is skipped and restarts the prediction.

#![warn(missing_docs)]

use serde::Serialize;

/// Thresholds of the secant-predictor jump check (module docs).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct JumpCheck {
    /// A jump is an error more than this many times the expected one ...
    pub factor: f64,
    /// ... and more than this share of the largest |y| so far.
    pub floor: f64,
}

impl Default for JumpCheck {
    fn default() -> Self {
        JumpCheck { factor: 10.0, floor: 0.02 }
    }
}

/// A step whose change the previous steps did not predict.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jump {
    /// The step ends at point `index` (it starts at `index - 1`).
    pub index: usize,
    /// y_pred,k, the secant prediction.
    pub predicted: f64,
    /// e_k = |y_k - y_pred,k|.
    pub error: f64,
    /// max(E_k, floor Y_k).
    pub expected_error: f64,
}

/// The jumps of the observable `y` along the parameters `p` (same length; module docs).
pub fn jumps(p: &[f64], y: &[f64], check: &JumpCheck) -> Vec<Jump> {
    let mut out = Vec::new();
    let mut prev_err: Option<f64> = None;
    let mut ymax = y.iter().take(2).map(|v| v.abs()).fold(0.0, f64::max);
    for k in 2..p.len().min(y.len()) {
        let (h0, h1) = (p[k - 1] - p[k - 2], p[k] - p[k - 1]);
        ymax = ymax.max(y[k].abs());
        if h0 == 0.0 {
            prev_err = None;
            continue;
        }
        let pred = y[k - 1] + (y[k - 1] - y[k - 2]) * h1 / h0;
        let e = (y[k] - pred).abs();
        let expected = match prev_err {
            Some(ep) if k >= 3 => {
                let hm = p[k - 2] - p[k - 3];
                ep * (h1 * (h1 + h0)).abs() / (h0 * (h0 + hm)).abs().max(f64::MIN_POSITIVE)
            }
            _ => (pred - y[k - 1]).abs(),
        };
        let expected = expected.max(check.floor * ymax);
        if e > check.factor * expected {
            out.push(Jump { index: k, predicted: pred, error: e, expected_error: expected });
        }
        prev_err = Some(e);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_smooth_path_has_no_jump_and_a_step_change_is_found() {
        let p: Vec<f64> = (0..12).map(|k| 0.1 * k as f64 * (1.0 + 0.05 * k as f64)).collect();
        let smooth: Vec<f64> = p.iter().map(|x| 1.0 + x * x).collect();
        assert!(jumps(&p, &smooth, &JumpCheck::default()).is_empty());
        let mut stepped = smooth.clone();
        for y in stepped.iter_mut().skip(7) {
            *y += 0.5;
        }
        let j = jumps(&p, &stepped, &JumpCheck::default());
        assert_eq!(j.iter().map(|j| j.index).collect::<Vec<_>>(), vec![7]);
        assert!(j[0].error > 10.0 * j[0].expected_error);
    }
}
