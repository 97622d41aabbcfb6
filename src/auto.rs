//! `--strategy auto` and `--sampler auto`: short pilot renders at reduced resolution estimate
//! each candidate method's time to an error — with no reference — and the best is rendered.
//!
//! Each candidate renders the pilot image twice, with two independent seeds (independent
//! scramblings for sobol and halton). Half the mean squared difference of the two images is an
//! unbiased estimate of one image's variance whatever the sampler — also for quasi-Monte Carlo,
//! whose error the per-pixel sample variance (which assumes independent samples) overstates —
//! and it is turned into compare's relative MSE, (x − r)² / (r² + [`REL_EPS`]), with r the
//! robust method's (mis) pilot mean. A candidate's score is that error times its seconds per
//! image: the time it needs to reach a given error is proportional to it (for an estimator whose
//! MSE falls as 1/time). The lowest score wins.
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
//! Cost: with both choices left open, the strategy is chosen first (bsdf, env, mis with sobol),
//! then the sampler for it (sobol, halton, random, stratified, nrooks; another than sobol must
//! score [`SAMPLER_MARGIN`] times better): 7 candidates, 14 pilot
//! images. Their size is set so that they take about [`PILOT_SHARE`] of the budget: of the time
//! budget, or of the time the full render is predicted to take (from a first 1-spp probe);
//! every pilot image takes [`PILOT_SPP`] samples per pixel over at least [`MIN_PILOT_PIXELS`]
//! pixels (smaller ones measure thread start-up rather than paths). A budget too small for all 7
//! candidates at that size keeps to the strategy stage (sobol stays the sampler); for tiny
//! budgets the pilots still take a larger share (the stats say how much).
//! Under `--time` the final render gets what is left of the budget.
//!
//! The choice depends on measured time, so it may differ between runs where two candidates are
//! close; the image of a chosen method is deterministic as always (the stats name the method).

use std::time::Instant;

use serde_json::{json, Value};

use crate::accel::Accel;
use crate::compare::REL_EPS;
use crate::error::Result;
use crate::film::Sums;
use crate::integrator::{Budget, Flow, Settings, Strategy, Work};
use crate::job::{strata, AutoRequest, RenderJob};
use crate::sampling::SamplerKind;
use crate::{luminance, Rgb};

/// Share of the budget the pilots aim at.
pub const PILOT_SHARE: f64 = 0.1;
/// Samples per pixel of a pilot image (a power of two for sobol, one stratified set).
pub const PILOT_SPP: u32 = 16;
/// Fewest pixels of a pilot image.
pub const MIN_PILOT_PIXELS: u64 = 256;
/// A candidate whose pilot mean luminance lies more than this many standard errors below mis's
/// is disqualified.
pub const GUARD_SIGMAS: f64 = 4.0;

/// In the sampler stage another sampler must beat sobol's score by this factor: a 16-spp pilot
/// understates quasi-Monte Carlo's advantage, which grows with the sample count (sobol's error
/// falls faster than 1/n), and pilot timings of a few milliseconds wobble by tens of percent.
pub const SAMPLER_MARGIN: f64 = 1.5;

/// Seeds of the two pilot images: far from the seeds of ordinary renders.
const PILOT_SEEDS: [u64; 2] = [0x7069_6c6f_7400_0001, 0x7069_6c6f_7400_0002];

/// The strategies and samplers a pilot compares.
const STRATEGIES: [Strategy; 3] = [Strategy::Mis, Strategy::Bsdf, Strategy::Env];
const SAMPLERS: [SamplerKind; 5] =
    [SamplerKind::Sobol, SamplerKind::Halton, SamplerKind::Random, SamplerKind::Stratified, SamplerKind::NRooks];

/// One candidate's pilot figures.
#[derive(Clone, Debug, PartialEq)]
pub struct Pilot {
    /// Its strategy.
    pub strategy: Strategy,
    /// Its sampler.
    pub sampler: SamplerKind,
    /// Seconds per pilot image (the faster of the two).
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
    /// `rel_mse × seconds`: proportional to its time to a given error (lower is better).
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
    /// Every candidate's figures, in the order rendered.
    pub pilots: Vec<Pilot>,
    /// Pilot image size.
    pub width: u32,
    /// Pilot image size.
    pub height: u32,
    /// Seconds of all pilots (the probe included).
    pub seconds: f64,
    /// `--sampler auto` kept sobol without pilots: the budget was too small for them.
    pub sampler_stage_skipped: bool,
}

impl Choice {
    /// The stats' `auto` object.
    pub fn json(&self, budget_seconds: Option<f64>) -> Value {
        json!({
            "strategy": self.strategy.name(),
            "sampler": self.sampler.name(),
            "pilot_width": self.width,
            "pilot_height": self.height,
            "pilot_spp": PILOT_SPP,
            "pilot_seconds": self.seconds,
            "pilot_share_of_time_budget": budget_seconds.map(|t| self.seconds / t),
            "guard_sigmas": GUARD_SIGMAS,
            "sampler_margin": SAMPLER_MARGIN,
            "sampler_stage_skipped": self.sampler_stage_skipped,
            "pilots": self.pilots.iter().map(|p| json!({
                "strategy": p.strategy.name(),
                "sampler": p.sampler.name(),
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

    /// For the summary line: `auto chose mis/sobol (score 1.2e-3; env out: darker …)`.
    pub fn describe(&self) -> String {
        let out: Vec<String> = self
            .pilots
            .iter()
            .filter(|p| p.disqualified.is_some())
            .map(|p| format!("{}/{} out", p.strategy, p.sampler))
            .collect();
        let others = if out.is_empty() { String::new() } else { format!("; {}", out.join(", ")) };
        format!(
            "auto chose {}/{} from {} pilots of {}×{} in {:.2} s{others}",
            self.strategy,
            self.sampler,
            self.pilots.len(),
            self.width,
            self.height,
            self.seconds
        )
    }
}

/// Runs the pilots of a render of `job`'s scene with settings `s` within `budget` on `accel`
/// and returns the choice of what `request` leaves open; `s`'s strategy and sampler stand for
/// those it does not.
pub fn choose(
    job: &RenderJob,
    accel: &dyn Accel,
    s: &Settings,
    request: AutoRequest,
    budget: Budget,
) -> Result<Choice> {
    let t0 = Instant::now();
    let strategies: Vec<Strategy> = if request.strategy { STRATEGIES.to_vec() } else { vec![s.strategy] };
    let first_sampler = if request.sampler { SamplerKind::Sobol } else { s.sampler };

    // A 1-spp probe sizes the pilots: seconds per pixel-sample of the first candidate.
    let (w0, h0) = scaled(s.width, s.height, (u64::from(s.width) * u64::from(s.height) / 16).max(MIN_PILOT_PIXELS));
    let probe = pilot_settings(s, strategies[0], first_sampler, w0, h0, Budget::Spp(1), PILOT_SEEDS[0]);
    let tp = Instant::now();
    render_sums(job, accel, probe, 1)?;
    let per_sample = tp.elapsed().as_secs_f64() / f64::from(w0 * h0);
    let full_seconds = match budget {
        Budget::Seconds(t) => t,
        Budget::Spp(n) => per_sample * f64::from(n) * f64::from(s.width) * f64::from(s.height),
    };
    let affordable = |stages: usize| {
        let per_image = PILOT_SHARE * full_seconds / (2 * stages) as f64;
        (per_image / per_sample.max(1e-12) / f64::from(PILOT_SPP)) as u64
    };
    // A budget too small for every candidate at the smallest pilot size keeps to the strategy
    // stage (the sampler changes the error far less than the strategy can).
    let sampler_stage = request.sampler && affordable(strategies.len() + SAMPLERS.len() - 1) >= MIN_PILOT_PIXELS;
    let stages = strategies.len() + if sampler_stage { SAMPLERS.len() - 1 } else { 0 };
    let pixels = affordable(stages);
    let full = u64::from(s.width) * u64::from(s.height);
    let (w, h) = scaled(s.width, s.height, pixels.clamp(MIN_PILOT_PIXELS.min(full), (full / 4).max(1)));

    let mut pilots = Vec::new();
    let mut robust: Option<Robust> = None;
    for &strategy in &strategies {
        pilots.push(run_pilot(job, accel, s, (strategy, first_sampler), (w, h), &mut robust)?);
    }
    let strategy = best(&pilots).map_or(s.strategy, |p| p.strategy);
    if sampler_stage {
        for &sampler in &SAMPLERS[1..] {
            pilots.push(run_pilot(job, accel, s, (strategy, sampler), (w, h), &mut robust)?);
        }
    }
    let stage: Vec<&Pilot> = pilots.iter().filter(|p| p.strategy == strategy).collect();
    let first = stage.iter().find(|p| p.sampler == first_sampler).map_or(f64::INFINITY, |p| p.score);
    let sampler = best(stage.iter().copied())
        .filter(|p| p.sampler == first_sampler || p.score * SAMPLER_MARGIN < first)
        .map_or(first_sampler, |p| p.sampler);
    let seconds = t0.elapsed().as_secs_f64();
    let sampler_stage_skipped = request.sampler && !sampler_stage;
    Ok(Choice { strategy, sampler, pilots, width: w, height: h, seconds, sampler_stage_skipped })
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
    strategy: Strategy,
    sampler: SamplerKind,
    w: u32,
    h: u32,
    budget: Budget,
    seed: u64,
) -> Settings {
    Settings {
        strategy,
        sampler,
        seed,
        width: w,
        height: h,
        spp: strata(budget, sampler, false),
        adaptive: None,
        ..s.clone()
    }
}

fn render_sums(job: &RenderJob, accel: &dyn Accel, settings: Settings, spp: u32) -> Result<Sums> {
    let it = job.integrator(accel, settings)?;
    Ok(it.run_from(Work::Samples { first: 0, end: spp }, None, &|_| {}, &mut |_| Flow::Continue)?.sums)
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
    (strategy, sampler): (Strategy, SamplerKind),
    (w, h): (u32, u32),
    robust: &mut Option<Robust>,
) -> Result<Pilot> {
    let mut images = Vec::new();
    // The faster of the two images: the other machine load only ever adds time.
    let mut seconds = f64::INFINITY;
    for seed in PILOT_SEEDS {
        let settings = pilot_settings(s, strategy, sampler, w, h, Budget::Spp(PILOT_SPP), seed);
        let t = Instant::now();
        let sums = render_sums(job, accel, settings, PILOT_SPP)?;
        seconds = seconds.min(t.elapsed().as_secs_f64());
        images.push(sums);
    }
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
    Ok(Pilot { strategy, sampler, seconds, rel_mse, mean, se, guard_z, score: rel_mse * seconds, disqualified })
}

/// The first candidate's pilot (mis, when the strategy is chosen): the reference of the relative
/// error and of the guard.
struct Robust {
    image: Vec<Rgb>,
    sampler: SamplerKind,
    mean: f64,
}
