//! Convergence measurements of the sample generators: RMSE of per-pixel estimates of a known
//! integral against the sample count, and the log-log slope of that curve.

use crate::sampling::sampler::{PixelSampler, Sampler, SamplerKind};

/// Most dimensions [`estimate_pixel`] draws per sample point.
pub const MAX_DIMS: usize = 64;

/// One point of a convergence curve.
#[derive(Clone, Copy, Debug)]
pub struct ConvergencePoint {
    /// Samples per pixel N.
    pub n: u32,
    /// sqrt(mean over pixels of (estimate − exact)²).
    pub rmse: f64,
}

/// (1/N) Σᵢ f(xᵢ) over the N samples of one pixel; each xᵢ has `dims` coordinates drawn as
/// consecutive 2D pairs (and one 1D value if `dims` is odd), as the renderer draws them.
pub fn estimate_pixel(sampler: &mut PixelSampler, pixel: u32, n: u32, dims: usize, f: &impl Fn(&[f32]) -> f64) -> f64 {
    let dims = dims.clamp(1, MAX_DIMS);
    let mut x = [0f32; MAX_DIMS];
    let mut sum = 0.0;
    for i in 0..n {
        sampler.start(pixel, i);
        let mut d = 0;
        while d + 1 < dims {
            let p = sampler.next_2d();
            x[d] = p.x;
            x[d + 1] = p.y;
            d += 2;
        }
        if d < dims {
            x[d] = sampler.next_1d();
        }
        sum += f(&x[..dims]);
    }
    sum / n.max(1) as f64
}

/// RMSE over `pixels` independent pixels (0..pixels, each its own scrambling) of the N-sample
/// estimate of ∫ f = `exact`, for each N in `ns`; the sampler is built for spp = N.
pub fn rmse_curve(
    kind: SamplerKind,
    seed: u64,
    dims: usize,
    f: &impl Fn(&[f32]) -> f64,
    exact: f64,
    ns: &[u32],
    pixels: u32,
) -> Vec<ConvergencePoint> {
    ns.iter()
        .map(|&n| {
            let mut s = PixelSampler::new(kind, seed, n, true);
            let mse = (0..pixels)
                .map(|p| {
                    let e = estimate_pixel(&mut s, p, n, dims, f) - exact;
                    e * e
                })
                .sum::<f64>()
                / pixels.max(1) as f64;
            ConvergencePoint { n, rmse: mse.sqrt() }
        })
        .collect()
}

/// Least-squares slope of ln(rmse) against ln(N).
pub fn log_log_slope(points: &[ConvergencePoint]) -> f64 {
    let k = points.len() as f64;
    let xs: Vec<f64> = points.iter().map(|p| (p.n as f64).ln()).collect();
    let ys: Vec<f64> = points.iter().map(|p| p.rmse.max(1e-300).ln()).collect();
    let mx = xs.iter().sum::<f64>() / k;
    let my = ys.iter().sum::<f64>() / k;
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    if sxx > 0.0 {
        sxy / sxx
    } else {
        0.0
    }
}

/// Smooth test integrand on [0,1)²: f(x, y) = x·e^(xy), ∫∫ f = e − 2.
pub fn smooth_2d(x: &[f32]) -> f64 {
    let (a, b) = (x[0] as f64, x[1] as f64);
    a * (a * b).exp()
}

/// ∫∫ [`smooth_2d`] = e − 2.
pub const SMOOTH_2D_INTEGRAL: f64 = std::f64::consts::E - 2.0;

/// Discontinuous test integrand on [0,1)²: the indicator of the disk of radius 0.75 about the
/// origin, ∫∫ = π·0.75²/4 (an edge as in a shadow boundary).
pub fn disk_2d(x: &[f32]) -> f64 {
    let (a, b) = (x[0] as f64, x[1] as f64);
    if a * a + b * b < 0.5625 {
        1.0
    } else {
        0.0
    }
}

/// ∫∫ [`disk_2d`] = 0.5625 π / 4.
pub const DISK_2D_INTEGRAL: f64 = 0.5625 * std::f64::consts::FRAC_PI_4;

/// Product integrand on [0,1)^d: Πᵢ 2xᵢ, ∫ = 1; its variance (4/3)^d − 1 lives mostly in
/// interactions between coordinates of different 2D pairs once d is large.
pub fn product(x: &[f32]) -> f64 {
    x.iter().map(|&v| 2.0 * v as f64).product()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_of_a_power_law() {
        let pts: Vec<ConvergencePoint> =
            [16u32, 64, 256].iter().map(|&n| ConvergencePoint { n, rmse: 3.0 * (n as f64).powf(-0.75) }).collect();
        assert!((log_log_slope(&pts) + 0.75).abs() < 1e-12);
    }
}
