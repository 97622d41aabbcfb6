//! The path tracer: camera rays through jittered pixel points, BRDF-sampled continuation, direct
//! light from the environment map by importance sampling, and MIS between the two (SPEC section 5).
//!
//! Every pixel's samples depend only on (seed, pixel, sample index), and tiles are gathered in a
//! fixed order, so the image is bit-identical for any thread count or tile schedule.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;

use crate::accel::{Accel, Hit, Ray, PACKET};
use crate::bsdf::Phong;
use crate::env::{EnvSample, Environment};
use crate::error::{Error, Result};
use crate::film::Film;
use crate::sampling::{Frame, PixelSampler, Sampler, SamplerKind};
use crate::scene::{Camera, Scene};
use crate::Rgb;

/// Which estimator gathers light from the environment (SPEC section 5).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Strategy {
    /// Paths continue by BRDF sampling; the map's radiance is added where a path escapes.
    Bsdf,
    /// Map importance sampling plus a shadow ray; escaping BRDF rays add nothing.
    Env,
    /// Both, weighted by the MIS heuristic.
    Mis,
}

impl std::str::FromStr for Strategy {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "bsdf" => Ok(Strategy::Bsdf),
            "env" => Ok(Strategy::Env),
            "mis" => Ok(Strategy::Mis),
            _ => Err(format!("unknown strategy '{s}' (expected bsdf, env or mis)")),
        }
    }
}

impl Strategy {
    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Strategy::Bsdf => "bsdf",
            Strategy::Env => "env",
            Strategy::Mis => "mis",
        }
    }
}

/// The MIS weighting heuristic: w_a = p_a^β / (p_a^β + p_b^β).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Heuristic {
    /// β = 2 (the default).
    Power,
    /// β = 1.
    Balance,
}

impl std::str::FromStr for Heuristic {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "power" => Ok(Heuristic::Power),
            "balance" => Ok(Heuristic::Balance),
            _ => Err(format!("unknown MIS heuristic '{s}' (expected power or balance)")),
        }
    }
}

impl Heuristic {
    /// Weight of the strategy with density `a` against one with density `b`.
    #[inline]
    pub fn weight(self, a: f32, b: f32) -> f32 {
        let (a, b) = match self {
            Heuristic::Power => (a * a, b * b),
            Heuristic::Balance => (a, b),
        };
        if a.is_infinite() {
            return 1.0;
        }
        if a + b > 0.0 {
            a / (a + b)
        } else {
            0.0
        }
    }
}

/// Everything that decides the image besides the scene and the environment.
#[derive(Clone, Debug)]
pub struct Settings {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// Maximum number of surface interactions on a path.
    pub max_depth: u32,
    /// Light-gathering strategy.
    pub strategy: Strategy,
    /// MIS heuristic (used by [`Strategy::Mis`]).
    pub heuristic: Heuristic,
    /// Sample generator.
    pub sampler: SamplerKind,
    /// Per-pixel decorrelation of the sample sequence.
    pub scramble: bool,
    /// Seed of every random stream.
    pub seed: u64,
    /// Worker threads (0 = all cores).
    pub threads: usize,
    /// The camera.
    pub camera: Camera,
}

/// The largest image, in pixels: pixel indices and sample counts then stay well inside u32, and the
/// film's sums (48 bytes a pixel) inside 13 GiB.
pub const MAX_PIXELS: u64 = 1 << 28;

/// The default of `--max-depth`.
pub const DEFAULT_MAX_DEPTH: u32 = 8;

impl Settings {
    /// `width`×`height` at `spp` through `camera`, everything else the command line's defaults:
    /// depth 8, `mis` with the power heuristic, scrambled `sobol`, seed 0, all cores.
    pub fn new(camera: Camera, width: u32, height: u32, spp: u32) -> Self {
        Settings {
            width,
            height,
            spp,
            max_depth: DEFAULT_MAX_DEPTH,
            strategy: Strategy::Mis,
            heuristic: Heuristic::Power,
            sampler: SamplerKind::Sobol,
            scramble: true,
            seed: 0,
            threads: 0,
            camera,
        }
    }
}

/// Counts of traced rays by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayCounts {
    /// Primary rays.
    pub camera: u64,
    /// Continuation rays.
    pub bounce: u64,
    /// Shadow rays towards environment samples.
    pub shadow: u64,
}

impl RayCounts {
    /// All rays.
    pub fn total(&self) -> u64 {
        self.camera + self.bounce + self.shadow
    }
    fn add(&mut self, o: &RayCounts) {
        self.camera += o.camera;
        self.bounce += o.bounce;
        self.shadow += o.shadow;
    }
}

/// The result of a render.
#[derive(Clone, Debug)]
pub struct Rendered {
    /// The image.
    pub film: Film,
    /// Rays traced.
    pub rays: RayCounts,
    /// Wall-clock seconds spent rendering.
    pub seconds: f64,
    /// Samples whose radiance was not finite, or whose path made a ray no backend may trace
    /// ([`Ray::is_valid`]; the path ends there): counted as black; should be 0.
    pub invalid_samples: u64,
    /// True when env/mis fell back to BRDF sampling because the map has no distribution.
    pub fell_back: bool,
}

/// Side length of the square tiles the image is split into.
pub const TILE: u32 = 16;

/// The path tracer over one scene, backend and environment.
pub struct Integrator<'a> {
    scene: &'a Scene,
    accel: &'a dyn Accel,
    env: &'a Environment,
    settings: Settings,
    /// Ray-origin offset along the geometric normal, proportional to the scene's size so that a
    /// continuation ray clears its own surface's rounding error without skipping real contacts.
    eps: f32,
    strategy: Strategy,
    /// Trace each pixel's camera rays in packets (when the backend has them).
    packets: bool,
    /// Each material's BRDF where no texture modulates it (built once, not at every hit).
    phongs: Vec<Phong>,
    /// The camera's tan(yfov/2), computed once rather than per ray.
    half_tan: f32,
}

struct Shading {
    p: Vec3,
    ng: Vec3,
    frame: Frame,
    phong: Phong,
}

impl<'a> Integrator<'a> {
    /// An integrator; `env`/`mis` fall back to `bsdf` when the map has no sampling distribution.
    pub fn new(scene: &'a Scene, accel: &'a dyn Accel, env: &'a Environment, settings: Settings) -> Result<Self> {
        if settings.width == 0 || settings.height == 0 {
            return Err(Error::input("--width and --height must be at least 1"));
        }
        let pixels = u64::from(settings.width) * u64::from(settings.height);
        if pixels > MAX_PIXELS {
            return Err(Error::input(format!(
                "--width {} --height {}: at most {MAX_PIXELS} pixels (16384×16384)",
                settings.width, settings.height
            )));
        }
        if settings.spp == 0 {
            return Err(Error::input("--spp must be at least 1"));
        }
        let strategy = if env.has_distribution() { settings.strategy } else { Strategy::Bsdf };
        let packets = accel.has_packets();
        let half_tan = settings.camera.half_tan();
        Ok(Integrator {
            scene,
            accel,
            env,
            eps: scene.ray_offset(),
            strategy,
            settings,
            packets,
            phongs: scene.materials.iter().map(|m| m.phong_at(None)).collect(),
            half_tan,
        })
    }

    /// Turns camera-ray packets off or on (on by default where the backend has them); the image
    /// is the same either way.
    pub fn with_packets(mut self, on: bool) -> Self {
        self.packets = on && self.accel.has_packets();
        self
    }

    /// True when the requested strategy could not be used (the map has no distribution).
    pub fn fell_back(&self) -> bool {
        self.strategy != self.settings.strategy
    }

    /// Renders the image; `progress(done, total)` is called after each tile.
    pub fn render(&self, progress: &(dyn Fn(usize, usize) + Sync)) -> Result<Rendered> {
        let s = &self.settings;
        let pool = self.pool()?;
        let mut tiles = self.tiles();
        let total = tiles.len();
        let done = AtomicUsize::new(0);
        let start = Instant::now();
        pool.install(|| {
            tiles.par_iter_mut().for_each(|t| {
                self.add_samples(t, 0, s.spp);
                progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
            })
        });
        Ok(self.film_from_sums(&tiles, s.spp, start.elapsed().as_secs_f64()))
    }

    fn pool(&self) -> Result<rayon::ThreadPool> {
        rayon::ThreadPoolBuilder::new()
            .num_threads(self.settings.threads)
            .build()
            .map_err(|e| Error::internal(format!("cannot start worker threads: {e}")))
    }

    /// Empty running sums for every tile, in the fixed order the image is assembled in.
    fn tiles(&self) -> Vec<TileSums> {
        let s = &self.settings;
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

    /// Adds samples `first..first + count` of every pixel of a tile to its running sums, in
    /// sample-index order, so that any split of a pixel's samples into passes gives the same bits.
    ///
    /// The tile's work is the sequence of (pixel, sample) pairs, pixels in row order and each
    /// pixel's samples in index order; runs of [`PACKET`] consecutive pairs (one pixel's samples,
    /// or neighbouring pixels' at low spp) have coherent camera rays, which a packet-capable
    /// backend traces together with the same hits as one by one.
    fn add_samples(&self, t: &mut TileSums, first: u32, count: u32) {
        self.accel.prepare_thread();
        let s = &self.settings;
        let tile_w = TILE.min(s.width - t.tx * TILE);
        let pixel_of = |k: usize| (t.tx * TILE + k as u32 % tile_w, t.ty * TILE + k as u32 / tile_w);
        let mut sampler = PixelSampler::new(s.sampler, s.seed, s.spp, s.scramble);
        // Each packet ray's sampler, saved after its camera dimensions were drawn, so that its
        // path continues from the same state as when traced alone (no value is drawn twice).
        let mut samplers: [PixelSampler; PACKET] = std::array::from_fn(|_| sampler.clone());
        let mut cam = [Ray::new(Vec3::ZERO, Vec3::Z); PACKET];
        let mut cam_hits = [None; PACKET];
        let items = t.sum.len() * count as usize;
        let step = if self.packets { PACKET } else { 1 };
        for start in (0..items).step_by(step) {
            let n = step.min(items - start);
            let item = |j: usize| ((start + j) / count as usize, first + ((start + j) % count as usize) as u32);
            let mut packed = false;
            if self.packets {
                for (j, (r, sp)) in cam[..n].iter_mut().zip(samplers.iter_mut()).enumerate() {
                    let (k, i) = item(j);
                    let (x, y) = pixel_of(k);
                    sampler.start(y * s.width + x, i);
                    *r = self.camera_ray(x, y, &mut sampler);
                    sp.clone_from(&sampler);
                }
                // A ray no backend may trace goes to `trace`, which ends its path (counted invalid).
                packed = cam[..n].iter().all(Ray::is_valid);
                if packed {
                    self.accel.intersect_packet(&cam[..n], &mut cam_hits[..n]);
                }
            }
            for j in 0..n {
                let (k, i) = item(j);
                let mut l = if self.packets {
                    self.trace(cam[j], packed.then_some(cam_hits[j]), &mut samplers[j], &mut t.rays)
                } else {
                    let (x, y) = pixel_of(k);
                    sampler.start(y * s.width + x, i);
                    let ray = self.camera_ray(x, y, &mut sampler);
                    self.trace(ray, None, &mut sampler, &mut t.rays)
                };
                if !l.is_finite() {
                    t.invalid += 1;
                    l = Rgb::ZERO;
                }
                let (sum, sq) = (&mut t.sum[k], &mut t.sq[k]);
                for c in 0..3 {
                    sum[c] += l[c] as f64;
                    sq[c] += (l[c] as f64) * (l[c] as f64);
                }
            }
        }
    }

    /// The image of running sums of `spp` samples: means, and variances of the means s²/n.
    fn film_from_sums(&self, tiles: &[TileSums], spp: u32, seconds: f64) -> Rendered {
        let s = &self.settings;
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
        Rendered { film, rays, seconds, invalid_samples: invalid, fell_back: self.fell_back() }
    }

    /// One path through pixel (x, y): an estimate of the pixel's mean radiance.
    pub fn sample_pixel(&self, x: u32, y: u32, sampler: &mut impl Sampler, rays: &mut RayCounts) -> Rgb {
        let ray = self.camera_ray(x, y, sampler);
        self.trace(ray, None, sampler, rays)
    }

    /// The camera ray through a jittered point of pixel (x, y) (the sampler's first 2D value).
    #[inline]
    fn camera_ray(&self, x: u32, y: u32, sampler: &mut impl Sampler) -> Ray {
        let s = &self.settings;
        let jitter = sampler.next_2d();
        let dir = s.camera.direction_with(self.half_tan, x as f32 + jitter.x, y as f32 + jitter.y, s.width, s.height);
        Ray::new(s.camera.position, dir)
    }

    /// Radiance along one path starting with `ray`; `first_hit` is the camera ray's hit when it
    /// was already traced (in a packet).
    fn trace(
        &self,
        mut ray: Ray,
        first_hit: Option<Option<Hit>>,
        sampler: &mut impl Sampler,
        rays: &mut RayCounts,
    ) -> Rgb {
        let s = &self.settings;
        rays.camera += 1;
        let mut beta = Rgb::ONE;
        let mut radiance = Rgb::ZERO;
        let mut depth = 0;
        let mut bsdf_pdf = 0.0f32;
        let mut pending = first_hit;
        loop {
            // Embree aborts on such a ray: it ends the path, and the NaN marks the sample invalid.
            if !ray.is_valid() {
                return Rgb::splat(f32::NAN);
            }
            let found = match pending.take() {
                Some(h) => h,
                None => self.accel.intersect(&ray),
            };
            let Some(hit) = found else {
                let (le, w) = match self.strategy {
                    _ if depth == 0 => (self.env.radiance(ray.dir), 1.0),
                    Strategy::Bsdf => (self.env.radiance(ray.dir), 1.0),
                    Strategy::Env => break,
                    Strategy::Mis => {
                        let (le, env_pdf) = self.env.radiance_pdf(ray.dir);
                        (le, s.heuristic.weight(bsdf_pdf, env_pdf))
                    }
                };
                radiance += beta * le * w;
                break;
            };
            depth += 1;
            if depth > s.max_depth {
                break;
            }
            let u_light = sampler.next_2d();
            let u_comp = sampler.next_1d();
            let u_bsdf = sampler.next_2d();
            let u_rr = sampler.next_1d();
            // The light sample needs only u_light: drawn before the hit's shading data is read,
            // its environment-table cache misses overlap with those of the vertex fetches.
            let light = if self.strategy != Strategy::Bsdf { self.env.sample(u_light) } else { None };
            let Some(sh) = self.shading(&hit, ray.dir) else { break };
            let wo = sh.frame.to_local(-ray.dir);

            if let Some(es) = light {
                radiance += beta * self.direct(&sh, wo, es, rays);
            }

            let Some(bs) = sh.phong.sample(wo, u_comp, u_bsdf) else { break };
            let wi = sh.frame.to_world(bs.wi);
            // A direction on the shading normal's side but below the true surface would leak
            // light through it: such a sample gets weight zero.
            if wi.dot(sh.ng) <= 0.0 {
                break;
            }
            beta *= bs.weight;
            bsdf_pdf = bs.pdf;
            if depth >= 3 {
                let survive = beta.max_element().min(1.0);
                if u_rr >= survive {
                    break;
                }
                beta /= survive;
            }
            ray = Ray::new(sh.p + sh.ng * self.eps, wi);
            rays.bounce += 1;
        }
        radiance
    }

    /// The environment sample's contribution through a shadow ray, weighted for the strategy.
    fn direct(&self, sh: &Shading, wo: Vec3, es: EnvSample, rays: &mut RayCounts) -> Rgb {
        if es.pdf <= 0.0 || es.dir.dot(sh.ng) <= 0.0 {
            return Rgb::ZERO;
        }
        let wi = sh.frame.to_local(es.dir);
        let (f, bsdf_pdf) = sh.phong.eval_pdf(wo, wi);
        if f == Rgb::ZERO || es.radiance == Rgb::ZERO {
            return Rgb::ZERO;
        }
        rays.shadow += 1;
        let shadow = Ray::new(sh.p + sh.ng * self.eps, es.dir);
        if !shadow.is_valid() {
            return Rgb::splat(f32::NAN);
        }
        if self.accel.occluded(&shadow) {
            return Rgb::ZERO;
        }
        let w = match self.strategy {
            Strategy::Mis => self.settings.heuristic.weight(es.pdf, bsdf_pdf),
            _ => 1.0,
        };
        f * wi.z * es.radiance * (w / es.pdf)
    }

    fn shading(&self, hit: &Hit, dir: Vec3) -> Option<Shading> {
        if hit.ng == Vec3::ZERO {
            return None;
        }
        let mesh = &self.scene.meshes[hit.geom as usize];
        let [a, b, c] = mesh.triangle(hit.prim as usize);
        let (u, v) = (hit.u, hit.v);
        let w = 1.0 - u - v;
        let p = a * w + b * u + c * v;
        // Two-sided: both normals are turned towards the viewer.
        let ng = if hit.ng.dot(dir) > 0.0 { -hit.ng } else { hit.ng };
        let ns = match &mesh.normals {
            Some(nrm) => {
                let [i0, i1, i2] = mesh.indices[hit.prim as usize];
                let n = (nrm[i0 as usize] * w + nrm[i1 as usize] * u + nrm[i2 as usize] * v).normalize_or_zero();
                if n == Vec3::ZERO {
                    ng
                } else if n.dot(ng) < 0.0 {
                    -n
                } else {
                    n
                }
            }
            None => ng,
        };
        let material = &self.scene.materials[mesh.material as usize];
        let texel = match (material.base_color_texture, &mesh.uvs) {
            (Some(t), Some(uv)) => {
                let [i0, i1, i2] = mesh.indices[hit.prim as usize];
                let st = uv[i0 as usize] * w + uv[i1 as usize] * u + uv[i2 as usize] * v;
                self.scene.textures.get(t.index).map(|tex| tex.sample_bilinear(st))
            }
            _ => None,
        };
        let phong = match texel {
            Some(_) => material.phong_at(texel),
            None => self.phongs[mesh.material as usize],
        };
        Some(Shading { p, ng, frame: Frame::from_z(ns), phong })
    }
}

/// Stratification size of `stratified` and `nrooks` in a progressive (`--time`) render: their
/// strata depend on the total sample count, which a time budget cannot know upfront, so every
/// pass of theirs is a whole number of complete 16-sample stratified sets.
pub const PROGRESSIVE_STRATA: u32 = 16;

/// The result of [`Integrator::render_time`]: the image and the samples per pixel it reached.
#[derive(Clone, Debug)]
pub struct Progressive {
    /// The image of `spp` samples per pixel.
    pub rendered: Rendered,
    /// Samples per pixel reached within the budget.
    pub spp: u32,
}

/// Running per-pixel sums of one tile of a progressive render.
struct TileSums {
    tx: u32,
    ty: u32,
    sum: Vec<[f64; 3]>,
    sq: Vec<[f64; 3]>,
    rays: RayCounts,
    invalid: u64,
}

impl<'a> Integrator<'a> {
    /// Renders progressively until `budget_s` seconds are spent and returns the image of the
    /// samples reached (at least one pass, so at least one sample per pixel).
    ///
    /// Samples are added to per-pixel f64 sums in sample-index order across passes, exactly as
    /// [`Integrator::render`] adds them, so an image that reached N samples per pixel is
    /// bit-identical to a one-shot render of `spp = N` for the samplers whose values do not
    /// depend on the total count (random, halton, sobol). For stratified and nrooks the
    /// sampler is built for `settings.spp` samples and every pass is a multiple of it (the CLI
    /// sets it to [`PROGRESSIVE_STRATA`]). A pass that is predicted to end past the budget is
    /// not started. `progress(spp, elapsed_s)` is called after each pass.
    pub fn render_time(&self, budget_s: f64, progress: &(dyn Fn(u32, f64) + Sync)) -> Result<Progressive> {
        let s = &self.settings;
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
            progress(spp, elapsed);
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
}
