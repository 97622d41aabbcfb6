//! Adaptive sampling to a noise threshold (`--noise-threshold T`): which pixels keep taking
//! samples, decided only at fixed sample counts (the decision points) from the exact sums.
//!
//! The rule: at a decision point d (every pixel still sampling holds exactly d samples), a pixel
//! stops when d ≥ [`MIN_SPP`] and the standard error of the mean luminance is at most
//! T · max(Ȳ, ε), with ε = [`FLOOR_SHARE`] × the image's mean luminance at that point, and with
//! the standard error (root mean variance of the mean) and Ȳ both taken over the pixel's 3×3
//! window ([`WINDOW`]) rather than the pixel alone. Deciding on a pixel's own samples biases its
//! value: the samples that make its estimate also decide when it stops, and under a small sun a
//! pixel whose early samples hit the sun more often than on average shows a smaller *relative*
//! error and stops on a high estimate (measured: +0.17 T on stability case 1's sun at T = 0.05,
//! 27 σ). Over the window, a pixel's own samples are a ninth of what decides, and the bias falls
//! far below T (`tests/adaptive.rs` measures it). The floor
//! keeps near-black pixels (a shadow, a black background: relative error over a mean near 0)
//! from taking every sample of the cap; tied to the image's own mean it is scale-free (the same
//! pixels stop under `--env-scale 1` and `--env-scale 1000`) and says what a viewer of an image
//! exposed for its mean sees: noise of T·ε is T/10 of the average brightness.
//!
//! Decision points are a function of the sampler alone, never of timing, so the set of pixels
//! that stop — hence the image — is the same bits for any thread count, block size, time budget
//! pass or resume point: sobol stops only at powers of two (16, 32, 64, …: each pixel's samples
//! are then a whole (0, m, 2)-net prefix, Sobol's stratification kept); random and halton at
//! multiples of 16 growing by about 1.5× (16, 32, 48, 80, 128, 192, …), any prefix of theirs
//! being as good as another; stratified and nrooks at the same points, with their strata built
//! for sets of [`super::PROGRESSIVE_STRATA`] (16) samples, so that every pixel stops after whole
//! stratified sets. A pixel's state is its count: it is still sampling exactly when its count
//! is the render's next sample index, so a checkpoint's per-pixel counts and sums are all a
//! resume needs.

use crate::film::{PixelSum, Sums};
use crate::sampling::SamplerKind;

/// Samples every pixel takes before it may stop (a power of two for sobol's sake).
pub const MIN_SPP: u32 = 16;

/// ε of the near-black guard, as a share of the image's mean luminance.
pub const FLOOR_SHARE: f64 = 0.1;

/// Half-side of the square window of pixels whose statistics decide for its centre (1: 3×3,
/// clipped at the image's edges).
pub const WINDOW: u32 = 1;

/// `--noise-threshold`: the relative standard error of the mean luminance a pixel stops at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Adaptive {
    /// T, in (0, 1].
    pub threshold: f64,
}

impl Adaptive {
    /// The first decision point after `count` samples: see the module's schedule.
    pub fn next_decision(count: u32, sampler: SamplerKind) -> u32 {
        if count < MIN_SPP {
            return MIN_SPP;
        }
        let next = match sampler {
            SamplerKind::Sobol => {
                count.checked_next_power_of_two().map(|p| if p == count { p.saturating_mul(2) } else { p })
            }
            _ => {
                let grown = (u64::from(count) * 3 / 2).div_ceil(16) * 16;
                u32::try_from(grown.max(u64::from(count) + 16)).ok()
            }
        };
        next.unwrap_or(u32::MAX)
    }

    /// Whether `count` is a decision point of `sampler`.
    pub fn is_decision(count: u32, sampler: SamplerKind) -> bool {
        count >= MIN_SPP && {
            let mut d = MIN_SPP;
            while d < count {
                d = Self::next_decision(d, sampler);
            }
            d == count
        }
    }

    /// ε of the near-black guard for these sums: [`FLOOR_SHARE`] × the mean of the pixels' mean
    /// luminance (summed in pixel order: the same bits whoever calls it).
    pub fn floor(pixels: &[&PixelSum]) -> f64 {
        if pixels.is_empty() {
            return 0.0;
        }
        let total: f64 = pixels.iter().map(|p| p.luminance_mean()).sum();
        FLOOR_SHARE * (total / pixels.len() as f64).max(0.0)
    }

    /// True when pixel `p` alone has met the threshold under near-black floor `floor`.
    pub fn converged(&self, p: &PixelSum, floor: f64) -> bool {
        p.count >= MIN_SPP && p.luminance_rel_error(floor) <= self.threshold
    }

    /// Whether each pixel of a `width`×`height` image (row-major sums) has met the threshold by
    /// the rule of the module: its own count at least [`MIN_SPP`], and over its [`WINDOW`] the
    /// root mean variance of the mean luminance at most T · max(mean luminance, floor).
    pub fn decide(&self, width: u32, height: u32, pixels: &[PixelSum]) -> Vec<bool> {
        let all: Vec<&PixelSum> = pixels.iter().collect();
        let floor = Self::floor(&all);
        let mean: Vec<f64> = pixels.iter().map(PixelSum::luminance_mean).collect();
        let var: Vec<f64> = pixels.iter().map(PixelSum::luminance_variance_of_mean).collect();
        let (w, h) = (width as usize, height as usize);
        let r = WINDOW as usize;
        (0..w * h)
            .map(|i| {
                if pixels[i].count < MIN_SPP {
                    return false;
                }
                let (x, y) = (i % w, i / w);
                let (mut m, mut v, mut n) = (0.0, 0.0, 0.0);
                for yy in y.saturating_sub(r)..(y + r + 1).min(h) {
                    for xx in x.saturating_sub(r)..(x + r + 1).min(w) {
                        m += mean[yy * w + xx];
                        v += var[yy * w + xx];
                        n += 1.0;
                    }
                }
                let (m, se) = (m / n, (v / n).sqrt());
                let scale = m.max(floor);
                se <= self.threshold * scale && (scale > 0.0 || se == 0.0)
            })
            .collect()
    }

    /// What an adaptive image's sums say: (mean spp, pixels that met the threshold, fewest and
    /// most samples of a pixel).
    pub fn summary(&self, sums: &Sums) -> AdaptiveSummary {
        let all: Vec<&PixelSum> = sums.pixels.iter().collect();
        let floor = Self::floor(&all);
        let converged = self.decide(sums.width, sums.height, &sums.pixels);
        let n = all.len().max(1) as f64;
        AdaptiveSummary {
            threshold: self.threshold,
            mean_spp: all.iter().map(|p| f64::from(p.count)).sum::<f64>() / n,
            min_spp: all.iter().map(|p| p.count).min().unwrap_or(0),
            max_spp: all.iter().map(|p| p.count).max().unwrap_or(0),
            pixels_converged: converged.iter().filter(|&&c| c).count() as u64,
            pixels: all.len() as u64,
            floor,
        }
    }
}

/// The figures of an adaptive render (its stats' `adaptive` object).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptiveSummary {
    /// T.
    pub threshold: f64,
    /// Mean samples per pixel.
    pub mean_spp: f64,
    /// Fewest samples of a pixel.
    pub min_spp: u32,
    /// Most samples of a pixel.
    pub max_spp: u32,
    /// Pixels that meet the threshold at the end ([`Adaptive::decide`]).
    pub pixels_converged: u64,
    /// All pixels.
    pub pixels: u64,
    /// ε of the near-black guard at the end.
    pub floor: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decision_points() {
        let walk = |s: SamplerKind| {
            let mut v = vec![Adaptive::next_decision(0, s)];
            for _ in 0..6 {
                v.push(Adaptive::next_decision(*v.last().unwrap_or(&0), s));
            }
            v
        };
        assert_eq!(walk(SamplerKind::Sobol), [16, 32, 64, 128, 256, 512, 1024]);
        assert_eq!(walk(SamplerKind::Random), [16, 32, 48, 80, 128, 192, 288]);
        assert_eq!(Adaptive::next_decision(20, SamplerKind::Sobol), 32);
        assert!(Adaptive::is_decision(64, SamplerKind::Sobol) && !Adaptive::is_decision(48, SamplerKind::Sobol));
        assert!(Adaptive::is_decision(48, SamplerKind::Halton) && !Adaptive::is_decision(8, SamplerKind::Halton));
        assert_eq!(Adaptive::next_decision(u32::MAX - 3, SamplerKind::Random), u32::MAX);
        assert_eq!(Adaptive::next_decision(1 << 31, SamplerKind::Sobol), u32::MAX);
    }

    #[test]
    fn near_black_pixels_stop_under_the_floor() {
        let a = Adaptive { threshold: 0.1 };
        let mut dark = PixelSum::default();
        for i in 0..16 {
            dark.add(crate::Rgb::splat(if i % 2 == 0 { 0.0 } else { 1e-3 }));
        }
        // Relative to its own mean (5e-4) its error is 26 %; under a floor of 0.01 it is 1.3 %.
        assert!(!a.converged(&dark, 0.0));
        assert!(a.converged(&dark, 0.01));
        let mut black = PixelSum::default();
        (0..16).for_each(|_| _ = black.add(crate::Rgb::ZERO));
        assert!(a.converged(&black, 0.0), "no variance at all: converged");
    }
}
