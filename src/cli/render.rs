//! `embrace render`: its arguments, the render itself (from a checkpoint, with checkpoints, until
//! done or a signal), its outputs, statistics and summary line.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use serde_json::json;

use crate::checkpoint::{self, Outcome, Plan, Target};
use crate::choice::Pick;
use crate::error::{Error, Result};
use crate::film::aov::Aovs;
use crate::film::{self, DisplayOptions, Metadata, Written};
use crate::integrator::{AdaptiveSummary, Budget, Rendered, Strategy};
use crate::job::{EnvironmentOptions, ImageOptions, RenderJob, RenderOptions};
use crate::partial::{Identity, Ranges};
use crate::sampling::SamplerKind;
use crate::stop::{self, StopRequest};

use super::command_line;
use super::progress::{progress_bar, show_progress};

/// Arguments of `embrace render` (SPEC section 6).
#[derive(Args, Debug, Clone)]
pub struct RenderArgs {
    /// The scene (.gltf or .glb).
    pub scene: PathBuf,
    /// Output image, its format by its extension: .exr (OpenEXR, linear float), .png (8-bit sRGB
    /// through --exposure and --tonemap), .hdr (Radiance RGBE) or .pfm [default: SCENE-stem.exr
    /// in the current folder].
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// Also write an 8-bit sRGB PNG (the name must end in .png), through --exposure and --tonemap.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Exposure and tone curve of the 8-bit outputs.
    #[command(flatten)]
    pub display: DisplayOptions,
    /// Size and camera.
    #[command(flatten)]
    pub image: ImageOptions,
    /// Samples per pixel [default: 64]; with --samples, the whole render's count (stratified and
    /// nrooks need it: their strata depend on it).
    #[arg(long, conflicts_with = "time")]
    pub spp: Option<u32>,
    /// Render progressively until this many seconds are spent instead of a fixed --spp.
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true)]
    pub time: Option<f64>,
    /// Render sample indices A ≤ i < B of every pixel (--spp N is --samples 0..N).
    #[arg(long, value_name = "A..B", conflicts_with = "time", value_parser = parse_samples)]
    pub samples: Option<(u32, u32)>,
    /// Write the exact per-pixel sums to this partial file, for `embrace merge` or --resume
    /// (the EXR is then written only when -o names it).
    #[arg(long, value_name = "FILE")]
    pub partial: Option<PathBuf>,
    /// Write the sums to this partial file every --checkpoint-every seconds, on SIGINT/SIGTERM
    /// and at the end [default with --resume: the resumed file].
    #[arg(long, value_name = "FILE")]
    pub checkpoint: Option<PathBuf>,
    /// Seconds between checkpoints.
    #[arg(long, value_name = "SECONDS", default_value_t = 60.0, allow_hyphen_values = true)]
    pub checkpoint_every: f64,
    /// Continue from this checkpoint (or partial file) of the same render; the image is the one
    /// an uninterrupted render gives. Under --time, the seconds it already spent count.
    #[arg(long, value_name = "FILE")]
    pub resume: Option<PathBuf>,
    /// The `--env*` flags.
    #[command(flatten)]
    pub environment: EnvironmentOptions,
    /// Strategy, sampler, depth, seed, threads and backend.
    #[command(flatten)]
    pub render: RenderOptions,
    /// Write the per-pixel variance of the mean: .exr, .hdr or .pfm linear, or .png greyscale
    /// (the mean of R, G and B, scaled to the largest; never tone-mapped).
    #[arg(long)]
    pub variance: Option<PathBuf>,
    /// Write the samples each pixel took: .exr, .hdr or .pfm (the count in every channel), or
    /// .png greyscale (linear, black 0 and white the most samples; never tone-mapped).
    #[arg(long, value_name = "FILE")]
    pub spp_map: Option<PathBuf>,
    /// Add AOV layers to the EXR: a comma list of albedo, normal, depth, position, variance, spp
    /// (never tone-mapped; kept exactly in partial files).
    #[arg(long, value_name = "LIST")]
    pub aov: Option<String>,
    /// Denoise the image with Intel Open Image Denoise (cargo feature `denoise`), guided by the
    /// first-hit albedo and normal; an EXR keeps the noisy image as layer noisy.R/G/B.
    #[arg(long)]
    pub denoise: bool,
    /// Write render statistics as JSON.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// No progress bar or summary on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

/// `A..B` with A < B, as `--samples` takes it.
fn parse_samples(text: &str) -> std::result::Result<(u32, u32), String> {
    let need = || format!("need A..B, two sample indices with A < B (e.g. 0..64), not {text:?}");
    let (a, b) = text.split_once("..").ok_or_else(need)?;
    let (a, b) = (a.trim().parse::<u32>().map_err(|_| need())?, b.trim().parse::<u32>().map_err(|_| need())?);
    if a >= b {
        return Err(need());
    }
    Ok((a, b))
}

/// What a finished render reports.
pub struct RenderReport {
    /// The `--stats` JSON.
    pub stats: serde_json::Value,
    /// The signal that stopped it before its last sample, if one did.
    pub signal: Option<i32>,
}

impl RenderArgs {
    /// The samples asked for, and the budget the job's settings are made for (the strata).
    fn target(&self) -> Result<(Target, Budget)> {
        if let Some(t) = self.time {
            return Ok((Target::Seconds(t), Budget::new(1, Some(t))?));
        }
        if let (Some((a, b)), Some(t)) = (self.samples.filter(|s| s.0 > 0), self.render.noise_threshold) {
            return Err(Error::input(format!(
                "--samples {a}..{b} with --noise-threshold {t}: which pixels take samples {a}.. depends on the decisions made at samples 0..{a}, so an adaptive render cannot be split by sample ranges (render 0..{b}, or use --checkpoint and --resume)"
            )));
        }
        let Some((a, b)) = self.samples else {
            let n = self.spp.unwrap_or(64);
            return Ok((Target::Samples { start: 0, end: n }, Budget::new(n, None)?));
        };
        if self.render.method.strategy.is_auto() || self.render.method.sampler.is_auto() {
            return Err(Error::input(format!(
                "--samples {a}..{b} with --strategy/--sampler auto: the parts of one render must share one method, and auto chooses by measured time; name the method (an auto render's stats say which it chose)"
            )));
        }
        let stratified =
            matches!(self.render.method.sampler, Pick::Fixed(SamplerKind::Stratified | SamplerKind::NRooks));
        match self.spp {
            Some(n) if b > n => {
                Err(Error::input(format!("--samples {a}..{b} runs past --spp {n}, the render's total")))
            }
            Some(n) => Ok((Target::Samples { start: a, end: b }, Budget::new(n, None)?)),
            // The whole render needs no total: it is the range's end.
            None if stratified && a == 0 => Ok((Target::Samples { start: 0, end: b }, Budget::new(b, None)?)),
            None if stratified => Err(Error::input(format!(
                "--samples {a}..{b} with --sampler {}: name the render's total with --spp N (its strata depend on it; only 0..N is the whole render)",
                self.render.method.sampler
            ))),
            None => Ok((Target::Samples { start: a, end: b }, Budget::Spp(b))),
        }
    }

    /// Where checkpoints go: `--checkpoint`, else the `--resume` file (unless `--partial` names it).
    fn checkpoint_file(&self) -> Option<PathBuf> {
        self.checkpoint.clone().or_else(|| self.resume.clone().filter(|r| Some(r) != self.partial.as_ref()))
    }
}

/// `embrace render`: load, build, render (from a checkpoint, with checkpoints, until done or a
/// signal), write. Output files appear only on success (checkpoints as they are written).
pub fn render(args: &RenderArgs) -> Result<RenderReport> {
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
        (o, _) => Some(o.clone().unwrap_or_else(|| default_output(&args.scene))),
    };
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
    let needs_identity = args.partial.is_some() || checkpoint_file.is_some() || args.resume.is_some();
    let identity = if needs_identity { Some(Identity::of_settings(&job, &settings)?) } else { None };
    // An EXR's header names the scene's and the map's hashes (SPEC section 8): the same identity.
    let exr = output.as_deref().is_some_and(|o| film::Format::of(o) == Some(film::Format::Exr));
    let image_identity = match (&identity, exr) {
        (None, true) => Some(Identity::of_settings(&job, &settings)?),
        _ => None,
    };
    let integrator = job.integrator(accel.as_ref(), settings.clone())?;
    let stop = StopRequest::install()?;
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
    let denoising = args.denoise && (output.is_some() || args.png.is_some());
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
    if let (Some(p), Some(id)) = (&args.partial, &identity) {
        written.add(p, outcome.partial(id, &integrator, "render").write(p))?;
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
    Ok(RenderReport { stats, signal: outcome.signal })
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

/// The samples of each pixel as a data map (the count in R, G and B; greyscale when PNG).
/// `--aov`'s layers live in an EXR: refuses them with an `-o` of another format.
pub(super) fn check_aov_output(aovs: Aovs, output: Option<&Path>) -> Result<()> {
    match output {
        Some(o) if !aovs.is_empty() && film::Format::of(o) != Some(film::Format::Exr) => Err(Error::input(format!(
            "--aov: the layers go into an OpenEXR image, and -o {} is not one (name it .exr)",
            o.display()
        ))),
        _ => Ok(()),
    }
}

/// A denoised image and the seconds the denoiser took.
pub(super) struct Denoised {
    /// The denoised means (the variance stays the noisy mean's).
    pub film: film::Film,
    /// Seconds spent denoising (the guides' means included).
    pub seconds: f64,
}

impl Denoised {
    /// `film` denoised with the albedo and normal guides of `sums`.
    pub fn of(sums: &film::Sums, film: &film::Film) -> Result<Denoised> {
        let t = Instant::now();
        let film = film::denoise::denoise_film(sums, film)?;
        Ok(Denoised { film, seconds: t.elapsed().as_secs_f64() })
    }
}

/// The `--stats` keys of denoising: whether it ran, the OIDN version and its seconds.
pub(super) fn denoise_stats(stats: &mut serde_json::Value, seconds: Option<f64>) {
    stats["denoised"] = json!(seconds.is_some());
    stats["oidn_version"] = json!(seconds.and(film::denoise::version()));
    stats["seconds_denoise"] = json!(seconds);
}

/// Writes the image: an EXR with the alpha channel, the noisy image (when `film` is denoised)
/// and the `aovs` layers, another format as [`film::Film::write_image`] does.
pub(super) fn write_output(
    path: &Path,
    film: &film::Film,
    sums: &film::Sums,
    noisy: Option<&[crate::Rgb]>,
    aovs: Aovs,
    display: &DisplayOptions,
    metadata: &Metadata,
) -> Result<()> {
    match film::Format::of(path) {
        Some(film::Format::Exr) => film::aov::write_exr(path, sums, film, noisy, aovs, metadata),
        _ => film.write_image(path, display),
    }
}

pub fn write_spp_map(path: &Path, sums: &crate::film::Sums) -> Result<()> {
    let counts: Vec<crate::Rgb> = sums.pixels.iter().map(|p| crate::Rgb::splat(p.count as f32)).collect();
    film::output::write_data_map(path, sums.width, sums.height, &counts)
}

pub(super) fn warn_saturated(n: u64) {
    if n > 0 {
        eprintln!(
            "embrace: warning: {n} sample(s) saturated the exact sums (a radiance past about 1e13, or a pixel's total past 9.2e18); those pixels are clamped"
        );
    }
}

/// The scene's warnings, what sanitising did, and a strategy that fell back.
fn print_notes(job: &RenderJob) {
    for line in job.notes() {
        eprintln!("embrace: {line}");
    }
}

/// A finished render, for its statistics and summary line.
struct Run<'a> {
    job: &'a RenderJob,
    accel: &'a dyn crate::accel::Accel,
    rendered: &'a Rendered,
    outcome: &'a Outcome,
    /// The EXR and the partial file written, where they are.
    outputs: [Option<&'a Path>; 2],
    checkpoint: Option<&'a Path>,
    spp_map: Option<&'a Path>,
    /// The PNG and the variance map, where written (for the summary line).
    images: [Option<&'a Path>; 2],
    /// The settings rendered with (after an automatic choice).
    settings: &'a crate::integrator::Settings,
    /// The pilots' choice, under `auto`.
    auto: Option<&'a crate::auto::Choice>,
    seconds_build: f64,
    /// Seconds spent denoising, when the image was denoised.
    seconds_denoise: Option<f64>,
}

/// The `embrace.*` header attributes of an image of `sums` rendered as `id` says (SPEC section 8):
/// spp is the most samples of a pixel (with the mean under --noise-threshold), seconds those
/// spent rendering the samples (every session's, every part's).
pub(super) fn image_metadata(id: &Identity, embree: Option<String>, sums: &film::Sums, seconds: f64) -> Metadata {
    let setting = |k: &str| match id.settings.get(k) {
        Some(serde_json::Value::String(s)) => s.clone(),
        Some(v) => v.to_string(),
        None => String::new(),
    };
    let (environment, environment_hash) = match &id.environment {
        Some(e) => (e.file.clone(), e.blake3.clone()),
        None => {
            let s = id.settings.get("uniform_env_radiance").and_then(serde_json::Value::as_f64).unwrap_or(1.0);
            // 0: the black default of a scene with lights, or --uniform-env --env-scale 0.
            let what = if s == 0.0 {
                "none (black)".to_string()
            } else {
                format!("none (uniform sky of radiance {})", s as f32)
            };
            (what, String::new())
        }
    };
    let metadata = Metadata::default()
        .text("version", &id.embrace)
        .text("command", command_line())
        .text("scene", &id.scene.file)
        .text("scene_blake3", &id.scene.blake3)
        .text("environment", environment)
        .text("environment_blake3", environment_hash)
        .text("backend", setting("backend"))
        .text("embree_version", embree.unwrap_or_else(|| "none".into()))
        .text("sampler", setting("sampler"))
        .text("strategy", setting("strategy"))
        .text("seed", setting("seed"))
        .float("spp", f64::from(sums.max_count()))
        .float("seconds", seconds);
    if !id.settings.contains_key("noise_threshold") {
        return metadata;
    }
    let n = sums.pixels.len().max(1) as f64;
    metadata.float("mean_spp", sums.pixels.iter().map(|p| f64::from(p.count)).sum::<f64>() / n)
}

pub(super) fn ranges_json(r: &Ranges) -> serde_json::Value {
    json!(r.0.iter().map(|&(a, b)| [a, b]).collect::<Vec<_>>())
}

pub(super) fn path_json(p: Option<&Path>) -> serde_json::Value {
    json!(p.map(|p| p.display().to_string()))
}

impl Run<'_> {
    fn spp(&self) -> u32 {
        self.outcome.done.sums.max_count()
    }

    fn adaptive(&self) -> Option<AdaptiveSummary> {
        self.settings.adaptive.map(|a| a.summary(&self.outcome.done.sums))
    }

    /// The `--stats` JSON (SPEC section 6's keys and more).
    fn stats(&self, seconds_total: f64) -> serde_json::Value {
        let (job, r, s, o) = (self.job, self.rendered, self.settings, self.outcome);
        let rays = r.rays.total();
        let strategy_used = if r.fell_back { Strategy::Bsdf } else { s.strategy };
        let adaptive = self.adaptive().map(|a| {
            json!({
                "threshold": a.threshold,
                "mean_spp": a.mean_spp,
                "min_spp": a.min_spp,
                "max_spp": a.max_spp,
                "pixels_converged": a.pixels_converged,
                "pixels": a.pixels,
                "near_black_floor": a.floor,
                "min_spp_before_stopping": crate::integrator::adaptive::MIN_SPP,
            })
        });
        let mut stats = json!({
            "backend": self.accel.name(),
            "embree_version": self.accel.version(),
            "width": s.width,
            "height": s.height,
            "spp": self.spp(),
            "samples": ranges_json(&o.samples),
            "time_budget": job.budget.seconds(),
            "strategy": s.strategy.name(),
            "strategy_used": strategy_used.name(),
            "mis": s.heuristic.name(),
            "mis_compensation": s.compensate,
            "sampler": s.sampler.name(),
            "scramble": s.scramble,
            "max_depth": s.max_depth,
            "seed": s.seed,
            "seconds_total": seconds_total,
            "seconds_build": self.seconds_build,
            "seconds_render": r.seconds,
            "seconds_render_all_sessions": o.seconds_total,
            "rays_traced": rays,
            "rays_camera": r.rays.camera,
            "rays_bounce": r.rays.bounce,
            "rays_shadow": r.rays.shadow,
            "rays_per_second": rays as f64 / r.seconds.max(1e-9),
            "triangles": job.scene.triangle_count(),
            "threads": s.threads,
            "scene_bytes": job.scene.memory_bytes(),
            "accel_bytes": self.accel.memory_bytes(),
            "env": job.environment_file.as_ref().map(|p| p.display().to_string()),
            "env_texels_zeroed": job.texels_zeroed,
            "invalid_samples": r.invalid_samples,
            "saturated_samples": o.done.sums.saturated,
            "output": path_json(self.outputs[0]),
            "partial": path_json(self.outputs[1]),
            "checkpoint": path_json(self.checkpoint),
            "checkpoints_written": o.checkpoints,
            "resumed_from": o.resumed.as_ref().map(|r| json!({
                "file": r.file.display().to_string(),
                "samples": ranges_json(&r.samples),
                "seconds_render": r.seconds_render,
            })),
            "interrupted_by": o.signal.map(stop::name),
            "spp_map": path_json(self.spp_map),
            "adaptive": adaptive,
            "auto": self.auto.map(|c| c.json(job.budget.seconds())),
        });
        // Set apart: one more key in the literal above passes json!'s recursion limit.
        stats["env_filter"] = json!(job.map.as_ref().map(|m| m.filter.name()));
        stats["light_samples"] = json!(s.light_samples);
        stats["scene"] = json!(job.scene.path.display().to_string());
        stats["command"] = json!(command_line());
        stats["version"] = json!(env!("CARGO_PKG_VERSION"));
        denoise_stats(&mut stats, self.seconds_denoise);
        stats
    }

    /// The line on stderr after a render.
    fn summary(&self) -> String {
        let (r, s, o) = (self.rendered, self.settings, self.outcome);
        let mut notes = String::new();
        if o.samples.0.first().is_some_and(|&(a, _)| a > 0) {
            let _ = write!(notes, " (samples {})", o.samples.describe());
        }
        if let Some(t) = self.job.budget.seconds() {
            let _ = write!(notes, " (reached within --time {t})");
        }
        if let Some(c) = self.auto {
            let _ = write!(notes, " (auto: {})", c.method());
        }
        if let Some(a) = self.adaptive() {
            let _ = write!(
                notes,
                " (adaptive to {}: mean {:.1} spp, {} of {} pixels converged)",
                a.threshold, a.mean_spp, a.pixels_converged, a.pixels
            );
        }
        if self.seconds_denoise.is_some() {
            notes.push_str(" (denoised)");
        }
        if let Some(res) = &o.resumed {
            let _ = write!(notes, " (resumed from {} at {} spp)", res.file.display(), res.samples.count());
        }
        let stopped = o.signal.map(|sig| format!("stopped by {}: ", stop::name(sig))).unwrap_or_default();
        let written = self.outputs.iter().chain(&self.images).chain(std::iter::once(&self.spp_map));
        let mut to: Vec<String> = written.flatten().map(|p| p.display().to_string()).collect();
        if let Some(c) = self.checkpoint {
            to.push(format!("checkpoint {}", c.display()));
        }
        format!(
            "embrace: {stopped}{}×{} at {} spp{notes} in {:.2} s ({:.2} Mrays/s, {}, {} thread(s)) → {}",
            s.width,
            s.height,
            self.spp(),
            r.seconds,
            r.rays.total() as f64 / r.seconds.max(1e-9) / 1e6,
            self.accel.name(),
            s.threads,
            to.join(", ")
        )
    }
}

fn default_output(scene: &Path) -> PathBuf {
    let stem = scene.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "render".into());
    PathBuf::from(format!("{stem}.exr"))
}
