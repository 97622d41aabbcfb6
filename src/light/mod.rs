//! The lights a scene brings, gathered once per render for next-event estimation (SPEC section
//! 4, Lights): its emissive triangles (one-sided, front faces) and its punctual lights, and how
//! a light sample chooses among them and the map.
//!
//! A light sample first chooses a group by an estimate of power ([`Shares`]): the map (πR²·∫Y dω,
//! R the scene's bounding radius), the punctual lights (Σ of [`punctual::power`]) or the
//! emissive triangles (Σ π·A·Y(L)). Within the punctual group a light is chosen by its power;
//! among the triangles by power where there are at most [`FEW`], else by the light tree
//! ([`tree`]), whose choice depends on the shading point. Every choice's probability can be
//! evaluated again for MIS ([`Lights::area_pmf`]) and is bit for bit the one sampling used.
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
#[derive(Clone, Copy, Debug, PartialEq)]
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
        lights
    }

    /// Whether the scene has no light of its own (no emitter, no punctual light).
    pub fn is_empty(&self) -> bool {
        self.emitters.is_empty() && self.punctual.is_empty()
    }

    /// The groups' shares of the light samples: by power, the map's `env_power` (None where
    /// the map is not light-sampled), the punctual lights always, the triangles where
    /// `area_sampled`. With no scene light sampled the map has share 1 exactly.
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

    /// Chooses what light sample `u` samples at point `p` with normal `n`: the group by
    /// `shares` and `u.x`, then within it, `u.x` rescaled into the chosen interval each time
    /// (so the choice takes no sample dimension of its own); None when nothing can be chosen.
    pub fn choose(&self, shares: &Shares, p: Vec3, n: Vec3, u: Vec2) -> Option<Chosen> {
        let x = u.x;
        if x < shares.env {
            return Some(Chosen::Env(Vec2::new((x / shares.env).min(ONE_MINUS_EPSILON), u.y)));
        }
        let x = x - shares.env;
        if x < shares.punctual {
            let r = (x / shares.punctual).min(ONE_MINUS_EPSILON);
            let (index, q, _) = self.punctual_choice.as_ref()?.sample(p, n, r)?;
            return Some(Chosen::Punctual { index, pmf: shares.punctual * q });
        }
        if shares.area <= 0.0 {
            return None;
        }
        let r = ((x - shares.punctual) / shares.area).clamp(0.0, ONE_MINUS_EPSILON);
        let (index, q, r) = self.area_choice.as_ref()?.sample(p, n, r)?;
        Some(Chosen::Area { index, pmf: shares.area * q, u: Vec2::new(r, u.y) })
    }

    /// The emitter of triangle `prim` of mesh `mesh`, if it is one.
    #[inline]
    pub fn emitter_of(&self, mesh: u32, prim: u32) -> Option<usize> {
        let i = *self.index.get(mesh as usize)?.get(prim as usize)?;
        (i != u32::MAX).then_some(i as usize)
    }

    /// The probability that a light sample at (p, n) chooses emitter `i`: its group's share
    /// times the choice within it, as [`Lights::choose`] computes it.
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
}
