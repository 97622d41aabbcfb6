//! The command line of SPEC section 6: the subcommands' arguments (flag groups shared through
//! [`crate::job`]), the `render` and `info` commands, and the mapping of errors to exit codes
//! (2 bad input, 1 internal, never a panic's 101).

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, Parser, Subcommand};
use serde_json::json;

use crate::error::{Error, Result};
use crate::film::{self, Written};
use crate::integrator::{Budget, Gathering, Progress, Progressive, Strategy};
use crate::job::{EnvironmentOptions, ImageOptions, MethodOptions, RenderJob, RenderOptions};
use crate::scene::Scene;

#[derive(Parser, Debug)]
#[command(name = "embrace", version, about = "Monte Carlo path tracer for image-based lighting")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Render a glTF scene to OpenEXR.
    Render(Box<RenderArgs>),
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
    /// Output OpenEXR file [default: SCENE-stem.exr in the current folder].
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// Also write a clamped sRGB PNG preview.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Size and camera.
    #[command(flatten)]
    pub image: ImageOptions,
    /// Samples per pixel.
    #[arg(long, default_value_t = 64, conflicts_with = "time")]
    pub spp: u32,
    /// Render progressively until this many seconds are spent instead of a fixed --spp.
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true)]
    pub time: Option<f64>,
    /// The `--env*` flags.
    #[command(flatten)]
    pub environment: EnvironmentOptions,
    /// Strategy, sampler, depth, seed, threads and backend.
    #[command(flatten)]
    pub render: RenderOptions,
    /// Write the per-pixel variance of the mean as OpenEXR.
    #[arg(long)]
    pub variance: Option<PathBuf>,
    /// Write render statistics as JSON.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// No progress bar or summary on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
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
    std::panic::set_hook(Box::new(|info| {
        eprintln!("embrace: internal error: {info}");
        std::process::exit(1);
    }));
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => return usage_error(e),
    };
    let result = match cli.command {
        Command::Render(a) => render(&a).map(|_| ()),
        Command::Info(a) => info(&a.scene, a.json),
        Command::Compare(a) => crate::compare::run(&a),
        Command::Bench(a) => bench(*a),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("embrace: {e}");
            e.exit_code()
        }
    }
}

/// Prints clap's help or version (exit 0), or its error as one line (exit 2).
fn usage_error(e: clap::Error) -> i32 {
    use clap::error::ErrorKind;
    if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
        print!("{e}");
        return 0;
    }
    if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
        eprint!("{e}");
        return 2;
    }
    // One line, as SPEC section 6 asks: clap's first paragraph (what is wrong, then the
    // missing argument or the possible values on lines of their own), joined.
    let text = e.to_string();
    let first = text.split("\n\n").next().unwrap_or("bad arguments").trim_start_matches("error: ");
    let first = first.split_whitespace().collect::<Vec<_>>().join(" ");
    eprintln!("embrace: {first} (see embrace --help)");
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
}

/// `embrace render`: load, build, render, write. Output files appear only on success.
pub fn render(args: &RenderArgs) -> Result<RenderReport> {
    let t0 = Instant::now();
    let budget = Budget::new(args.spp, args.time)?;
    let output = args.output.clone().unwrap_or_else(|| default_output(&args.scene));
    let outputs = [Some(&output), args.png.as_ref(), args.variance.as_ref(), args.stats.as_ref()];
    film::check_outputs(&outputs.into_iter().flatten().map(PathBuf::as_path).collect::<Vec<_>>())?;
    let job = RenderJob::load(&args.scene, &args.image, &args.environment, &args.render, budget)?;
    if !args.quiet {
        print_notes(&job);
    }

    let tb = Instant::now();
    let accel = job.accel()?;
    let seconds_build = tb.elapsed().as_secs_f64();
    let bar = progress_bar(args.quiet, budget);
    let done = job.render(accel.as_ref(), &|p| show_progress(bar.as_ref(), budget, p))?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }

    let mut written = Written::default();
    written.add(&output, done.rendered.film.write_exr(&output))?;
    if let Some(p) = &args.png {
        written.add(p, done.rendered.film.write_png(p))?;
    }
    if let Some(p) = &args.variance {
        written.add(p, done.rendered.film.write_variance_exr(p))?;
    }
    let run = Run { job: &job, accel: accel.as_ref(), done: &done, output: &output, seconds_build };
    let stats = run.stats(t0.elapsed().as_secs_f64());
    if let Some(p) = &args.stats {
        written.add(p, film::write_json(p, &stats))?;
    }
    written.keep();
    if !args.quiet {
        eprintln!("{}", run.summary());
    }
    Ok(RenderReport { stats })
}

/// The scene's warnings, what sanitising did, and a strategy that fell back.
fn print_notes(job: &RenderJob) {
    for w in &job.scene.warnings {
        eprintln!("embrace: warning: {w}");
    }
    if let (Some(p), n @ 1..) = (&job.environment_file, job.texels_zeroed) {
        eprintln!("embrace: {}: --env-sanitize zeroed {n} texel(s)", p.display());
    }
    let s = &job.settings;
    if Gathering::new(s.strategy, s.heuristic, &job.environment).fell_back() {
        eprintln!(
            "embrace: note: the environment has zero total luminance, so --strategy {} falls back to BRDF sampling",
            job.settings.strategy
        );
    }
}

/// A finished render, for its statistics and summary line.
struct Run<'a> {
    job: &'a RenderJob,
    accel: &'a dyn crate::accel::Accel,
    done: &'a Progressive,
    output: &'a Path,
    seconds_build: f64,
}

impl Run<'_> {
    /// The `--stats` JSON (SPEC section 6's keys and more).
    fn stats(&self, seconds_total: f64) -> serde_json::Value {
        let (job, r, s) = (self.job, &self.done.rendered, &self.job.settings);
        let rays = r.rays.total();
        let strategy_used = if r.fell_back { Strategy::Bsdf } else { s.strategy };
        json!({
            "backend": self.accel.name(),
            "embree_version": self.accel.version(),
            "width": s.width,
            "height": s.height,
            "spp": self.done.spp,
            "time_budget": job.budget.seconds(),
            "strategy": s.strategy.name(),
            "strategy_used": strategy_used.name(),
            "mis": s.heuristic.name(),
            "sampler": s.sampler.name(),
            "scramble": s.scramble,
            "max_depth": s.max_depth,
            "seed": s.seed,
            "seconds_total": seconds_total,
            "seconds_build": self.seconds_build,
            "seconds_render": r.seconds,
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
            "output": self.output.display().to_string(),
        })
    }

    /// The line on stderr after a render.
    fn summary(&self) -> String {
        let (r, s) = (&self.done.rendered, &self.job.settings);
        format!(
            "embrace: {}×{} at {} spp{} in {:.2} s ({:.2} Mrays/s, {}, {} thread(s)) → {}",
            s.width,
            s.height,
            self.done.spp,
            self.job.budget.seconds().map(|t| format!(" (reached within --time {t})")).unwrap_or_default(),
            r.seconds,
            r.rays.total() as f64 / r.seconds.max(1e-9) / 1e6,
            self.accel.name(),
            s.threads,
            self.output.display()
        )
    }
}

fn default_output(scene: &Path) -> PathBuf {
    let stem = scene.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "render".into());
    PathBuf::from(format!("{stem}.exr"))
}

fn progress_bar(quiet: bool, budget: Budget) -> Option<indicatif::ProgressBar> {
    if quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(1);
    let template = match budget {
        Budget::Seconds(_) => "{spinner} rendering [{bar:40}] {msg}, {elapsed} of the time budget",
        Budget::Spp(_) => "{spinner} rendering [{bar:40}] {percent} %, {elapsed} elapsed, ETA {eta}",
    };
    if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
        bar.set_style(style.progress_chars("=> "));
    }
    Some(bar)
}

fn show_progress(bar: Option<&indicatif::ProgressBar>, budget: Budget, p: Progress) {
    let Some(b) = bar else { return };
    match (p, budget) {
        (Progress::Tiles { done, total, .. }, _) => {
            b.set_length(total);
            b.set_position(done);
        }
        (Progress::Pass { spp, elapsed }, Budget::Seconds(limit)) => {
            b.set_length((limit * 1000.0) as u64);
            b.set_position(((elapsed * 1000.0) as u64).min((limit * 1000.0) as u64));
            b.set_message(format!("{spp} spp"));
        }
        (Progress::Pass { .. }, Budget::Spp(_)) => {}
    }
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
    let v = json!({
        "file": path.display().to_string(),
        "triangles": tris,
        "meshes": scene.meshes.len(),
        "vertices": scene.meshes.iter().map(|m| m.positions.len()).sum::<usize>(),
        "materials": scene.materials.iter().map(|m| json!({
            "name": m.name, "diffuse": m.rho_d.to_array(), "specular": m.rho_s.to_array(), "exponent": m.exponent,
            "textured": m.base_color_texture.is_some()})).collect::<Vec<_>>(),
        "bounds": {"min": lo.to_array(), "max": hi.to_array()},
        "camera": camera,
        "cameras": scene.cameras.len(),
        "environment": scene.environment.as_ref().map(|e| e.path.display().to_string()),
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
        None => writeln!(out, "camera      none (framed from +Z, yfov 40°)").ok(),
    };
    if let Some(e) = &scene.environment {
        let _ = writeln!(out, "environment {}", e.path.display());
    }
    let _ = writeln!(out, "memory      {bytes} bytes ({:.1} bytes/triangle)", bytes as f64 / tris.max(1) as f64);
    for w in &scene.warnings {
        let _ = writeln!(out, "warning     {w}");
    }
    emit(&out)
}

/// Prints to stdout; a closed pipe (e.g. `| head`) is not an error worth a message.
fn emit(text: &str) -> Result<()> {
    use std::io::Write;
    let _ = std::io::stdout().write_all(text.as_bytes());
    Ok(())
}
