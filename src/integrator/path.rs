//! The path layer: the radiance of a list of work items, each one path through one pixel sample.
//!
//! The seam the tile layer (`tiles.rs`) calls is [`Paths::radiance`]: an ordered slice of
//! (pixel, sample index) items in, one radiance per item out, plus the rays traced. Every value
//! is a function of (seed, pixel, sample index) alone, so how the tile layer orders, splits or
//! batches its items never changes a bit of them. This implementation traces one path at a time;
//! where the backend has packets, runs of [`PACKET`] consecutive items trace their camera rays
//! together (same hits as one by one).

use glam::Vec3;

use super::rendered::RayCounts;
use super::settings::Settings;
use super::shading::{ShadingPoint, Surfaces};
use super::strategy::Gathering;
use crate::accel::{Accel, Hit, Ray, PACKET};
use crate::env::{EnvSample, Environment};
use crate::sampling::{PixelSampler, Sampler};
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

/// Paths through one scene, backend and environment, as the settings ask.
pub(crate) struct Paths<'a> {
    surfaces: Surfaces<'a>,
    accel: &'a dyn Accel,
    env: &'a Environment,
    gather: Gathering,
    settings: Settings,
    /// Ray-origin offset along the geometric normal, proportional to the scene's size so that a
    /// continuation ray clears its own surface's rounding error without skipping real contacts.
    eps: f32,
    /// Trace camera rays in packets (when the backend has them).
    packets: bool,
    /// The camera's tan(yfov/2), computed once rather than per ray.
    half_tan: f32,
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
        Paths {
            surfaces: Surfaces::new(scene),
            accel,
            env,
            gather,
            eps: scene.ray_offset(),
            packets: accel.has_packets(),
            half_tan,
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

    /// `out[i]` = the radiance of one path through `items[i]` (`out` as long as `items`); the
    /// rays traced are added to `rays`. Non-finite values are returned as they are, and so is NaN
    /// for a path that made a ray no backend may trace ([`Ray::is_valid`]; the path ends there).
    pub fn radiance(&self, items: &[WorkItem], out: &mut [Rgb], rays: &mut RayCounts) {
        self.accel.prepare_thread();
        let s = &self.settings;
        let mut sampler = PixelSampler::new(s.sampler, s.seed, s.spp, s.scramble);
        if !self.packets {
            for (item, l) in items.iter().zip(out.iter_mut()) {
                sampler.start(item.y * s.width + item.x, item.sample);
                let ray = self.camera_ray(item.x, item.y, &mut sampler);
                *l = self.trace(ray, None, &mut sampler, rays);
            }
            return;
        }
        // Each packet ray's sampler, saved after its camera dimensions were drawn, so that its
        // path continues from the same state as when traced alone (no value is drawn twice).
        let mut samplers: [PixelSampler; PACKET] = std::array::from_fn(|_| sampler.clone());
        let mut cam = [Ray::new(Vec3::ZERO, Vec3::Z); PACKET];
        let mut cam_hits = [None; PACKET];
        for (run, ls) in items.chunks(PACKET).zip(out.chunks_mut(PACKET)) {
            let n = run.len();
            for ((item, r), sp) in run.iter().zip(cam.iter_mut()).zip(samplers.iter_mut()) {
                sampler.start(item.y * s.width + item.x, item.sample);
                *r = self.camera_ray(item.x, item.y, &mut sampler);
                sp.clone_from(&sampler);
            }
            // A ray no backend may trace goes to `trace` alone, which ends its path (invalid).
            let packed = cam[..n].iter().all(Ray::is_valid);
            if packed {
                self.accel.intersect_packet(&cam[..n], &mut cam_hits[..n]);
            }
            for (j, l) in ls.iter_mut().enumerate() {
                *l = self.trace(cam[j], packed.then_some(cam_hits[j]), &mut samplers[j], rays);
            }
        }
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
                if let Some((le, w)) = self.gather.on_escape(self.env, ray.dir, depth, bsdf_pdf) {
                    radiance += beta * le * w;
                }
                break;
            };
            depth += 1;
            if depth > self.settings.max_depth {
                break;
            }
            // Every hit draws the same dimensions, used or not, so that a sample's values never
            // depend on the strategy's choices.
            let u_light = sampler.next_2d();
            let u_comp = sampler.next_1d();
            let u_bsdf = sampler.next_2d();
            let u_rr = sampler.next_1d();
            // The light sample needs only u_light: drawn before the hit's shading data is read,
            // its environment-table cache misses overlap with those of the vertex fetches.
            let light = if self.gather.samples_light() { self.env.sample(u_light) } else { None };
            let Some(sh) = self.surfaces.at(&hit, ray.dir) else { break };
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
            if depth >= RR_DEPTH {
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
    fn direct(&self, sh: &ShadingPoint, wo: Vec3, es: EnvSample, rays: &mut RayCounts) -> Rgb {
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
        let w = self.gather.light_weight(es.pdf, bsdf_pdf);
        f * wi.z * es.radiance * (w / es.pdf)
    }
}
