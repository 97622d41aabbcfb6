//! Per-pixel sample generators: independent random (PCG32), jittered stratified, N-rooks
//! (Latin hypercube), scrambled Halton and Owen-scrambled Sobol'.
//!
//! Every value is a pure function of (kind, seed, spp, scramble, pixel, sample index,
//! dimension): a [`PixelSampler`] holds no history across pixels, so images do not depend on
//! the order in which threads visit pixels.

use super::distribution::ONE_MINUS_EPSILON;
use glam::Vec2;
use rand_core::RngCore;
use rand_pcg::Pcg32;

/// A source of uniform variates in [0,1) for one pixel sample at a time; dimensions are
/// consumed in order (next_1d takes one, next_2d two) from 0 after each `start`.
pub trait Sampler {
    /// Begin sample `sample_index` of `pixel`: the dimension counter returns to 0.
    fn start(&mut self, pixel: u32, sample_index: u32);
    /// The next dimension, in [0,1).
    fn next_1d(&mut self) -> f32;
    /// The next two dimensions as a point of [0,1)², stratified jointly where the kind allows.
    fn next_2d(&mut self) -> Vec2;
}

/// The sample generators of `--sampler`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum SamplerKind {
    /// Independent uniforms from PCG32 seeded by a hash of (seed, pixel, sample index).
    Random,
    /// Jittered nx×ny strata per 2D pair (nx·ny = spp), strata order permuted per dimension.
    Stratified,
    /// Latin hypercube: each axis of a pair permutes its own spp strata.
    #[value(name = "nrooks")]
    NRooks,
    /// Radical inverse in the d-th prime base, random-digit scrambled per pixel.
    Halton,
    /// Owen-scrambled Sobol' (`sobol_burley`), seeded per pixel.
    #[default]
    Sobol,
}

crate::choice::named_choice!(SamplerKind, "sampler");

impl SamplerKind {
    /// Every kind, in the order of the command line's help.
    pub fn all() -> &'static [SamplerKind] {
        <SamplerKind as clap::ValueEnum>::value_variants()
    }
}

/// SplitMix64's finaliser: a bijective 64-bit mix with full avalanche.
#[inline]
pub fn mix64(mut x: u64) -> u64 {
    x ^= x >> 30;
    x = x.wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x ^= x >> 27;
    x = x.wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// Order-dependent hash of two words: mix64(a ⊕ mix64(b + φ·2⁶⁴)).
#[inline]
pub fn hash2(a: u64, b: u64) -> u64 {
    mix64(a ^ mix64(b.wrapping_add(0x9e37_79b9_7f4a_7c15)))
}

/// Hash of three words, hash2(hash2(a, b), c).
#[inline]
pub fn hash3(a: u64, b: u64, c: u64) -> u64 {
    hash2(hash2(a, b), c)
}

/// The top 24 bits of h as a uniform in [0,1) (exact in f32).
#[inline]
pub fn hash_to_unit(h: u64) -> f32 {
    (h >> 40) as f32 * (1.0 / 16_777_216.0)
}

/// Kensler's hash-based permutation ("Correlated Multi-Jittered Sampling", 2013): the image
/// of i under a pseudo-random permutation of 0..l chosen by p (cycle-walking within the next
/// power of two).
pub fn permute(i: u32, l: u32, p: u32) -> u32 {
    if l <= 1 {
        return 0;
    }
    let mut w = l - 1;
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    let mut i = i;
    loop {
        i ^= p;
        i = i.wrapping_mul(0xe170_893d);
        i ^= p >> 16;
        i ^= (i & w) >> 4;
        i ^= p >> 8;
        i = i.wrapping_mul(0x0929_eb3f);
        i ^= p >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | p >> 27);
        i = i.wrapping_mul(0x6935_fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dc_b303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e50_1cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860_a3df);
        i &= w;
        i ^= i >> 5;
        if i < l {
            break;
        }
    }
    ((i as u64 + p as u64) % l as u64) as u32
}

const fn first_primes<const N: usize>() -> [u32; N] {
    let mut out = [0u32; N];
    let mut count = 0;
    let mut c = 2u32;
    while count < N {
        let mut d = 2;
        let mut prime = true;
        while d * d <= c {
            if c.is_multiple_of(d) {
                prime = false;
                break;
            }
            d += 1;
        }
        if prime {
            out[count] = c;
            count += 1;
        }
        c += 1;
    }
    out
}

/// Bases of the Halton dimensions: dimension d uses `PRIMES[d]`; beyond, hashed random values.
pub const PRIMES: [u32; 128] = first_primes::<128>();

/// Radical inverse of `a` in `base` with digit j permuted by Kensler's permute seeded by
/// (seed, j) — Matoušek's random digit scrambling; digits continue past the index's own
/// (permuted zeros) until they no longer change an f32.
pub fn scrambled_radical_inverse(base: u32, mut a: u64, seed: u64) -> f32 {
    let b = base as u64;
    let inv_base = 1.0 / base as f64;
    let mut inv_base_m = 1.0f64;
    let mut reversed = 0u64;
    let mut j = 0u64;
    // 2⁻²⁷ is below the f32 resolution of [0,1); reversed < base^k stays far below 2⁶⁴.
    while inv_base_m > 1.0 / 134_217_728.0 {
        let next = a / b;
        let digit = (a - next * b) as u32;
        let p = (hash2(seed, j) >> 32) as u32;
        reversed = reversed * b + permute(digit, base, p) as u64;
        inv_base_m *= inv_base;
        a = next;
        j += 1;
    }
    ((reversed as f64 * inv_base_m) as f32).min(ONE_MINUS_EPSILON)
}

/// Plain radical inverse Φ_b(a) = Σ digitⱼ b^−(j+1).
pub fn radical_inverse(base: u32, mut a: u64) -> f32 {
    let b = base as u64;
    let inv_base = 1.0 / base as f64;
    let mut inv_base_m = 1.0f64;
    let mut reversed = 0u64;
    while a > 0 {
        let next = a / b;
        reversed = reversed * b + (a - next * b);
        inv_base_m *= inv_base;
        a = next;
    }
    ((reversed as f64 * inv_base_m) as f32).min(ONE_MINUS_EPSILON)
}

/// Most square factorisation spp = nx·ny with nx ≤ ny (1×p for a prime p).
pub fn strata_2d(spp: u32) -> (u32, u32) {
    let spp = spp.max(1);
    let mut nx = (spp as f64).sqrt() as u32;
    while nx > 1 && !spp.is_multiple_of(nx) {
        nx -= 1;
    }
    let nx = nx.max(1);
    (nx, spp / nx)
}

/// A [`Sampler`] for one rendering thread, reused across pixels: `start` costs a few hashes
/// and no allocation, and the value of dimension d is a pure function of
/// (kind, seed, spp, scramble, pixel, sample index, d).
#[derive(Clone, Debug)]
pub struct PixelSampler {
    kind: SamplerKind,
    seed: u64,
    spp: u32,
    scramble: bool,
    nx: u32,
    ny: u32,
    key: u64,
    index: u32,
    dim: u32,
    rng: Pcg32,
    /// Sobol' values of dimension set `sobol_set − 1` (0: none yet); sobol_burley computes four
    /// dimensions at once for the cost of about one.
    sobol_set: u32,
    sobol_cache: [f32; 4],
}

/// Stands in for the pixel in the key when scrambling is off: not a valid u32 pixel, so no
/// scrambled pixel shares it.
const UNSCRAMBLED: u64 = 1 << 40;

impl PixelSampler {
    /// A sampler of `kind` for `spp` samples per pixel (0 is taken as 1); `scramble = false`
    /// gives every pixel the same sample set (still a function of `seed`).
    pub fn new(kind: SamplerKind, seed: u64, spp: u32, scramble: bool) -> Self {
        let spp = spp.max(1);
        let (nx, ny) = strata_2d(spp);
        let mut s = PixelSampler {
            kind,
            seed,
            spp,
            scramble,
            nx,
            ny,
            key: 0,
            index: 0,
            dim: 0,
            rng: Pcg32::new(0, 0),
            sobol_set: 0,
            sobol_cache: [0.0; 4],
        };
        s.start(0, 0);
        s
    }

    /// The generator kind.
    pub fn kind(&self) -> SamplerKind {
        self.kind
    }

    /// Samples per pixel the strata are built for.
    pub fn spp(&self) -> u32 {
        self.spp
    }

    /// Dimensions consumed since `start`.
    pub fn dimension(&self) -> u32 {
        self.dim
    }

    /// Hashed uniform for dimension d (used where a sequence runs out of dimensions/indices).
    #[inline]
    fn hashed(&self, d: u32, salt: u64) -> f32 {
        hash_to_unit(hash3(self.key ^ salt, self.index as u64, d as u64))
    }

    /// Stratum of the current sample among spp for dimension tag `tag`: permuted per (pixel,
    /// dimension, pass) so that dimensions are decorrelated; sample indices ≥ spp start a new
    /// pass with a new permutation.
    #[inline]
    fn stratum(&self, tag: u64) -> u32 {
        let pass = (self.index / self.spp) as u64;
        let h = hash3(self.key, tag, pass);
        permute(self.index % self.spp, self.spp, (h >> 32) as u32)
    }

    #[inline]
    fn jitter2(&self, d: u32) -> (f32, f32) {
        let h = hash3(self.key ^ 0x6a09_e667_f3bc_c908, self.index as u64, d as u64);
        (hash_to_unit(h), hash_to_unit(h << 24))
    }

    #[inline]
    fn pcg_unit(&mut self) -> f32 {
        (self.rng.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    #[inline]
    fn halton(&self, d: u32) -> f32 {
        match PRIMES.get(d as usize) {
            Some(&base) => scrambled_radical_inverse(base, self.index as u64, hash2(self.key, d as u64)),
            None => self.hashed(d, 0x4a1d),
        }
    }

    #[inline]
    fn sobol(&mut self, d: u32) -> f32 {
        if d < sobol_burley::NUM_DIMENSIONS && self.index < (1 << 16) {
            // Identical to sobol_burley::sample(index, d, seed), four dimensions at a time.
            if self.sobol_set != d / 4 + 1 {
                let seed = (self.key ^ (self.key >> 32)) as u32;
                self.sobol_cache = sobol_burley::sample_4d(self.index, d / 4, seed);
                self.sobol_set = d / 4 + 1;
            }
            self.sobol_cache[(d % 4) as usize].min(ONE_MINUS_EPSILON)
        } else {
            self.hashed(d, 0x50b0)
        }
    }
}

#[inline]
fn cell(stratum: u32, jitter: f32, n: u32) -> f32 {
    (((stratum as f64 + jitter as f64) / n as f64) as f32).min(ONE_MINUS_EPSILON)
}

impl Sampler for PixelSampler {
    fn start(&mut self, pixel: u32, sample_index: u32) {
        self.index = sample_index;
        self.dim = 0;
        self.sobol_set = 0;
        let p = if self.scramble { pixel as u64 } else { UNSCRAMBLED };
        self.key = hash2(self.seed, p);
        if self.kind == SamplerKind::Random {
            let h = hash2(self.key, sample_index as u64);
            self.rng = Pcg32::new(h, mix64(h ^ 0xda94_2042_e4dd_58b5));
        }
    }

    fn next_1d(&mut self) -> f32 {
        let d = self.dim;
        self.dim += 1;
        match self.kind {
            SamplerKind::Random => self.pcg_unit(),
            SamplerKind::Stratified | SamplerKind::NRooks => {
                let s = self.stratum(d as u64);
                cell(s, self.jitter2(d).0, self.spp)
            }
            SamplerKind::Halton => self.halton(d),
            SamplerKind::Sobol => self.sobol(d),
        }
    }

    fn next_2d(&mut self) -> Vec2 {
        let d = self.dim;
        self.dim += 2;
        match self.kind {
            SamplerKind::Random => {
                let x = self.pcg_unit();
                Vec2::new(x, self.pcg_unit())
            }
            SamplerKind::Stratified => {
                let s = self.stratum(d as u64);
                let (jx, jy) = self.jitter2(d);
                Vec2::new(cell(s % self.nx, jx, self.nx), cell(s / self.nx, jy, self.ny))
            }
            SamplerKind::NRooks => {
                // Two independent permutations of the spp strata, one per axis.
                let sx = self.stratum(d as u64);
                let sy = self.stratum(d as u64 | 1 << 40);
                let (jx, jy) = self.jitter2(d);
                Vec2::new(cell(sx, jx, self.spp), cell(sy, jy, self.spp))
            }
            SamplerKind::Halton => Vec2::new(self.halton(d), self.halton(d + 1)),
            SamplerKind::Sobol => Vec2::new(self.sobol(d), self.sobol(d + 1)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_errors_list_names() {
        for &k in SamplerKind::all() {
            assert_eq!(k.name().parse::<SamplerKind>().unwrap(), k);
        }
        let e = "owen".parse::<SamplerKind>().unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("owen") && msg.contains("random|stratified".replace('|', ", ").as_str()));
        assert!(msg.contains("halton") && msg.contains("sobol") && msg.contains("nrooks"));
        assert!(matches!(e, crate::error::Error::Input(_)));
    }

    #[test]
    fn permute_is_a_permutation() {
        for l in [1u32, 2, 3, 7, 16, 17, 100, 1000] {
            for p in [0u32, 1, 0xdead_beef, 12345] {
                let mut seen = vec![false; l as usize];
                for i in 0..l {
                    let j = permute(i, l, p);
                    assert!(j < l && !seen[j as usize], "l={l} p={p}");
                    seen[j as usize] = true;
                }
            }
        }
    }

    #[test]
    fn strata_are_as_square_as_possible() {
        assert_eq!(strata_2d(16), (4, 4));
        assert_eq!(strata_2d(32), (4, 8));
        assert_eq!(strata_2d(13), (1, 13));
        assert_eq!(strata_2d(0), (1, 1));
        assert_eq!(strata_2d(1000), (25, 40));
    }

    #[test]
    fn radical_inverse_values() {
        assert_eq!(radical_inverse(2, 1), 0.5);
        assert_eq!(radical_inverse(2, 6), 0.375);
        // 5 = 12₃: digits 2, 1 → 2/3 + 1/9.
        assert!((radical_inverse(3, 5) - (2.0 / 3.0 + 1.0 / 9.0)).abs() < 1e-7);
    }

    #[test]
    fn every_kind_stratifies_where_it_should_and_stays_in_range() {
        let spp = 64;
        for &kind in SamplerKind::all() {
            let mut s = PixelSampler::new(kind, 3, spp, true);
            let mut first = vec![0u32; spp as usize];
            let mut base2 = vec![0u32; spp as usize];
            let mut pair = vec![0u32; 64];
            for i in 0..spp {
                s.start(77, i);
                let p = s.next_2d();
                let x = s.next_1d();
                for _ in 0..60 {
                    let v = s.next_1d();
                    assert!((0.0..1.0).contains(&v), "{kind}");
                    let q = s.next_2d();
                    assert!((0.0..1.0).contains(&q.x) && (0.0..1.0).contains(&q.y));
                }
                assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&p.x));
                first[(x * spp as f32) as usize] += 1;
                base2[(p.x * spp as f32) as usize] += 1;
                pair[(p.x * 8.0) as usize + 8 * (p.y * 8.0) as usize] += 1;
            }
            // 1D strata: one sample in each of 64 intervals; 2D: one per 8×8 cell. Halton's
            // bases 3 and 5 do not divide 64, so only its base-2 axis is checked; jittered 8×8 strata
            // stratify each axis only in 8.
            use SamplerKind::*;
            if matches!(kind, Stratified | NRooks | Sobol) {
                assert!(first.iter().all(|&c| c == 1), "{kind} 1D {first:?}");
            }
            if matches!(kind, NRooks | Halton | Sobol) {
                assert!(base2.iter().all(|&c| c == 1), "{kind} 1D {base2:?}");
            }
            if matches!(kind, Stratified | Sobol) {
                assert!(pair.iter().all(|&c| c == 1), "{kind} 2D {pair:?}");
            }
        }
    }
}
