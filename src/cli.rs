//! The command line of SPEC section 6: the subcommands' arguments (flag groups shared through
//! [`crate::job`]), the `render` and `info` commands, and the mapping of errors to exit codes
//! (2 bad input, 1 internal, never a panic's 101).

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, Parser, Subcommand};
use serde_json::json;

use crate::checkpoint::{self, Outcome, Plan, Target};
use crate::choice::Pick;
use crate::error::{Error, Result};
use crate::film::{self, DisplayOptions, Written};
use crate::integrator::{AdaptiveSummary, Budget, Progress, Rendered, Strategy};
use crate::job::{EnvironmentOptions, ImageOptions, MethodOptions, RenderJob, RenderOptions};
use crate::partial::{self, Identity, Ranges};
use crate::sampling::SamplerKind;
use crate::scene::Scene;
use crate::stop::{self, StopRequest};

#[derive(Parser, Debug)]
#[command(name = "embrace", version, about = "Monte Carlo path tracer for image-based lighting")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Render a glTF scene to OpenEXR (or a range of its samples to a partial file).
    Render(Box<RenderArgs>),
    /// Add up partial renders of one scene and settings into one image (and partial file).
    Merge(Box<MergeArgs>),
    /// Describe a scene: triangles, meshes, materials, bounds, camera, memory.
    Info(InfoArgs),
    /// Raw ray rates of each compiled backend, BVH build time and memory per triangle.
    Bench(Box<BenchArgs>),
    /// Speed against accuracy: render methods at several budgets, measure error against a reference.
    Compare(Box<crate::compare::CompareArgs>),
}

#[derive(Args, Debug)]
struct BenchArgs {
    /// Scenes [default: a procedural mesh of --triangles triangles, and
    /// ../shared/assets/models/lucy_100k.glb when present].
    scenes: Vec<PathBuf>,
    /// Size of the procedural mesh.
    #[arg(long, default_value_t = 1_000_000)]
    triangles: usize,
    /// The integrator runs' map [default of --env: ../shared/assets/hdri/quarry_01_1k.hdr when present].
    #[command(flatten)]
    environment: EnvironmentOptions,
    /// The integrator's strategy and sampler.
    #[command(flatten)]
    method: MethodOptions,
    /// Camera rays form a SIDE×SIDE grid.
    #[arg(long, default_value_t = 512)]
    side: u32,
    /// Timed passes over each ray set and renders per thread count (the fastest counts; builds: up to 3).
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    /// Integrator image side (pixels).
    #[arg(long, default_value_t = 256)]
    image: u32,
    /// Integrator samples per pixel.
    #[arg(long, default_value_t = 4)]
    spp: u32,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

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
    /// Write render statistics as JSON.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// No progress bar or summary on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

/// Arguments of `embrace merge` (SPEC section 6).
#[derive(Args, Debug, Clone)]
pub struct MergeArgs {
    /// Partial files of one render (same scene, map and settings; disjoint sample ranges).
    #[arg(required = true, value_name = "PART")]
    pub parts: Vec<PathBuf>,
    /// The merged image, its format by its extension: .exr (OpenEXR, linear float), .png (8-bit
    /// sRGB through --exposure and --tonemap), .hdr (Radiance RGBE) or .pfm.
    #[arg(short = 'o', long = "output", required_unless_present = "partial")]
    pub output: Option<PathBuf>,
    /// Also write an 8-bit sRGB PNG (the name must end in .png), through --exposure and --tonemap.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Exposure and tone curve of the 8-bit outputs.
    #[command(flatten)]
    pub display: DisplayOptions,
    /// Write the per-pixel variance of the mean: .exr, .hdr or .pfm linear, or .png greyscale
    /// (the mean of R, G and B, scaled to the largest; never tone-mapped).
    #[arg(long)]
    pub variance: Option<PathBuf>,
    /// Write the merged sums as a partial file (to merge again, or to --resume).
    #[arg(long, value_name = "FILE")]
    pub partial: Option<PathBuf>,
    /// Write merge statistics as JSON.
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

#[derive(Args, Debug)]
struct InfoArgs {
    /// The scene (.gltf or .glb).
    scene: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

/// Runs the command line and returns the process exit code.
pub fn main() -> i32 {
    crate::error::install_panic_hook();
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => return usage_error(e),
    };
    let result = match cli.command {
        // A render stopped by a signal exits as the signal would have ended it: 128 + its number.
        Command::Render(a) => render(&a).map(|r| r.signal.map_or(0, |s| 128 + s)),
        Command::Merge(a) => merge(&a).map(|_| 0),
        Command::Info(a) => info(&a.scene, a.json).map(|_| 0),
        Command::Compare(a) => crate::compare::run(&a).map(|_| 0),
        Command::Bench(a) => bench(*a).map(|_| 0),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("embrace: {e}");
            e.exit_code()
        }
    }
}

/// Prints clap's help or version (exit 0, also into a closed pipe such as `| head -1`), or its
/// error as one line (exit 2).
fn usage_error(e: clap::Error) -> i32 {
    use clap::error::ErrorKind;
    if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
        return match emit(&e.to_string()) {
            Ok(()) => 0,
            Err(e) => {
                eprintln!("embrace: {e}");
                e.exit_code()
            }
        };
    }
    if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
        eprint!("{e}");
        return 2;
    }
    // One line, as SPEC section 6 asks: clap's first paragraph (what is wrong, then the
    // missing argument or the possible values on lines of their own), joined.
    // A "tip:" paragraph (a similar flag that exists, for a misspelt one) joins the line.
    let text = e.to_string();
    let mut paragraphs = text.split("\n\n");
    let first = paragraphs.next().unwrap_or("bad arguments").trim_start_matches("error: ");
    let mut line = first.split_whitespace().collect::<Vec<_>>().join(" ");
    for tip in paragraphs.map(str::trim).filter(|p| p.starts_with("tip:")) {
        line.push_str("; ");
        line.push_str(&tip.split_whitespace().collect::<Vec<_>>().join(" "));
    }
    eprintln!("embrace: {line} (see embrace --help)");
    2
}

fn bench(a: BenchArgs) -> Result<()> {
    let scenes = match a.scenes.is_empty() {
        true => crate::bench::default_scenes(&std::env::temp_dir(), a.triangles)?,
        false => a.scenes.clone(),
    };
    let mut environment = a.environment.clone();
    if environment.env.is_none() && !environment.uniform {
        environment.env = crate::bench::default_env();
    }
    let cfg = crate::bench::BenchConfig {
        scenes,
        environment,
        method: a.method.clone(),
        side: a.side.max(4),
        repeats: a.repeats.max(1),
        image: a.image.max(4),
        spp: a.spp.max(1),
    };
    let report = crate::bench::run(&cfg)?;
    if a.json {
        emit(&format!("{}\n", serde_json::to_string_pretty(&report).map_err(Error::internal)?))
    } else {
        emit(&crate::bench::table(&report))
    }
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
    // --quiet silences progress, not what the user must know about the scene and the map.
    print_notes(&job);

    let tb = Instant::now();
    let accel = job.accel()?;
    let seconds_build = tb.elapsed().as_secs_f64();
    let (settings, auto, target) = choose_method(&job, accel.as_ref(), target, args.quiet)?;
    let needs_identity = args.partial.is_some() || checkpoint_file.is_some() || args.resume.is_some();
    let identity = if needs_identity { Some(Identity::of_settings(&job, &settings)?) } else { None };
    let integrator = job.integrator(accel.as_ref(), settings.clone())?;
    let stop = StopRequest::install()?;
    let bar = progress_bar(args.quiet, target);
    let plan = Plan {
        target,
        identity: identity.as_ref(),
        resume: args.resume.as_deref(),
        checkpoint: checkpoint_file.as_deref().map(|p| (p, args.checkpoint_every)),
        stop: &stop,
    };
    let outcome = checkpoint::run(&integrator, &plan, &|p| show_progress(bar.as_ref(), target, p))?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let rendered = outcome.done.rendered(integrator.fell_back());

    let mut written = Written::default();
    if let Some(o) = &output {
        written.add(o, rendered.film.write_image(o, &args.display))?;
    }
    if let Some(p) = &args.png {
        written.add(p, rendered.film.write_png(p, &args.display))?;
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
        seconds_build,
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
pub fn write_spp_map(path: &Path, sums: &crate::film::Sums) -> Result<()> {
    let counts: Vec<crate::Rgb> = sums.pixels.iter().map(|p| crate::Rgb::splat(p.count as f32)).collect();
    film::output::write_data_map(path, sums.width, sums.height, &counts)
}

fn warn_saturated(n: u64) {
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
    /// The settings rendered with (after an automatic choice).
    settings: &'a crate::integrator::Settings,
    /// The pilots' choice, under `auto`.
    auto: Option<&'a crate::auto::Choice>,
    seconds_build: f64,
}

fn ranges_json(r: &Ranges) -> serde_json::Value {
    json!(r.0.iter().map(|&(a, b)| [a, b]).collect::<Vec<_>>())
}

fn path_json(p: Option<&Path>) -> serde_json::Value {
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
        if let Some(res) = &o.resumed {
            let _ = write!(notes, " (resumed from {} at {} spp)", res.file.display(), res.samples.count());
        }
        let stopped = o.signal.map(|sig| format!("stopped by {}: ", stop::name(sig))).unwrap_or_default();
        let mut to: Vec<String> = self.outputs.iter().flatten().map(|p| p.display().to_string()).collect();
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

/// `embrace merge`: the parts' sums added up, written as an image (and a partial file).
pub fn merge(args: &MergeArgs) -> Result<serde_json::Value> {
    let t0 = Instant::now();
    let outputs =
        [args.output.as_ref(), args.png.as_ref(), args.variance.as_ref(), args.partial.as_ref(), args.stats.as_ref()];
    film::output::check_names(
        args.png.as_deref(),
        &[("-o", args.output.as_deref()), ("--variance", args.variance.as_deref())],
    )?;
    film::check_outputs(&outputs.into_iter().flatten().map(PathBuf::as_path).collect::<Vec<_>>())?;
    let bar = bytes_bar(args.quiet);
    let merged = partial::merge(&args.parts, &mut |done, total| {
        if let Some(b) = &bar {
            b.set_length(total);
            b.set_position(done);
        }
    })?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let (h, sums) = (&merged.partial.header, &merged.partial.sums);
    let spp = h.samples.count();
    let gaps = h.samples.gaps();
    if !gaps.0.is_empty() {
        eprintln!(
            "embrace: merge: the parts hold samples {} ({spp} spp); missing: {} — the image is the mean of the samples present",
            h.samples.describe(),
            gaps.describe()
        );
    }
    let film = sums.film();
    let mut written = Written::default();
    if let Some(o) = &args.output {
        written.add(o, film.write_image(o, &args.display))?;
    }
    if let Some(p) = &args.png {
        written.add(p, film.write_png(p, &args.display))?;
    }
    if let Some(p) = &args.variance {
        written.add(p, film.write_variance(p))?;
    }
    if let Some(p) = &args.partial {
        written.add(p, merged.partial.write(p))?;
    }
    let id = &h.identity;
    let stats = json!({
        "command": "merge",
        "width": h.width,
        "height": h.height,
        "spp": spp,
        "samples": ranges_json(&h.samples),
        "gaps": ranges_json(&gaps),
        "parts": merged.parts.iter().map(|(p, r)| json!({
            "file": p.display().to_string(), "samples": ranges_json(r), "spp": r.count()
        })).collect::<Vec<_>>(),
        "sampler": h.sampler,
        "strategy": id.settings.get("strategy"),
        "seed": id.settings.get("seed"),
        "backend": id.settings.get("backend"),
        "settings": id.settings,
        "scene": id.scene,
        "environment": id.environment,
        "embrace": id.embrace,
        "seconds_total": t0.elapsed().as_secs_f64(),
        "seconds_render_parts": h.seconds_render,
        "rays_traced": h.rays.total(),
        "rays_camera": h.rays.camera,
        "rays_bounce": h.rays.bounce,
        "rays_shadow": h.rays.shadow,
        "invalid_samples": h.invalid_samples,
        "saturated_samples": h.saturated_samples,
        "output": path_json(args.output.as_deref()),
        "partial": path_json(args.partial.as_deref()),
    });
    if let Some(p) = &args.stats {
        written.add(p, film::write_json(p, &stats))?;
    }
    written.keep();
    warn_saturated(h.saturated_samples);
    if !args.quiet {
        let to: Vec<String> =
            [&args.output, &args.partial].into_iter().flatten().map(|p| p.display().to_string()).collect();
        eprintln!(
            "embrace: merged {} part(s): {}×{}, samples {} ({spp} spp) in {:.2} s → {}",
            merged.parts.len(),
            h.width,
            h.height,
            h.samples.describe(),
            t0.elapsed().as_secs_f64(),
            to.join(", ")
        );
    }
    Ok(stats)
}

fn default_output(scene: &Path) -> PathBuf {
    let stem = scene.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "render".into());
    PathBuf::from(format!("{stem}.exr"))
}

fn progress_bar(quiet: bool, target: Target) -> Option<indicatif::ProgressBar> {
    if quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(1);
    let template = match target {
        Target::Seconds(_) => "{spinner} rendering [{bar:40}] {msg}, {elapsed} of the time budget",
        Target::Samples { .. } => "{spinner} rendering [{bar:40}] {msg}",
    };
    if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
        bar.set_style(style.progress_chars("=> "));
    }
    Some(bar)
}

fn show_progress(bar: Option<&indicatif::ProgressBar>, target: Target, p: Progress) {
    let Some(b) = bar else { return };
    match (p, target) {
        (Progress::Tiles { done, total, spp }, Target::Samples { end, .. }) => {
            b.set_length(total.max(1));
            b.set_position(done);
            // indicatif's own ETA follows the rate of recent steps, which the first block
            // (warm-up, one sample) misjudges: the mean rate since the start is steadier.
            let elapsed = b.elapsed().as_secs_f64();
            let eta = match done {
                0 => "ETA …".to_string(),
                _ => format!("ETA {}", seconds(elapsed * (total.saturating_sub(done)) as f64 / done as f64)),
            };
            b.set_message(format!("{spp}/{end} spp, {} elapsed, {eta}", seconds(elapsed)));
        }
        (Progress::Pass { spp, elapsed }, Target::Seconds(limit)) => {
            b.set_length((limit * 1000.0) as u64);
            b.set_position(((elapsed * 1000.0) as u64).min((limit * 1000.0) as u64));
            b.set_message(format!("{spp} spp"));
        }
        _ => {}
    }
}

/// Seconds as a progress display shows them: "0.4 s", "12 s", "3 min 05 s".
fn seconds(t: f64) -> String {
    match t {
        t if t < 10.0 => format!("{t:.1} s"),
        t if t < 60.0 => format!("{t:.0} s"),
        t => format!("{} min {:02} s", (t / 60.0) as u64, (t % 60.0) as u64),
    }
}

/// The command line as given, each argument quoted where a shell would need it (for --stats
/// and the image's metadata).
pub fn command_line() -> String {
    std::env::args()
        .map(|a| {
            let plain = !a.is_empty() && a.chars().all(|c| c.is_ascii_alphanumeric() || "-_./,:=+@%".contains(c));
            if plain {
                a
            } else {
                format!("'{}'", a.replace('\'', "'\\''"))
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// A bar over the bytes of the parts a merge reads.
fn bytes_bar(quiet: bool) -> Option<indicatif::ProgressBar> {
    if quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(1);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{spinner} merging [{bar:40}] {bytes}/{total_bytes}, ETA {eta}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    Some(bar)
}

/// `embrace info`: what the scene holds and what it costs in memory.
pub fn info(path: &Path, as_json: bool) -> Result<()> {
    let scene = Scene::load(path)?;
    let (lo, hi) = scene.bounds;
    let camera = scene.cameras.first().map(|(name, c)| {
        json!({"name": name, "position": c.position.to_array(), "forward": c.forward.to_array(), "yfov_deg": c.yfov.to_degrees()})
    });
    let tris = scene.triangle_count();
    let bytes = scene.memory_bytes();
    let emissive = scene.emissive_triangles();
    let v = json!({
        "file": path.display().to_string(),
        "triangles": tris,
        "meshes": scene.meshes.len(),
        "vertices": scene.meshes.iter().map(|m| m.positions.len()).sum::<usize>(),
        "materials": scene.materials.iter().map(|m| json!({
            "name": m.name, "diffuse": m.rho_d.to_array(), "specular": m.rho_s.to_array(), "exponent": m.exponent,
            "textured": m.base_color_texture.is_some(), "emission": m.emission.to_array(),
            "textures": material_textures(m).iter().map(|(kind, t, used)| json!({
                "kind": kind, "texcoord": t.tex_coord, "transformed": t.transform.is_some(), "used": used}))
                .collect::<Vec<_>>()})).collect::<Vec<_>>(),
        "unmodelled": scene.features.unmodelled,
        "notes": scene.features.notes,
        "bounds": {"min": lo.to_array(), "max": hi.to_array()},
        "camera": camera,
        "cameras": scene.cameras.len(),
        "environment": scene.environment.as_ref().map(|e| e.path.display().to_string()),
        "environment_mapping": scene.environment.as_ref().map(|e| e.mapping.unwrap_or_default().name()),
        "environment_scale": scene.environment.as_ref().map(|e| e.scale.unwrap_or(1.0)),
        "environment_rotate_deg": scene.environment.as_ref().map(|e| e.rotate_deg.unwrap_or(0.0)),
        "lights": {
            "emissive_triangles": emissive.0,
            "emissive_materials": emissive.1,
            "punctual": scene.features.punctual_lights,
            "punctual_modelled": false,
        },
        "scene_bytes": bytes,
        "bytes_per_triangle": bytes as f64 / tris.max(1) as f64,
        "warnings": scene.warnings,
    });
    let mut out = String::new();
    if as_json {
        let _ = writeln!(out, "{}", serde_json::to_string_pretty(&v).map_err(Error::internal)?);
        return emit(&out);
    }
    let _ = writeln!(out, "file        {}", path.display());
    let _ = writeln!(out, "triangles   {tris}");
    let _ = writeln!(out, "meshes      {}", scene.meshes.len());
    let _ = writeln!(out, "materials   {}", scene.materials.len());
    for m in &scene.materials {
        let _ = writeln!(
            out,
            "  {:<20} diffuse {:.3?} specular {:.3?} exponent {}{}",
            m.name,
            m.rho_d.to_array(),
            m.rho_s.to_array(),
            m.exponent,
            if m.base_color_texture.is_some() { " (textured)" } else { "" }
        );
        if m.emission != crate::Rgb::ZERO {
            let _ = writeln!(out, "  {:<20} emission {:.3?}", "", m.emission.to_array());
        }
        let textures: Vec<String> = material_textures(m)
            .iter()
            .map(|(kind, t, used)| {
                format!(
                    "{kind} (TEXCOORD_{}{}{})",
                    t.tex_coord,
                    if t.transform.is_some() { ", transformed" } else { "" },
                    if *used { "" } else { ", ignored" }
                )
            })
            .collect();
        if !textures.is_empty() {
            let _ = writeln!(out, "  {:<20} textures: {}", "", textures.join(", "));
        }
    }
    let _ = writeln!(out, "bounds      {:.4?} .. {:.4?}", lo.to_array(), hi.to_array());
    match scene.cameras.first() {
        Some((name, c)) => writeln!(
            out,
            "camera      \"{name}\" at {:.3?} looking {:.3?}, yfov {:.1}° ({} in file)",
            c.position.to_array(),
            c.forward.to_array(),
            c.yfov.to_degrees(),
            scene.cameras.len()
        )
        .ok(),
        None => writeln!(
            out,
            "camera      none (the bounds framed from a three-quarter view above, yfov 40°; or --eye/--target)"
        )
        .ok(),
    };
    let _ = match &scene.environment {
        Some(e) => writeln!(
            out,
            "environment {} ({}, scale {}, rotated {}° about +Y; --env overrides it)",
            e.path.display(),
            e.mapping.unwrap_or_default().name(),
            e.scale.unwrap_or(1.0),
            e.rotate_deg.unwrap_or(0.0)
        ),
        None => writeln!(out, "environment none: the default uniform sky of radiance 1 (or --env FILE)"),
    };
    let mut lights = vec!["the environment".to_string()];
    if emissive.0 > 0 {
        lights.push(format!("{} emissive triangle(s) in {} material(s)", emissive.0, emissive.1));
    }
    if scene.features.punctual_lights > 0 {
        lights.push(format!("{} KHR_lights_punctual light(s), not rendered", scene.features.punctual_lights));
    }
    let _ = writeln!(out, "lights      {}", lights.join("; "));
    let _ = writeln!(out, "memory      {bytes} bytes ({:.1} bytes/triangle)", bytes as f64 / tris.max(1) as f64);
    if !scene.features.unmodelled.is_empty() {
        let _ = writeln!(out, "unmodelled  {}", scene.features.unmodelled.join(", "));
    }
    for w in &scene.warnings {
        let _ = writeln!(out, "warning     {w}");
    }
    for n in &scene.features.notes {
        let _ = writeln!(out, "note        {n}");
    }
    emit(&out)
}

/// A material's textures by kind (baseColor, metallicRoughness, normal, emissive, occlusion) and
/// whether shading reads them (occlusion never; metallicRoughness not under `extras.phong`).
fn material_textures(m: &crate::bsdf::Material) -> Vec<(&'static str, crate::bsdf::TextureRef, bool)> {
    [
        ("baseColor", m.base_color_texture, true),
        ("metallicRoughness", m.metallic_roughness_texture, m.pbr.is_some()),
        ("normal", m.normal_map.map(|n| n.texture), true),
        ("emissive", m.emissive_texture, true),
        ("occlusion", m.occlusion_texture, false),
    ]
    .into_iter()
    .filter_map(|(kind, t, used)| t.map(|t| (kind, t, used)))
    .collect()
}

/// Prints to stdout. A closed pipe (e.g. `| head`) is success: the reader has what it wanted
/// (`print!` would panic on it); any other failure to write is an internal error.
fn emit(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(Error::internal(format!("writing to stdout: {e}"))),
        _ => Ok(()),
    }
}
