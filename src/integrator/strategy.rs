//! Every question of the light-gathering strategy (SPEC section 5), answered in one place: which
//! samples a surface hit draws, what a path adds where it escapes to the environment, and how a
//! light sample is weighted. The path loop asks; it never looks at the strategy itself.

use crate::env::Environment;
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
/// distribution (zero total luminance), with the heuristic that `mis` weights by.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Gathering {
    requested: Strategy,
    used: Strategy,
    heuristic: Heuristic,
}

impl Gathering {
    /// `requested` over `env`: `env` and `mis` fall back to `bsdf` where the map cannot be sampled.
    pub fn new(requested: Strategy, heuristic: Heuristic, env: &Environment) -> Self {
        let used = if env.has_distribution() { requested } else { Strategy::Bsdf };
        Gathering { requested, used, heuristic }
    }

    /// The strategy in use (after any fallback).
    pub fn strategy(&self) -> Strategy {
        self.used
    }

    /// True when the requested strategy could not be used (the map has no distribution).
    pub fn fell_back(&self) -> bool {
        self.used != self.requested
    }

    /// Whether a surface hit draws a light sample from the map (and so may trace a shadow ray).
    #[inline]
    pub fn samples_light(&self) -> bool {
        self.used != Strategy::Bsdf
    }

    /// What a path adds where it escapes in direction `dir` after `depth` surface hits, the last
    /// one sampled with BRDF density `bsdf_pdf`: the map's radiance and its weight (added as
    /// β·L·w), or None when the escape adds nothing (`env` past the camera ray, whose light
    /// samples already count that light).
    #[inline]
    pub fn on_escape(&self, env: &Environment, dir: glam::Vec3, depth: u32, bsdf_pdf: f32) -> Option<(Rgb, f32)> {
        match self.used {
            _ if depth == 0 => Some((env.radiance(dir), 1.0)),
            Strategy::Bsdf => Some((env.radiance(dir), 1.0)),
            Strategy::Env => None,
            Strategy::Mis => {
                let (le, env_pdf) = env.radiance_pdf(dir);
                Some((le, self.heuristic.weight(bsdf_pdf, env_pdf)))
            }
        }
    }

    /// The weight of a light sample of density `light_pdf` that the BRDF would draw with
    /// density `bsdf_pdf`: the heuristic's under `mis`, else 1.
    #[inline]
    pub fn light_weight(&self, light_pdf: f32, bsdf_pdf: f32) -> f32 {
        match self.used {
            Strategy::Mis => self.heuristic.weight(light_pdf, bsdf_pdf),
            _ => 1.0,
        }
    }
}
