//! The lights a scene brings, gathered once per render for next-event estimation (SPEC section
//! 4, Lights): its emissive triangles (one-sided, front faces) and its punctual lights, and how
//! a light sample chooses among them and the map.
//!
//! A light sample first chooses a group ([`Shares`]) in proportion to an estimate of the
//! irradiance each brings to the shading point (p, n) — the power arriving there
//! ([`Lights::shares_at`]): the map's from its band-limited projection
//! ([`crate::env::Irradiance`]), the punctual lights' as I·cos θ/r² (spot: times its falloff;
//! directional: E·cos θ), the emissive triangles' from the light tree's importance of all of them
//! (Φ·cos θ′/d² times the cosine bound, over π). Within the punctual group a light is chosen by
//! the same estimate where there are at most [`FEW`], else by power; among the triangles by power
//! where there are at most [`FEW`], else by the light tree ([`tree`]). The shares of a point are
//! kept with the path that leaves it, and the choice within the area group can be evaluated
//! again for MIS ([`Lights::area_pmf`]), bit for bit the probability sampling used.
//!
//! The method, its choices and their reasons: `docs/methods/lights.md`.

pub mod punctual;
pub mod tree;
pub mod triangle;

use glam::{Vec2, Vec3};
use std::f32::consts::PI;

use crate::bsdf::Material;
use crate::sampling::ONE_MINUS_EPSILON;
use crate::scene::{Punctual, Scene};
use crate::{luminance, Rgb};
use tree::{LightBounds, LightTree};

/// At most this many emissive triangles are chosen by power alone; more go into a light tree.
pub const FEW: usize = 8;

/// One emissive triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Emitter {
    /// Its corners (counter-clockwise seen from the side it emits to).
    pub v: [Vec3; 3],
    /// Mesh index in [`Scene::meshes`].
    pub mesh: u32,
    /// Triangle index within the mesh.
    pub prim: u32,
}

/// How emitters are chosen within their group.
#[derive(Clone, Debug)]
enum Choice {
    /// By power: the cumulative sums (cdf[i] = Σ_{j<i+1} p_j, the last 1) and pmf.
    Power { cdf: Vec<f32>, pmf: Vec<f32> },
    /// By the light tree's importance at the shading point.
    Tree(LightTree),
}

impl Choice {
    /// Choice by power of items with powers `power` (None when all are zero).
    fn by_power(power: &[f32]) -> Option<Self> {
        let total: f64 = power.iter().map(|&p| p as f64).sum();
        if !(total > 0.0 && total.is_finite()) {
            return None;
        }
        let pmf: Vec<f32> = power.iter().map(|&p| (p as f64 / total) as f32).collect();
        let mut acc = 0.0f64;
        let mut cdf: Vec<f32> = power
            .iter()
            .map(|&p| {
                acc += p as f64 / total;
                acc as f32
            })
            .collect();
        if let Some(last) = cdf.iter().rposition(|&c| c > 0.0) {
            for c in &mut cdf[last..] {
                *c = 1.0;
            }
        }
        Some(Choice::Power { cdf, pmf })
    }

    /// (item, probability, `u` rescaled into [0,1)), None where nothing can be chosen.
    #[inline]
    fn sample(&self, p: Vec3, n: Vec3, u: f32) -> Option<(usize, f32, f32)> {
        match self {
            Choice::Tree(t) => t.sample(p, n, u),
            Choice::Power { cdf, pmf } => {
                let i = cdf.partition_point(|&c| c <= u).min(cdf.len() - 1);
                let q = pmf[i];
                if q <= 0.0 {
                    return None;
                }
                let lo = if i == 0 { 0.0 } else { cdf[i - 1] };
                Some((i, q, ((u - lo) / q).clamp(0.0, ONE_MINUS_EPSILON)))
            }
        }
    }

    /// The probability [`Choice::sample`] picks `i` at (p, n).
    #[inline]
    fn pmf(&self, i: usize, p: Vec3, n: Vec3) -> f32 {
        match self {
            Choice::Tree(t) => t.pmf(i, p, n),
            Choice::Power { pmf, .. } => pmf.get(i).copied().unwrap_or(0.0),
        }
    }
}

/// The probabilities of a light sample's three groups (summing to 1, or all 0).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Shares {
    /// The map.
    pub env: f32,
    /// The punctual lights.
    pub punctual: f32,
    /// The emissive triangles.
    pub area: f32,
}

impl Shares {
    /// Whether any scene light is sampled (else only the map is, as without scene lights).
    pub fn scene_lights(&self) -> bool {
        self.punctual > 0.0 || self.area > 0.0
    }
}

/// What a light sample chose, with the probability of the choice.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Chosen {
    /// The map, with its two uniforms (the first rescaled into [0,1)).
    Env(Vec2),
    /// Punctual light `index`.
    Punctual { index: usize, pmf: f32 },
    /// Emitter `index`, with its two uniforms for the triangle (the first rescaled).
    Area { index: usize, pmf: f32, u: Vec2 },
}

/// The scene's emitters and punctual lights, and how to choose among them.
#[derive(Clone, Debug, Default)]
pub struct Lights {
    /// The emissive triangles (zero-area ones skipped).
    pub emitters: Vec<Emitter>,
    /// Per mesh, the emitter index of each triangle (u32::MAX: none); empty for meshes whose
    /// material does not emit.
    index: Vec<Vec<u32>>,
    /// The emitters' estimated power (luminance, W): π·A·Y(emission × mean texture).
    pub area_power: f64,
    area_choice: Option<Choice>,
    /// The punctual lights and their estimated power.
    pub punctual: Vec<Punctual>,
    /// Σ of the punctual lights' power.
    pub punctual_power: f64,
    punctual_choice: Option<Choice>,
    /// Σ power / (4π R²), R the scene's bounding radius: the punctual group's irradiance
    /// estimate where it has more than [`FEW`] lights (the mean over the scene's sphere).
    punctual_mean: f32,
    /// The union of the emitters' bounds: the area group's irradiance estimate is its importance.
    area_bounds: Option<LightBounds>,
    /// Emissive triangles skipped for zero area.
    pub zero_area: usize,
}

/// The mean of a material's emissive texture (1 without one), for power estimates only.
fn mean_emission(scene: &Scene, m: &Material) -> Rgb {
    let Some(t) = m.emissive_texture.and_then(|t| scene.textures.get(t.index)) else { return m.emission };
    let (w, h) = (t.width() as i64, t.height() as i64);
    if w == 0 || h == 0 {
        return m.emission;
    }
    let mut sum = glam::DVec3::ZERO;
    for y in 0..h {
        for x in 0..w {
            sum += m.emission_at(Some(t.texel(x, y))).as_dvec3();
        }
    }
    (sum / (w * h) as f64).as_vec3()
}

impl Lights {
    /// The lights of `scene`: the triangles of every mesh whose material emits, and its
    /// punctual lights.
    pub fn new(scene: &Scene) -> Self {
        let mut lights = Lights { index: vec![Vec::new(); scene.meshes.len()], ..Default::default() };
        let mut bounds = Vec::new();
        let mut power = Vec::new();
        // Each material's mean emitted luminance, once (a texture's mean reads all its texels).
        let mut mean: Vec<Option<f32>> = vec![None; scene.materials.len()];
        for (mi, mesh) in scene.meshes.iter().enumerate() {
            let Some(m) = scene.materials.get(mesh.material as usize) else { continue };
            if m.emission == Rgb::ZERO {
                continue;
            }
            let y = *mean[mesh.material as usize].get_or_insert_with(|| luminance(mean_emission(scene, m)).max(0.0));
            let mut index = vec![u32::MAX; mesh.indices.len()];
            for (prim, slot) in index.iter_mut().enumerate() {
                let v = mesh.triangle(prim);
                let area = 0.5 * (v[1] - v[0]).cross(v[2] - v[0]).length();
                if !(area > 0.0 && area.is_finite()) {
                    lights.zero_area += 1;
                    continue;
                }
                *slot = lights.emitters.len() as u32;
                let phi = PI * area * y;
                lights.emitters.push(Emitter { v, mesh: mi as u32, prim: prim as u32 });
                bounds.push(LightBounds::triangle(&v, phi));
                power.push(phi);
                lights.area_power += phi as f64;
            }
            lights.index[mi] = index;
        }
        lights.area_bounds = bounds.iter().copied().reduce(|a, b| a.union(&b));
        lights.area_choice = if lights.emitters.len() <= FEW {
            Choice::by_power(&power)
        } else {
            LightTree::new(&bounds).map(Choice::Tree)
        };
        let radius = scene.bounding_sphere().1;
        lights.punctual = scene.lights.iter().map(|l| l.light).collect();
        let pp: Vec<f32> = lights.punctual.iter().map(|l| punctual::power(l, radius)).collect();
        lights.punctual_power = pp.iter().map(|&p| p as f64).sum();
        lights.punctual_choice = Choice::by_power(&pp);
        lights.punctual_mean = (lights.punctual_power / (4.0 * std::f64::consts::PI * (radius as f64).powi(2))) as f32;
        lights
    }

    /// Whether the scene has no light of its own (no emitter, no punctual light).
    pub fn is_empty(&self) -> bool {
        self.emitters.is_empty() && self.punctual.is_empty()
    }

    /// The groups a render samples, with shares by power over the whole scene: the map's
    /// `env_power` (None where the map is not light-sampled), the punctual lights always, the
    /// triangles where `area_sampled`. With no scene light sampled the map has share 1 exactly.
    /// A shading point's own shares ([`Lights::shares_at`]) are positive only for these groups;
    /// these shares serve where its estimates are not finite.
    pub fn shares(&self, env_power: Option<f64>, area_sampled: bool) -> Shares {
        let env = env_power.filter(|p| *p > 0.0 && p.is_finite()).unwrap_or(0.0);
        let punct = if self.punctual_choice.is_some() { self.punctual_power } else { 0.0 };
        let area = if area_sampled && self.area_choice.is_some() { self.area_power } else { 0.0 };
        if punct + area == 0.0 {
            return Shares { env: if env > 0.0 { 1.0 } else { 0.0 }, punctual: 0.0, area: 0.0 };
        }
        let total = env + punct + area;
        Shares { env: (env / total) as f32, punctual: (punct / total) as f32, area: (area / total) as f32 }
    }

    /// The estimated irradiance (luminance) each of the first [`FEW`] punctual lights brings to
    /// (p, n) into `out`, and their sum: Y(I/r²·falloff, or E)·max(0, n·ω), exactly zero where the
    /// light cannot light the point (behind its surface, outside its cone).
    #[inline]
    fn punctual_estimates(&self, p: Vec3, n: Vec3, out: &mut [f32; FEW]) -> f32 {
        let mut sum = 0.0;
        for (o, l) in out.iter_mut().zip(&self.punctual) {
            *o = punctual::incident(l, p).map_or(0.0, |i| luminance(i.l) * i.dir.dot(n).max(0.0));
            sum += *o;
        }
        sum
    }

    /// The groups' shares of a light sample at point `p` with geometric normal `n`: each group
    /// in proportion to its estimated irradiance there — the map's `env` (0 where it is not
    /// light-sampled), the punctual lights' ([`Lights::punctual_estimates`], or their mean over
    /// the scene where they are many), the triangles' importance/π (0 unless `groups.area` > 0) —
    /// among the groups `groups` samples (the render's [`Lights::shares`]). `groups` itself
    /// where it samples one group only, or where the estimates are not finite; all zero where
    /// none of several groups can light the point.
    #[inline]
    pub fn shares_at(&self, groups: &Shares, env: f32, p: Vec3, n: Vec3) -> Shares {
        // One group alone takes every sample (its share is exactly 1): nothing to estimate.
        // Where it cannot light the point, its own sampling finds that out.
        if (groups.env > 0.0) as u8 + (groups.punctual > 0.0) as u8 + (groups.area > 0.0) as u8 <= 1 {
            return *groups;
        }
        let env = if groups.env > 0.0 { env } else { 0.0 };
        let punctual = if groups.punctual <= 0.0 {
            0.0
        } else if self.punctual.len() <= FEW {
            self.punctual_estimates(p, n, &mut [0.0; FEW])
        } else {
            self.punctual_mean
        };
        let area = match &self.area_bounds {
            Some(b) if groups.area > 0.0 => b.importance(p, n) * (1.0 / PI),
            _ => 0.0,
        };
        let total = env + punctual + area;
        if !total.is_finite() {
            return *groups;
        }
        if total <= 0.0 {
            return Shares { env: 0.0, punctual: 0.0, area: 0.0 };
        }
        let inv = 1.0 / total;
        Shares { env: env * inv, punctual: punctual * inv, area: area * inv }
    }

    /// Chooses what light sample `u` samples at point `p` with normal `n`: the group by
    /// `shares` (of this point: [`Lights::shares_at`]) and `u.x`, then within it, `u.x` rescaled
    /// into the chosen interval each time (so the choice takes no sample dimension of its own);
    /// None when nothing can be chosen.
    pub fn choose(&self, shares: &Shares, p: Vec3, n: Vec3, u: Vec2) -> Option<Chosen> {
        let x = u.x;
        if x < shares.env {
            return Some(Chosen::Env(Vec2::new((x / shares.env).min(ONE_MINUS_EPSILON), u.y)));
        }
        let x = x - shares.env;
        if x < shares.punctual {
            let r = (x / shares.punctual).min(ONE_MINUS_EPSILON);
            let (index, q) = self.choose_punctual(p, n, r)?;
            return Some(Chosen::Punctual { index, pmf: shares.punctual * q });
        }
        if shares.area <= 0.0 {
            return None;
        }
        let r = ((x - shares.punctual) / shares.area).clamp(0.0, ONE_MINUS_EPSILON);
        let (index, q, r) = self.area_choice.as_ref()?.sample(p, n, r)?;
        Some(Chosen::Area { index, pmf: shares.area * q, u: Vec2::new(r, u.y) })
    }

    /// A punctual light by `r` ∈ [0,1) and its probability: by the estimates at (p, n) where
    /// there are at most [`FEW`], else by power.
    #[inline]
    fn choose_punctual(&self, p: Vec3, n: Vec3, r: f32) -> Option<(usize, f32)> {
        if self.punctual.len() > FEW {
            let (index, q, _) = self.punctual_choice.as_ref()?.sample(p, n, r)?;
            return Some((index, q));
        }
        let mut est = [0.0; FEW];
        let total = self.punctual_estimates(p, n, &mut est);
        if !(total > 0.0 && total.is_finite()) {
            return None;
        }
        let target = r * total;
        let mut acc = 0.0;
        let last = self.punctual.len() - 1;
        for (i, &e) in est[..=last].iter().enumerate() {
            acc += e;
            if e > 0.0 && (target < acc || i == last) {
                return Some((i, e / total));
            }
        }
        // Rounding left `target` past the sum: the last light that can light the point.
        let i = est[..=last].iter().rposition(|&e| e > 0.0)?;
        Some((i, est[i] / total))
    }

    /// The emitter of triangle `prim` of mesh `mesh`, if it is one.
    #[inline]
    pub fn emitter_of(&self, mesh: u32, prim: u32) -> Option<usize> {
        let i = *self.index.get(mesh as usize)?.get(prim as usize)?;
        (i != u32::MAX).then_some(i as usize)
    }

    /// The probability that a light sample at (p, n) chooses emitter `i`: its group's share
    /// there (`shares`, from [`Lights::shares_at`]) times the choice within it, as
    /// [`Lights::choose`] computes it.
    #[inline]
    pub fn area_pmf(&self, shares: &Shares, i: usize, p: Vec3, n: Vec3) -> f32 {
        match &self.area_choice {
            Some(c) if shares.area > 0.0 => shares.area * c.pmf(i, p, n),
            _ => 0.0,
        }
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.emitters.len() * std::mem::size_of::<Emitter>()
            + self.index.iter().map(|v| v.len() * 4).sum::<usize>()
            + match &self.area_choice {
                Some(Choice::Tree(t)) => t.memory_bytes(),
                Some(Choice::Power { cdf, .. }) => cdf.len() * 8,
                None => 0,
            }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn choice_by_power_rescales_its_uniform_and_reports_its_pmf() {
        let c = Choice::by_power(&[1.0, 0.0, 3.0]).expect("choice");
        assert_eq!(c.sample(Vec3::ZERO, Vec3::Y, 0.1), Some((0, 0.25, 0.4)));
        let (i, q, r) = c.sample(Vec3::ZERO, Vec3::Y, 0.625).expect("some");
        assert_eq!((i, q), (2, 0.75));
        assert!((r - 0.5).abs() < 1e-6);
        assert_eq!(c.pmf(1, Vec3::ZERO, Vec3::Y), 0.0);
    }

    #[test]
    fn shares_are_one_for_the_map_without_scene_lights() {
        let l = Lights::default();
        assert_eq!(l.shares(Some(5.0), true), Shares { env: 1.0, punctual: 0.0, area: 0.0 });
        assert!(!l.shares(Some(5.0), true).scene_lights());
    }

    /// Lights of three point lights (no emitters), as [`Lights::new`] would gather them.
    fn three_points() -> Lights {
        let punctual = vec![
            Punctual::Point { position: Vec3::new(0.0, 1.0, 0.0), intensity: Rgb::splat(1.0) },
            Punctual::Point { position: Vec3::new(3.0, 2.0, 0.0), intensity: Rgb::splat(4.0) },
            Punctual::Point { position: Vec3::new(0.0, -1.0, 0.0), intensity: Rgb::splat(9.0) },
        ];
        let pp: Vec<f32> = punctual.iter().map(|l| punctual::power(l, 5.0)).collect();
        Lights {
            punctual_power: pp.iter().map(|&p| p as f64).sum(),
            punctual_choice: Choice::by_power(&pp),
            punctual,
            ..Default::default()
        }
    }

    #[test]
    fn shares_at_a_point_follow_the_irradiance_each_group_brings_there() {
        let l = three_points();
        let groups = Shares { env: 0.5, punctual: 0.5, area: 0.0 };
        // At the origin facing up: lights 0 (E = 1) and 1 (E = 4·2/13^1.5) above, 2 below (0).
        let e1 = 4.0 * 2.0 / 13f32.powf(1.5);
        let s = l.shares_at(&groups, 2.0, Vec3::ZERO, Vec3::Y);
        assert!((s.env - 2.0 / (3.0 + e1)).abs() < 1e-5, "{s:?}");
        assert!((s.env + s.punctual + s.area - 1.0).abs() < 1e-6);
        assert_eq!(s.area, 0.0);
        // Facing down only light 2 lights the point.
        let s = l.shares_at(&groups, 0.0, Vec3::ZERO, -Vec3::Y);
        assert_eq!((s.env, s.punctual), (0.0, 1.0));
        // A group the render does not sample gets nothing, whatever its estimate.
        let s = l.shares_at(&Shares { env: 1.0, punctual: 0.0, area: 0.0 }, 2.0, Vec3::ZERO, Vec3::Y);
        assert_eq!((s.env, s.punctual), (1.0, 0.0));
    }

    #[test]
    fn the_punctual_choice_at_a_point_reports_the_frequency_it_samples_with() {
        let l = three_points();
        let (p, n) = (Vec3::new(0.5, 0.0, 0.0), Vec3::Y);
        let m = 100_000;
        let mut count = [0u32; 3];
        let mut pmf = [0.0f32; 3];
        for k in 0..m {
            let (i, q) = l.choose_punctual(p, n, (k as f32 + 0.5) / m as f32).expect("lit");
            count[i] += 1;
            pmf[i] = q;
        }
        assert_eq!(count[2], 0, "a light below the surface is never chosen");
        assert!((pmf[0] + pmf[1] - 1.0).abs() < 1e-6);
        for i in 0..2 {
            assert!((count[i] as f32 / m as f32 - pmf[i]).abs() < 1e-4, "light {i}: {count:?} {pmf:?}");
        }
        // Half-way up to light 0, it brings 96 % of the light: r = 0.3 chooses it.
        assert_eq!(l.choose_punctual(Vec3::new(0.0, 0.5, 0.0), Vec3::Y, 0.3).map(|c| c.0), Some(0));
    }
}
