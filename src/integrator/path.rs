//! The path layer: the radiance of a list of work items, each one path through one pixel sample,
//! advanced together as a batch (a wavefront), stage by stage.
//!
//! The seam the tile layer (`tiles.rs`) calls is [`Paths::radiance`]: an ordered slice of
//! (pixel, sample index) items in, one radiance per item out, plus the rays traced. Every value
//! is a function of (seed, pixel, sample index) alone, so how the tile layer orders, splits or
//! batches its items never changes a bit of them.
//!
//! All paths of a batch are at the same depth; each bounce runs one stage after another over
//! the structure-of-arrays state of the paths still alive ([`Live`]):
//! 1. trace: the rays of every live path (camera rays in packets of [`PACKET`] consecutive items,
//!    the same hits as one by one; later rays through [`Accel::intersect_batch`]);
//! 2. escapes: a path whose ray left the scene adds the map's radiance, weighted as the strategy
//!    says (a camera ray under `--transparent` adds 0), and ends; the others are compacted;
//! 3. samples: each path's next four sample dimensions (light sample, BRDF sample);
//! 4. shading points: position, normals, frame, BRDF and emission of every hit;
//! 5. light samples: one environment sample per path (those below the hit's surface, which
//!    cannot contribute, without the map's radiance look-up); under `product` one resampled
//!    from candidates of the map and the BRDF (`path/product.rs`);
//! 6. light and continuation: the hit's emission, each path's light sample through its BRDF (a
//!    shadow ray when it can contribute), its BRDF sample, Russian roulette, and the continuing
//!    paths compacted;
//! 7. shadow rays of the whole batch through [`Accel::occluded_batch`], and the unblocked light
//!    samples added.
//!
//! Besides the radiance, each item's [`FirstHit`]: whether its camera ray hit (the alpha
//! channel), and, when the settings' AOVs need them, the first hit's albedo, shading normal,
//! distance and position (or for an escape, the map's radiance clamped as its albedo).
//!
//! A stage is a loop over the batch rather than one path's chain of dependent steps, so the
//! cache misses of many paths (the environment's tables, the hit triangles' normals) are in
//! flight at once. Each path still does exactly the arithmetic, in the same order, that it
//! would do alone: the batch's size and composition change no bit of its radiance.

use glam::{Vec2, Vec3};

use super::direct::{LightSample, MapChoices, SceneLights};
use super::rendered::RayCounts;
use super::settings::Settings;
use super::shading::{ShadingPoint, Surfaces};
use super::strategy::Gathering;
use crate::accel::{Accel, Hit, Ray, PACKET};
use crate::env::{Draws, EnvSample, Environment, Lookups};
use crate::film::aov::FirstHit;
use crate::sampling::{SampleState, Sequence};
use crate::scene::Scene;
use crate::Rgb;

/// One path to trace: sample `sample` of pixel (`x`, `y`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WorkItem {
    /// Pixel column.
    pub x: u32,
    /// Pixel row.
    pub y: u32,
    /// Sample index within the pixel.
    pub sample: u32,
}

/// Russian roulette starts after this many surface hits.
const RR_DEPTH: u32 = 3;

/// The probability that a path with throughput β continues past Russian roulette:
/// q = min(1, √max(β)). The usual q = min(1, max β) ends too many paths that still carry
/// light: between a 0.8 sphere and a 0.5 ground, β is 0.2–0.32 at the third hit, so that rule
/// ends 68–80 % of the paths there and weighs the survivors 3–5×; the square root ends 43–55 %
/// and still ends paths fast once β is small. Against min(1, max β) on the Mitsuba peer scenes
/// (`equal_time.py`'s scenes and references, 16/64/256 spp, 3 seeds) the time to the same
/// error was 0.81× on sphere_plane_sun and 0.92× on sphere_plane_env (the convex scenes never
/// reach roulette). 2·max β gained about as much, and so did a later start (after 5 hits,
/// Mitsuba's default), but the spec fixes the start.
#[inline]
pub(crate) fn survival(beta: Rgb) -> f32 {
    beta.max_element().sqrt().min(1.0)
}

/// Paths through one scene, backend and environment, as the settings ask.
pub(crate) struct Paths<'a> {
    surfaces: Surfaces<'a>,
    /// The scene's own lights, where it has any (None: the map is the only light).
    lights: Option<SceneLights>,
    accel: &'a dyn Accel,
    env: &'a Environment,
    gather: Gathering,
    settings: Settings,
    /// The sample sequence every path draws from (its per-path state is a [`SampleState`]).
    seq: Sequence,
    /// Ray-origin offset along the geometric normal, proportional to the scene's size so that a
    /// continuation ray clears its own surface's rounding error without skipping real contacts.
    eps: f32,
    /// Trace camera rays in packets (when the backend has them).
    packets: bool,
    /// The camera's tan(yfov/2), computed once rather than per ray.
    half_tan: f32,
}

/// The state of the paths in flight, one entry per live path, in work-item order.
#[derive(Default)]
struct Live {
    /// Index of the path's work item (and of its radiance in the output).
    slot: Vec<u32>,
    /// Where the path stands in its pixel sample's sequence.
    sample: Vec<SampleState>,
    /// The ray being traced.
    ray: Vec<Ray>,
    /// Throughput β: the product of f·cos/pdf (and 1/survival) along the path.
    beta: Vec<Rgb>,
    /// BRDF pdf of the direction `ray` was sampled in (for the MIS weight of an escape).
    pdf: Vec<f32>,
    /// The closest hit of `ray`.
    hit: Vec<Option<Hit>>,
    /// The shading point `ray` left and its geometric normal (for the MIS weight of emission
    /// the ray finds: the light choice there depends on both).
    prev_p: Vec<Vec3>,
    prev_n: Vec<Vec3>,
}

thread_local! {
    /// Each rendering thread's batch state, reused from call to call.
    static BATCH: std::cell::RefCell<(Live, Scratch)> = std::cell::RefCell::default();
}

impl Live {
    fn clear(&mut self) {
        self.truncate(0);
    }

    fn len(&self) -> usize {
        self.slot.len()
    }

    /// Moves path `from` to position `to` ≤ `from` (compaction in place, order kept).
    #[inline]
    fn keep(&mut self, from: usize, to: usize) {
        if from != to {
            self.slot[to] = self.slot[from];
            self.sample.swap(to, from);
            self.ray[to] = self.ray[from];
            self.beta[to] = self.beta[from];
            self.pdf[to] = self.pdf[from];
            self.hit[to] = self.hit[from];
            self.prev_p[to] = self.prev_p[from];
            self.prev_n[to] = self.prev_n[from];
        }
    }

    /// Keeps the first `n` paths.
    fn truncate(&mut self, n: usize) {
        self.slot.truncate(n);
        self.sample.truncate(n);
        self.ray.truncate(n);
        self.beta.truncate(n);
        self.pdf.truncate(n);
        self.hit.truncate(n);
        self.prev_p.truncate(n);
        self.prev_n.truncate(n);
    }
}

/// Per-bounce values of the live paths, the batch's escapes and its shadow rays.
#[derive(Default)]
struct Scratch {
    /// Escaped paths: slot, throughput, direction, BRDF pdf; their texels and what they add.
    esc_slot: Vec<u32>,
    esc_beta: Vec<Rgb>,
    esc_dir: Vec<Vec3>,
    esc_pdf: Vec<f32>,
    lookups: Lookups,
    looked: Vec<(Rgb, f32)>,
    /// The bounce's four sample dimensions: light sample (0, 1), BRDF sample (2, 3).
    u: Vec<[f32; 4]>,
    /// The light samples' uniforms, and the texels drawn for them (scratch of the map's sampling).
    light_u: Vec<Vec2>,
    /// The geometric normal of each light sample's hit: samples below it skip their look-ups.
    normals: Vec<Vec3>,
    draws: Draws,
    light: Vec<Option<EnvSample>>,
    /// The light samples where the scene has lights of its own (instead of `light`).
    scene_light: Vec<Option<LightSample>>,
    /// The light samples among those that chose the map, drawn together.
    map_choices: MapChoices,
    shading: Vec<Option<ShadingPoint>>,
    /// Shadow rays towards light samples that can contribute, with the path's slot and the
    /// radiance it adds when the ray is not blocked.
    shadow: Vec<Ray>,
    shadow_slot: Vec<u32>,
    shadow_radiance: Vec<Rgb>,
    blocked: Vec<bool>,
    /// The candidates of `product`'s resampled light samples.
    product: product::Candidates,
}

/// Bytes of batch state per path in flight: the live paths' arrays and the per-bounce scratch.
pub const BYTES_PER_PATH: usize = std::mem::size_of::<u32>()
    + std::mem::size_of::<Rgb>()
    + std::mem::size_of::<Vec3>()
    + std::mem::size_of::<f32>()
    + Lookups::BYTES_PER_ITEM
    + std::mem::size_of::<(Rgb, f32)>()
    + std::mem::size_of::<u32>()
    + std::mem::size_of::<SampleState>()
    + std::mem::size_of::<Ray>()
    + std::mem::size_of::<Rgb>()
    + std::mem::size_of::<f32>()
    + std::mem::size_of::<Option<Hit>>()
    + 2 * std::mem::size_of::<Vec3>()
    + std::mem::size_of::<Option<LightSample>>()
    + std::mem::size_of::<[f32; 4]>()
    + std::mem::size_of::<Vec2>()
    + std::mem::size_of::<Vec3>()
    + Draws::BYTES_PER_ITEM
    + std::mem::size_of::<Option<EnvSample>>()
    + std::mem::size_of::<Option<ShadingPoint>>()
    + std::mem::size_of::<Ray>()
    + std::mem::size_of::<u32>()
    + std::mem::size_of::<Rgb>()
    + std::mem::size_of::<bool>()
    // With scene lights, where the map's samples go and their uniforms (the rest of
    // `MapChoices` stands in for the map-only buffers, then empty).
    + std::mem::size_of::<u32>()
    + std::mem::size_of::<Vec2>();

/// Whether a backend may trace `ray` ([`Ray::is_valid`]: a camera or mesh with broken values
/// can make one it may not, and Embree aborts on it). A path that makes such a ray ends there
/// with NaN radiance, which the tile layer counts as an invalid sample.
#[inline]
fn traceable(ray: &Ray) -> bool {
    ray.is_valid()
}

impl<'a> Paths<'a> {
    /// Paths over `scene` traced by `accel` under `env`, gathering light as `gather` says.
    pub fn new(
        scene: &'a Scene,
        accel: &'a dyn Accel,
        env: &'a Environment,
        gather: Gathering,
        settings: Settings,
    ) -> Self {
        let half_tan = settings.camera.half_tan();
        let (lights, gather) = SceneLights::new(scene, env, gather);
        Paths {
            surfaces: Surfaces::new(scene),
            lights,
            accel,
            env,
            gather,
            eps: scene.ray_offset(),
            packets: accel.has_packets(),
            half_tan,
            seq: Sequence::new(settings.sampler, settings.seed, settings.spp, settings.scramble),
            settings,
        }
    }

    /// Turns camera-ray packets off or on (where the backend has them); the radiance is the same.
    pub fn set_packets(&mut self, on: bool) {
        self.packets = on && self.accel.has_packets();
    }

    /// The strategy the paths use.
    pub fn gathering(&self) -> Gathering {
        self.gather
    }

    /// `out[i]` = the radiance of one path through `items[i]` and `first[i]` what its camera ray
    /// found (both as long as `items`); the rays traced are added to `rays`. Non-finite values
    /// are returned as they are, and so is NaN for a path that made a ray no backend may trace
    /// ([`Ray::is_valid`]; the path ends there).
    pub fn radiance(&self, items: &[WorkItem], out: &mut [Rgb], first: &mut [FirstHit], rays: &mut RayCounts) {
        self.accel.prepare_thread();
        out.fill(Rgb::ZERO);
        first.fill(FirstHit::default());
        // The batch state lives on with its thread: allocating it per call (hundreds of KiB)
        // cost the page faults of fresh memory on every batch.
        BATCH.with(|b| {
            let mut b = b.borrow_mut();
            let (live, scratch) = &mut *b;
            live.clear();
            self.radiance_with(items, out, first, rays, live, scratch);
        });
    }

    /// [`Paths::radiance`] with the thread's batch state.
    fn radiance_with(
        &self,
        items: &[WorkItem],
        out: &mut [Rgb],
        first: &mut [FirstHit],
        rays: &mut RayCounts,
        live: &mut Live,
        scratch: &mut Scratch,
    ) {
        self.camera_rays(items, live, &mut scratch.u, out);
        rays.camera += live.len() as u64;
        self.trace_camera(live);
        self.camera_hits(live, first);
        let mut depth = 0;
        loop {
            self.escapes(live, scratch, depth, out, first);
            depth += 1;
            if live.len() == 0 {
                break;
            }
            if depth > self.settings.max_depth {
                self.last_emission(live, depth, out);
                break;
            }
            self.bounce(live, scratch, depth, out, rays, first);
            if live.len() == 0 {
                break;
            }
            rays.bounce += live.len() as u64;
            self.accel.intersect_batch(&live.ray, &mut live.hit);
        }
    }

    /// Stage 0: every item's sample state and camera ray through a jittered point of its pixel
    /// (the sequence's first set of dimensions; 0 and 1 jitter the point). The states and
    /// their dimensions are drawn for the whole batch first, so that a pixel's samples share
    /// the hashes of its key and scrambles.
    fn camera_rays(&self, items: &[WorkItem], live: &mut Live, u: &mut Vec<[f32; 4]>, out: &mut [Rgb]) {
        let s = &self.settings;
        debug_assert_eq!(live.len(), 0, "a batch starts with no paths");
        self.seq.start_many(items.iter().map(|item| (item.y * s.width + item.x, item.sample)), &mut live.sample);
        self.seq.next_4d_many(&mut live.sample, u);
        let mut kept = 0;
        for (i, (item, u)) in items.iter().zip(u.iter()).enumerate() {
            let (origin, dir) =
                s.camera.ray_with(self.half_tan, item.x as f32 + u[0], item.y as f32 + u[1], s.width, s.height);
            let ray = Ray::new(origin, dir);
            if !traceable(&ray) {
                out[i] = Rgb::NAN;
                continue;
            }
            live.sample.swap(kept, i);
            kept += 1;
            live.slot.push(i as u32);
            live.ray.push(ray);
            live.beta.push(Rgb::ONE);
            live.pdf.push(0.0);
            live.hit.push(None);
            live.prev_p.push(Vec3::ZERO);
            live.prev_n.push(Vec3::ZERO);
        }
        live.sample.truncate(kept);
    }

    /// Stage 1 for camera rays: packets of [`PACKET`] consecutive items where the backend has
    /// them (a run is the same whatever the batch, as long as the items are whole runs).
    fn trace_camera(&self, live: &mut Live) {
        if !self.packets {
            self.accel.intersect_batch(&live.ray, &mut live.hit);
            return;
        }
        for (r, h) in live.ray.chunks(PACKET).zip(live.hit.chunks_mut(PACKET)) {
            self.accel.intersect_packet(r, h);
        }
    }

    /// Each camera ray's hit flag, and with first-hit AOVs its distance and position.
    fn camera_hits(&self, live: &Live, first: &mut [FirstHit]) {
        let aov = self.settings.first_hit_sums();
        for ((&slot, hit), ray) in live.slot.iter().zip(&live.hit).zip(&live.ray) {
            if let Some(h) = hit {
                let f = &mut first[slot as usize];
                f.hit = true;
                if aov {
                    f.depth = h.t * ray.dir.length();
                    f.position = ray.org + ray.dir * h.t;
                }
            }
        }
    }

    /// Stage 2: paths whose ray escaped add the map's radiance as the strategy weighs it (after
    /// `depth` surface hits) and end; the paths with a hit are compacted to the front. The
    /// escapes' look-ups of the whole batch go to the map together.
    fn escapes(&self, live: &mut Live, scratch: &mut Scratch, depth: u32, out: &mut [Rgb], first: &mut [FirstHit]) {
        let Scratch { esc_slot, esc_beta, esc_dir, esc_pdf, lookups, looked, .. } = scratch;
        esc_slot.clear();
        esc_beta.clear();
        esc_dir.clear();
        esc_pdf.clear();
        let mut kept = 0;
        for i in 0..live.len() {
            if live.hit[i].is_some() {
                live.keep(i, kept);
                kept += 1;
                continue;
            }
            esc_slot.push(live.slot[i]);
            esc_beta.push(live.beta[i]);
            esc_dir.push(live.ray[i].dir);
            esc_pdf.push(live.pdf[i]);
        }
        live.truncate(kept);
        let camera = depth == 0;
        let albedo = camera && self.settings.first_hit_sums();
        let transparent = camera && self.settings.transparent;
        if esc_slot.is_empty() || (transparent && !albedo) {
            return;
        }
        self.gather.on_escapes(self.env, depth, esc_dir, esc_pdf, lookups, looked);
        for ((&slot, &beta), &(le, w)) in esc_slot.iter().zip(esc_beta.iter()).zip(looked.iter()) {
            if albedo {
                first[slot as usize].albedo = le.clamp(Rgb::ZERO, Rgb::ONE);
            }
            if w != 0.0 && !transparent {
                out[slot as usize] += beta * le * w;
            }
        }
    }

    /// Stages 3–7 for the live paths (all with a hit, at surface hit number `depth`).
    fn bounce(
        &self,
        live: &mut Live,
        scratch: &mut Scratch,
        depth: u32,
        out: &mut [Rgb],
        rays: &mut RayCounts,
        first: &mut [FirstHit],
    ) {
        let n = live.len();
        let Scratch {
            u,
            light_u,
            normals,
            draws,
            light,
            scene_light,
            shading,
            shadow,
            shadow_slot,
            shadow_radiance,
            blocked,
            product,
            ..
        } = scratch;
        // 3. Every hit draws the same dimensions, used or not, so that a sample's values never
        // depend on the strategy's choices.
        self.seq.next_4d_many(&mut live.sample, u);
        // 4. Shading points, the vertex-normal fetches of the whole batch together: first, so
        // that the light samples below a hit's surface (which add nothing) skip their look-ups.
        shading.clear();
        shading
            .extend(live.hit.iter().zip(&live.ray).map(|(h, r)| h.as_ref().and_then(|h| self.surfaces.at(h, r.dir))));
        if depth == 1 && self.settings.first_hit_sums() {
            for (&slot, sh) in live.slot.iter().zip(shading.iter()) {
                if let Some(sh) = sh {
                    let f = &mut first[slot as usize];
                    f.albedo = sh.phong.rho_d() + sh.phong.rho_s();
                    f.normal = sh.frame.n;
                }
            }
        }
        // 5. Light samples, drawn for the whole batch, so that their table look-ups are in
        // flight together. A hit that draws k > 1 takes the others' uniforms from further sets
        // of four dimensions (two samples a set), so its samples are light[k·i..k·(i+1)].
        let k = self.gather.light_count(depth) as usize;
        let scene_lights = self.lights.as_ref().filter(|l| l.sampled());
        if scene_lights.is_some() || self.gather.samples_light() {
            self.light_uniforms(live, u, k, light_u);
        }
        if let Some(sl) = scene_lights {
            sl.sample_many(self.env, &self.surfaces, shading, light_u, k, &mut scratch.map_choices, scene_light);
            rays.extra_light += ((k - 1) * n) as u64;
        } else if self.gather.resamples() {
            // `product`: each light sample resampled from candidates (see `product.rs`). With
            // scene lights the light choice above samples the map, weighted as under `env`.
            self.product_samples(live, u, shading, k, product, light);
            rays.extra_light += ((k - 1) * n) as u64;
        } else if self.gather.samples_light() {
            // A hit without a shading point gets the zero normal: all its samples are culled.
            normals.clear();
            for sh in shading.iter() {
                let ng = sh.as_ref().map_or(Vec3::ZERO, |sh| sh.ng);
                normals.extend(std::iter::repeat_n(ng, k));
            }
            self.gather.light_samples(self.env, light_u, normals, draws, light);
            rays.extra_light += ((k - 1) * n) as u64;
        } else {
            light.clear();
            light.resize(n * k, None);
        }
        // 6. Light samples through the BRDF, BRDF samples, roulette; continuing paths compacted.
        shadow.clear();
        shadow_slot.clear();
        shadow_radiance.clear();
        let mut kept = 0;
        for i in 0..n {
            let Some(sh) = &shading[i] else { continue };
            let dir = live.ray[i].dir;
            let wo = sh.frame.to_local(-dir);
            let beta = live.beta[i];
            // Emission: full weight for camera rays and where no emitter is light-sampled;
            // otherwise as the strategy weighs a BRDF sample that finds an emitter.
            if sh.le != Rgb::ZERO {
                let w = self.emission_weight(live, i, depth, sh.p);
                if w != 0.0 {
                    out[live.slot[i] as usize] += beta * sh.le * w;
                }
            }
            let mut broken = false;
            for j in k * i..k * (i + 1) {
                let found = match scene_lights {
                    Some(sl) => scene_light[j].as_ref().and_then(|ls| self.direct_light(sl, sh, wo, ls, k as u32)),
                    None => light[j].as_ref().and_then(|es| self.direct(sh, wo, es, k as u32)),
                };
                if let Some((ray, l)) = found {
                    if traceable(&ray) {
                        shadow.push(ray);
                        shadow_slot.push(live.slot[i]);
                        shadow_radiance.push(beta * l);
                    } else {
                        broken = true;
                        break;
                    }
                }
            }
            if broken {
                out[live.slot[i] as usize] = Rgb::NAN;
                continue;
            }
            let Some(bs) = sh.phong.sample_2d(wo, Vec2::new(u[i][2], u[i][3])) else { continue };
            let wi = sh.frame.to_world(bs.wi);
            // A direction on the shading normal's side but below the true surface would leak
            // light through it: such a sample gets weight zero.
            if wi.dot(sh.ng) <= 0.0 {
                continue;
            }
            let mut beta = beta * bs.weight;
            if depth >= RR_DEPTH {
                let survive = survival(beta);
                if self.seq.decision(&live.sample[i], depth) >= survive {
                    continue;
                }
                beta /= survive;
            }
            let ray = Ray::new(sh.p + sh.ng * self.eps, wi);
            if !traceable(&ray) {
                out[live.slot[i] as usize] = Rgb::NAN;
                continue;
            }
            live.keep(i, kept);
            live.ray[kept] = ray;
            live.beta[kept] = beta;
            live.pdf[kept] = bs.pdf;
            live.prev_p[kept] = sh.p;
            live.prev_n[kept] = sh.ng;
            kept += 1;
        }
        live.truncate(kept);
        // 7. The batch's shadow rays together; unblocked light samples add their radiance.
        rays.shadow += shadow.len() as u64;
        blocked.clear();
        blocked.resize(shadow.len(), false);
        self.accel.occluded_batch(shadow, blocked);
        for ((&slot, &l), &b) in shadow_slot.iter().zip(shadow_radiance.iter()).zip(blocked.iter()) {
            if !b {
                out[slot as usize] += l;
            }
        }
    }

    /// The uniforms of each live path's k light samples into `light_u` (`light_u[k·i..k·(i+1)]`
    /// for path i): the bounce's first two dimensions, then, for k > 1, further sets of four
    /// (two samples a set).
    fn light_uniforms(&self, live: &mut Live, u: &[[f32; 4]], k: usize, light_u: &mut Vec<Vec2>) {
        light_u.clear();
        if k == 1 {
            light_u.extend(u.iter().map(|u| Vec2::new(u[0], u[1])));
            return;
        }
        for (s, u) in live.sample.iter_mut().zip(u.iter()) {
            light_u.push(Vec2::new(u[0], u[1]));
            let mut extra = [0.0; 4];
            for j in 1..k {
                if j % 2 == 1 {
                    extra = self.seq.next_4d(s);
                }
                let o = 2 * ((j - 1) % 2);
                light_u.push(Vec2::new(extra[o], extra[o + 1]));
            }
        }
    }

    /// The weight of the emission live path `i` finds at its hit number `depth` (at `p`): 1
    /// for a camera ray or without emitters to sample, else the strategy's for the BRDF sample
    /// that left the previous hit.
    #[inline]
    fn emission_weight(&self, live: &Live, i: usize, depth: u32, p: Vec3) -> f32 {
        match (&self.lights, &live.hit[i]) {
            (Some(sl), Some(hit)) if depth > 1 => sl.emission_weight(
                hit,
                live.ray[i].dir,
                p,
                live.prev_p[i],
                live.prev_n[i],
                live.pdf[i],
                self.gather.light_count(depth - 1),
            ),
            _ => 1.0,
        }
    }

    /// The emission of the hits past the last bounce (hit number `depth` = max depth + 1),
    /// weighted as [`Paths::emission_weight`]: its light samples, at the last bounce, already
    /// count part of that light, so the BRDF's share must count too. Only where the scene has
    /// emitters (without them nothing is emitted, and the stage is skipped).
    fn last_emission(&self, live: &Live, depth: u32, out: &mut [Rgb]) {
        if !self.lights.as_ref().is_some_and(|l| l.has_emitters()) {
            return;
        }
        for i in 0..live.len() {
            let Some(hit) = &live.hit[i] else { continue };
            if hit.ng.dot(live.ray[i].dir) >= 0.0 {
                continue;
            }
            let le = self.surfaces.emission(hit.geom, hit.prim, hit.u, hit.v);
            if le == Rgb::ZERO {
                continue;
            }
            let p = live.ray[i].org + live.ray[i].dir * hit.t;
            let w = self.emission_weight(live, i, depth, p);
            if w != 0.0 {
                out[live.slot[i] as usize] += live.beta[i] * le * w;
            }
        }
    }

    /// [`Paths::direct`] of a light sample of the scene's lights (or the map among them).
    #[inline]
    fn direct_light(
        &self,
        sl: &SceneLights,
        sh: &ShadingPoint,
        wo: Vec3,
        ls: &LightSample,
        n: u32,
    ) -> Option<(Ray, Rgb)> {
        if ls.pdf <= 0.0 || ls.dir.dot(sh.ng) <= 0.0 || ls.radiance == Rgb::ZERO {
            return None;
        }
        let wi = sh.frame.to_local(ls.dir);
        let (f, bsdf_pdf) = sh.phong.eval_pdf(wo, wi);
        if f == Rgb::ZERO {
            return None;
        }
        let w = sl.light_weight(ls, n, bsdf_pdf);
        if w == 0.0 {
            return None;
        }
        let ray = sl.shadow_ray(ls, sh.p + sh.ng * self.eps);
        // A light at the ray's origin (no segment to test) brings nothing.
        if ray.tfar.is_nan() || ray.tfar <= 0.0 {
            return None;
        }
        Some((ray, f * wi.z * ls.radiance * (w / (n as f32 * ls.pdf))))
    }

    /// The shadow ray of one of a hit's `n` light samples (not yet checked: [`traceable`]) and
    /// the radiance it brings (before β) when unblocked, weighted for the strategy and divided
    /// by n; None when it cannot contribute.
    #[inline]
    fn direct(&self, sh: &ShadingPoint, wo: Vec3, es: &EnvSample, n: u32) -> Option<(Ray, Rgb)> {
        if es.pdf <= 0.0 || es.dir.dot(sh.ng) <= 0.0 {
            return None;
        }
        let wi = sh.frame.to_local(es.dir);
        let (f, bsdf_pdf) = sh.phong.eval_pdf(wo, wi);
        if f == Rgb::ZERO || es.radiance == Rgb::ZERO {
            return None;
        }
        let w = self.gather.light_weight_of(n, es.pdf, bsdf_pdf);
        // n = 1 divides by the pdf alone, so that one sample's radiance keeps its bits.
        let pdf = if n == 1 { es.pdf } else { n as f32 * es.pdf };
        Some((Ray::new(sh.p + sh.ng * self.eps, es.dir), f * wi.z * es.radiance * (w / pdf)))
    }
}

#[cfg(test)]
mod oracle;
mod product;
