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
//!
//! The stages are here; their batch state is in `path/state.rs`, and the light they gather (light
//! samples' uniforms, emission weights, a light sample through the BRDF) in `path/light.rs`.

use glam::{Vec2, Vec3};

use super::direct::{LeftFrom, SceneLights};
use super::rendered::RayCounts;
use super::settings::Settings;
use super::shading::Surfaces;
use super::strategy::{Escaping, Gathering};
use crate::accel::{Accel, Ray, PACKET};
use crate::env::Environment;
use crate::film::aov::FirstHit;
use crate::light::Shares;
use crate::sampling::Sequence;
use crate::scene::Scene;
use crate::Rgb;
use seen::EdgeRays;
pub use state::BYTES_PER_PATH;
use state::{Live, Scratch, BATCH};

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
    /// The sample sequence every path draws from (its per-path state is a [`SampleState`](crate::sampling::SampleState)).
    seq: Sequence,
    /// Ray-origin offset along the geometric normal, proportional to the scene's size so that a
    /// continuation ray clears its own surface's rounding error without skipping real contacts.
    eps: f32,
    /// Trace camera rays in packets (when the backend has them).
    packets: bool,
    /// The camera's tan(yfov/2), computed once rather than per ray.
    half_tan: f32,
    /// More camera rays for the direct light of pixels on an emitter's edge (`seen.rs`), where
    /// the scene has emitters and `--edge-rays` is above 1.
    edge: Option<EdgeRays>,
}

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
        let seq = Sequence::new(settings.sampler, settings.seed, settings.spp, settings.scramble);
        let emitters = lights.as_ref().is_some_and(|l| l.has_emitters());
        let edge = if emitters {
            EdgeRays::new(
                settings.edge_rays,
                &seq,
                settings.seed,
                settings.scramble,
                settings.width as usize * settings.height as usize,
            )
        } else {
            None
        };
        Paths {
            surfaces: Surfaces::new(scene),
            lights,
            accel,
            env,
            gather,
            eps: scene.ray_offset(),
            packets: accel.has_packets(),
            half_tan,
            seq,
            edge,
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
        self.edge_rays(items, &mut scratch.edge, out, rays);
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
            live.prev.push(LeftFrom::default());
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
        let Scratch { esc_slot, esc_beta, esc_dir, esc_pdf, esc_share, lookups, looked, .. } = scratch;
        esc_slot.clear();
        esc_beta.clear();
        esc_dir.clear();
        esc_pdf.clear();
        esc_share.clear();
        // Past the camera ray, where light samples may choose a scene light, the map's share of
        // them at the hit the escaping ray left weighs the escape.
        let shares = self.lights.as_ref().is_some_and(|l| depth > 0 && l.sampled());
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
            if shares {
                esc_share.push(live.prev[i].shares.env);
            }
        }
        live.truncate(kept);
        let camera = depth == 0;
        let albedo = camera && self.settings.first_hit_sums();
        let transparent = camera && self.settings.transparent;
        if esc_slot.is_empty() || (transparent && !albedo) {
            return;
        }
        let esc = Escaping { dirs: esc_dir, bsdf_pdf: esc_pdf, env_share: shares.then_some(esc_share.as_slice()) };
        self.gather.on_escapes(self.env, depth, esc, lookups, looked);
        let own = &scratch.edge.own;
        for ((&slot, &beta), &(le, w)) in esc_slot.iter().zip(esc_beta.iter()).zip(looked.iter()) {
            if albedo {
                first[slot as usize].albedo = le.clamp(Rgb::ZERO, Rgb::ONE);
            }
            // A camera ray on an emitter's edge sees one of its pixel's K shares.
            let w = if camera && !own.is_empty() { w * own[slot as usize] } else { w };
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
            let (map, shares) = (&mut scratch.map_choices, &mut scratch.shares);
            sl.sample_many(self.env, &self.surfaces, shading, light_u, k, map, shares, scene_light);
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
                let own = &scratch.edge.own;
                let w = if depth == 1 && !own.is_empty() { w * own[live.slot[i] as usize] } else { w };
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
            let shares = if scene_lights.is_some() { scratch.shares[i] } else { Shares::default() };
            live.prev[kept] = LeftFrom { p: sh.p, n: sh.ng, shares };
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
}

mod light;
#[cfg(test)]
mod oracle;
mod product;
mod seen;
mod state;
