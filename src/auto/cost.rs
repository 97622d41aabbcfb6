//! The pilots' cost model: a render's cost counted from its rays, in units of a camera ray, so
//! that the choice is a function of the arguments alone (never of timing or threads).

use crate::integrator::{RayCounts, Strategy};
use crate::sampling::SamplerKind;

// The cost model, in units of a camera ray's cost (camera rays are coherent, traced in packets,
// and pay only for a primary hit): a continuation ray also pays for a BSDF sample and a closest
// hit of an incoherent ray; a shadow ray for an any-hit query; and under env and mis every
// shading point that continues also draws an environment sample and evaluates the BSDF for it
// (paid even where the BRDF is ~0 and no shadow ray follows: env on the mirror). Calibrated
// once by a least-squares fit of log seconds = log k_scene + log Σ_kind rays_kind × c_kind (a
// free factor k per scene: its triangles' cost) over the three strategies with sobol on the five
// scenes of scripts/compare-auto.sh (`embrace render SCENE --env MAP --width 160 --height 120
// --spp 32 --threads 1 --strategy S --stats s.json`, the stats' rays_* and seconds_render,
// medians of 3 rounds on a shared 2-core machine): c_bounce 2.7, c_shadow 0.8, c_light 1.6,
// root-mean-square residual 3 % (max 6 %), where counting every ray alike left 10 % (max 23 %).
// The samplers' own cost, from mis on diffuse_sun the same way (seconds relative to sobol at the
// same rays): halton 3.6 (2.9–3.9), random 0.93, stratified 1.03, nrooks 1.18.
/// Cost of a camera ray.
pub const COST_CAMERA: f64 = 1.0;
/// Cost of a continuation ray, in camera rays.
pub const COST_BOUNCE: f64 = 2.7;
/// Cost of a shadow ray, in camera rays.
pub const COST_SHADOW: f64 = 0.8;
/// Cost of an environment sample drawn at a shading point (one per continuation ray, under env
/// and mis), in camera rays.
pub const COST_LIGHT_SAMPLE: f64 = 1.6;
/// Cost of a resampled light sample of `product` (its eight candidates: map draws, BRDF draws,
/// BRDF evaluations and map look-ups), in camera rays, in place of [`COST_LIGHT_SAMPLE`].
/// Calibrated by the other costs: the c that makes the model's cost ratio product/mis equal
/// the measured seconds ratio, on the two glossy scenes of examples/docs_scenes.rs (`cargo build
/// --release --features obvhs`, then `embrace render glossy.glb --env
/// blouberg_sunrise_2_1k.hdr` and `sphere_ground.glb --env venice_sunset_1k.hdr`, each
/// `--width 160 --height 120 --spp 32 --threads 1 --strategy mis|product --stats s.json`, the
/// stats' rays_* and seconds_render, medians of 3 alternating rounds on the shared 2-core
/// machine): product took 2.90× and 2.65× mis's seconds at the same camera and continuation
/// rays (plus its shadow ray at every hit, where mis skips those of a light sample the lobe
/// gives ~0), which c = 13.8 and 11.6 explain; 12.7 is their geometric mean.
pub const COST_PRODUCT_SAMPLE: f64 = 12.7;
/// Cost units per second that turn a `--time` budget into a cost: a fixed figure, not this
/// machine's, so that the choice does not depend on timing (a faster machine gives the pilots a
/// smaller share of its seconds, a slower one a larger). Measured with 2 threads on the shared
/// 2-core machine of the fit: 3.5–4.4 × 10⁶ a second, pilots and final renders alike (`render
/// diffuse_sun.glb --env quarry_01_1k.hdr --width 160 --height 120 --time 1` and `--time 4`
/// with `--strategy auto --sampler auto`: the stats' `auto.pilot_cost` over
/// `auto.pilot_seconds`); with 10⁷, the first guess, the pilots took 21–28 % of those budgets.
pub const NOMINAL_RATE: f64 = 4.0e6;

/// A sampler's cost factor (relative to sobol at the same rays; see the calibration above).
pub(super) fn sampler_factor(k: SamplerKind) -> f64 {
    match k {
        SamplerKind::Sobol => 1.0,
        SamplerKind::Halton => 3.5,
        SamplerKind::Random => 0.95,
        SamplerKind::Stratified => 1.0,
        SamplerKind::NRooks => 1.2,
    }
}

/// The cost of a render that traced `rays` with `strategy` and `sampler`, in camera rays:
/// (Σ rays of each kind × its cost + environment samples × [`COST_LIGHT_SAMPLE`] (under
/// `product` [`COST_PRODUCT_SAMPLE`]), one per continuation ray and those beyond a hit's first)
/// × the sampler's factor. A count, so the same on every run and for any `--threads`.
pub fn cost(rays: &RayCounts, strategy: Strategy, sampler: SamplerKind) -> f64 {
    let light = match strategy {
        Strategy::Bsdf => 0.0,
        Strategy::Product => COST_PRODUCT_SAMPLE,
        _ => COST_LIGHT_SAMPLE,
    };
    let per_kind = rays.camera as f64 * COST_CAMERA
        + rays.bounce as f64 * (COST_BOUNCE + light)
        + rays.shadow as f64 * COST_SHADOW
        + rays.extra_light as f64 * light;
    per_kind * sampler_factor(sampler)
}
