//! The path tracer: camera rays through jittered pixel points, BRDF-sampled continuation, direct
//! light from the environment map by importance sampling, and MIS between the two (SPEC section 5).
//!
//! In layers, each in its own file:
//! - `settings.rs`: what decides the image and what a render may spend, checked once;
//! - `strategy.rs`: every strategy and MIS question (which samples a hit draws, what an escape
//!   adds, how a light sample is weighted);
//! - `tiles.rs`: tiles, exact per-pixel sums, blocks and passes, the time budget, the threads;
//! - `path.rs`: the radiance of a batch of (pixel, sample) work items, one path each;
//! - `shading.rs`: a hit's position, normals, frame and BRDF;
//! - `rendered.rs`: ray counts and results.
//!
//! Every pixel's samples depend only on (seed, pixel, sample index), and their sums are exact
//! (fixed point), so the image is bit-identical for any thread count, block or pass schedule,
//! resume point or split into partial renders.

pub mod adaptive;
mod direct;
mod path;
mod rendered;
mod settings;
mod shading;
mod strategy;
mod tiles;

pub use adaptive::{Adaptive, AdaptiveSummary};
pub use path::{WorkItem, BYTES_PER_PATH};
pub use rendered::{Accumulated, Progressive, RayCounts, Rendered};
pub use settings::{
    all_cores, Budget, Settings, DEFAULT_EDGE_RAYS, DEFAULT_MAX_DEPTH, MAX_EDGE_RAYS, MAX_LIGHT_SAMPLES, MAX_PIXELS,
    PROGRESSIVE_STRATA,
};
pub use strategy::{Gathering, Heuristic, Strategy};
pub use tiles::{AfterBlock, BlockEnd, Flow, Progress, Work, BATCH, BLOCK, BLOCK_SECONDS, TILE};

use crate::accel::Accel;
use crate::env::Environment;
use crate::error::Result;
use crate::film::Sums;
use crate::scene::Scene;
use path::Paths;
use tiles::Tiles;

/// The path tracer over one scene, backend and environment, with its settings.
pub struct Integrator<'a> {
    paths: Paths<'a>,
    settings: Settings,
}

impl<'a> Integrator<'a> {
    /// An integrator for valid `settings` ([`Settings::validate`]); `env`/`mis` fall back to
    /// `bsdf` when the map has no sampling distribution.
    pub fn new(scene: &'a Scene, accel: &'a dyn Accel, env: &'a Environment, settings: Settings) -> Result<Self> {
        settings.validate()?;
        let gather = Gathering::new(settings.strategy, settings.heuristic, settings.compensate, env)
            .with_first_hit_samples(settings.light_samples);
        Ok(Integrator { paths: Paths::new(scene, accel, env, gather, settings.clone()), settings })
    }

    /// Turns camera-ray packets off or on (on by default where the backend has them); the image
    /// is the same either way.
    pub fn with_packets(mut self, on: bool) -> Self {
        self.paths.set_packets(on);
        self
    }

    /// The settings it renders with.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// True when the requested strategy could not be used (the map has no distribution).
    pub fn fell_back(&self) -> bool {
        self.paths.gathering().fell_back()
    }

    /// Renders within `budget`; `progress` is called after each tile (spp) or pass (time).
    pub fn run(&self, budget: Budget, progress: &(dyn Fn(Progress) + Sync)) -> Result<Progressive> {
        Tiles::new(&self.paths, &self.settings).render(budget, progress)
    }

    /// Adds `work`'s samples to `start` (or to empty sums), calling `after_block` between
    /// blocks (to checkpoint, or to stop); see [`Work`] and [`Flow`].
    pub fn run_from(
        &self,
        work: Work,
        start: Option<&Sums>,
        progress: &(dyn Fn(Progress) + Sync),
        after_block: &mut AfterBlock,
    ) -> Result<Accumulated> {
        Tiles::new(&self.paths, &self.settings).run(work, start, progress, after_block)
    }

    /// Renders `settings.spp` samples per pixel; `progress(done, total)` is called after each
    /// tile of each block (in tile-samples).
    pub fn render(&self, progress: &(dyn Fn(usize, usize) + Sync)) -> Result<Rendered> {
        let on_tile = |p: Progress| {
            if let Progress::Tiles { done, total, .. } = p {
                progress(done as usize, total as usize)
            }
        };
        Ok(self.run(Budget::Spp(self.settings.spp), &on_tile)?.rendered)
    }

    /// Renders progressively until `budget_s` seconds are spent (see [`Budget::Seconds`]);
    /// `progress(spp, elapsed_s)` is called after each pass.
    pub fn render_time(&self, budget_s: f64, progress: &(dyn Fn(u32, f64) + Sync)) -> Result<Progressive> {
        let on_pass = |p: Progress| {
            if let Progress::Pass { spp, elapsed } = p {
                progress(spp, elapsed)
            }
        };
        self.run(Budget::Seconds(budget_s), &on_pass)
    }
}
