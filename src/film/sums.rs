//! Exact per-pixel sums: each sample's radiance in signed 128-bit fixed point, so that a pixel's
//! sums do not depend on the order, the split or the batching of its samples at all.
//!
//! The rule: a sample's channel value v (an f32, widened exactly to f64) adds
//! trunc(v · 2^64) to the pixel's sum and trunc(v² · 2^40) to its sum of squares, as i128
//! ([`SUM_BITS`], [`SQ_BITS`]). Every f32 ≥ 2^-41 is exact at 2^-64 (its 24-bit mantissa ends at or
//! above 2^-64), and v² of an f32 is exact in f64, so only values far below anything visible are
//! truncated — the same way in every split. Integers add associatively: any split of a pixel's
//! sample indices into ranges, passes, threads, checkpoints or partial files gives the same
//! integers, hence the same image. A sum holds up to 2^63 ≈ 9.2e18 (radiance × samples), a sum of
//! squares up to 2^87 ≈ 1.5e26; beyond, values saturate (never wrap) and the sample is counted in
//! [`Sums::saturated`]. The mean is (sum as f64) · 2^-64 / n.

use super::Film;
use crate::Rgb;

/// Fractional bits of a sum: a value v is stored as trunc(v · 2^SUM_BITS).
pub const SUM_BITS: i32 = 64;
/// Fractional bits of a sum of squares: v² is stored as trunc(v² · 2^SQ_BITS).
pub const SQ_BITS: i32 = 40;

const SUM_SCALE: f64 = (1u128 << SUM_BITS) as f64;
const SQ_SCALE: f64 = (1u128 << SQ_BITS) as f64;
/// 2^127: an f64 at or beyond it does not fit an i128.
const LIMIT: f64 = 1.701_411_834_604_692_3e38;

/// `v · scale` truncated to an i128, and whether it saturated.
#[inline]
fn fixed(v: f64, scale: f64) -> (i128, bool) {
    let x = v * scale;
    // `as` saturates at i128::MIN/MAX (and v is finite, so never NaN).
    (x as i128, x.abs() >= LIMIT)
}

/// One pixel's exact sums and its sample count.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PixelSum {
    /// Σ trunc(v · 2^64) per channel.
    pub sum: [i128; 3],
    /// Σ trunc(v² · 2^40) per channel.
    pub sq: [i128; 3],
    /// Samples added (per pixel, so that a render may stop pixels at different counts).
    pub count: u32,
}

impl PixelSum {
    /// Adds one finite sample; true when a value saturated.
    #[inline]
    pub fn add(&mut self, l: Rgb) -> bool {
        let mut saturated = false;
        for c in 0..3 {
            let v = l[c] as f64;
            let (s, s_sat) = fixed(v, SUM_SCALE);
            let (q, q_sat) = fixed(v * v, SQ_SCALE);
            let (sum, a) = self.sum[c].overflowing_add(s);
            let (sq, b) = self.sq[c].overflowing_add(q);
            self.sum[c] = if a { saturate(self.sum[c]) } else { sum };
            self.sq[c] = if b { i128::MAX } else { sq };
            saturated |= s_sat | q_sat | a | b;
        }
        self.count += 1;
        saturated
    }

    /// Adds another pixel's sums (samples of other indices); true when a value saturated.
    pub fn merge(&mut self, o: &PixelSum) -> bool {
        let mut saturated = false;
        for c in 0..3 {
            let (sum, a) = self.sum[c].overflowing_add(o.sum[c]);
            let (sq, b) = self.sq[c].overflowing_add(o.sq[c]);
            self.sum[c] = if a { saturate(self.sum[c]) } else { sum };
            self.sq[c] = if b { i128::MAX } else { sq };
            saturated |= a | b;
        }
        self.count = self.count.saturating_add(o.count);
        saturated
    }

    /// The mean of the samples, (sum as f64) · 2^-64 / n per channel (0 with no sample).
    pub fn mean(&self) -> [f64; 3] {
        if self.count == 0 {
            return [0.0; 3];
        }
        let inv = 1.0 / (SUM_SCALE * self.count as f64);
        self.sum.map(|s| s as f64 * inv)
    }

    /// The variance of the mean, s²/n with s² the unbiased sample variance (0 below 2 samples).
    pub fn variance_of_mean(&self) -> [f64; 3] {
        if self.count < 2 {
            return [0.0; 3];
        }
        let n = self.count as f64;
        let mean = self.mean();
        [0, 1, 2].map(|c| {
            let sq = self.sq[c] as f64 / SQ_SCALE;
            ((sq - n * mean[c] * mean[c]) / (n - 1.0)).max(0.0) / n
        })
    }
}

/// An overflowed sum sticks at the end it ran past.
#[inline]
fn saturate(before: i128) -> i128 {
    if before >= 0 {
        i128::MAX
    } else {
        i128::MIN
    }
}

/// The exact sums of every pixel of an image, row-major, (0, 0) top-left.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Sums {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major pixel sums.
    pub pixels: Vec<PixelSum>,
    /// Samples (or merged pixels) some value of which saturated.
    pub saturated: u64,
}

impl Sums {
    /// Empty sums of a `width`×`height` image.
    pub fn new(width: u32, height: u32) -> Self {
        Sums { width, height, pixels: vec![PixelSum::default(); width as usize * height as usize], saturated: 0 }
    }

    /// Adds `other` (same size, samples of other indices) pixel by pixel.
    pub fn merge(&mut self, other: &Sums) {
        debug_assert_eq!((self.width, self.height), (other.width, other.height));
        self.saturated += other.saturated;
        for (a, b) in self.pixels.iter_mut().zip(&other.pixels) {
            self.saturated += a.merge(b) as u64;
        }
    }

    /// The image of these sums: per-pixel means and variances of the means.
    pub fn film(&self) -> Film {
        let to_rgb = |v: [f64; 3]| {
            // Values beyond f32's range (squares of radiances past ~1e19) saturate rather than become inf.
            let v = v.map(|x| x.clamp(-(f32::MAX as f64), f32::MAX as f64) as f32);
            Rgb::new(v[0], v[1], v[2])
        };
        Film {
            width: self.width,
            height: self.height,
            pixels: self.pixels.iter().map(|p| to_rgb(p.mean())).collect(),
            variance: self.pixels.iter().map(|p| to_rgb(p.variance_of_mean())).collect(),
        }
    }

    /// The sample count of every pixel, if they all have the same one.
    pub fn uniform_count(&self) -> Option<u32> {
        let first = self.pixels.first().map_or(0, |p| p.count);
        self.pixels.iter().all(|p| p.count == first).then_some(first)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::xorshift::XorShift64;

    fn samples(n: usize, seed: u64) -> Vec<Rgb> {
        let mut r = XorShift64::new(seed);
        (0..n)
            .map(|i| {
                // Values over many magnitudes, as a sky with a sun gives.
                let mag = 10f32.powi((i % 13) as i32 - 6);
                Rgb::new(r.next_f32() * mag, r.next_f32() * mag * 100.0, r.next_f32())
            })
            .collect()
    }

    #[test]
    fn any_order_and_split_gives_the_same_integers() {
        let v = samples(1000, 7);
        let mut whole = PixelSum::default();
        v.iter().for_each(|&l| assert!(!whole.add(l)));
        let mut reversed = PixelSum::default();
        v.iter().rev().for_each(|&l| assert!(!reversed.add(l)));
        assert_eq!(whole, reversed);
        for cut in [1, 13, 64, 500, 999] {
            let (mut a, mut b) = (PixelSum::default(), PixelSum::default());
            v[..cut].iter().for_each(|&l| _ = a.add(l));
            v[cut..].iter().for_each(|&l| _ = b.add(l));
            assert!(!b.merge(&a));
            assert_eq!(b, whole, "split at {cut}");
        }
        // An f64 running sum in another order does differ in its last bits: the property is not vacuous.
        let f = |it: &mut dyn Iterator<Item = &Rgb>| it.fold(0.0f64, |s, l| s + l.y as f64);
        assert_ne!(f(&mut v.iter()), f(&mut v.iter().rev()));
    }

    #[test]
    fn mean_and_variance_match_f64_arithmetic() {
        let v = samples(4096, 3);
        let mut p = PixelSum::default();
        v.iter().for_each(|&l| _ = p.add(l));
        let n = v.len() as f64;
        for c in 0..3 {
            let mean = v.iter().map(|l| l[c] as f64).sum::<f64>() / n;
            let sq = v.iter().map(|l| (l[c] as f64).powi(2)).sum::<f64>();
            let var = (sq - n * mean * mean) / (n - 1.0) / n;
            assert!((p.mean()[c] - mean).abs() <= 1e-14 * mean.abs(), "channel {c}");
            assert!((p.variance_of_mean()[c] - var).abs() <= 1e-9 * var.abs(), "channel {c}");
        }
        assert_eq!(PixelSum::default().mean(), [0.0; 3]);
    }

    #[test]
    fn exact_down_to_two_to_the_minus_41() {
        let tiny = 2f32.powi(-41) * 1.5;
        let mut p = PixelSum::default();
        p.add(Rgb::splat(tiny));
        assert_eq!(p.mean()[0], tiny as f64);
    }

    #[test]
    fn huge_values_saturate_and_are_counted() {
        let mut p = PixelSum::default();
        assert!(!p.add(Rgb::splat(1e12)));
        assert!(p.add(Rgb::splat(1e19)), "1e19 · 2^64 is past 2^127");
        assert_eq!(p.sum[0], i128::MAX);
        // Once saturated, it stays saturated: a saturated sum never wraps to a negative one.
        assert!(p.add(Rgb::splat(1e18)));
        assert_eq!(p.sum[0], i128::MAX);
        let mut s = Sums::new(1, 1);
        s.pixels[0] = p;
        let mut t = s.clone();
        t.merge(&s);
        assert_eq!(t.saturated, 1);
        assert!(t.film().pixels[0].is_finite());
    }
}
