//! The command line of SPEC section 6: argument parsing, the `render` and `info` commands, and
//! the mapping of errors to exit codes (2 bad input, 1 internal, never a panic's 101).

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, Parser, Subcommand};
use serde_json::json;

use crate::accel;
use crate::env::{Environment, Mapping};
use crate::error::{Error, Result};
use crate::integrator::{Heuristic, Integrator, Settings, Strategy};
use crate::sampling::SamplerKind;
use crate::scene::Scene;
use crate::Rgb;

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
    Bench(BenchArgs),
    /// Speed against accuracy: render methods at several budgets, measure error against a reference.
    Compare(Box<CompareArgs>),
}

/// Arguments of `embrace compare`: methods × budgets × seeds measured against a reference.
#[derive(Args, Debug, Clone)]
pub struct CompareArgs {
    /// The scene (.gltf or .glb).
    pub scene: PathBuf,
    /// Reference image (OpenEXR of the same size) instead of rendering one.
    #[arg(long, conflicts_with = "reference_spp")]
    pub reference: Option<PathBuf>,
    /// Samples per pixel of the rendered reference (mis/sobol) [default: 4096].
    #[arg(long)]
    pub reference_spp: Option<u32>,
    /// Comma-separated methods strategy/sampler[/backend], e.g. mis/sobol,bsdf/random/obvhs.
    #[arg(long)]
    pub methods: Option<String>,
    /// Comma-separated sample counts per pixel, e.g. 1,4,16,64.
    #[arg(long, conflicts_with = "times")]
    pub spp: Option<String>,
    /// Comma-separated time budgets in seconds (progressive renders), e.g. 0.25,0.5,1,2.
    #[arg(long)]
    pub times: Option<String>,
    /// Seeds per budget in the lower half of the budget range (larger budgets get one).
    #[arg(long, default_value_t = 4)]
    pub seeds: u32,
    /// Output folder for the CSVs, charts, grid and cached reference.
    #[arg(long, default_value = "compare")]
    pub out: PathBuf,
    /// Image width in pixels.
    #[arg(long, default_value_t = 160)]
    pub width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 120)]
    pub height: u32,
    /// The `--env*` flags.
    #[command(flatten)]
    pub environment: EnvFlags,
    /// Maximum number of surface interactions per path.
    #[arg(long, default_value_t = crate::integrator::DEFAULT_MAX_DEPTH)]
    pub max_depth: u32,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Index of the glTF camera to use (in node order).
    #[arg(long)]
    pub camera: Option<usize>,
    /// Crop of the image grid as X,Y,W,H [default: a centred square of side min(W,H)/2, at most 48].
    #[arg(long)]
    pub crop: Option<String>,
    /// Relative MSE whose time and spp the summary interpolates.
    #[arg(long, default_value_t = 0.05)]
    pub target: f64,
    /// No per-render lines on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

#[derive(Args, Debug)]
struct BenchArgs {
    /// Scenes [default: a procedural mesh of --triangles triangles, and
    /// ../shared/assets/models/lucy_100k.glb when present].
    scenes: Vec<PathBuf>,
    /// Size of the procedural mesh.
    #[arg(long, default_value_t = 1_000_000)]
    triangles: usize,
    /// Lat-long environment map for the integrator runs [default: ../shared/assets/hdri/quarry_01_1k.hdr when present].
    #[arg(long, conflicts_with = "uniform_env")]
    env: Option<PathBuf>,
    /// Integrator runs under the uniform sky of radiance 1 instead of a map.
    #[arg(long)]
    uniform_env: bool,
    /// Integrator's light-gathering strategy.
    #[arg(long, default_value = "mis", value_parser = ["bsdf", "env", "mis"])]
    strategy: String,
    /// Integrator's sample generator.
    #[arg(long, default_value = "sobol", value_parser = ["random", "stratified", "nrooks", "halton", "sobol"])]
    sampler: String,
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
    /// Image width in pixels.
    #[arg(long, default_value_t = 512)]
    pub width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 512)]
    pub height: u32,
    /// Samples per pixel.
    #[arg(long, default_value_t = 64, conflicts_with = "time")]
    pub spp: u32,
    /// Render progressively until this many seconds are spent instead of a fixed --spp.
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true)]
    pub time: Option<f64>,
    /// The `--env*` flags.
    #[command(flatten)]
    pub environment: EnvFlags,
    /// Light-gathering strategy.
    #[arg(long, default_value = "mis", value_parser = ["bsdf", "env", "mis"])]
    pub strategy: String,
    /// MIS heuristic.
    #[arg(long, default_value = "power", value_parser = ["power", "balance"])]
    pub mis: String,
    /// Sample generator.
    #[arg(long, default_value = "sobol", value_parser = ["random", "stratified", "nrooks", "halton", "sobol"])]
    pub sampler: String,
    /// Use the same sample sequence in every pixel (shows the artefact decorrelation removes).
    #[arg(long)]
    pub no_scramble: bool,
    /// Maximum number of surface interactions per path.
    #[arg(long, default_value_t = crate::integrator::DEFAULT_MAX_DEPTH)]
    pub max_depth: u32,
    /// Seed of every random stream.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Intersection backend: embree or obvhs [default: the first compiled].
    #[arg(long)]
    pub backend: Option<String>,
    /// Index of the glTF camera to use (in node order).
    #[arg(long)]
    pub camera: Option<usize>,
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
    crate::error::install_panic_hook();
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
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
            return 2;
        }
    };
    let result = match cli.command {
        Command::Render(a) => render(&a).map(|_| ()),
        Command::Info(a) => info(&a.scene, a.json),
        Command::Compare(a) => crate::compare::run(&a),
        Command::Bench(a) => bench(a),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("embrace: {e}");
            e.exit_code()
        }
    }
}

fn bench(a: BenchArgs) -> Result<()> {
    let scenes = match a.scenes.is_empty() {
        true => crate::bench::default_scenes(&std::env::temp_dir(), a.triangles)?,
        false => a.scenes.clone(),
    };
    let env = match a.uniform_env {
        true => None,
        false => a.env.clone().or_else(crate::bench::default_env),
    };
    let cfg = crate::bench::BenchConfig {
        scenes,
        env,
        strategy: a.strategy.parse().map_err(Error::input)?,
        sampler: a.sampler.parse()?,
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

/// The `--env*` flags of `render` and `compare`.
#[derive(Args, Clone, Debug, Default, PartialEq)]
pub struct EnvFlags {
    /// Environment map (.hdr or .exr); overrides the scene's extras.environment.
    #[arg(long = "env", value_name = "FILE")]
    pub env: Option<PathBuf>,
    /// How the map covers the sphere.
    #[arg(long = "env-mapping", value_name = "MAPPING", value_parser = ["latlong", "angular", "cube"])]
    pub mapping: Option<String>,
    /// Radiance scale of the map.
    #[arg(long = "env-scale", value_name = "S", allow_hyphen_values = true)]
    pub scale: Option<f32>,
    /// Rotation of the map about +Y, degrees.
    #[arg(long = "env-rotate", value_name = "DEG", allow_hyphen_values = true)]
    pub rotate: Option<f32>,
    /// Zero non-finite or negative texels instead of refusing the map.
    #[arg(long = "env-sanitize")]
    pub sanitize: bool,
}

/// Refuses a zero image size, depth or thread count (shared by `render` and `compare`).
pub(crate) fn check_image_args(width: u32, height: u32, max_depth: u32, threads: Option<usize>) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(Error::input("--width and --height must be at least 1"));
    }
    if max_depth == 0 {
        return Err(Error::input("--max-depth 0: need at least one bounce"));
    }
    if threads == Some(0) {
        return Err(Error::input("--threads 0: need at least one thread"));
    }
    Ok(())
}

/// The environment a render uses: the `--env` flags over the scene's `extras.environment`, else
/// the uniform furnace of radiance 1. Returns the map and how many texels sanitising zeroed.
pub fn environment_from(args: &EnvFlags, scene: &Scene) -> Result<(Environment, Option<PathBuf>, usize)> {
    // The flags are checked even when no map is used, so that a bad value never passes unnoticed;
    // the scene's own values were checked when it was loaded.
    if let Some(scale) = args.scale.filter(|s| !s.is_finite() || *s < 0.0) {
        return Err(Error::input(format!("--env-scale {scale}: must be a finite number ≥ 0")));
    }
    if args.rotate.is_some_and(|r| !r.is_finite()) {
        return Err(Error::input("--env-rotate must be finite"));
    }
    let from_scene = scene.environment.as_ref();
    let path = args.env.clone().or_else(|| from_scene.map(|e| e.path.clone()));
    let Some(path) = path else {
        return Ok((Environment::uniform(Rgb::ONE), None, 0));
    };
    let mapping_name = args
        .mapping
        .clone()
        .or_else(|| if args.env.is_none() { from_scene.and_then(|e| e.mapping.clone()) } else { None })
        .unwrap_or_else(|| "latlong".into());
    let mapping: Mapping = mapping_name.parse().map_err(|e: Error| Error::file(&scene.path, e))?;
    let pick = |flag: Option<f32>, extra: Option<f32>, default: f32| {
        flag.or(if args.env.is_none() { extra } else { None }).unwrap_or(default)
    };
    let scale = pick(args.scale, from_scene.and_then(|e| e.scale), 1.0);
    let rotate = pick(args.rotate, from_scene.and_then(|e| e.rotate_deg), 0.0);
    let (env, zeroed) = Environment::load(&path, mapping, scale, rotate, args.sanitize)?;
    Ok((env, Some(path), zeroed))
}

/// What a finished render reports.
pub struct RenderReport {
    /// The `--stats` JSON.
    pub stats: serde_json::Value,
}

/// `embrace render`: load, build, render, write. Output files appear only on success.
pub fn render(args: &RenderArgs) -> Result<RenderReport> {
    let t0 = Instant::now();
    if args.spp == 0 {
        return Err(Error::input("--spp 0: need at least one sample per pixel"));
    }
    if let Some(t) = args.time {
        if !(t.is_finite() && t > 0.0) {
            return Err(Error::input(format!("--time {t}: need a positive number of seconds")));
        }
    }
    check_image_args(args.width, args.height, args.max_depth, args.threads)?;
    let strategy: Strategy = args.strategy.parse().map_err(Error::input)?;
    let heuristic: Heuristic = args.mis.parse().map_err(Error::input)?;
    let sampler: SamplerKind = args.sampler.parse()?;
    if let Some(b) = &args.backend {
        // Fail before loading anything: the message names the missing feature.
        accel::build_check(b)?;
    }

    let scene = Scene::load(&args.scene)?;
    let output = args.output.clone().unwrap_or_else(|| default_output(&args.scene));
    let outputs = [Some(&output), args.png.as_ref(), args.variance.as_ref(), args.stats.as_ref()];
    crate::film::check_outputs(&outputs.into_iter().flatten().map(PathBuf::as_path).collect::<Vec<_>>())?;
    if !args.quiet {
        for w in &scene.warnings {
            eprintln!("embrace: warning: {w}");
        }
    }
    let (env, env_path, zeroed) = environment_from(&args.environment, &scene)?;
    if zeroed > 0 && !args.quiet {
        if let Some(p) = &env_path {
            eprintln!("embrace: {}: --env-sanitize zeroed {zeroed} texel(s)", p.display());
        }
    }

    let threads = args.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let aspect = args.width as f32 / args.height as f32;
    let camera = scene.camera(args.camera, aspect)?;

    let tb = Instant::now();
    let accel = accel::build(&scene, args.backend.as_deref())?;
    let seconds_build = tb.elapsed().as_secs_f64();

    let settings = Settings {
        width: args.width,
        height: args.height,
        // A time budget fixes no count: spp is then only the stratification size of the samplers
        // that need one (see Integrator::render_time).
        spp: if args.time.is_some() { time_mode_strata(sampler) } else { args.spp },
        max_depth: args.max_depth,
        strategy,
        heuristic,
        sampler,
        scramble: !args.no_scramble,
        seed: args.seed,
        threads,
        camera,
    };
    let integrator = Integrator::new(&scene, accel.as_ref(), &env, settings)?;
    if integrator.fell_back() && !args.quiet {
        eprintln!(
            "embrace: note: the environment has zero total luminance, so --strategy {} falls back to BRDF sampling",
            strategy.name()
        );
    }
    let bar = progress_bar(args.quiet, args.time.is_some());
    let (rendered, spp) = match args.time {
        Some(budget) => {
            let p = integrator.render_time(budget, &|spp, elapsed| {
                if let Some(b) = &bar {
                    b.set_length((budget * 1000.0) as u64);
                    b.set_position(((elapsed * 1000.0) as u64).min((budget * 1000.0) as u64));
                    b.set_message(format!("{spp} spp"));
                }
            })?;
            (p.rendered, p.spp)
        }
        None => (
            integrator.render(&|done, total| {
                if let Some(b) = &bar {
                    b.set_length(total as u64);
                    b.set_position(done as u64);
                }
            })?,
            args.spp,
        ),
    };
    if let Some(b) = bar {
        b.finish_and_clear();
    }

    let mut written = crate::film::Written::default();
    written.add(&output, rendered.film.write_exr(&output))?;
    if let Some(p) = &args.png {
        written.add(p, rendered.film.write_png(p))?;
    }
    if let Some(p) = &args.variance {
        written.add(p, rendered.film.write_variance_exr(p))?;
    }
    let rays = rendered.rays.total();
    let stats = json!({
        "backend": accel.name(),
        "embree_version": accel.version(),
        "width": args.width,
        "height": args.height,
        "spp": spp,
        "time_budget": args.time,
        "strategy": strategy.name(),
        "strategy_used": if rendered.fell_back { "bsdf" } else { strategy.name() },
        "mis": args.mis,
        "sampler": sampler.name(),
        "scramble": !args.no_scramble,
        "max_depth": args.max_depth,
        "seed": args.seed,
        "seconds_total": t0.elapsed().as_secs_f64(),
        "seconds_build": seconds_build,
        "seconds_render": rendered.seconds,
        "rays_traced": rays,
        "rays_camera": rendered.rays.camera,
        "rays_bounce": rendered.rays.bounce,
        "rays_shadow": rendered.rays.shadow,
        "rays_per_second": rays as f64 / rendered.seconds.max(1e-9),
        "triangles": scene.triangle_count(),
        "threads": threads,
        "scene_bytes": scene.memory_bytes(),
        "accel_bytes": accel.memory_bytes(),
        "env": env_path.as_ref().map(|p| p.display().to_string()),
        "env_texels_zeroed": zeroed,
        "invalid_samples": rendered.invalid_samples,
        "output": output.display().to_string(),
    });
    if let Some(p) = &args.stats {
        written.add(p, crate::film::write_json(p, &stats))?;
    }
    written.keep();
    if !args.quiet {
        eprintln!(
            "embrace: {}×{} at {} spp{} in {:.2} s ({:.2} Mrays/s, {}, {} thread(s)) → {}",
            args.width,
            args.height,
            spp,
            args.time.map(|t| format!(" (reached within --time {t})")).unwrap_or_default(),
            rendered.seconds,
            rays as f64 / rendered.seconds.max(1e-9) / 1e6,
            accel.name(),
            threads,
            output.display()
        );
    }
    Ok(RenderReport { stats })
}

fn default_output(scene: &Path) -> PathBuf {
    let stem = scene.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "render".into());
    PathBuf::from(format!("{stem}.exr"))
}

/// The stratification size a `--time` render gives `sampler` (1 where the sampler has none).
pub fn time_mode_strata(sampler: SamplerKind) -> u32 {
    match sampler {
        SamplerKind::Stratified | SamplerKind::NRooks => crate::integrator::PROGRESSIVE_STRATA,
        _ => 1,
    }
}

fn progress_bar(quiet: bool, timed: bool) -> Option<indicatif::ProgressBar> {
    if quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(1);
    let template = if timed {
        "{spinner} rendering [{bar:40}] {msg}, {elapsed} of the time budget"
    } else {
        "{spinner} rendering [{bar:40}] {pos}/{len} tiles, {elapsed} elapsed, ETA {eta}"
    };
    if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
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
