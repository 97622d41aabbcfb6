//! Sampling (temporary minimal version; replaced by the sampling branch).

use glam::{Vec2, Vec3};
use rand_core::{RngCore, SeedableRng};

/// Orthonormal frame.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    /// Tangent.
    pub s: Vec3,
    /// Bitangent.
    pub t: Vec3,
    /// Normal.
    pub n: Vec3,
}

impl Frame {
    /// Duff et al. 2017.
    pub fn from_z(n: Vec3) -> Frame {
        let sign = 1f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Frame { s, t, n }
    }
    /// World to local.
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }
    /// Local to world.
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}

/// Sample generator interface.
pub trait Sampler {
    /// Start.
    fn start(&mut self, pixel: u32, sample_index: u32);
    /// 1D.
    fn next_1d(&mut self) -> f32;
    /// 2D.
    fn next_2d(&mut self) -> Vec2;
}

/// Kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SamplerKind {
    /// PCG.
    Random,
}

impl std::str::FromStr for SamplerKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "random" | "sobol" => Ok(SamplerKind::Random),
            _ => Err(format!("unknown sampler {s}")),
        }
    }
}

impl SamplerKind {
    /// Name.
    pub fn name(&self) -> &'static str {
        "random"
    }
}

/// Per-pixel sampler.
pub struct PixelSampler {
    seed: u64,
    rng: rand_pcg::Pcg32,
}

impl PixelSampler {
    /// New.
    pub fn new(_kind: SamplerKind, seed: u64, _spp: u32, _scramble: bool) -> Self {
        PixelSampler { seed, rng: rand_pcg::Pcg32::seed_from_u64(seed) }
    }
}

impl Sampler for PixelSampler {
    fn start(&mut self, pixel: u32, sample_index: u32) {
        self.rng = rand_pcg::Pcg32::new(self.seed ^ ((pixel as u64) << 32 | sample_index as u64), 0xa02bdbf7bb3c0a7);
    }
    fn next_1d(&mut self) -> f32 {
        (self.rng.next_u32() >> 8) as f32 * (1.0 / 16777216.0)
    }
    fn next_2d(&mut self) -> Vec2 {
        Vec2::new(self.next_1d(), self.next_1d())
    }
}
