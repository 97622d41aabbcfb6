//! The tile layer: the only place that knows the order in which samples are accumulated, the
//! passes of a progressive render, its time budget and the thread pool.
//!
//! The image is cut into [`TILE`]-sided square tiles, gathered in a fixed order. A tile's work
//! is the sequence of (pixel, sample) items — pixels in row order, each pixel's samples in index
//! order — handed to the path layer (`Paths::radiance`) in batches, whose radiance
//! is added to per-pixel f64 sums in item order. So any split of a pixel's samples into passes,
//! and any thread count, gives the same bits.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use super::path::{Paths, WorkItem};
use super::rendered::{Progressive, RayCounts, Rendered};
use super::settings::{Budget, Settings};
use crate::accel::PACKET;
use crate::error::{Error, Result};
use crate::film::Film;
use crate::sampling::SamplerKind;
use crate::Rgb;

/// Side length of the square tiles the image is split into.
pub const TILE: u32 = 16;

/// Work items per call of the path layer: a whole number of camera packets, so that packets are
/// the same runs of [`PACKET`] consecutive items of a tile whatever the batch.
const BATCH: usize = 64 * PACKET;

/// How far a render has come, for a progress display.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Progress {
    /// An spp budget: `done` of `total` tiles finished.
    Tiles {
        /// Tiles finished.
        done: usize,
        /// All tiles.
        total: usize,
    },
    /// A time budget: a pass finished with `spp` samples per pixel after `elapsed` seconds.
    Pass {
        /// Samples per pixel so far.
        spp: u32,
        /// Seconds since the render started.
        elapsed: f64,
    },
}

/// Running per-pixel sums of one tile.
struct TileSums {
    tx: u32,
    ty: u32,
    /// Σ L per pixel and channel, pixels in row order within the tile.
    sum: Vec<[f64; 3]>,
    /// Σ L² per pixel and channel.
    sq: Vec<[f64; 3]>,
    rays: RayCounts,
    invalid: u64,
}

/// The image's tiles, the paths that fill them and the threads that run them.
pub(crate) struct Tiles<'a> {
    paths: &'a Paths<'a>,
    settings: &'a Settings,
}

impl<'a> Tiles<'a> {
    /// Tiles of `settings`' image, filled by `paths`.
    pub fn new(paths: &'a Paths<'a>, settings: &'a Settings) -> Self {
        Tiles { paths, settings }
    }

    /// Renders within `budget`; `progress` is called after each tile (spp budget) or pass (time).
    pub fn render(&self, budget: Budget, progress: &(dyn Fn(Progress) + Sync)) -> Result<Progressive> {
        budget.validate()?;
        match budget {
            Budget::Spp(n) => self.render_spp(n, progress),
            Budget::Seconds(t) => self.render_time(t, progress),
        }
    }

    /// Samples 0..n of every pixel, each tile in one go.
    fn render_spp(&self, n: u32, progress: &(dyn Fn(Progress) + Sync)) -> Result<Progressive> {
        let pool = self.pool()?;
        let mut tiles = self.tiles();
        let total = tiles.len();
        let done = AtomicUsize::new(0);
        let start = Instant::now();
        pool.install(|| {
            tiles.par_iter_mut().for_each(|t| {
                self.add_samples(t, 0, n);
                progress(Progress::Tiles { done: done.fetch_add(1, Ordering::Relaxed) + 1, total });
            })
        });
        Ok(Progressive { rendered: self.film_from_sums(&tiles, n, start.elapsed().as_secs_f64()), spp: n })
    }

    /// Renders progressively until `budget_s` seconds are spent and returns the image of the
    /// samples reached (at least one pass, so at least one sample per pixel).
    ///
    /// An image that reached N samples per pixel is bit-identical to a one-shot render of
    /// `spp = N` for the samplers whose values do not depend on the total count (random,
    /// halton, sobol). For stratified and nrooks the sampler is built for `settings.spp`
    /// samples and every pass is a multiple of it ([`Budget::strata`]). A pass that is
    /// predicted to end past the budget is not started.
    fn render_time(&self, budget_s: f64, progress: &(dyn Fn(Progress) + Sync)) -> Result<Progressive> {
        let s = self.settings;
        let unit = match s.sampler {
            SamplerKind::Stratified | SamplerKind::NRooks => s.spp.max(1),
            _ => 1,
        };
        let pool = self.pool()?;
        let mut tiles = self.tiles();
        let start = Instant::now();
        let mut spp = 0u32;
        let mut count = unit;
        loop {
            let t_pass = Instant::now();
            pool.install(|| tiles.par_iter_mut().for_each(|t| self.add_samples(t, spp, count)));
            spp += count;
            let pass_s = t_pass.elapsed().as_secs_f64();
            let elapsed = start.elapsed().as_secs_f64();
            progress(Progress::Pass { spp, elapsed });
            // The last pass's rate predicts the next one best (the first also pays for warm-up);
            // passes at most double the total so that the rate is re-measured often.
            let per_unit = pass_s / (count / unit) as f64;
            let affordable = ((budget_s - elapsed) / per_unit.max(1e-12)).floor();
            let units = affordable.min((spp / unit) as f64 * 2.0).min(((u32::MAX - spp) / unit) as f64);
            if units < 1.0 {
                break;
            }
            count = units as u32 * unit;
        }
        let seconds = start.elapsed().as_secs_f64();
        Ok(Progressive { rendered: self.film_from_sums(&tiles, spp, seconds), spp })
    }

    fn pool(&self) -> Result<rayon::ThreadPool> {
        rayon::ThreadPoolBuilder::new()
            .num_threads(self.settings.threads)
            .build()
            .map_err(|e| Error::internal(format!("cannot start worker threads: {e}")))
    }

    /// Empty running sums for every tile, in the fixed order the image is assembled in.
    fn tiles(&self) -> Vec<TileSums> {
        let s = self.settings;
        let (tiles_x, tiles_y) = (s.width.div_ceil(TILE), s.height.div_ceil(TILE));
        (0..tiles_y)
            .flat_map(|ty| (0..tiles_x).map(move |tx| (tx, ty)))
            .map(|(tx, ty)| {
                let n = ((TILE.min(s.width - tx * TILE)) * (TILE.min(s.height - ty * TILE))) as usize;
                TileSums {
                    tx,
                    ty,
                    sum: vec![[0.0; 3]; n],
                    sq: vec![[0.0; 3]; n],
                    rays: RayCounts::default(),
                    invalid: 0,
                }
            })
            .collect()
    }

    /// Adds samples `first..first + count` of every pixel of a tile to its running sums: the
    /// tile's items in order, in batches, through the path layer.
    fn add_samples(&self, t: &mut TileSums, first: u32, count: u32) {
        let tile_w = TILE.min(self.settings.width - t.tx * TILE);
        let per_pixel = count as usize;
        let total = t.sum.len() * per_pixel;
        let mut items = Vec::with_capacity(BATCH.min(total));
        let mut out = vec![Rgb::ZERO; BATCH.min(total)];
        for start in (0..total).step_by(BATCH) {
            let n = BATCH.min(total - start);
            items.clear();
            items.extend((start..start + n).map(|k| {
                let pixel = (k / per_pixel) as u32;
                WorkItem {
                    x: t.tx * TILE + pixel % tile_w,
                    y: t.ty * TILE + pixel / tile_w,
                    sample: first + (k % per_pixel) as u32,
                }
            }));
            self.paths.radiance(&items, &mut out[..n], &mut t.rays);
            for (k, &l) in (start..start + n).zip(&out[..n]) {
                let l = if l.is_finite() {
                    l
                } else {
                    t.invalid += 1;
                    Rgb::ZERO
                };
                let pixel = k / per_pixel;
                let (sum, sq) = (&mut t.sum[pixel], &mut t.sq[pixel]);
                for c in 0..3 {
                    sum[c] += l[c] as f64;
                    sq[c] += (l[c] as f64) * (l[c] as f64);
                }
            }
        }
    }

    /// The image of running sums of `spp` samples: means, and variances of the means s²/n.
    fn film_from_sums(&self, tiles: &[TileSums], spp: u32, seconds: f64) -> Rendered {
        let s = self.settings;
        let n = (s.width * s.height) as usize;
        let mut film =
            Film { width: s.width, height: s.height, pixels: vec![Rgb::ZERO; n], variance: vec![Rgb::ZERO; n] };
        let mut rays = RayCounts::default();
        let mut invalid = 0;
        let inv_n = 1.0 / spp as f64;
        for t in tiles {
            rays.add(&t.rays);
            invalid += t.invalid;
            let mut k = 0;
            for y in t.ty * TILE..((t.ty + 1) * TILE).min(s.height) {
                for x in t.tx * TILE..((t.tx + 1) * TILE).min(s.width) {
                    let (sum, sq) = (t.sum[k], t.sq[k]);
                    let mean = sum.map(|v| v * inv_n);
                    let var = if spp > 1 {
                        let n = spp as f64;
                        [0, 1, 2].map(|c| ((sq[c] - n * mean[c] * mean[c]) / (n - 1.0)).max(0.0) / n)
                    } else {
                        [0.0; 3]
                    };
                    // Radiances beyond ~1e19 square past f32's range: saturate rather than store inf.
                    let var = var.map(|v| v.min(f32::MAX as f64) as f32);
                    let i = (y * s.width + x) as usize;
                    film.pixels[i] = Rgb::new(mean[0] as f32, mean[1] as f32, mean[2] as f32);
                    film.variance[i] = Rgb::new(var[0], var[1], var[2]);
                    k += 1;
                }
            }
        }
        Rendered { film, rays, seconds, invalid_samples: invalid, fell_back: self.paths.gathering().fell_back() }
    }
}
