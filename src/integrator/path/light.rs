//! The light of the path layer: the uniforms of a bounce's light samples, the weight of the
//! emission a path finds, and what a light sample brings through a hit's BRDF.

use glam::{Vec2, Vec3};

use super::{Live, Paths};
use crate::accel::Ray;
use crate::env::EnvSample;
use crate::integrator::direct::{LightSample, SceneLights};
use crate::integrator::shading::ShadingPoint;
use crate::Rgb;

impl Paths<'_> {
    /// The uniforms of each live path's k light samples into `light_u` (`light_u[k·i..k·(i+1)]`
    /// for path i): the bounce's first two dimensions, then, for k > 1, further sets of four
    /// (two samples a set).
    pub(super) fn light_uniforms(&self, live: &mut Live, u: &[[f32; 4]], k: usize, light_u: &mut Vec<Vec2>) {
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
    pub(super) fn emission_weight(&self, live: &Live, i: usize, depth: u32, p: Vec3) -> f32 {
        match (&self.lights, &live.hit[i]) {
            (Some(sl), Some(hit)) if depth > 1 => sl.emission_weight(
                hit,
                live.ray[i].dir,
                p,
                &live.prev[i],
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
    pub(super) fn last_emission(&self, live: &Live, depth: u32, out: &mut [Rgb]) {
        if !self.lights.as_ref().is_some_and(|l| l.has_emitters()) {
            return;
        }
        for i in 0..live.len() {
            let Some(hit) = &live.hit[i] else { continue };
            let le = self.surfaces.emission_seen(hit, live.ray[i].dir);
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
    pub(super) fn direct_light(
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

    /// The shadow ray of one of a hit's `n` light samples (not yet checked: [`traceable`](super::traceable)) and
    /// the radiance it brings (before β) when unblocked, weighted for the strategy and divided
    /// by n; None when it cannot contribute.
    #[inline]
    pub(super) fn direct(&self, sh: &ShadingPoint, wo: Vec3, es: &EnvSample, n: u32) -> Option<(Ray, Rgb)> {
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
