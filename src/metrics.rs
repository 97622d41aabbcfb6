//! Error of an image against a reference, and the log-log interpolation that turns a
//! convergence curve into "time to reach a target error".

use crate::Rgb;

/// ε of the relative MSE: (x − r)² / (r² + ε). It keeps black and near-black reference pixels
/// from dominating the average; 0.01 is 10 % of the radiance of a dark grey (0.1) pixel.
pub const REL_EPS: f64 = 1e-2;

/// Errors of one image against the reference, over all pixels and the three channels.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Errors {
    /// Root mean squared error.
    pub rmse: f64,
    /// Mean of (x − r)² / (r² + [`REL_EPS`]).
    pub rel_mse: f64,
    /// Mean signed difference x − r (the image's bias plus the noise's mean).
    pub bias: f64,
    /// `bias` over the mean of the reference.
    pub rel_bias: f64,
}

/// The errors of `img` against `reference` (same length; channels averaged with equal weight).
pub fn errors(img: &[Rgb], reference: &[Rgb]) -> Errors {
    let (mut se, mut rel, mut diff, mut sum_ref) = (0f64, 0f64, 0f64, 0f64);
    for (a, b) in img.iter().zip(reference) {
        for c in 0..3 {
            let (x, r) = (a[c] as f64, b[c] as f64);
            let d = x - r;
            se += d * d;
            rel += d * d / (r * r + REL_EPS);
            diff += d;
            sum_ref += r;
        }
    }
    let n = (img.len().min(reference.len()) * 3).max(1) as f64;
    let bias = diff / n;
    let mean_ref = sum_ref / n;
    Errors {
        rmse: (se / n).sqrt(),
        rel_mse: rel / n,
        bias,
        rel_bias: if mean_ref > 0.0 { bias / mean_ref } else { 0.0 },
    }
}

/// How a cost to reach a target error was found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reach {
    /// Interpolated in log-log between the two measured points that bracket the target.
    Interpolated(f64),
    /// The cheapest measured point is already at or below the target: its cost is an upper bound.
    AtMost(f64),
    /// Beyond the dearest measured point: extrapolated from it with slope −1 (an unbiased
    /// estimator's MSE against its cost).
    Extrapolated(f64),
}

impl Reach {
    /// The cost.
    pub fn cost(self) -> f64 {
        match self {
            Reach::Interpolated(c) | Reach::AtMost(c) | Reach::Extrapolated(c) => c,
        }
    }

    /// `interpolated`, `at_most` or `extrapolated` (the summary CSV's `status`).
    pub fn status(self) -> &'static str {
        match self {
            Reach::Interpolated(_) => "interpolated",
            Reach::AtMost(_) => "at_most",
            Reach::Extrapolated(_) => "extrapolated",
        }
    }
}

/// Where a decreasing curve of (cost, error) points first reaches `target` (see [`Reach`]);
/// None without usable points.
pub fn cost_to_reach(points: &[(f64, f64)], target: f64) -> Option<Reach> {
    let mut pts: Vec<(f64, f64)> = points.iter().copied().filter(|(c, e)| *c > 0.0 && *e > 0.0).collect();
    if pts.is_empty() || target <= 0.0 {
        return None;
    }
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (c0, e0) = pts[0];
    if e0 <= target {
        return Some(Reach::AtMost(c0));
    }
    for w in pts.windows(2) {
        let ((ca, ea), (cb, eb)) = (w[0], w[1]);
        if eb <= target && ea > target {
            let f = (target.ln() - ea.ln()) / (eb.ln() - ea.ln());
            return Some(Reach::Interpolated((ca.ln() + f * (cb.ln() - ca.ln())).exp()));
        }
    }
    let (cl, el) = pts[pts.len() - 1];
    Some(Reach::Extrapolated(cl * el / target))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_of_a_known_offset() {
        let r = vec![Rgb::splat(1.0); 4];
        let x = vec![Rgb::splat(1.1); 4];
        let e = errors(&x, &r);
        assert!((e.rmse - 0.1).abs() < 1e-6);
        assert!((e.bias - 0.1).abs() < 1e-6);
        assert!((e.rel_mse - 0.01 / (1.0 + REL_EPS)).abs() < 1e-6);
        assert!((e.rel_bias - 0.1).abs() < 1e-6);
    }

    #[test]
    fn interpolation_in_log_log() {
        // error = 1/cost: reaches 0.05 at cost 20, inside the range.
        let pts = [(1.0, 1.0), (10.0, 0.1), (100.0, 0.01)];
        let r = cost_to_reach(&pts, 0.05).expect("points");
        assert!(matches!(r, Reach::Interpolated(_)) && (r.cost() - 20.0).abs() < 1e-9);
        let r = cost_to_reach(&pts, 0.001).expect("points");
        assert!(matches!(r, Reach::Extrapolated(_)) && (r.cost() - 1000.0).abs() < 1e-9);
        assert_eq!(cost_to_reach(&pts, 2.0), Some(Reach::AtMost(1.0)));
        assert!(cost_to_reach(&[], 0.1).is_none());
    }
}
