//! `embrace render`: the render itself (from a checkpoint, with checkpoints, until done or a
//! signal) and its outputs; its arguments are in `render/args.rs`, its statistics and summary
//! line in `render/stats.rs`, what it shares with `merge` in `outputs.rs`.

mod args;
mod stats;

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::checkpoint::{self, Plan, Target};
use crate::error::{Error, Result};
use crate::film::aov::Aovs;
use crate::film::{self, Written};
use crate::job::RenderJob;
use crate::partial::Identity;
use crate::stop::StopRequest;

pub use args::RenderArgs;
use stats::Run;

use super::outputs::{check_aov_output, image_metadata, warn_saturated, write_output, write_spp_map, Denoised};
use super::progress::{progress_bar, show_progress};

/// What a finished render reports.
pub struct RenderReport {
    /// The `--stats` JSON.
    pub stats: serde_json::Value,
    /// The signal that stopped it before its last sample, if one did.
    pub signal: Option<i32>,
}

/// `embrace render`: load, build, render (from a checkpoint, with checkpoints, until done or a
/// signal), write. Output files appear only on success (checkpoints as they are written).
pub fn render(args: &RenderArgs) -> Result<RenderReport> {
    render_hosted(args, Host::cli()).map(|r| r.report)
}

/// Who runs a render: the command line, or a library caller that keeps the results in memory.
pub struct Host {
    /// How a stop is asked for: `None` installs the SIGINT/SIGTERM handlers (the command line's).
    pub stop: Option<StopRequest>,
    /// Whether the image goes to a file when `-o` names none (SCENE-stem.exr, the command
    /// line's), or stays in memory only (with the partial of `--samples` and the denoised image).
    pub default_output: bool,
}

impl Host {
    /// The command line's: signal handlers, and an image file by default.
    pub fn cli() -> Host {
        Host { stop: None, default_output: true }
    }

    /// A caller's that keeps the results in memory and asks for a stop through `stop`.
    pub fn in_memory(stop: StopRequest) -> Host {
        Host { stop: Some(stop), default_output: false }
    }
}

/// A finished render in memory: what its files hold (the files named by its flags are written too).
pub struct RenderResult {
    /// The statistics, and the signal that stopped it.
    pub report: RenderReport,
    /// The exact sums of its samples.
    pub sums: film::Sums,
    /// The means and their variance (before denoising).
    pub film: film::Film,
    /// The image: the means, or the denoised means under `--denoise`.
    pub image: Vec<crate::Rgb>,
    /// The `--aov` layers asked for.
    pub aovs: Aovs,
    /// The partial file's content, for a `--samples` render kept in memory or a `--partial` one.
    pub partial: Option<crate::partial::Partial>,
}

/// [`render`] as `host` runs it, its results kept.
pub fn render_hosted(args: &RenderArgs, host: Host) -> Result<RenderResult> {
    let t0 = Instant::now();
    if args.denoise {
        film::denoise::require()?;
    }
    let aovs = args.aov.as_deref().map_or(Ok(Aovs::NONE), Aovs::parse)?;
    let (target, budget) = args.target()?;
    if !(args.checkpoint_every.is_finite() && args.checkpoint_every >= 0.0) {
        return Err(Error::input(format!(
            "--checkpoint-every {}: need a number of seconds ≥ 0",
            args.checkpoint_every
        )));
    }
    // With --partial alone, the sums are the output; otherwise the EXR (by default SCENE-stem.exr).
    let output = match (&args.output, &args.partial) {
        (None, Some(_)) => None,
        (None, None) if !host.default_output => None,
        (o, _) => Some(o.clone().unwrap_or_else(|| default_output(&args.scene))),
    };
    let in_memory = !host.default_output;
    let checkpoint_file = args.checkpoint_file();
    let outputs = [
        output.as_ref(),
        args.png.as_ref(),
        args.variance.as_ref(),
        args.spp_map.as_ref(),
        args.stats.as_ref(),
        args.partial.as_ref(),
    ];
    let images =
        [("-o", output.as_deref()), ("--variance", args.variance.as_deref()), ("--spp-map", args.spp_map.as_deref())];
    film::output::check_names(args.png.as_deref(), &images)?;
    check_aov_output(aovs, output.as_deref())?;
    let mut check: Vec<&Path> = outputs.into_iter().flatten().map(PathBuf::as_path).collect();
    check.extend(checkpoint_file.as_deref());
    film::check_outputs(&check)?;
    if let Some(r) = args.resume.as_ref().filter(|r| !r.is_file()) {
        return Err(Error::file(r, "cannot resume: no such checkpoint file"));
    }
    let job = RenderJob::load(&args.scene, &args.image, &args.environment, &args.render, budget)?;
    if let (Some(r), true) = (&args.resume, job.auto.any()) {
        return Err(Error::file(
            r,
            "cannot resume with --strategy/--sampler auto: auto chooses by measured time; name the method the checkpoint was rendered with (its stats say which)",
        ));
    }

    let tb = Instant::now();
    let accel = job.accel()?;
    let seconds_build = tb.elapsed().as_secs_f64();
    let (mut settings, auto, target) = choose_method(&job, accel.as_ref(), target, args.quiet)?;
    settings.aov = aovs;
    settings.denoise_guides = args.denoise;
    let keep_partial = args.partial.is_some() || (in_memory && args.samples.is_some());
    let needs_identity = keep_partial || checkpoint_file.is_some() || args.resume.is_some();
    let identity = if needs_identity { Some(Identity::of_settings(&job, &settings)?) } else { None };
    // An EXR's header names the scene's and the map's hashes (SPEC section 8): the same identity.
    let exr = output.as_deref().is_some_and(|o| film::Format::of(o) == Some(film::Format::Exr));
    let image_identity = match (&identity, exr) {
        (None, true) => Some(Identity::of_settings(&job, &settings)?),
        _ => None,
    };
    let integrator = job.integrator(accel.as_ref(), settings.clone())?;
    let stop = match host.stop {
        Some(s) => s,
        None => StopRequest::install()?,
    };
    let bar = progress_bar(args.quiet, target);
    let plan = Plan {
        target,
        identity: identity.as_ref(),
        resume: args.resume.as_deref(),
        checkpoint: checkpoint_file.as_deref().map(|p| (p, args.checkpoint_every)),
        stop: &stop,
        // --quiet silences progress, not what the user must know about the scene and the map.
        on_start: &|| print_notes(&job),
    };
    let outcome = checkpoint::run(&integrator, &plan, &|p| show_progress(bar.as_ref(), target, p))?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let rendered = outcome.done.rendered(integrator.fell_back());
    // Only an image is denoised: with --partial alone the sums are the output.
    let denoising = args.denoise && (output.is_some() || args.png.is_some() || in_memory);
    let denoised = denoising.then(|| Denoised::of(&outcome.done.sums, &rendered.film)).transpose()?;
    let image = denoised.as_ref().map_or(&rendered.film, |d| &d.film);
    let noisy = denoised.as_ref().map(|_| rendered.film.pixels.as_slice());

    let mut written = Written::default();
    if let Some(o) = &output {
        let metadata = identity.as_ref().or(image_identity.as_ref()).map_or_else(Default::default, |id| {
            image_metadata(id, accel.version(), &outcome.done.sums, outcome.seconds_total)
        });
        written.add(o, write_output(o, image, &outcome.done.sums, noisy, aovs, &args.display, &metadata))?;
    }
    if let Some(p) = &args.png {
        written.add(p, image.write_png(p, &args.display))?;
    }
    if let Some(p) = &args.variance {
        written.add(p, rendered.film.write_variance(p))?;
    }
    if let Some(p) = &args.spp_map {
        written.add(p, write_spp_map(p, &outcome.done.sums))?;
    }
    let partial = identity.as_ref().filter(|_| keep_partial).map(|id| outcome.partial(id, &integrator, "render"));
    if let (Some(p), Some(part)) = (&args.partial, &partial) {
        written.add(p, part.write(p))?;
    }
    let run = Run {
        job: &job,
        accel: accel.as_ref(),
        rendered: &rendered,
        outcome: &outcome,
        settings: &settings,
        auto: auto.as_ref(),
        outputs: [output.as_deref(), args.partial.as_deref()],
        checkpoint: checkpoint_file.as_deref(),
        spp_map: args.spp_map.as_deref(),
        images: [args.png.as_deref(), args.variance.as_deref()],
        seconds_build,
        seconds_denoise: denoised.as_ref().map(|d| d.seconds),
    };
    let stats = run.stats(t0.elapsed().as_secs_f64());
    if let Some(p) = &args.stats {
        written.add(p, film::write_json(p, &stats))?;
    }
    written.keep();
    warn_saturated(outcome.done.sums.saturated);
    if !args.quiet {
        eprintln!("{}", run.summary());
    }
    let image = image.pixels.clone();
    let report = RenderReport { stats, signal: outcome.signal };
    Ok(RenderResult { report, sums: outcome.done.sums, film: rendered.film, image, aovs, partial })
}

/// The job's settings, or under `--strategy/--sampler auto` those of the pilots' choice (and
/// the choice), with the target left for the final render (a time budget less the pilots').
fn choose_method(
    job: &RenderJob,
    accel: &dyn crate::accel::Accel,
    target: Target,
    quiet: bool,
) -> Result<(crate::integrator::Settings, Option<crate::auto::Choice>, Target)> {
    if !job.auto.any() {
        return Ok((job.settings.clone(), None, target));
    }
    let choice = crate::auto::choose(job, accel, &job.settings, job.auto, job.budget)?;
    let mut settings = job.settings.clone();
    crate::job::check_cap(job.budget, choice.sampler, settings.adaptive.is_some())?;
    settings.strategy = choice.strategy;
    settings.sampler = choice.sampler;
    settings.light_samples = choice.light_samples;
    settings.spp = crate::job::strata(job.budget, choice.sampler, settings.adaptive.is_some());
    if !quiet {
        eprintln!("embrace: {}", choice.describe());
    }
    let target = match target {
        // The pilots' seconds count against the budget (at least a pass is always rendered).
        Target::Seconds(t) => Target::Seconds((t - choice.seconds).max(1e-3)),
        t => t,
    };
    Ok((settings, Some(choice), target))
}

/// The scene's warnings, what sanitising did, and a strategy that fell back.
fn print_notes(job: &RenderJob) {
    for line in job.notes() {
        eprintln!("embrace: {line}");
    }
}

fn default_output(scene: &Path) -> PathBuf {
    let stem = scene.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "render".into());
    PathBuf::from(format!("{stem}.exr"))
}
