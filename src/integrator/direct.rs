//! Next-event estimation of the scene's own lights together with the map (SPEC section 4,
//! Lights): what one light sample of a hit brings, and the MIS weight of emission that a
//! BRDF-sampled ray finds. The path loop calls this only where the scene has lights that are
//! sampled; without them it runs the map-only stages, whose arithmetic this never touches.
//!
//! Per light sample: the map with probability p_env ([`Shares`] of the shading point: each group
//! in proportion to the irradiance it is estimated to bring there), else a scene light; the map's
//! sample is drawn as without lights from its uniforms with the first rescaled, u₀/p_env, so the
//! choice takes no sample dimension of its own (every hit keeps drawing the same four, and a
//! sample's values never depend on what was chosen). Densities are per solid angle and include
//! the choice: p = P(choice) × pdf(direction). Delta lights have weight 1; area emitters and the
//! map are weighted by the heuristic against the BRDF's density under `mis`, weight 1 under
//! `env`, and are not light-sampled under `bsdf` (the map's own fallback aside: a map that
//! cannot be sampled has share 0, and the scene's lights keep the requested strategy).

use glam::{Vec2, Vec3};

use super::shading::{ShadingPoint, Surfaces};
use super::strategy::{Gathering, Strategy};
use crate::accel::{Hit, Ray};
use crate::env::{Draws, EnvSample, Environment, Irradiance};
use crate::light::{punctual, triangle, Chosen, Lights, Shares};
use crate::scene::Scene;
use crate::Rgb;

/// A shadow ray stops this fraction short of the light's point, so as not to hit the light.
const SHADOW_SHORT: f32 = 1e-4;

/// One light sample of a shading point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LightSample {
    /// Unit direction towards the light.
    pub dir: Vec3,
    /// Where the shadow ray must reach: a point on the light, or None (the map, a directional
    /// light: to infinity).
    pub target: Option<Vec3>,
    /// Radiance arriving (for a delta light: irradiance on a surface facing it).
    pub radiance: Rgb,
    /// Density per solid angle including the choice (a delta light: the choice's probability).
    pub pdf: f32,
    /// Whether its weight is the MIS heuristic's (else 1).
    pub mis: bool,
}

/// The shading point a BRDF-sampled ray left, as the MIS weight of what the ray finds needs it:
/// its position and geometric normal (the light tree's choice depends on them) and the groups'
/// shares of its light samples there.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct LeftFrom {
    /// Position.
    pub p: Vec3,
    /// Geometric normal.
    pub n: Vec3,
    /// The groups' shares of its light samples (all 0 without scene lights sampled).
    pub shares: Shares,
}

/// Scratch of [`SceneLights::sample_many`]: the light samples that chose the map, each with
/// where it goes in the output, its rescaled uniforms and its hit's geometric normal, and the
/// map's batched draw of them.
#[derive(Default)]
pub(crate) struct MapChoices {
    at: Vec<u32>,
    /// The map's share at each sample's shading point.
    share: Vec<f32>,
    u: Vec<Vec2>,
    normals: Vec<Vec3>,
    draws: Draws,
    drawn: Vec<Option<EnvSample>>,
}

/// The scene's lights as a render samples them, and how the strategy weighs them.
pub(crate) struct SceneLights {
    lights: Lights,
    /// The groups sampled, with their shares over the whole scene (see [`Lights::shares`]).
    shares: Shares,
    /// The map's irradiance estimate, where the map is light-sampled among scene lights.
    irradiance: Option<Irradiance>,
    /// The strategy the area emitters follow (the requested one).
    area: Strategy,
    /// The strategy the map follows (after its own fallback).
    map: Strategy,
    gather: Gathering,
}

impl SceneLights {
    /// The lights of `scene` under `gather` and `env`, and the gathering that knows the map's
    /// share; None (and `gather` unchanged) where no scene light is sampled.
    pub fn new(scene: &Scene, env: &Environment, gather: Gathering) -> (Option<Self>, Gathering) {
        let lights = Lights::new(scene);
        if lights.is_empty() {
            return (None, gather);
        }
        let r = scene.bounding_sphere().1 as f64;
        let env_power = gather.samples_light().then(|| std::f64::consts::PI * r * r * env.luminance_integral());
        let area = gather.requested();
        let shares = lights.shares(env_power, area != Strategy::Bsdf);
        let has_emitters = !lights.emitters.is_empty();
        if !shares.scene_lights() && !has_emitters {
            return (None, gather);
        }
        // Without a sampled scene light the map's weights stay exactly as without lights.
        let gather = if shares.scene_lights() { gather.with_lights(true) } else { gather };
        // A map without an estimate (none has a distribution without one) is not chosen.
        let irradiance = if shares.env > 0.0 { Irradiance::of(env) } else { None };
        let shares = if irradiance.is_none() { Shares { env: 0.0, ..shares } } else { shares };
        (Some(SceneLights { lights, shares, irradiance, area, map: gather.strategy(), gather }), gather)
    }

    /// The groups' shares of a light sample at shading point `p` with geometric normal `n`:
    /// [`Lights::shares_at`] with the map's estimated irradiance onto n.
    #[inline]
    fn shares_at(&self, p: Vec3, n: Vec3) -> Shares {
        let env = self.irradiance.as_ref().map_or(0.0, |e| e.at(n));
        self.lights.shares_at(&self.shares, env, p, n)
    }

    /// Whether light samples may choose a scene light (else the map-only stages serve).
    pub fn sampled(&self) -> bool {
        self.shares.scene_lights()
    }

    /// Whether the scene has emissive triangles (whose hits need a weight).
    pub fn has_emitters(&self) -> bool {
        !self.lights.emitters.is_empty()
    }

    /// The light samples of a batch of shading points (None: a hit without one), `k` a point
    /// from `u[k·i..k·(i+1)]`, into `out[k·i..k·(i+1)]` (None where one brings nothing), and
    /// each point's shares into `shares[i]` (for the MIS weights of what its BRDF ray finds). Every
    /// light choice is made first; the samples that chose the map are then drawn together
    /// ([`Gathering::light_samples`]: their table look-ups in flight at once, and those below
    /// their hit's geometric normal, which the path loop rejects anyway, without their radiance
    /// look-up), bit for bit the samples one draw at a time would give.
    #[allow(clippy::too_many_arguments)]
    pub fn sample_many(
        &self,
        env: &Environment,
        surfaces: &Surfaces,
        shading: &[Option<ShadingPoint>],
        u: &[Vec2],
        k: usize,
        map: &mut MapChoices,
        shares: &mut Vec<Shares>,
        out: &mut Vec<Option<LightSample>>,
    ) {
        out.clear();
        shares.clear();
        map.at.clear();
        map.share.clear();
        map.u.clear();
        map.normals.clear();
        for (sh, u) in shading.iter().zip(u.chunks_exact(k)) {
            let Some(sh) = sh else {
                out.extend(std::iter::repeat_n(None, k));
                shares.push(Shares::default());
                continue;
            };
            let here = self.shares_at(sh.p, sh.ng);
            shares.push(here);
            for &u in u {
                let s = match self.lights.choose(&here, sh.p, sh.ng, u) {
                    Some(Chosen::Env(u)) => {
                        map.at.push(out.len() as u32);
                        map.share.push(here.env);
                        map.u.push(u);
                        map.normals.push(sh.ng);
                        None
                    }
                    Some(chosen) => self.sample_chosen(surfaces, sh, chosen),
                    None => None,
                };
                out.push(s);
            }
        }
        if map.u.is_empty() {
            return;
        }
        self.gather.light_samples(env, &map.u, &map.normals, &mut map.draws, &mut map.drawn);
        let mis = self.map == Strategy::Mis;
        for ((&j, &share), es) in map.at.iter().zip(&map.share).zip(&map.drawn) {
            out[j as usize] =
                es.map(|es| LightSample { dir: es.dir, target: None, radiance: es.radiance, pdf: share * es.pdf, mis });
        }
    }

    /// The light sample of a scene light `chosen` (not the map) at shading point `sh`; None
    /// where it brings nothing.
    #[inline]
    fn sample_chosen(&self, surfaces: &Surfaces, sh: &ShadingPoint, chosen: Chosen) -> Option<LightSample> {
        match chosen {
            // The map's samples are drawn together, by `sample_many`.
            Chosen::Env(_) => None,
            Chosen::Punctual { index, pmf } => {
                let i = punctual::incident(&self.lights.punctual[index], sh.p)?;
                let target = i.dist.is_finite().then(|| sh.p + i.dir * i.dist);
                Some(LightSample { dir: i.dir, target, radiance: i.l, pdf: pmf, mis: false })
            }
            Chosen::Area { index, pmf, u } => {
                let e = &self.lights.emitters[index];
                // One-sided: a point behind the triangle's plane gets nothing from it.
                let n = (e.v[1] - e.v[0]).cross(e.v[2] - e.v[0]);
                if n.dot(sh.p - e.v[0]) <= 0.0 {
                    return None;
                }
                let ts = triangle::sample(&e.v, sh.p, u)?;
                let radiance = surfaces.emission(e.mesh, e.prim, ts.uv.x, ts.uv.y);
                let pdf = pmf * ts.pdf;
                (pdf > 0.0 && pdf.is_finite()).then_some(LightSample {
                    dir: ts.dir,
                    target: Some(ts.point),
                    radiance,
                    pdf,
                    mis: self.area == Strategy::Mis,
                })
            }
        }
    }

    /// The weight of one of `n` light samples `ls` whose direction the BRDF draws with density
    /// `bsdf_pdf`: the heuristic's of n·p_light against it where the sample is MIS-weighted.
    #[inline]
    pub fn light_weight(&self, ls: &LightSample, n: u32, bsdf_pdf: f32) -> f32 {
        if ls.mis {
            self.gather.heuristic().weight(n as f32 * ls.pdf, bsdf_pdf)
        } else {
            1.0
        }
    }

    /// The shadow ray of `ls` from `origin` (the shading point lifted off its surface).
    #[inline]
    pub fn shadow_ray(&self, ls: &LightSample, origin: Vec3) -> Ray {
        match ls.target {
            None => Ray::new(origin, ls.dir),
            Some(t) => {
                let d = t - origin;
                let len = d.length();
                Ray { org: origin, dir: d / len, tnear: 0.0, tfar: len * (1.0 - SHADOW_SHORT) }
            }
        }
    }

    /// The weight of the emission of `hit` (found along unit `dir` at point `p`) by a ray the
    /// BRDF sampled with density `bsdf_pdf` from `prev`, a hit that drew `n` light samples: 1
    /// under `bsdf` (or for an emitter no light sample can choose), 0 under `env`, else the
    /// heuristic's of the BRDF's density against n·P(choose it)·pdf(dir).
    #[inline]
    pub fn emission_weight(&self, hit: &Hit, dir: Vec3, p: Vec3, prev: &LeftFrom, bsdf_pdf: f32, n: u32) -> f32 {
        let (prev_p, prev_n) = (prev.p, prev.n);
        if self.area == Strategy::Bsdf {
            return 1.0;
        }
        let Some(i) = self.lights.emitter_of(hit.geom, hit.prim) else { return 1.0 };
        let q = self.lights.area_pmf(&prev.shares, i, prev_p, prev_n);
        if q <= 0.0 {
            return 1.0;
        }
        let pd = triangle::pdf(&self.lights.emitters[i].v, prev_p, dir, (p - prev_p).length());
        if pd.is_nan() || pd <= 0.0 {
            return 1.0;
        }
        // `product` weighs scene lights as `env` does (its light samples have weight 1).
        if matches!(self.area, Strategy::Env | Strategy::Product) {
            return 0.0;
        }
        self.gather.heuristic().weight(bsdf_pdf, n as f32 * q * pd)
    }
}
