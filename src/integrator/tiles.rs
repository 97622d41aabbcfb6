//! The tile layer: the only place that knows the order in which samples are accumulated, the
//! blocks and passes of a render, its time budget and the thread pool.
//!
//! The image is cut into [`TILE`]-sided square tiles. A render is a sequence of blocks: a block
//! adds sample indices `next..next + count` to every pixel of every tile (tiles in parallel), and
//! between blocks the caller may checkpoint the sums or stop (a signal). A tile's work in a block
//! is the sequence of (pixel, sample) items — pixels in row order, each pixel's samples in index
//! order — handed to the path layer (`Paths::radiance`) in batches. Radiance goes into exact
//! fixed-point sums ([`crate::film::sums`]), which do not depend on the order or the split of
//! the samples, so blocks are sized by time alone: the image is the same bits for any block
//! sizes, thread count, `--time` pass schedule, resume point or partial split.
//!
//! Under `--noise-threshold` ([`super::adaptive`]) each tile keeps the list of its pixels still
//! sampling; the lists change only at the decision points, which blocks never cross, and are
//! computed from the exact sums alone, so the same holds of adaptive images.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use super::adaptive::Adaptive;
use super::path::{Paths, WorkItem};
use super::rendered::{Accumulated, Progressive, RayCounts};
use super::settings::{Budget, Settings};
use crate::accel::PACKET;
use crate::error::{Error, Result};
use crate::film::aov::{AovSum, FirstHit};
use crate::film::{PixelSum, Sums};
use crate::sampling::SamplerKind;
use crate::Rgb;

/// Side length of the square tiles the image is split into.
pub const TILE: u32 = 16;

/// Work items per call of the path layer: a whole number of camera packets, so that packets are
/// the same runs of [`PACKET`] consecutive items of a tile whatever the batch.
pub const BATCH: usize = 64 * PACKET;

/// The most samples per pixel in one block: 64 keeps a block of a small image short enough to
/// answer a signal at once and fills the path layer's batches ([`BATCH`] items are 4 samples
/// of a full 16×16 tile).
pub const BLOCK: u32 = 64;

/// A block is sized (from the last block's rate) to take about this long, so that a stop request
/// (SIGINT, or Slurm's SIGTERM with its 30 s grace) or a checkpoint waits for at most about a
/// second — or one sample of every pixel, on an image so large that one sample takes longer.
pub const BLOCK_SECONDS: f64 = 1.0;

/// How far a render has come, for a progress display.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Progress {
    /// A sample range: `done` of `total` tile-samples (a tile taking one more sample in every
    /// pixel) of this run; `spp` samples per pixel are complete.
    Tiles {
        /// Tile-samples finished.
        done: u64,
        /// All tile-samples of the range.
        total: u64,
        /// Samples per pixel done, on average over the image (those of a resumed checkpoint
        /// included), so that the count follows the bar within a block.
        spp: u32,
    },
    /// A time budget: a pass finished with `spp` samples per pixel after `elapsed` seconds.
    Pass {
        /// Samples per pixel so far.
        spp: u32,
        /// Seconds since the render started.
        elapsed: f64,
    },
}

/// What a render adds to its sums.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Work {
    /// Sample indices `first..end` of every pixel (none when `first == end`).
    Samples {
        /// The first index.
        first: u32,
        /// One past the last index.
        end: u32,
    },
    /// Sample indices from `first` on, in passes, until `seconds` are spent (at least one
    /// pass). A pass that is predicted to end past the budget is not started.
    Seconds {
        /// The first index.
        first: u32,
        /// The time budget of this run.
        seconds: f64,
    },
}

/// What the caller wants after a block.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flow {
    /// Render the next block.
    Continue,
    /// Stop now with the blocks done (a signal).
    Stop,
}

/// The state between two blocks, for a checkpoint.
pub struct BlockEnd<'t> {
    tiles: &'t Tiles<'t>,
    sums: &'t [TileSums],
    base_saturated: u64,
    /// The sample index after the last one rendered.
    pub next: u32,
    /// Seconds since this run started.
    pub elapsed: f64,
}

impl BlockEnd<'_> {
    /// The exact sums so far and what they took (gathered into image order: O(pixels)).
    pub fn accumulated(&self) -> Accumulated {
        self.tiles.gather(self.sums, self.base_saturated, self.next, self.elapsed, false)
    }
}

/// Called between blocks (on the calling thread): may checkpoint, and says whether to go on.
pub type AfterBlock<'a> = dyn FnMut(&BlockEnd) -> Flow + 'a;

/// Running per-pixel sums of one tile.
struct TileSums {
    tx: u32,
    ty: u32,
    /// Exact sums per pixel, pixels in row order within the tile.
    px: Vec<PixelSum>,
    /// First-hit AOV sums per pixel, as `px`, when the settings keep them (else empty).
    aov: Vec<AovSum>,
    /// The pixels (indices into `px`, ascending) that take the next samples: all of them, or
    /// under a noise threshold those still above it.
    active: Vec<u32>,
    rays: RayCounts,
    invalid: u64,
    saturated: u64,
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

    /// Renders within `budget` from nothing; `progress` is called after each tile and pass.
    pub fn render(&self, budget: Budget, progress: &(dyn Fn(Progress) + Sync)) -> Result<Progressive> {
        budget.validate()?;
        let work = match budget {
            Budget::Spp(n) => Work::Samples { first: 0, end: n },
            Budget::Seconds(t) => Work::Seconds { first: 0, seconds: t },
        };
        let done = self.run(work, None, progress, &mut |_| Flow::Continue)?;
        let spp = done.sums.max_count();
        Ok(Progressive { rendered: done.rendered(self.paths.gathering().fell_back()), spp })
    }

    /// Adds `work`'s samples to `start` (empty sums when `None`) block by block, calling
    /// `after_block` between blocks, and returns the sums.
    ///
    /// Under a time budget the samplers whose values do not depend on the total count (random,
    /// halton, sobol) take passes of any size; stratified and nrooks, built for `settings.spp`
    /// samples ([`Budget::strata`]), take passes of whole multiples of it. Either way an image
    /// that reached N samples per pixel is bit-identical to a render of N samples.
    ///
    /// Under a noise threshold, only the pixels still sampling ([`TileSums::active`]) take the
    /// samples, blocks end at every decision point, and the render ends early once no pixel is
    /// left; stratified and nrooks take whole sets of their (16) strata. An adaptive `--time`
    /// image that reached decision point N is that of an adaptive render capped at N.
    pub fn run(
        &self,
        work: Work,
        start: Option<&Sums>,
        progress: &(dyn Fn(Progress) + Sync),
        after_block: &mut AfterBlock,
    ) -> Result<Accumulated> {
        let s = self.settings;
        if let Work::Seconds { seconds, .. } = work {
            Budget::Seconds(seconds).validate()?;
        }
        let adaptive = s.adaptive;
        let stratified = matches!(s.sampler, SamplerKind::Stratified | SamplerKind::NRooks);
        let unit = match work {
            Work::Seconds { .. } if stratified => s.spp.max(1),
            Work::Samples { .. } if stratified && adaptive.is_some() => s.spp.max(1),
            _ => 1,
        };
        let (first, end) = match work {
            Work::Samples { first, end } if first > end => {
                return Err(Error::input(format!("--samples {first}..{end}: the range is empty")))
            }
            Work::Samples { first, end } => (first, end),
            Work::Seconds { first, .. } => (first, u32::MAX),
        };
        let pool = self.pool()?;
        let mut tiles = self.tiles(start)?;
        let base_saturated = start.map_or(0, |s| s.saturated);
        let base_spp = start.map_or(0, |s| s.max_count());
        // Which pixels sample first: at a decision point (a fresh render, or a checkpoint taken
        // at one) the threshold decides; between two (a checkpoint mid-pass) those at `first`.
        let mut decide_at = u32::MAX;
        if let Some(a) = adaptive {
            self.choose_active(&mut tiles, first, Adaptive::is_decision(first, s.sampler).then_some(&a));
            decide_at = Adaptive::next_decision(first, s.sampler);
        }
        let total = tiles.len() as u64 * u64::from(end - first);
        let done = AtomicU64::new(0);
        let t0 = Instant::now();
        let mut next = first;
        let mut active = Self::active_pixels(&tiles);
        let mut count = if active == 0 { 0 } else { unit.min(end - first).min(decide_at - first) };
        let mut stopped = false;
        while count > 0 {
            let items = u64::from(count) * active;
            let t_block = Instant::now();
            pool.install(|| {
                // One tile a job: rayon's default splits the tiles into a few runs only, and one
                // thread's run of costly tiles (a bright corner, a glossy object) then kept the
                // other thread idle for a tenth of the Cornell box's render.
                tiles.par_iter_mut().with_max_len(1).for_each(|t| {
                    self.add_samples(t, next, count);
                    if let Work::Samples { .. } = work {
                        let done = done.fetch_add(u64::from(count), Ordering::Relaxed) + u64::from(count);
                        let spp =
                            base_spp + (u128::from(done) * u128::from(end - first) / u128::from(total.max(1))) as u32;
                        progress(Progress::Tiles { done, total, spp });
                    }
                })
            });
            next += count;
            if let Some(a) = adaptive.filter(|_| next == decide_at) {
                self.choose_active(&mut tiles, next, Some(&a));
                decide_at = Adaptive::next_decision(next, s.sampler);
            }
            let block_s = t_block.elapsed().as_secs_f64();
            let elapsed = t0.elapsed().as_secs_f64();
            let spp = base_spp + (next - first);
            match work {
                Work::Samples { .. } => progress(Progress::Tiles { done: done.load(Ordering::Relaxed), total, spp }),
                Work::Seconds { .. } => progress(Progress::Pass { spp, elapsed }),
            }
            let at = BlockEnd { tiles: self, sums: &tiles, base_saturated, next, elapsed };
            if after_block(&at) == Flow::Stop {
                stopped = true;
                break;
            }
            // The last block's rate predicts the next one best (the first also pays for warm-up),
            // per item, since an adaptive render's next block may have fewer pixels.
            let per_item = block_s / items.max(1) as f64;
            active = Self::active_pixels(&tiles);
            if active == 0 {
                break;
            }
            let per_unit = (per_item * (active * u64::from(unit)) as f64).max(1e-12);
            let units = ((BLOCK_SECONDS / per_unit).floor()).clamp(1.0, f64::from((BLOCK / unit).max(1)));
            count = match work {
                Work::Samples { .. } => (units as u32 * unit).min(end - next).min(decide_at - next),
                Work::Seconds { seconds, .. } => {
                    // Passes at most double the samples of this run, so that the rate is
                    // re-measured often, and never run past the budget.
                    let affordable = ((seconds - elapsed) / per_unit).floor();
                    let growth = f64::from((next - first) / unit) * 2.0;
                    let room = f64::from((u32::MAX - next) / unit);
                    let n = units.min(affordable).min(growth).min(room);
                    if n < 1.0 {
                        0
                    } else {
                        (n as u32 * unit).min(decide_at - next)
                    }
                }
            };
        }
        Ok(self.gather(&tiles, base_saturated, next, t0.elapsed().as_secs_f64(), stopped))
    }

    fn pool(&self) -> Result<rayon::ThreadPool> {
        rayon::ThreadPoolBuilder::new()
            .num_threads(self.settings.threads)
            .build()
            .map_err(|e| Error::internal(format!("cannot start worker threads: {e}")))
    }

    /// The running sums of every tile, in the fixed order the image is assembled in, from
    /// `start` (which must be of this image's size) or empty.
    fn tiles(&self, start: Option<&Sums>) -> Result<Vec<TileSums>> {
        let s = self.settings;
        if let Some(st) = start.filter(|st| (st.width, st.height) != (s.width, s.height)) {
            return Err(Error::internal(format!(
                "sums of {}×{} cannot continue a {}×{} render",
                st.width, st.height, s.width, s.height
            )));
        }
        let (tiles_x, tiles_y) = (s.width.div_ceil(TILE), s.height.div_ceil(TILE));
        Ok((0..tiles_y)
            .flat_map(|ty| (0..tiles_x).map(move |tx| (tx, ty)))
            .map(|(tx, ty)| {
                let px: Vec<PixelSum> =
                    self.tile_pixels(tx, ty).map(|i| start.map_or(PixelSum::default(), |st| st.pixels[i])).collect();
                let aov: Vec<AovSum> = match s.first_hit_sums() {
                    true => self
                        .tile_pixels(tx, ty)
                        .map(|i| start.and_then(|st| st.aov.get(i).copied()).unwrap_or_default())
                        .collect(),
                    false => Vec::new(),
                };
                let active = (0..px.len() as u32).collect();
                TileSums { tx, ty, px, aov, active, rays: RayCounts::default(), invalid: 0, saturated: 0 }
            })
            .collect())
    }

    /// Pixels that still take samples, over all tiles.
    fn active_pixels(tiles: &[TileSums]) -> u64 {
        tiles.iter().map(|t| t.active.len() as u64).sum()
    }

    /// Sets every tile's pixels that sample from index `next` on: those holding `next` samples
    /// that, when `decide` is given, have not met its threshold ([`Adaptive::decide`], on the
    /// sums gathered in image order: the same bits for any thread count).
    fn choose_active(&self, tiles: &mut [TileSums], next: u32, decide: Option<&Adaptive>) {
        let s = self.settings;
        let converged = match decide {
            Some(a) => {
                let mut image = vec![PixelSum::default(); s.width as usize * s.height as usize];
                for t in tiles.iter() {
                    for (i, p) in self.tile_pixels(t.tx, t.ty).zip(&t.px) {
                        image[i] = *p;
                    }
                }
                a.decide(s.width, s.height, &image)
            }
            None => Vec::new(),
        };
        for t in tiles {
            let image: Vec<usize> = self.tile_pixels(t.tx, t.ty).collect();
            let keep = |i: usize| t.px[i].count == next && !converged.get(image[i]).copied().unwrap_or(false);
            t.active = (0..t.px.len()).filter(|&i| keep(i)).map(|i| i as u32).collect();
        }
    }

    /// Row-major image indices of tile (tx, ty)'s pixels, in the tile's own order.
    fn tile_pixels(&self, tx: u32, ty: u32) -> impl Iterator<Item = usize> {
        let (w, h) = (self.settings.width, self.settings.height);
        (ty * TILE..((ty + 1) * TILE).min(h))
            .flat_map(move |y| (tx * TILE..((tx + 1) * TILE).min(w)).map(move |x| (y * w + x) as usize))
    }

    /// Adds samples `first..first + count` of every active pixel of a tile to its running sums:
    /// the tile's items in order, in batches, through the path layer.
    fn add_samples(&self, t: &mut TileSums, first: u32, count: u32) {
        let tile_w = TILE.min(self.settings.width - t.tx * TILE);
        let per_pixel = count as usize;
        let total = t.active.len() * per_pixel;
        let mut items = Vec::with_capacity(BATCH.min(total));
        let mut out = vec![Rgb::ZERO; BATCH.min(total)];
        let mut hits = vec![FirstHit::default(); BATCH.min(total)];
        let keep_aov = !t.aov.is_empty();
        // Item k is sample k % per_pixel of active pixel k / per_pixel: the two are stepped
        // along rather than divided out per item (a division costs more than the rest of it).
        let mut next = (0usize, 0usize);
        for start in (0..total).step_by(BATCH) {
            let n = BATCH.min(total - start);
            let batch_start = next;
            items.clear();
            let (mut a, mut j) = next;
            while items.len() < n {
                let pixel = t.active[a];
                let (x, y) = (t.tx * TILE + pixel % tile_w, t.ty * TILE + pixel / tile_w);
                let m = (per_pixel - j).min(n - items.len());
                items.extend((j..j + m).map(|j| WorkItem { x, y, sample: first + j as u32 }));
                j += m;
                if j == per_pixel {
                    (a, j) = (a + 1, 0);
                }
            }
            next = (a, j);
            self.paths.radiance(&items, &mut out[..n], &mut hits[..n], &mut t.rays);
            let (mut a, mut j) = batch_start;
            for (&l, f) in out[..n].iter().zip(&hits[..n]) {
                let l = if l.is_finite() {
                    l
                } else {
                    t.invalid += 1;
                    Rgb::ZERO
                };
                let p = t.active[a] as usize;
                t.saturated += u64::from(t.px[p].add(l));
                t.px[p].hits += u32::from(f.hit);
                if keep_aov {
                    t.aov[p].add(f);
                }
                j += 1;
                if j == per_pixel {
                    (a, j) = (a + 1, 0);
                }
            }
        }
    }

    /// The tiles' sums in image order, with their rays and counts.
    fn gather(&self, tiles: &[TileSums], base_saturated: u64, next: u32, seconds: f64, stopped: bool) -> Accumulated {
        let s = self.settings;
        let mut sums =
            if s.first_hit_sums() { Sums::with_aov(s.width, s.height) } else { Sums::new(s.width, s.height) };
        sums.saturated = base_saturated;
        let mut rays = RayCounts::default();
        let mut invalid = 0;
        for t in tiles {
            rays.add(&t.rays);
            invalid += t.invalid;
            sums.saturated += t.saturated;
            for (i, p) in self.tile_pixels(t.tx, t.ty).zip(&t.px) {
                sums.pixels[i] = *p;
            }
            for (i, a) in self.tile_pixels(t.tx, t.ty).zip(&t.aov) {
                sums.aov[i] = *a;
            }
        }
        Accumulated { sums, next, rays, invalid_samples: invalid, seconds, stopped }
    }
}
