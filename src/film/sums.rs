//! Exact per-pixel sums: each sample's radiance in signed 128-bit fixed point, so that a pixel's
//! sums do not depend on the order, the split or the batching of its samples at all.
//!
//! The rule: a sample's channel value v (an f32) adds trunc(v · 2^64) to the pixel's sum and
//! trunc(q² · 2^-24), with q = trunc(v · 2^32), to its sum of squares (v² at 2^-40), as i128
//! ([`SUM_BITS`], [`SQ_BITS`]). Every f32 ≥ 2^-41 is exact at 2^-64 (its 24-bit mantissa ends at
//! or above 2^-64), so only values far below anything visible are truncated — the same way in
//! every split; squares are exact for |v| ≥ 2^-9 and within 2^-31·|v| below. Integers add
//! associatively: any split of a pixel's sample indices into ranges, passes, threads,
//! checkpoints or partial files gives the same integers, hence the same image. A sum holds up to
//! 2^63 ≈ 9.2e18 (radiance × samples), a sum of squares up to 2^87 ≈ 1.5e26 (so one radiance up
//! to about 1e13); beyond, values saturate (never wrap) and the sample is counted in
//! [`Sums::saturated`]. The mean is (sum as f64) · 2^-64 / n.
//!
//! Cost: one float-to-integer conversion and one 64×64-bit product per channel for radiance
//! below 2^31 (the exact f64 products beyond), about 30 ns a sample on the 2-core test machine
//! against about 1.3 µs for a path of the studio scene.

use super::aov::AovSum;
use super::Film;
use crate::Rgb;

/// Fractional bits of a sum: a value v is stored as trunc(v · 2^SUM_BITS).
pub const SUM_BITS: i32 = 64;
/// Fractional bits of a sum of squares: v² is stored as trunc(v² · 2^SQ_BITS).
pub const SQ_BITS: i32 = 40;

const SUM_SCALE: f64 = (1u128 << SUM_BITS) as f64;
const SQ_SCALE: f64 = (1u128 << SQ_BITS) as f64;

const TWO_64: f64 = 18_446_744_073_709_551_616.0;
/// 2^63: an f64 at or past it does not fit an i64 (nor, times 2^64, an i128).
const TWO_63: f64 = 9_223_372_036_854_775_808.0;

/// trunc(x · 2^64) for 0 ≤ x < 2^63 as an i128, from x's integer and fractional parts (each
/// exact in f64 when x has at most 53 significant bits), with hardware conversions only.
#[inline]
fn times_two_64(x: f64) -> i128 {
    let int = x as u64;
    let frac = ((x - int as f64) * TWO_64) as u64;
    ((u128::from(int) << 64) | u128::from(frac)) as i128
}

/// 2^31: below it, trunc(v · 2^32) fits an i64 and its square an i128.
const TWO_31: f64 = 2_147_483_648.0;
const TWO_32: f64 = 4_294_967_296.0;

/// A sample value's two fixed-point terms and whether either saturated: trunc(v · 2^64) for the
/// sum, and q²·2^-24 truncated, with q = trunc(v · 2^32), for the sum of squares (v² at 2^-40,
/// from v at 2^-32: a square exact to the last bit for |v| ≥ 2^-9 and to 2^-32·2|v| below).
///
/// For |v| < 2^31 (radiance up to 2.1e9) this is one hardware conversion and one 64×64-bit
/// product: below 1/2, v · 2^64 fits an i64 and q is its top bits; from 1/2 on, v has no bits
/// below 2^-32 (an f32 has 24), so v · 2^64 = q · 2^32 exactly. Beyond 2^31 the terms are the
/// exact f64 products, truncated.
#[inline]
fn fixed(v: f32) -> (i128, i128, bool) {
    const _: () = assert!(SUM_BITS == 64 && SQ_BITS == 40);
    let a = (v as f64).abs();
    let (sum, sq, saturated) = if a < TWO_31 {
        let small = a < 0.5;
        let t = (a * if small { SUM_SCALE } else { TWO_32 }) as i64;
        let (sum, q) = if small { (i128::from(t), t >> 32) } else { (i128::from(t) << 32, t) };
        (sum, (i128::from(q) * i128::from(q)) >> 24, false)
    } else {
        let q = a * a * (1.0 / 16_777_216.0);
        let (sum_ok, sq_ok) = (a < TWO_63, q < TWO_63);
        let sum = if sum_ok { times_two_64(a) } else { i128::MAX };
        let sq = if sq_ok { times_two_64(q) } else { i128::MAX };
        (sum, sq, !(sum_ok && sq_ok))
    };
    let sum = match (v.is_sign_negative(), sum == i128::MAX) {
        (false, _) => sum,
        (true, false) => -sum,
        (true, true) => i128::MIN,
    };
    (sum, sq, saturated)
}

/// One pixel's exact sums and its sample count.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PixelSum {
    /// Σ trunc(v · 2^64) per channel.
    pub sum: [i128; 3],
    /// Σ trunc(v² · 2^40) per channel.
    pub sq: [i128; 3],
    /// Σ trunc(Y² · 2^40) of the samples' luminance Y = [`crate::luminance`] (as the channels' squares).
    pub lum_sq: i128,
    /// Samples added (per pixel, so that a render may stop pixels at different counts).
    pub count: u32,
    /// Samples whose camera ray hit a primitive: the alpha channel is hits / count.
    pub hits: u32,
}

impl PixelSum {
    /// Adds one finite sample; true when a value saturated.
    #[inline]
    pub fn add(&mut self, l: Rgb) -> bool {
        let terms = [fixed(l.x), fixed(l.y), fixed(l.z)];
        let y = fixed(crate::luminance(l));
        let mut sum = self.sum;
        let mut sq = self.sq;
        let (lum_sq, mut any) = self.lum_sq.overflowing_add(y.1);
        any |= y.2;
        for c in 0..3 {
            let (s, q, sat) = terms[c];
            let (x, a) = sum[c].overflowing_add(s);
            let (y, b) = sq[c].overflowing_add(q);
            (sum[c], sq[c]) = (x, y);
            any |= sat | a | b;
        }
        if any {
            return self.add_saturating(terms, y.1);
        }
        (self.sum, self.sq, self.lum_sq) = (sum, sq, lum_sq);
        self.count += 1;
        false
    }

    /// [`PixelSum::add`] when a term or a total saturated: totals stick at the end they ran past.
    #[cold]
    fn add_saturating(&mut self, terms: [(i128, i128, bool); 3], lum_sq: i128) -> bool {
        for (c, (s, q, _)) in terms.into_iter().enumerate() {
            let (sum, a) = self.sum[c].overflowing_add(s);
            let (sq, b) = self.sq[c].overflowing_add(q);
            self.sum[c] = if a { saturate(self.sum[c]) } else { sum };
            self.sq[c] = if b { i128::MAX } else { sq };
        }
        self.lum_sq = self.lum_sq.checked_add(lum_sq).unwrap_or(i128::MAX);
        self.count += 1;
        true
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
        let (lum_sq, c) = self.lum_sq.overflowing_add(o.lum_sq);
        self.lum_sq = if c { i128::MAX } else { lum_sq };
        self.count = self.count.saturating_add(o.count);
        self.hits = self.hits.saturating_add(o.hits);
        saturated | c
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

impl PixelSum {
    /// The mean luminance of the samples: Y of the channel means (Y is linear).
    pub fn luminance_mean(&self) -> f64 {
        let m = self.mean();
        0.2126 * m[0] + 0.7152 * m[1] + 0.0722 * m[2]
    }

    /// The variance of the mean luminance, (Σ Y² − n·Ȳ²) / (n − 1) / n (0 below 2 samples).
    pub fn luminance_variance_of_mean(&self) -> f64 {
        if self.count < 2 {
            return 0.0;
        }
        let n = self.count as f64;
        let mean = self.luminance_mean();
        ((self.lum_sq as f64 / SQ_SCALE - n * mean * mean) / (n - 1.0)).max(0.0) / n
    }

    /// The standard error of the mean luminance relative to max(Ȳ, `floor`): what
    /// `--noise-threshold` compares against its T (a floor > 0 keeps near-black pixels from
    /// needing endless samples).
    pub fn luminance_rel_error(&self, floor: f64) -> f64 {
        let scale = self.luminance_mean().max(floor);
        let se = self.luminance_variance_of_mean().sqrt();
        if scale > 0.0 {
            se / scale
        } else if se > 0.0 {
            f64::INFINITY
        } else {
            0.0
        }
    }
}

/// trunc(v · 2^64) as an i128 (the sum term of [`PixelSum::add`], for values with no sum of
/// squares: the AOVs); 0 for a non-finite v, the i128 range's end past it.
#[inline]
pub(crate) fn fixed_sum(v: f32) -> i128 {
    if !v.is_finite() {
        return 0;
    }
    let a = (v as f64).abs();
    let s = if a < TWO_63 { times_two_64(a) } else { i128::MAX };
    if v.is_sign_negative() {
        -s
    } else {
        s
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
    /// Row-major first-hit AOV sums, one per pixel when the render keeps them, else empty.
    pub aov: Vec<AovSum>,
    /// Samples (or merged pixels) some value of which saturated.
    pub saturated: u64,
}

impl Sums {
    /// Empty sums of a `width`×`height` image.
    pub fn new(width: u32, height: u32) -> Self {
        Sums {
            width,
            height,
            pixels: vec![PixelSum::default(); width as usize * height as usize],
            aov: Vec::new(),
            saturated: 0,
        }
    }

    /// Empty sums that keep first-hit AOV sums too ([`Sums::aov`]).
    pub fn with_aov(width: u32, height: u32) -> Self {
        let mut s = Sums::new(width, height);
        s.aov = vec![AovSum::default(); s.pixels.len()];
        s
    }

    /// Adds `other` (same size, samples of other indices) pixel by pixel.
    pub fn merge(&mut self, other: &Sums) {
        debug_assert_eq!((self.width, self.height), (other.width, other.height));
        self.saturated += other.saturated;
        for (a, b) in self.pixels.iter_mut().zip(&other.pixels) {
            self.saturated += a.merge(b) as u64;
        }
        for (a, b) in self.aov.iter_mut().zip(&other.aov) {
            a.merge(b);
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

    /// The most samples of any pixel (the count of all of them, unless adaptive).
    pub fn max_count(&self) -> u32 {
        self.pixels.iter().map(|p| p.count).max().unwrap_or(0)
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

    /// The definition, in f64 (exact products; `as` truncates and saturates at the i128 range):
    /// trunc(v · 2^64), and trunc(trunc(v · 2^32)² · 2^-24).
    fn by_f64(v: f32) -> (i128, i128) {
        let v = v as f64;
        let q = (v * TWO_32).trunc();
        ((v * SUM_SCALE) as i128, (q * q / 16_777_216.0) as i128)
    }

    #[test]
    fn mantissa_arithmetic_equals_the_f64_definition() {
        let mut r = XorShift64::new(11);
        let mut checked = 0;
        for _ in 0..200_000 {
            let v = f32::from_bits(r.next_u64() as u32);
            if !v.is_finite() {
                continue;
            }
            let (s, q, sat) = fixed(v);
            let (s0, q0) = by_f64(v);
            let limit = 1.701_411_834_604_692_3e38;
            let qq = ((v as f64) * TWO_32).trunc();
            let sat0 = ((v as f64) * SUM_SCALE).abs() >= limit || qq * qq / 16_777_216.0 >= limit;
            assert_eq!(sat, sat0, "{v:e}");
            if !sat {
                assert_eq!((s, q), (s0, q0), "{v:e}");
                checked += 1;
            }
        }
        assert!(checked > 100_000, "only {checked} values in range");
        // Radiance-like values, 2^-50 to 2^40, both signs: the fast path and its edges.
        for i in 0..100_000u32 {
            let m = (r.next_u64() as u32) & 0x7f_ffff;
            let e = 77 + i % 91;
            let v = f32::from_bits(((i & 1) << 31) | (e << 23) | m);
            let (s, q, sat) = fixed(v);
            assert!(!sat && (s, q) == by_f64(v), "{v:e}");
        }
        for v in [0.0, -0.0, 1.0, -1.0, f32::MIN_POSITIVE, 1e-45, 2f32.powi(-41), 3.0e12, 1.3e13, 8e18, 9.3e18] {
            let (s, q, sat) = fixed(v);
            if !sat {
                assert_eq!((s, q), by_f64(v), "{v:e}");
            }
        }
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
