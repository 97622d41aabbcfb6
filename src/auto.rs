//! `--strategy auto` and `--sampler auto`: short pilot renders at reduced resolution estimate
//! each candidate method's time to an error — with no reference — and the best is rendered.
//!
//! Each candidate renders the pilot image twice, with two independent seeds (independent
//! scramblings for sobol and halton). Half the mean squared difference of the two images is an
//! unbiased estimate of one image's variance whatever the sampler — also for quasi-Monte Carlo,
//! whose error the per-pixel sample variance (which assumes independent samples) overstates —
//! and it is turned into compare's relative MSE, (x − r)² / (r² + [`REL_EPS`]), with r the
//! robust method's (mis) pilot mean. A candidate's score is that error times its cost per image:
//! the time it needs to reach a given error is proportional to it (for an estimator whose MSE
//! falls as 1/time). The lowest score wins. The cost is not measured time but a count: the
//! pilot's rays of each kind (camera, continuation, shadow) weighed by fixed costs per ray
//! ([`COST_CAMERA`], [`COST_BOUNCE`], [`COST_SHADOW`], [`COST_LIGHT_SAMPLE`], and a factor per
//! sampler, calibrated once, see there), so the
//! choice is a function of the arguments and the seed alone — the same whatever `--threads`
//! and whatever else the machine runs (SPEC §5).
//!
//! The classic failure of such a choice: a method that misses a small bright source (bsdf under
//! a small sun, env on a near mirror) rarely sees it in a short pilot, so its pilot images are
//! both dark and alike — a LOW variance. The guard: the mean luminance of a candidate's pilot
//! images must not lie significantly below that of mis (by more than [`GUARD_SIGMAS`] standard
//! errors). The comparison is paired: the candidates of the strategy stage share mis's sampler
//! and seeds, hence its camera rays, so pixels whose value does not depend on the strategy (the
//! sky seen directly) cancel exactly, and the standard error of the mean difference comes from
//! the spread of the per-pixel differences (independent across pixels; under the hypothesis that
//! the candidate is unbiased each has mean zero). Missing light is what makes those methods
//! fail, and it shows as a darker image before it shows as variance; a candidate that did catch
//! the source shows its huge variance instead. mis itself is always a candidate when the
//! strategy is chosen. (The sampler stage keeps the chosen strategy: a sampler does not miss
//! light, and its candidates are not paired, so it has no guard.)
//!
//! Cost: with both choices left open, the strategy is chosen first (bsdf, env, mis with sobol,
//! and product where a glossy lobe lies under a map: see [`product_is_candidate`]), then the
//! sampler for it (sobol, random, stratified, nrooks; another than sobol must score
//! [`SAMPLER_MARGIN`] times better; halton is not a candidate, see [`SAMPLERS`]): 6 candidates,
//! 12 pilot images (7 and 14 with product). Budgets and pilots are
//! counted in the same ray cost: a first 1-spp probe of the robust candidate gives the cost of a
//! pixel-sample, hence that of an `--spp N` render; a `--time T` budget is T × [`NOMINAL_RATE`]
//! (a fixed rate, not this machine's: the choice must not depend on timing). The pilots are
//! sized to take about [`PILOT_SHARE`] of the budget's cost; every pilot image takes
//! [`PILOT_SPP`] samples per pixel over at least [`MIN_PILOT_PIXELS`] pixels (fewer make the
//! variance and the guard's mean too rough). product's pilot counts by its cost over the
//! probe's at the probe's rays (about 2.7 pilots of mis). A budget too small for all candidates
//! at that size keeps to the strategy stage (sobol stays the sampler); one too small for product
//! among the strategy candidates at that size (more than [`MAX_PILOT_SHARE`] of it) drops product;
//! a budget in which even the 3 other
//! strategy candidates at that size would cost more than [`MAX_PILOT_SHARE`] of it skips the
//! pilots and renders mis/sobol (the robust default): such a render is over before a choice
//! could pay for itself (the stats' `auto.skipped` says so).
//! Under `--time` the final render gets what is left of the wall-clock budget, so its sample
//! count depends on the machine as for any `--time` render; the choice does not.
//!
//! `--light-samples auto` adds a last stage, with or without the other two: the chosen method
//! with 2 and 4 light samples at the first hit (`LIGHT_CANDIDATES`) against its pilot with
//! 1, under env and mis; another count must score [`LIGHT_MARGIN`] times better.

use std::time::Instant;

use serde_json::{json, Value};

use crate::accel::Accel;
use crate::error::Result;
use crate::film::Sums;
use crate::integrator::{Accumulated, Budget, Flow, RayCounts, Settings, Strategy, Work};
use crate::job::{strata, AutoRequest, RenderJob};
use crate::metrics::REL_EPS;
use crate::sampling::SamplerKind;
use crate::{luminance, Rgb};

mod candidates;
mod cost;

pub use candidates::{glossy, product_is_candidate, PRODUCT_MIN_EXPONENT};
use cost::sampler_factor;
pub use cost::{cost, COST_BOUNCE, COST_CAMERA, COST_LIGHT_SAMPLE, COST_PRODUCT_SAMPLE, COST_SHADOW, NOMINAL_RATE};

/// Share of the budget's cost the pilots aim at.
pub const PILOT_SHARE: f64 = 0.1;
/// The pilots are skipped (mis/sobol is rendered) when the smallest that can choose a strategy
/// (3 candidates at [`MIN_PILOT_PIXELS`], and the probe) would cost more than this share of the
/// budget (product, a fourth where it is a candidate, is dropped where it would pass it): the
/// final render would then get at most 1 − this share of it, more than the [`PILOT_SHARE`] a
/// choice is meant to cost, and the choice could no longer pay for itself.
pub const MAX_PILOT_SHARE: f64 = 0.2;

/// Samples per pixel of a pilot image (a power of two for sobol, one stratified set).
pub const PILOT_SPP: u32 = 16;
/// Fewest pixels of a pilot image.
pub const MIN_PILOT_PIXELS: u64 = 256;
/// A candidate whose pilot mean luminance lies more than this many standard errors below mis's
/// is disqualified.
pub const GUARD_SIGMAS: f64 = 4.0;

/// In the sampler stage another sampler must beat sobol's score by this factor. A pilot is
/// biased against sobol twice over: its 16 samples are stratified's best case (one complete
/// set of 16 strata; a render beyond adds independent sets, at 1/n, where sobol's error falls
/// faster), and its pixels, 6–7× wider than the final image's at 160×120, carry much more
/// variance across the pixel's footprint, which 16 strata remove best. On sphere_ground under
/// `--time 2` mis/stratified's pilot scored 1.77× better than mis/sobol's (rel MSE 0.0044 ±
/// 0.0004 against 0.0078 ± 0.0009: no noise), yet at full size and equal time it was 2.4×
/// worse (docs/compare-auto/sphere_ground: 6.3e-4 against 2.66e-4 at 2 s), and with a margin
/// of 1.5 auto chose it. In the five scenes of scripts/compare-auto.sh no other sampler beats
/// sobol at equal time from 0.05 s on; at 1.5 stratified or nrooks also won pilots at
/// `--spp 64` and `--time 4` (by 1.3–1.4×). 3 keeps a choice for a scene whose pilots show
/// a decisive gain.
pub const SAMPLER_MARGIN: f64 = 3.0;

/// Most pixels of the probe that prices a pixel-sample (its cost is counted, not timed, so a
/// small one is as good and keeps large renders' probes cheap).
const PROBE_PIXELS: u64 = 4096;

/// Seeds of the two pilot images: far from the seeds of ordinary renders.
const PILOT_SEEDS: [u64; 2] = [0x7069_6c6f_7400_0001, 0x7069_6c6f_7400_0002];

/// The strategies a pilot always compares. `product` is a fourth only where it can gain (see
/// [`product_is_candidate`]): without a glossy lobe under a map it has nothing to gain over mis
/// (a broad lobe weighs the map's candidates alike, and under the uniform sky L is constant, so
/// BRDF sampling already draws in proportion to the integrand), while its pilot (eight candidates
/// a hit, about 2.7 mis pilots) would shrink the others, and the small budgets of tests/auto.rs
/// (32 and 64 spp) would skip the pilots; a method named `product` is still priced by [`cost`].
const STRATEGIES: [Strategy; 3] = [Strategy::Mis, Strategy::Bsdf, Strategy::Env];
/// The samplers a pilot compares. Not halton: at 3.5× sobol's cost a sample it would need a
/// pilot error 10× below sobol's ([`SAMPLER_MARGIN`] × its cost) to be chosen, and it is worse
/// than sobol at equal samples in every scene of scripts/compare-auto.sh; its pilots took 36 %
/// of all pilots' cost (3.5 of 9.65 units of a strategy pilot), which the others now share.
const SAMPLERS: [SamplerKind; 4] =
    [SamplerKind::Sobol, SamplerKind::Random, SamplerKind::Stratified, SamplerKind::NRooks];

/// The light-sample counts `--light-samples auto` tries against 1 (after the strategy and the
/// sampler are chosen, under `env` and `mis`).
const LIGHT_CANDIDATES: [u32; 2] = [2, 4];
/// A light-sample candidate's pilot cost in pilots of one sample: an extra light sample and
/// shadow ray at each first hit cost 0.3 of a path of a lone diffuse sphere (the Mitsuba 3
/// peer comparison's `sphere_env` at 256², render seconds 3.6, 4.7 and 7.2 for 1, 2 and 4), which the
/// pilot sizes assume.
fn light_stage_weight(k: u32) -> f64 {
    1.0 + 0.3 * f64::from(k - 1)
}
/// Another light-sample count must beat 1's score by this factor: its gain is a smaller share
/// of a pilot's error (whose pixels are wider, so the pixel footprint's variance weighs more)
/// than of the final image's, so a small lead is noise or an artefact of the pilot.
pub const LIGHT_MARGIN: f64 = 1.1;

/// One candidate's pilot figures.
#[derive(Clone, Debug, PartialEq)]
pub struct Pilot {
    /// Its strategy.
    pub strategy: Strategy,
    /// Its sampler.
    pub sampler: SamplerKind,
    /// Its light samples at the first hit.
    pub light_samples: u32,
    /// Rays of its two pilot images, by kind.
    pub rays: RayCounts,
    /// Cost of one pilot image (the mean of the two, in camera rays; see [`cost()`]).
    pub cost: f64,
    /// Measured seconds per pilot image (the faster of the two): for the stats, not the choice.
    pub seconds: f64,
    /// Estimated relative MSE of one pilot image (half the mean squared difference of the two).
    pub rel_mse: f64,
    /// Mean luminance of the two images.
    pub mean: f64,
    /// Standard error of `mean` (from the pixels' exact sums).
    pub se: f64,
    /// The paired difference of mean luminance from the robust method's, in its standard
    /// errors (None where not paired: the robust method itself, and the sampler stage).
    pub guard_z: Option<f64>,
    /// `rel_mse × cost`: proportional to its time to a given error (lower is better).
    pub score: f64,
    /// Why it cannot be chosen, if it cannot.
    pub disqualified: Option<String>,
}

/// What the pilots chose and what they cost.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice {
    /// The chosen strategy.
    pub strategy: Strategy,
    /// The chosen sampler.
    pub sampler: SamplerKind,
    /// The chosen light samples at the first hit (`--light-samples auto`; else the one asked for).
    pub light_samples: u32,
    /// Every candidate's figures, in the order rendered.
    pub pilots: Vec<Pilot>,
    /// Pilot image size.
    pub width: u32,
    /// Pilot image size.
    pub height: u32,
    /// Measured seconds of all pilots (the probe included).
    pub seconds: f64,
    /// `--sampler auto` kept sobol without pilots: the budget was too small for them.
    pub sampler_stage_skipped: bool,
    /// The budget's cost (camera rays): of `--spp` from the probe, of `--time` at [`NOMINAL_RATE`].
    pub budget_cost: f64,
    /// Cost of the probe and of all pilot images rendered, in camera rays.
    pub pilot_cost: f64,
    /// Why no pilots were rendered (the budget was too small), if so: the default was rendered.
    pub skipped: Option<String>,
}

impl Choice {
    /// The stats' `auto` object.
    pub fn json(&self, budget_seconds: Option<f64>) -> Value {
        json!({
            "strategy": self.strategy.name(),
            "sampler": self.sampler.name(),
            "light_samples": self.light_samples,
            "light_margin": LIGHT_MARGIN,
            "pilot_width": self.width,
            "pilot_height": self.height,
            "pilot_spp": PILOT_SPP,
            "pilot_seconds": self.seconds,
            "pilot_share_of_time_budget": budget_seconds.map(|t| self.seconds / t),
            "guard_sigmas": GUARD_SIGMAS,
            "sampler_margin": SAMPLER_MARGIN,
            "sampler_stage_skipped": self.sampler_stage_skipped,
            "skipped": self.skipped,
            "budget_cost": self.budget_cost,
            "pilot_cost": self.pilot_cost,
            "pilot_share_of_cost": self.pilot_cost / self.budget_cost.max(f64::MIN_POSITIVE),
            "max_pilot_share": MAX_PILOT_SHARE,
            "nominal_rate": NOMINAL_RATE,
            "pilots": self.pilots.iter().map(|p| json!({
                "strategy": p.strategy.name(),
                "sampler": p.sampler.name(),
                "light_samples": p.light_samples,
                "rays": {"camera": p.rays.camera, "bounce": p.rays.bounce, "shadow": p.rays.shadow,
                         "extra_light": p.rays.extra_light},
                "cost_per_image": p.cost,
                "seconds_per_image": p.seconds,
                "rel_mse": p.rel_mse,
                "mean_luminance": p.mean,
                "mean_se": p.se,
                "guard_z": p.guard_z,
                "score": p.score,
                "disqualified": p.disqualified,
            })).collect::<Vec<_>>(),
        })
    }

    /// The method as `compare` names it: `strategy[:N]/sampler`.
    pub fn method(&self) -> String {
        method_name(self.strategy, self.light_samples, self.sampler)
    }

    /// For the summary line: `auto chose mis/sobol (score 1.2e-3; env out: darker …)`.
    pub fn describe(&self) -> String {
        if let Some(why) = &self.skipped {
            return format!("auto rendered {} without pilots: {why}", self.method());
        }
        let out: Vec<String> = self
            .pilots
            .iter()
            .filter(|p| p.disqualified.is_some())
            .map(|p| format!("{} out", method_name(p.strategy, p.light_samples, p.sampler)))
            .collect();
        let others = if out.is_empty() { String::new() } else { format!("; {}", out.join(", ")) };
        format!(
            "auto chose {} from {} pilots of {}×{} in {:.2} s{others}",
            self.method(),
            self.pilots.len(),
            self.width,
            self.height,
            self.seconds
        )
    }
}

/// `strategy[:N]/sampler`, N shown when not 1 (compare's method names).
fn method_name(strategy: Strategy, light_samples: u32, sampler: SamplerKind) -> String {
    let n = if light_samples == 1 { String::new() } else { format!(":{light_samples}") };
    format!("{strategy}{n}/{sampler}")
}

/// Runs the pilots of a render of `job`'s scene with settings `s` within `budget` on `accel`
/// and returns the choice of what `request` leaves open; `s`'s strategy and sampler stand for
/// those it does not. The choice depends only on the arguments (never on timing or threads).
pub fn choose(
    job: &RenderJob,
    accel: &dyn Accel,
    s: &Settings,
    request: AutoRequest,
    budget: Budget,
) -> Result<Choice> {
    let t0 = Instant::now();
    let mut strategies: Vec<Strategy> = if request.strategy { STRATEGIES.to_vec() } else { vec![s.strategy] };
    let base = strategies.len() as f64;
    // product last, after the robust method (the reference of the error and the guard).
    let candidate = request.strategy && product_is_candidate(job);
    let mut product = candidate;
    if candidate {
        strategies.push(Strategy::Product);
    }
    let first_sampler = if request.sampler { SamplerKind::Sobol } else { s.sampler };
    let full = u64::from(s.width) * u64::from(s.height);

    let min_pixels = MIN_PILOT_PIXELS.min(full);
    // The light-sample stage's candidates, in pilots of one sample.
    let light_stage =
        if request.light_samples { LIGHT_CANDIDATES.iter().map(|&k| light_stage_weight(k)).sum() } else { 0.0 };
    // The first stages' candidates in pilots of the probe's cost: the three strategies (or the
    // one asked for) alike, and product (where it is a candidate) by `product_weight`, its cost
    // over the probe's at the same rays.
    let first_stages =
        |product: bool, product_weight: f64| base + light_stage + if product { product_weight } else { 0.0 };
    let smallest_pilots =
        |per_sample: f64, stages: f64| per_sample * f64::from(PILOT_SPP) * 2.0 * stages * min_pixels as f64;
    // A pixel-sample costs at least its camera ray: a `--time` budget that cannot pay even for
    // such pilots is skipped before the probe (which would take a good share of it); one that
    // cannot pay for product's among them drops it (a lower bound too: product costs more).
    if let Budget::Seconds(t) = budget {
        let floor = |stages| smallest_pilots(COST_CAMERA * sampler_factor(first_sampler), stages);
        let limit = MAX_PILOT_SHARE * t * NOMINAL_RATE;
        if floor(first_stages(false, 0.0)) > limit {
            return Ok(skip(request, s, first_sampler, t0, t * NOMINAL_RATE, 0.0, floor(first_stages(false, 0.0))));
        }
        product &= floor(first_stages(product, 1.0)) <= limit;
    }
    // A 1-spp probe of the first candidate gives the cost of a pixel-sample (its rays: exact).
    let (w0, h0) = scaled(s.width, s.height, (full / 16).clamp(MIN_PILOT_PIXELS, PROBE_PIXELS));
    let probe =
        pilot_settings(s, (strategies[0], first_sampler, s.light_samples), w0, h0, Budget::Spp(1), PILOT_SEEDS[0]);
    let probe_rays = render(job, accel, probe, 1)?.rays;
    let probe_cost = cost(&probe_rays, strategies[0], first_sampler);
    let per_sample = (probe_cost / f64::from(w0 * h0)).max(1.0);
    let budget_cost = match budget {
        Budget::Seconds(t) => t * NOMINAL_RATE,
        Budget::Spp(n) => per_sample * f64::from(n) * full as f64,
    };
    // product traces about the rays mis does (one shadow ray and one continuation a hit) and pays
    // more for its light sample: its cost at the probe's rays, over the probe's.
    let product_weight = cost(&probe_rays, Strategy::Product, first_sampler) / probe_cost.max(f64::MIN_POSITIVE);
    // A budget that can pay for the three strategies' smallest pilots but not for product's too
    // keeps to the three (the choice among them matters most; see `skip` for the rest).
    let smallest = |product| probe_cost + smallest_pilots(per_sample, first_stages(product, product_weight));
    if smallest(false) > MAX_PILOT_SHARE * budget_cost {
        return Ok(skip(request, s, first_sampler, t0, budget_cost, probe_cost, smallest(false)));
    }
    product &= smallest(product) <= MAX_PILOT_SHARE * budget_cost;
    if candidate && !product {
        strategies.pop();
    }
    // The pilots' cost at `pixels` each: `stages` candidates as costly as the probe's (strategy
    // candidates alike but product, by its weight; sampler candidates by their factor).
    let images = |stages: f64, pixels: u64| per_sample * f64::from(PILOT_SPP) * 2.0 * stages * pixels as f64;
    let strategy_stage = first_stages(product, product_weight);
    let all_stages = strategy_stage + SAMPLERS[1..].iter().map(|&k| sampler_factor(k)).sum::<f64>();
    let affordable = |stages: f64| ((PILOT_SHARE * budget_cost - probe_cost) / images(stages, 1)).max(0.0) as u64;
    // A budget too small for every candidate at the smallest pilot size keeps to the strategy
    // stage (the sampler changes the error far less than the strategy can). The sampler stage is
    // sized at mis's cost: where product is chosen, its 3 sampler pilots cost about 2.7× that,
    // which takes the pilots from 10 % of the budget to about 16 %, still below the 20 % limit.
    let sampler_stage = request.sampler && affordable(all_stages) >= MIN_PILOT_PIXELS;
    let pixels = affordable(if sampler_stage { all_stages } else { strategy_stage });
    let (w, h) = scaled(s.width, s.height, pixels.clamp(min_pixels, (full / 4).max(1)));

    let mut pilots = Vec::new();
    let mut robust: Option<Robust> = None;
    let one = s.light_samples;
    for &strategy in &strategies {
        pilots.push(run_pilot(job, accel, s, (strategy, first_sampler, one), (w, h), &mut robust)?);
    }
    let strategy = best(&pilots).map_or(s.strategy, |p| p.strategy);
    if sampler_stage {
        for &sampler in &SAMPLERS[1..] {
            pilots.push(run_pilot(job, accel, s, (strategy, sampler, one), (w, h), &mut robust)?);
        }
    }
    let stage: Vec<&Pilot> = pilots.iter().filter(|p| p.strategy == strategy).collect();
    let first = stage.iter().find(|p| p.sampler == first_sampler).map_or(f64::INFINITY, |p| p.score);
    let sampler = best(stage.iter().copied())
        .filter(|p| p.sampler == first_sampler || p.score * SAMPLER_MARGIN < first)
        .map_or(first_sampler, |p| p.sampler);
    // Light samples last, for the chosen strategy and sampler (bsdf draws none), against that
    // method's pilot with one.
    let mut light_samples = one;
    if request.light_samples && strategy != Strategy::Bsdf {
        let base = pilots
            .iter()
            .find(|p| (p.strategy, p.sampler, p.light_samples) == (strategy, sampler, one))
            .map_or(f64::INFINITY, |p| p.score);
        let first_light = pilots.len();
        for &k in &LIGHT_CANDIDATES {
            pilots.push(run_pilot(job, accel, s, (strategy, sampler, k), (w, h), &mut robust)?);
        }
        light_samples =
            best(&pilots[first_light..]).filter(|p| p.score * LIGHT_MARGIN < base).map_or(one, |p| p.light_samples);
    }
    let pilot_cost = probe_cost + pilots.iter().map(|p| 2.0 * p.cost).sum::<f64>();
    Ok(Choice {
        strategy,
        sampler,
        light_samples,
        pilots,
        width: w,
        height: h,
        seconds: t0.elapsed().as_secs_f64(),
        sampler_stage_skipped: request.sampler && !sampler_stage,
        budget_cost,
        pilot_cost,
        skipped: None,
    })
}

/// The choice without pilots, for a budget too small to pay for them: mis (where the strategy
/// is chosen) with `sampler` (sobol where the sampler is chosen).
fn skip(
    request: AutoRequest,
    s: &Settings,
    sampler: SamplerKind,
    t0: Instant,
    budget_cost: f64,
    probe_cost: f64,
    smallest: f64,
) -> Choice {
    let skipped = format!(
        "budget below what the pilots need: the smallest would cost {:.0}% of it (more than {:.0}%)",
        100.0 * smallest / budget_cost.max(f64::MIN_POSITIVE),
        100.0 * MAX_PILOT_SHARE
    );
    Choice {
        strategy: if request.strategy { Strategy::Mis } else { s.strategy },
        sampler,
        light_samples: s.light_samples,
        pilots: Vec::new(),
        width: 0,
        height: 0,
        seconds: t0.elapsed().as_secs_f64(),
        sampler_stage_skipped: request.sampler,
        budget_cost,
        pilot_cost: probe_cost,
        skipped: Some(skipped),
    }
}

/// The candidate with the lowest score that is not disqualified (the first on ties).
fn best<'a>(pilots: impl IntoIterator<Item = &'a Pilot>) -> Option<&'a Pilot> {
    pilots.into_iter().filter(|p| p.disqualified.is_none()).fold(None, |b: Option<&Pilot>, p| match b {
        Some(b) if b.score <= p.score => Some(b),
        _ => Some(p),
    })
}

/// A `width`×`height` image scaled to about `pixels` pixels (each side at least 1).
fn scaled(width: u32, height: u32, pixels: u64) -> (u32, u32) {
    let k = (pixels as f64 / (f64::from(width) * f64::from(height))).sqrt().min(1.0);
    let w = ((f64::from(width) * k).round() as u32).clamp(1, width);
    let h = ((f64::from(height) * k).round() as u32).clamp(1, height);
    (w, h)
}

fn pilot_settings(
    s: &Settings,
    (strategy, sampler, light_samples): (Strategy, SamplerKind, u32),
    w: u32,
    h: u32,
    budget: Budget,
    seed: u64,
) -> Settings {
    Settings {
        strategy,
        sampler,
        light_samples,
        seed,
        width: w,
        height: h,
        spp: strata(budget, sampler, false),
        adaptive: None,
        ..s.clone()
    }
}

fn render(job: &RenderJob, accel: &dyn Accel, settings: Settings, spp: u32) -> Result<Accumulated> {
    let it = job.integrator(accel, settings)?;
    it.run_from(Work::Samples { first: 0, end: spp }, None, &|_| {}, &mut |_| Flow::Continue)
}

/// The mean luminance of an image's pixels and its standard error.
fn mean_and_se(s: &Sums) -> (f64, f64) {
    let n = s.pixels.len().max(1) as f64;
    let mean = s.pixels.iter().map(|p| p.luminance_mean()).sum::<f64>() / n;
    let var = s.pixels.iter().map(|p| p.luminance_variance_of_mean()).sum::<f64>() / (n * n);
    (mean, var.sqrt())
}

/// Renders one candidate's two pilot images and scores it; the first candidate (mis, when the
/// strategy is chosen) becomes `robust`, the reference of the error and of the guard.
fn run_pilot(
    job: &RenderJob,
    accel: &dyn Accel,
    s: &Settings,
    (strategy, sampler, light_samples): (Strategy, SamplerKind, u32),
    (w, h): (u32, u32),
    robust: &mut Option<Robust>,
) -> Result<Pilot> {
    let mut images: Vec<Sums> = Vec::new();
    // The faster of the two images (for the stats only): machine load only ever adds time.
    let mut seconds = f64::INFINITY;
    let mut rays = RayCounts::default();
    for seed in PILOT_SEEDS {
        let settings = pilot_settings(s, (strategy, sampler, light_samples), w, h, Budget::Spp(PILOT_SPP), seed);
        let t = Instant::now();
        let run = render(job, accel, settings, PILOT_SPP)?;
        seconds = seconds.min(t.elapsed().as_secs_f64());
        rays.add(&run.rays);
        images.push(run.sums);
    }
    let cost = cost(&rays, strategy, sampler) / PILOT_SEEDS.len() as f64;
    let (fa, fb) = (images[0].film(), images[1].film());
    let mean_image: Vec<Rgb> = fa.pixels.iter().zip(&fb.pixels).map(|(a, b)| (*a + *b) * 0.5).collect();
    let (ma, sa) = mean_and_se(&images[0]);
    let (mb, sb) = mean_and_se(&images[1]);
    let (mean, se) = ((ma + mb) / 2.0, (sa * sa + sb * sb).sqrt() / 2.0);
    let first = robust.is_none();
    let r = robust.get_or_insert_with(|| Robust { image: mean_image.clone(), sampler, mean });
    // Paired: same sampler and seeds, so the same camera rays (see the module's guard).
    let guard_z = (!first && r.sampler == sampler).then(|| {
        let d: Vec<f64> =
            mean_image.iter().zip(&r.image).map(|(c, m)| f64::from(luminance(*c)) - f64::from(luminance(*m))).collect();
        let n = d.len().max(2) as f64;
        let mean_d = d.iter().sum::<f64>() / n;
        let var = d.iter().map(|x| (x - mean_d).powi(2)).sum::<f64>() / (n - 1.0);
        let se_d = (var / n).sqrt();
        if se_d > 0.0 {
            mean_d / se_d
        } else if mean_d < 0.0 {
            f64::NEG_INFINITY
        } else {
            0.0
        }
    });
    let r_mean = r.mean;
    let reference = &r.image;
    let mut rel = 0.0;
    for ((a, b), r) in fa.pixels.iter().zip(&fb.pixels).zip(reference) {
        for c in 0..3 {
            let d = f64::from(a[c]) - f64::from(b[c]);
            rel += d * d / 2.0 / (f64::from(r[c]).powi(2) + REL_EPS);
        }
    }
    let rel_mse = rel / (3 * fa.pixels.len()).max(1) as f64;
    let disqualified = guard_z.filter(|z| *z < -GUARD_SIGMAS).map(|z| {
        format!(
            "its pilot mean luminance {mean:.4} is {:.1} standard errors below {r_mean:.4}, the robust method's: it misses light",
            -z
        )
    });
    Ok(Pilot {
        strategy,
        sampler,
        light_samples,
        rays,
        cost,
        seconds,
        rel_mse,
        mean,
        se,
        guard_z,
        score: rel_mse * cost,
        disqualified,
    })
}

/// The first candidate's pilot (mis, when the strategy is chosen): the reference of the relative
/// error and of the guard.
struct Robust {
    image: Vec<Rgb>,
    sampler: SamplerKind,
    mean: f64,
}
