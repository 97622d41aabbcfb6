//! What decides an image besides the scene and the environment, and what a render may spend:
//! built from the command line's typed options (or by hand) and checked here, once, for every
//! caller (`render`, `compare`, `bench`, tests).

use super::adaptive::Adaptive;
use super::strategy::{Heuristic, Strategy};
use crate::error::{Error, Result};
use crate::film::aov::Aovs;
use crate::sampling::SamplerKind;
use crate::scene::Camera;

/// The largest image, in pixels: pixel indices and sample counts then stay well inside u32, and the
/// film's exact sums (128 bytes a pixel in memory, 120 in a partial file; 160 more each with first-hit AOVs) inside 34 GiB.
pub const MAX_PIXELS: u64 = 1 << 28;

/// The most light samples a first hit may draw (`--light-samples`).
pub const MAX_LIGHT_SAMPLES: u32 = 64;

/// The most camera rays a path in a pixel on an emitter's edge may trace (`--edge-rays`).
pub const MAX_EDGE_RAYS: u32 = 64;

/// The default of `--edge-rays`.
pub const DEFAULT_EDGE_RAYS: u32 = 16;

/// The default of `--max-depth`.
pub const DEFAULT_MAX_DEPTH: u32 = 8;

/// Stratification size of `stratified` and `nrooks` in a progressive (`--time`) render: their
/// strata depend on the total sample count, which a time budget cannot know upfront, so every
/// pass of theirs is a whole number of complete 16-sample stratified sets.
pub const PROGRESSIVE_STRATA: u32 = 16;

/// Everything that decides the image besides the scene and the environment.
#[derive(Clone, Debug)]
pub struct Settings {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Samples per pixel (under a time budget: the stratification size, see [`Budget::strata`]).
    pub spp: u32,
    /// Maximum number of surface interactions on a path.
    pub max_depth: u32,
    /// Light-gathering strategy.
    pub strategy: Strategy,
    /// MIS heuristic (used by [`Strategy::Mis`]).
    pub heuristic: Heuristic,
    /// `mis` draws its light samples from the map's compensated distribution (max(0, Y − Ȳ)),
    /// not its luminance (`--no-mis-compensation` turns it off).
    pub compensate: bool,
    /// Light samples at the first surface hit (`--light-samples`; 1 at every later hit).
    pub light_samples: u32,
    /// `--edge-rays`: camera rays per path for the light seen directly in a pixel on an
    /// emitter's edge (1: only the path's own).
    pub edge_rays: u32,
    /// Sample generator.
    pub sampler: SamplerKind,
    /// Per-pixel decorrelation of the sample sequence.
    pub scramble: bool,
    /// Seed of every random stream.
    pub seed: u64,
    /// Worker threads (at least 1).
    pub threads: usize,
    /// The camera.
    pub camera: Camera,
    /// `--noise-threshold`: pixels stop sampling once below it (None: every pixel takes every sample).
    pub adaptive: Option<Adaptive>,
    /// `--transparent`: camera rays that escape add 0, not the map's radiance (R, G, B then
    /// premultiplied by the alpha channel); later bounces still see the map.
    pub transparent: bool,
    /// `--aov`: the AOV layers the image gets (first-hit sums are kept when one needs them).
    pub aov: Aovs,
    /// `--denoise`: keep the albedo and normal first-hit sums (the denoiser's guides) even when
    /// `aov` asks for no first-hit layer.
    pub denoise_guides: bool,
}

impl Settings {
    /// `width`×`height` at `spp` through `camera`, everything else the command line's defaults:
    /// depth 8, `mis` with the power heuristic and the compensated map distribution, scrambled
    /// `sobol`, seed 0, all cores, the map behind the geometry, no AOV.
    pub fn new(camera: Camera, width: u32, height: u32, spp: u32) -> Self {
        Settings {
            width,
            height,
            spp,
            max_depth: DEFAULT_MAX_DEPTH,
            strategy: Strategy::default(),
            heuristic: Heuristic::default(),
            compensate: true,
            light_samples: 1,
            edge_rays: DEFAULT_EDGE_RAYS,
            sampler: SamplerKind::default(),
            scramble: true,
            seed: 0,
            threads: all_cores(),
            camera,
            adaptive: None,
            transparent: false,
            aov: Aovs::NONE,
            denoise_guides: false,
        }
    }

    /// Whether the render keeps first-hit sums: a first-hit AOV layer or the denoiser's guides.
    pub fn first_hit_sums(&self) -> bool {
        self.aov.needs_sums() || self.denoise_guides
    }

    /// Refuses what no render can do, naming the flag: an empty or oversized image, no samples,
    /// no bounce, no thread.
    pub fn validate(&self) -> Result<()> {
        if self.width == 0 || self.height == 0 {
            return Err(Error::input("--width and --height must be at least 1"));
        }
        if u64::from(self.width) * u64::from(self.height) > MAX_PIXELS {
            return Err(Error::input(format!(
                "--width {} --height {}: at most {MAX_PIXELS} pixels (16384×16384)",
                self.width, self.height
            )));
        }
        if self.spp == 0 {
            return Err(Error::input("--spp 0: need at least one sample per pixel"));
        }
        if self.max_depth == 0 {
            return Err(Error::input("--max-depth 0: need at least one bounce"));
        }
        if !(1..=MAX_EDGE_RAYS).contains(&self.edge_rays) {
            return Err(Error::input(format!("--edge-rays {}: need 1 to {MAX_EDGE_RAYS}", self.edge_rays)));
        }
        if !(1..=MAX_LIGHT_SAMPLES).contains(&self.light_samples) {
            return Err(Error::input(format!("--light-samples {}: need 1 to {MAX_LIGHT_SAMPLES}", self.light_samples)));
        }
        if self.threads == 0 {
            return Err(Error::input("--threads 0: need at least one thread"));
        }
        if let Some(t) = self.adaptive.map(|a| a.threshold).filter(|t| !(t.is_finite() && *t > 0.0 && *t <= 1.0)) {
            return Err(Error::input(format!("--noise-threshold {t}: need a relative error in (0, 1]")));
        }
        Ok(())
    }
}

/// The number of cores (`--threads`' default), 1 when unknown.
pub fn all_cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// What a render may spend: a sample count per pixel, or seconds of progressive passes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Budget {
    /// `--spp N`: exactly N samples per pixel.
    Spp(u32),
    /// `--time SECONDS`: passes until the time is spent (at least one).
    Seconds(f64),
}

impl Budget {
    /// `--spp` unless `--time` is given, checked ([`Budget::validate`]).
    pub fn new(spp: u32, time: Option<f64>) -> Result<Self> {
        let budget = match time {
            Some(t) => Budget::Seconds(t),
            None => Budget::Spp(spp),
        };
        budget.validate()?;
        Ok(budget)
    }

    /// Refuses no samples and a time that is not a positive number of seconds.
    pub fn validate(self) -> Result<()> {
        match self {
            Budget::Spp(0) => Err(Error::input("--spp 0: need at least one sample per pixel")),
            Budget::Seconds(t) if !(t.is_finite() && t > 0.0) => {
                Err(Error::input(format!("--time {t}: need a positive number of seconds")))
            }
            _ => Ok(()),
        }
    }

    /// [`Settings::spp`] for this budget: the count itself, or under a time budget the
    /// stratification size `sampler` needs ([`PROGRESSIVE_STRATA`] or 1), since no count is fixed.
    pub fn strata(self, sampler: SamplerKind) -> u32 {
        match (self, sampler) {
            (Budget::Spp(n), _) => n,
            (Budget::Seconds(_), SamplerKind::Stratified | SamplerKind::NRooks) => PROGRESSIVE_STRATA,
            (Budget::Seconds(_), _) => 1,
        }
    }

    /// The time budget in seconds, if this is one.
    pub fn seconds(self) -> Option<f64> {
        match self {
            Budget::Seconds(t) => Some(t),
            Budget::Spp(_) => None,
        }
    }
}
