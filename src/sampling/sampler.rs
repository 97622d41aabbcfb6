//! Per-pixel sample generators: independent random (PCG32), jittered stratified, N-rooks
//! (Latin hypercube), scrambled Halton and Owen-scrambled Sobol'.
//!
//! Every value is a pure function of (kind, seed, spp, scramble, pixel, sample index,
//! dimension): a [`PixelSampler`] holds no history across pixels, so images do not depend on
//! the order in which threads visit pixels.

use super::distribution::ONE_MINUS_EPSILON;
use super::hash::{hash2, hash3, hash_to_unit, mix64, permute};
use super::radical_inverse::{scrambled_radical_inverse, PRIMES};
use super::sobol;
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
    /// Owen-scrambled Sobol' (`sobol_burley`), seeded per pixel and per set of four dimensions.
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

/// What every pixel sample of a render shares: the kind, seed, spp, scrambling and strata.
/// With a [`SampleState`] per pixel sample it gives the values of that sample's dimensions, so
/// that a batch of paths keeps 32 bytes of sampler state per path ([`PixelSampler`] bundles one
/// of each for a caller that walks one sample at a time).
#[derive(Clone, Copy, Debug)]
pub struct Sequence {
    kind: SamplerKind,
    seed: u64,
    spp: u32,
    scramble: bool,
    nx: u32,
    ny: u32,
}

/// Where one pixel sample stands in its sequence: its pixel key, sample index, the next
/// dimension and (for `random`) its PCG32 stream. Every value is a pure function of
/// (sequence, pixel, sample index, dimension).
#[derive(Clone, Debug)]
pub struct SampleState {
    key: u64,
    index: u32,
    dim: u32,
    rng: Pcg32,
}

/// Stands in for the pixel in the key when scrambling is off: not a valid u32 pixel, so no
/// scrambled pixel shares it.
const UNSCRAMBLED: u64 = 1 << 40;

/// Salt of [`Sequence::decision`]'s hash, apart from every dimension's.
const DECISION_SALT: u64 = 0x5275_7373_6961_6e52;

/// Salt of [`Sequence::extra_2d`]'s hash, apart from every dimension's and the decisions'.
const EXTRA_SALT: u64 = 0x4361_6e64_6964_6174;

impl Sequence {
    /// The sequence of `kind` for `spp` samples per pixel (0 is taken as 1); `scramble = false`
    /// gives every pixel the same sample set (still a function of `seed`).
    pub fn new(kind: SamplerKind, seed: u64, spp: u32, scramble: bool) -> Self {
        let spp = spp.max(1);
        let (nx, ny) = strata_2d(spp);
        Sequence { kind, seed, spp, scramble, nx, ny }
    }

    /// The generator kind.
    pub fn kind(&self) -> SamplerKind {
        self.kind
    }

    /// Samples per pixel the strata are built for.
    pub fn spp(&self) -> u32 {
        self.spp
    }

    /// Sample `sample_index` of `pixel`, at dimension 0.
    #[inline]
    pub fn start(&self, pixel: u32, sample_index: u32) -> SampleState {
        self.start_keyed(self.key(pixel), sample_index)
    }

    /// [`Sequence::start`] of every (pixel, sample index) in turn, appended to `out`; a run of
    /// one pixel's samples hashes its key once.
    pub fn start_many(&self, samples: impl Iterator<Item = (u32, u32)>, out: &mut Vec<SampleState>) {
        let mut last = None;
        out.extend(samples.map(|(pixel, index)| {
            let key = match last {
                Some((p, key)) if p == pixel => key,
                _ => {
                    let key = self.key(pixel);
                    last = Some((pixel, key));
                    key
                }
            };
            self.start_keyed(key, index)
        }));
    }

    /// The key of `pixel`'s samples: every value they draw is hashed from it.
    #[inline]
    fn key(&self, pixel: u32) -> u64 {
        hash2(self.seed, if self.scramble { pixel as u64 } else { UNSCRAMBLED })
    }

    /// Sample `sample_index` of the pixel whose key is `key`, at dimension 0.
    #[inline]
    fn start_keyed(&self, key: u64, sample_index: u32) -> SampleState {
        let rng = if self.kind == SamplerKind::Random {
            let h = hash2(key, sample_index as u64);
            Pcg32::new(h, mix64(h ^ 0xda94_2042_e4dd_58b5))
        } else {
            Pcg32::new(0, 0)
        };
        SampleState { key, index: sample_index, dim: 0, rng }
    }

    /// Hashed uniform for dimension d (used where a sequence runs out of dimensions/indices).
    #[inline]
    fn hashed(&self, s: &SampleState, d: u32, salt: u64) -> f32 {
        hash_to_unit(hash3(s.key ^ salt, s.index as u64, d as u64))
    }

    /// Stratum of the sample among spp for dimension tag `tag`: permuted per (pixel,
    /// dimension, pass) so that dimensions are decorrelated; sample indices ≥ spp start a new
    /// pass with a new permutation.
    #[inline]
    fn stratum(&self, s: &SampleState, tag: u64) -> u32 {
        let pass = (s.index / self.spp) as u64;
        let h = hash3(s.key, tag, pass);
        permute(s.index % self.spp, self.spp, (h >> 32) as u32)
    }

    #[inline]
    fn jitter2(&self, s: &SampleState, d: u32) -> (f32, f32) {
        let h = hash3(s.key ^ 0x6a09_e667_f3bc_c908, s.index as u64, d as u64);
        (hash_to_unit(h), hash_to_unit(h << 24))
    }

    #[inline]
    fn halton(&self, s: &SampleState, d: u32) -> f32 {
        match PRIMES.get(d as usize) {
            Some(&base) => scrambled_radical_inverse(base, s.index as u64, hash2(s.key, d as u64)),
            None => self.hashed(s, d, 0x4a1d),
        }
    }

    /// Whether sample `index` comes from the Sobol' table (else from a hash).
    #[inline]
    fn in_sobol_table(index: u32) -> bool {
        index < sobol::MAX_INDEX
    }

    /// Dimensions 4·set..4·set+3: Owen-scrambled Sobol' dimensions 0–3,
    /// `sobol_burley::sample_4d(index, 0, seed)` (clamped below 1), with a seed of the set's own
    /// (hashed from the pixel's key and `set`): each set an independently shuffled and
    /// scrambled copy, padded as pbrt-v4's padded Sobol' sampler pads its pairs. Why not Sobol'
    /// dimensions 4·set.. (the crate's other sets): their two-dimensional projections are
    /// poorer, and every bounce's light sample (4k, 4k+1) and BRDF sample (4k+2, 4k+3) is a 2D
    /// integrand; padding lowered the relative MSE of the peers' sphere_env 19–29 % at equal
    /// spp (16–256).
    #[inline]
    fn sobol_set(&self, s: &SampleState, set: u32) -> [f32; 4] {
        if Self::in_sobol_table(s.index) {
            Self::sobol_in_table(&Self::scrambles(s.key, set), s.index)
        } else {
            self.sobol_hashed(s, set)
        }
    }

    /// The scramble seeds of set `set` of the pixel whose key is `key` (see `sobol_set`).
    #[inline]
    fn scrambles(key: u64, set: u32) -> sobol::Scrambles {
        let h = hash2(key, set as u64);
        sobol::Scrambles::new((h ^ (h >> 32)) as u32)
    }

    /// `sobol_set` of a sample index the table covers, from its set's scramble seeds.
    #[inline]
    fn sobol_in_table(scrambles: &sobol::Scrambles, index: u32) -> [f32; 4] {
        scrambles.sample(index).map(|v| v.min(ONE_MINUS_EPSILON))
    }

    /// `sobol_set` past the table's indices: hashed values.
    #[inline]
    fn sobol_hashed(&self, s: &SampleState, set: u32) -> [f32; 4] {
        std::array::from_fn(|k| self.hashed(s, 4 * set + k as u32, 0x50b0))
    }

    #[inline]
    fn pcg_unit(s: &mut SampleState) -> f32 {
        (s.rng.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    /// The value of dimension `d` for the kinds that compute one dimension at a time.
    #[inline]
    fn value_1d(&self, s: &mut SampleState, d: u32) -> f32 {
        match self.kind {
            SamplerKind::Random => Self::pcg_unit(s),
            SamplerKind::Stratified | SamplerKind::NRooks => {
                let st = self.stratum(s, d as u64);
                cell(st, self.jitter2(s, d).0, self.spp)
            }
            SamplerKind::Halton => self.halton(s, d),
            SamplerKind::Sobol => self.sobol_set(s, d / 4)[(d % 4) as usize],
        }
    }

    /// The values of dimensions `d`, `d` + 1, stratified jointly where the kind allows.
    #[inline]
    fn value_2d(&self, s: &mut SampleState, d: u32) -> Vec2 {
        match self.kind {
            SamplerKind::Random => {
                let x = Self::pcg_unit(s);
                Vec2::new(x, Self::pcg_unit(s))
            }
            SamplerKind::Stratified => {
                let st = self.stratum(s, d as u64);
                let (jx, jy) = self.jitter2(s, d);
                Vec2::new(cell(st % self.nx, jx, self.nx), cell(st / self.nx, jy, self.ny))
            }
            SamplerKind::NRooks => {
                // Two independent permutations of the spp strata, one per axis.
                let sx = self.stratum(s, d as u64);
                let sy = self.stratum(s, d as u64 | 1 << 40);
                let (jx, jy) = self.jitter2(s, d);
                Vec2::new(cell(sx, jx, self.spp), cell(sy, jy, self.spp))
            }
            SamplerKind::Halton => Vec2::new(self.halton(s, d), self.halton(s, d + 1)),
            SamplerKind::Sobol => {
                let v = self.sobol_set(s, d / 4);
                let k = (d % 4) as usize;
                // A pair that straddles two sets (d ≡ 3 mod 4) takes its second value from the next.
                Vec2::new(v[k], if k < 3 { v[k + 1] } else { self.sobol_set(s, d / 4 + 1)[0] })
            }
        }
    }

    /// The next dimension, in [0,1).
    #[inline]
    pub fn next_1d(&self, s: &mut SampleState) -> f32 {
        let d = s.dim;
        s.dim += 1;
        self.value_1d(s, d)
    }

    /// The next two dimensions as a point of [0,1)², stratified jointly where the kind allows.
    #[inline]
    pub fn next_2d(&self, s: &mut SampleState) -> Vec2 {
        let d = s.dim;
        s.dim += 2;
        self.value_2d(s, d)
    }

    /// The next whole set of four dimensions, 4k..4k+3 with 4k the first multiple of 4 not
    /// below the dimension counter (the skipped ones are never used): for `sobol` one table
    /// lookup of the four at once; for the others two [`Sequence::next_2d`] pairs.
    #[inline]
    pub fn next_4d(&self, s: &mut SampleState) -> [f32; 4] {
        let d = s.dim.next_multiple_of(4);
        s.dim = d + 4;
        match self.kind {
            SamplerKind::Sobol => self.sobol_set(s, d / 4),
            _ => {
                let a = self.value_2d(s, d);
                let b = self.value_2d(s, d + 2);
                [a.x, a.y, b.x, b.y]
            }
        }
    }

    /// [`Sequence::next_4d`] of every state in turn, into `out`: the same values. Under
    /// `sobol`, a run of states of one pixel at one set of dimensions (a pixel's samples, which
    /// a batch keeps together) hashes the set's scramble seeds once instead of once a state.
    pub fn next_4d_many(&self, states: &mut [SampleState], out: &mut Vec<[f32; 4]>) {
        out.clear();
        if self.kind != SamplerKind::Sobol {
            out.extend(states.iter_mut().map(|s| self.next_4d(s)));
            return;
        }
        let mut last: Option<(u64, u32, sobol::Scrambles)> = None;
        out.extend(states.iter_mut().map(|s| {
            let d = s.dim.next_multiple_of(4);
            s.dim = d + 4;
            let set = d / 4;
            if !Self::in_sobol_table(s.index) {
                return self.sobol_hashed(s, set);
            }
            let scrambles = match last {
                Some((key, at, scrambles)) if key == s.key && at == set => scrambles,
                _ => {
                    let scrambles = Self::scrambles(s.key, set);
                    last = Some((s.key, set, scrambles));
                    scrambles
                }
            };
            Self::sobol_in_table(&scrambles, s.index)
        }));
    }

    /// A uniform in [0,1) for a decision outside the sequence's dimensions (Russian roulette),
    /// hashed from (pixel key, sample index, `tag`): independent of every dimension's value.
    #[inline]
    pub fn decision(&self, s: &SampleState, tag: u32) -> f32 {
        self.hashed(s, tag, DECISION_SALT)
    }
}

impl Sequence {
    /// Two uniforms in [0,1) outside the sequence's dimensions (resampling candidates), the top
    /// and the middle 24 bits of one hash of (pixel key, sample index, the state's next
    /// dimension, `tag`): independent of every dimension's value and of [`Sequence::decision`],
    /// and drawing them consumes no dimension.
    #[inline]
    pub fn extra_2d(&self, s: &SampleState, tag: u32) -> Vec2 {
        let h = hash3(s.key ^ EXTRA_SALT, s.index as u64, ((s.dim as u64) << 32) | tag as u64);
        Vec2::new(hash_to_unit(h), hash_to_unit(h << 24))
    }
}

impl SampleState {
    /// Dimensions consumed since the start.
    pub fn dimension(&self) -> u32 {
        self.dim
    }
}

/// A [`Sampler`] for one rendering thread, reused across pixels: `start` costs a few hashes
/// and no allocation, and the value of dimension d is a pure function of
/// (kind, seed, spp, scramble, pixel, sample index, d).
#[derive(Clone, Debug)]
pub struct PixelSampler {
    seq: Sequence,
    state: SampleState,
    /// Sobol' values of dimension set `sobol_set − 1` (0: none yet); sobol_burley computes four
    /// dimensions at once for the cost of about one.
    sobol_set: u32,
    sobol_cache: [f32; 4],
}

impl PixelSampler {
    /// A sampler of `kind` for `spp` samples per pixel (0 is taken as 1); `scramble = false`
    /// gives every pixel the same sample set (still a function of `seed`).
    pub fn new(kind: SamplerKind, seed: u64, spp: u32, scramble: bool) -> Self {
        let seq = Sequence::new(kind, seed, spp, scramble);
        PixelSampler { state: seq.start(0, 0), seq, sobol_set: 0, sobol_cache: [0.0; 4] }
    }

    /// The generator kind.
    pub fn kind(&self) -> SamplerKind {
        self.seq.kind
    }

    /// Samples per pixel the strata are built for.
    pub fn spp(&self) -> u32 {
        self.seq.spp
    }

    /// Dimensions consumed since `start`.
    pub fn dimension(&self) -> u32 {
        self.state.dim
    }

    /// The sequence it walks.
    pub fn sequence(&self) -> &Sequence {
        &self.seq
    }

    #[inline]
    fn sobol(&mut self, d: u32) -> f32 {
        if self.sobol_set != d / 4 + 1 {
            self.sobol_cache = self.seq.sobol_set(&self.state, d / 4);
            self.sobol_set = d / 4 + 1;
        }
        self.sobol_cache[(d % 4) as usize]
    }
}

#[inline]
fn cell(stratum: u32, jitter: f32, n: u32) -> f32 {
    (((stratum as f64 + jitter as f64) / n as f64) as f32).min(ONE_MINUS_EPSILON)
}

impl Sampler for PixelSampler {
    fn start(&mut self, pixel: u32, sample_index: u32) {
        self.state = self.seq.start(pixel, sample_index);
        self.sobol_set = 0;
    }

    fn next_1d(&mut self) -> f32 {
        if self.seq.kind == SamplerKind::Sobol {
            let d = self.state.dim;
            self.state.dim += 1;
            return self.sobol(d);
        }
        self.seq.next_1d(&mut self.state)
    }

    fn next_2d(&mut self) -> Vec2 {
        if self.seq.kind == SamplerKind::Sobol {
            let d = self.state.dim;
            self.state.dim += 2;
            return Vec2::new(self.sobol(d), self.sobol(d + 1));
        }
        self.seq.next_2d(&mut self.state)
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
    fn batches_of_states_draw_what_each_state_draws_alone() {
        // Runs of one pixel's samples (which share their hashes), pixels changing back and
        // forth, indices past the Sobol' table, and states a set ahead of the rest: every kind,
        // scrambled or not (unscrambled pixels share one key).
        let samples =
            [(5, 0), (5, 1), (5, 2), (6, 0), (5, 3), (5, 70_000), (5, 70_001), (1 << 20, 9), (1 << 20, 9), (0, 65_535)];
        for &kind in SamplerKind::all() {
            for scramble in [true, false] {
                let seq = Sequence::new(kind, 3, 16, scramble);
                let mut many = Vec::new();
                seq.start_many(samples.iter().copied(), &mut many);
                let mut one: Vec<SampleState> = samples.iter().map(|&(p, i)| seq.start(p, i)).collect();
                for k in [2, 7] {
                    seq.next_4d(&mut many[k]);
                    seq.next_4d(&mut one[k]);
                }
                let mut out = Vec::new();
                for _ in 0..3 {
                    seq.next_4d_many(&mut many, &mut out);
                    assert_eq!(out.len(), samples.len());
                    for ((s, got), m) in one.iter_mut().zip(&out).zip(&many) {
                        let want = seq.next_4d(s);
                        assert_eq!(got.map(f32::to_bits), want.map(f32::to_bits), "{kind}, scramble {scramble}");
                        assert_eq!(m.dimension(), s.dimension());
                        assert_eq!(seq.decision(m, 1).to_bits(), seq.decision(s, 1).to_bits());
                    }
                }
            }
        }
    }

    #[test]
    fn sets_of_four_are_the_dimensions_of_the_sequence() {
        // next_4d gives dimensions 4k..4k+3 (k the next whole set), the same values the
        // pair-at-a-time walk gives there, for every kind; the decision hash is apart from them.
        for &kind in SamplerKind::all() {
            let seq = Sequence::new(kind, 9, 16, true);
            let mut walk = PixelSampler::new(kind, 9, 16, true);
            for (pixel, index) in [(0u32, 0u32), (77, 5), (1 << 20, 15), (3, 70_000)] {
                let mut s = seq.start(pixel, index);
                seq.next_2d(&mut s);
                let a = seq.next_4d(&mut s);
                assert_eq!(s.dimension(), 8, "{kind}");
                let b = seq.next_4d(&mut s);
                walk.start(pixel, index);
                let all: Vec<f32> = (0..6).flat_map(|_| walk.next_2d().to_array()).collect();
                if kind != SamplerKind::Random {
                    // (random draws its stream in order, whatever dimension it is asked for)
                    assert_eq!(a[..], all[4..8], "{kind}");
                    assert_eq!(b[..], all[8..12], "{kind}");
                }
                assert!(a.iter().chain(&b).all(|v| (0.0..1.0).contains(v)), "{kind}");
                let r = seq.decision(&s, 3);
                assert!((0.0..1.0).contains(&r) && !all.contains(&r) && r != seq.decision(&s, 4), "{kind}");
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
