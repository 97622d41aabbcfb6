//! Every question of the light-gathering strategy (SPEC section 5), answered in one place: which
//! samples a surface hit draws, what a path adds where it escapes to the environment, and how a
//! light sample is weighted. The path loop asks; it never looks at the strategy itself.

use crate::env::{Draws, EnvSample, Environment, Importance, Lookups};
use crate::Rgb;

/// Which estimator gathers light from the environment (`--strategy`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum Strategy {
    /// Paths continue by BRDF sampling; the map's radiance is added where a path escapes.
    Bsdf,
    /// Map importance sampling plus a shadow ray; escaping BRDF rays add nothing.
    Env,
    /// Both, weighted by the MIS heuristic.
    #[default]
    Mis,
    /// The map's light sample resampled from map and BRDF candidates by f·cos·L (RIS, see
    /// `integrator::path::product`); escaping BRDF rays add nothing (the candidates cover them).
    Product,
}

crate::choice::named_choice!(Strategy, "strategy");

/// The MIS weighting heuristic (`--mis`): w_a = p_a^β / (p_a^β + p_b^β).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum Heuristic {
    /// β = 2 (the default).
    #[default]
    Power,
    /// β = 1.
    Balance,
}

crate::choice::named_choice!(Heuristic, "MIS heuristic");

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

/// The strategy a render uses: the requested one, or `bsdf` when the map has no sampling
/// distribution (zero total luminance), with the heuristic that `mis` weights by and the map
/// distribution its light samples come from: under `mis` the compensated one (unless switched
/// off), whose BRDF samples cover what it leaves out; under `env` the luminance one, which must
/// reach every lit direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Gathering {
    requested: Strategy,
    used: Strategy,
    heuristic: Heuristic,
    /// The distribution light samples are drawn from (and escapes weighted by, under `mis`).
    light: Importance,
    /// Whether hits draw light samples: not under `bsdf`, nor under compensated `mis` of a map
    /// with no texel above its mean (a constant map), where they would all have weight zero.
    draws: bool,
    /// Light samples at the first surface hit (1 at every later one).
    first_hit: u32,
    /// Whether hits draw light samples of the scene's own lights (see [`Gathering::with_lights`]).
    scene_lights: bool,
}

/// A batch of escaping paths as [`Gathering::on_escapes`] weighs them.
#[derive(Clone, Copy, Debug)]
pub struct Escaping<'a> {
    /// Their unit directions.
    pub dirs: &'a [glam::Vec3],
    /// The BRDF density each was sampled with.
    pub bsdf_pdf: &'a [f32],
    /// The map's share of the light samples at the hit each left (None: 1, as without scene
    /// lights).
    pub env_share: Option<&'a [f32]>,
}

impl Gathering {
    /// `requested` over `env`: `env` and `mis` fall back to `bsdf` where the map cannot be
    /// sampled; `compensate` makes `mis` sample the compensated distribution.
    pub fn new(requested: Strategy, heuristic: Heuristic, compensate: bool, env: &Environment) -> Self {
        let used = if env.has_distribution() { requested } else { Strategy::Bsdf };
        let light = if used == Strategy::Mis && compensate { Importance::Compensated } else { Importance::Luminance };
        let draws = used != Strategy::Bsdf && env.has(light);
        Gathering { requested, used, heuristic, light, draws, first_hit: 1, scene_lights: false }
    }

    /// This gathering where each light sample may choose the scene's own lights instead of
    /// the map (`scene_lights`: whether any is sampled): the map's light density, in its MIS
    /// weights, becomes its share at the shading point × its pdf (see [`Gathering::on_escapes`]).
    pub fn with_lights(self, scene_lights: bool) -> Self {
        Gathering { scene_lights, ..self }
    }

    /// The strategy asked for (before the map's fallback): what governs the area emitters.
    pub fn requested(&self) -> Strategy {
        self.requested
    }

    /// The MIS heuristic.
    pub fn heuristic(&self) -> Heuristic {
        self.heuristic
    }

    /// This gathering with `n` ≥ 1 light samples at the first surface hit (`--light-samples`).
    pub fn with_first_hit_samples(self, n: u32) -> Self {
        Gathering { first_hit: n.max(1), ..self }
    }

    /// How many light samples a hit draws, at surface hit number `depth` (1 for the first):
    /// under `mis` each weighs as one of that many (the multi-sample heuristic's n·p), and so
    /// does the BRDF sample that leaves the hit.
    #[inline]
    pub fn light_count(&self, depth: u32) -> u32 {
        if depth == 1 && (self.draws || self.scene_lights) {
            self.first_hit
        } else {
            1
        }
    }

    /// The strategy in use (after any fallback).
    pub fn strategy(&self) -> Strategy {
        self.used
    }

    /// The map distribution light samples come from.
    pub fn light_distribution(&self) -> Importance {
        self.light
    }

    /// Whether the map's light samples are resampled by the product f·cos·L (`product`).
    #[inline]
    pub fn resamples(&self) -> bool {
        self.used == Strategy::Product && self.draws
    }

    /// True when the requested strategy could not be used (the map has no distribution and
    /// there are no scene lights it could apply to).
    pub fn fell_back(&self) -> bool {
        self.used != self.requested && !self.scene_lights
    }

    /// Whether a surface hit draws a light sample from the map (and so may trace a shadow ray).
    #[inline]
    pub fn samples_light(&self) -> bool {
        self.draws
    }

    /// [`Gathering::light_sample`] of every `u` into `out` (`draws` is scratch space), None
    /// where the sample falls below `normals[i]` (see [`Environment::sample_many`]).
    pub fn light_samples(
        &self,
        env: &Environment,
        u: &[glam::Vec2],
        normals: &[glam::Vec3],
        draws: &mut Draws,
        out: &mut Vec<Option<EnvSample>>,
    ) {
        if self.draws {
            env.sample_many(self.light, u, Some(normals), draws, out);
        } else {
            out.clear();
            out.resize(u.len(), None);
        }
    }

    /// The light sample of a hit from the uniforms `u`, if the strategy draws one.
    #[inline]
    pub fn light_sample(&self, env: &Environment, u: glam::Vec2) -> Option<EnvSample> {
        if self.draws {
            env.sample_from(self.light, u)
        } else {
            None
        }
    }

    /// What a path adds where it escapes in direction `dir` after `depth` surface hits, the last
    /// one sampled with BRDF density `bsdf_pdf` where the map had share `env_share` of the light
    /// samples (1 without scene lights): the map's radiance and its weight (added as β·L·w), or
    /// None when the escape adds nothing (`env` past the camera ray, whose light samples already
    /// count that light; `product` likewise, whose BRDF candidates cover it).
    #[inline]
    pub fn on_escape(
        &self,
        env: &Environment,
        dir: glam::Vec3,
        depth: u32,
        bsdf_pdf: f32,
        env_share: f32,
    ) -> Option<(Rgb, f32)> {
        match self.used {
            _ if depth == 0 => Some((env.radiance(dir), 1.0)),
            Strategy::Bsdf => Some((env.radiance(dir), 1.0)),
            Strategy::Env | Strategy::Product => None,
            Strategy::Mis => {
                let (le, env_pdf) = env.radiance_pdf_of(self.light, dir);
                let n = self.light_count(depth) as f32 * env_share;
                Some((le, self.heuristic.weight(bsdf_pdf, n * env_pdf)))
            }
        }
    }

    /// [`Gathering::on_escape`] of a batch of paths, all after `depth` surface hits, escaping as
    /// `esc` says: `out[i]` = (radiance, weight), weight 0 where the escape adds nothing. The
    /// map's look-ups go through [`Environment::radiance_pdf_many`] (`scratch` is its scratch
    /// space), their cache misses in flight together.
    pub fn on_escapes(
        &self,
        env: &Environment,
        depth: u32,
        esc: Escaping<'_>,
        scratch: &mut Lookups,
        out: &mut Vec<(Rgb, f32)>,
    ) {
        let Escaping { dirs, bsdf_pdf, env_share } = esc;
        match self.used {
            Strategy::Env | Strategy::Product if depth > 0 => {
                out.clear();
                out.resize(dirs.len(), (Rgb::ZERO, 0.0));
            }
            Strategy::Mis if depth > 0 => {
                env.radiance_pdf_many(Some(self.light), dirs, scratch, out);
                // The BRDF sample left hit number `depth`, which drew this many light samples
                // (× the map's share of them at that hit).
                let n = self.light_count(depth) as f32;
                match env_share {
                    None => {
                        for (o, &p) in out.iter_mut().zip(bsdf_pdf) {
                            o.1 = self.heuristic.weight(p, n * o.1);
                        }
                    }
                    Some(share) => {
                        for ((o, &p), &s) in out.iter_mut().zip(bsdf_pdf).zip(share) {
                            o.1 = self.heuristic.weight(p, n * s * o.1);
                        }
                    }
                }
            }
            _ => {
                env.radiance_pdf_many(None, dirs, scratch, out);
                for o in out.iter_mut() {
                    o.1 = 1.0;
                }
            }
        }
    }

    /// The weight of a light sample of density `light_pdf` (of [`Gathering::light_distribution`])
    /// that the BRDF would draw with density `bsdf_pdf`: the heuristic's under `mis`, else 1.
    #[inline]
    pub fn light_weight(&self, light_pdf: f32, bsdf_pdf: f32) -> f32 {
        self.light_weight_of(1, light_pdf, bsdf_pdf)
    }

    /// [`Gathering::light_weight`] of one of `n` light samples at a hit, against its one BRDF
    /// sample: the heuristic's of n·`light_pdf` against `bsdf_pdf` under `mis`, else 1.
    #[inline]
    pub fn light_weight_of(&self, n: u32, light_pdf: f32, bsdf_pdf: f32) -> f32 {
        match self.used {
            Strategy::Mis => self.heuristic.weight(n as f32 * light_pdf, bsdf_pdf),
            _ => 1.0,
        }
    }
}
