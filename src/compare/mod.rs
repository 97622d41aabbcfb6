//! `embrace compare`: renders each method (strategy/sampler[/backend]) at each budget (samples
//! per pixel or seconds) and seed, measures seconds, rays and error against a reference, and
//! writes a CSV, a summary, error charts and an image grid into the output folder.

mod charts;
pub mod metrics;

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::accel::{self, Accel};
use crate::cli::{environment_from, time_mode_strata, CompareArgs, EnvFlags};
use crate::env::Environment;
use crate::error::{Error, Result};
use crate::film::{self, Film};
use crate::integrator::{Integrator, Rendered, Settings, Strategy};
use crate::sampling::SamplerKind;
use crate::scene::{Camera, Scene};
use crate::Rgb;

pub use metrics::{cost_to_reach, errors, Errors, Reach, REL_EPS};

/// Samples per pixel of a rendered reference when `--reference-spp` is not given.
pub const DEFAULT_REFERENCE_SPP: u32 = 4096;

/// Seed of the rendered reference: far from the seeds 0..K of the measured renders, so that the
/// reference's own noise is independent of theirs and does not hide their error.
pub const REFERENCE_SEED: u64 = 0x7265_6665_7265_6e63;

/// Columns of `results.csv`, in order.
pub const CSV_COLUMNS: [&str; 14] = [
    "method",
    "strategy",
    "sampler",
    "backend",
    "budget_kind",
    "budget",
    "seed",
    "spp",
    "seconds",
    "rays",
    "rmse",
    "rel_mse",
    "bias",
    "rel_bias",
];

/// One method of `--methods`: a strategy, a sampler and optionally a backend.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Method {
    /// The text as given (normalised), e.g. `mis/sobol/embree`.
    pub label: String,
    /// Light-gathering strategy.
    pub strategy: Strategy,
    /// Sample generator.
    pub sampler: SamplerKind,
    /// Intersection backend; None is the first compiled.
    pub backend: Option<String>,
}

impl std::str::FromStr for Method {
    type Err = Error;

    /// Parses `strategy/sampler[/backend]`; the error names the method and what is wrong.
    fn from_str(text: &str) -> Result<Self> {
        let t = text.trim();
        let parts: Vec<&str> = t.split('/').map(str::trim).collect();
        let bad = |what: String| Error::input(format!("--methods '{t}': {what}"));
        if !(2..=3).contains(&parts.len()) || parts.iter().any(|p| p.is_empty()) {
            return Err(bad("expected strategy/sampler[/backend], e.g. mis/sobol or bsdf/random/obvhs".into()));
        }
        let strategy: Strategy = parts[0].parse().map_err(bad)?;
        let sampler: SamplerKind = parts[1].parse().map_err(|e: Error| bad(e.to_string()))?;
        let backend = parts.get(2).map(|b| b.to_string());
        if let Some(b) = &backend {
            accel::build_check(b).map_err(|e| bad(e.to_string()))?;
        }
        Ok(Method { label: parts.join("/"), strategy, sampler, backend })
    }
}

/// Parses a comma-separated `--methods` list (non-empty, no repeats).
pub fn parse_methods(list: &str) -> Result<Vec<Method>> {
    let methods = split_list("--methods", list)?.into_iter().map(str::parse).collect::<Result<Vec<Method>>>()?;
    for (i, m) in methods.iter().enumerate() {
        if methods[..i].contains(m) {
            return Err(Error::input(format!("--methods: '{}' is listed twice", m.label)));
        }
    }
    Ok(methods)
}

/// What a budget counts: samples per pixel or seconds of progressive rendering.
#[derive(Clone, Debug, PartialEq)]
pub enum Budgets {
    /// `--spp`: fixed sample counts.
    Spp(Vec<u32>),
    /// `--times`: seconds per render.
    Times(Vec<f64>),
}

impl Budgets {
    /// `"spp"` or `"seconds"`, the CSV's `budget_kind`.
    pub fn kind(&self) -> &'static str {
        match self {
            Budgets::Spp(_) => "spp",
            Budgets::Times(_) => "seconds",
        }
    }

    /// The budgets as numbers, ascending.
    pub fn values(&self) -> Vec<f64> {
        match self {
            Budgets::Spp(v) => v.iter().map(|&n| n as f64).collect(),
            Budgets::Times(v) => v.clone(),
        }
    }

    /// A budget for a label: `16 spp` or `0.5 s`.
    pub fn label(&self, value: f64) -> String {
        match self {
            Budgets::Spp(_) => format!("{value} spp"),
            Budgets::Times(_) => format!("{value} s"),
        }
    }
}

/// Parses `--spp` or `--times` (exactly one): positive values, sorted, repeats removed.
pub fn parse_budgets(spp: Option<&str>, times: Option<&str>) -> Result<Budgets> {
    match (spp, times) {
        (Some(_), Some(_)) => Err(Error::input("--spp and --times cannot be used together")),
        (None, None) => Err(Error::input("need a list of budgets: --spp 1,4,16,... or --times 0.5,1,2,...")),
        (Some(list), None) => {
            let mut v = split_list("--spp", list)?
                .into_iter()
                .map(|x| match x.parse::<u32>() {
                    Ok(n) if n > 0 => Ok(n),
                    _ => Err(Error::input(format!("--spp '{x}': need a whole number ≥ 1"))),
                })
                .collect::<Result<Vec<u32>>>()?;
            v.sort_unstable();
            v.dedup();
            Ok(Budgets::Spp(v))
        }
        (None, Some(list)) => {
            let mut v = split_list("--times", list)?
                .into_iter()
                .map(|x| match x.parse::<f64>() {
                    Ok(t) if t.is_finite() && t > 0.0 => Ok(t),
                    _ => Err(Error::input(format!("--times '{x}': need a positive number of seconds"))),
                })
                .collect::<Result<Vec<f64>>>()?;
            v.sort_by(f64::total_cmp);
            v.dedup();
            Ok(Budgets::Times(v))
        }
    }
}

fn split_list<'s>(flag: &str, list: &'s str) -> Result<Vec<&'s str>> {
    if list.trim().is_empty() {
        return Err(Error::input(format!("{flag}: empty list")));
    }
    let items: Vec<&str> = list.split(',').map(str::trim).collect();
    if items.iter().any(|s| s.is_empty()) {
        return Err(Error::input(format!("{flag} '{list}': empty item in the list")));
    }
    Ok(items)
}

/// Seeds rendered at `budget`: `k` in the lower half of the budget range (on a log scale, where
/// single images are noisiest and cheapest), one above it.
pub fn seeds_for(budget: f64, budgets: &[f64], k: u32) -> u32 {
    let lo = budgets.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = budgets.iter().copied().fold(0.0, f64::max);
    if budget <= (lo * hi).sqrt() * (1.0 + 1e-9) {
        k
    } else {
        1
    }
}

/// A crop rectangle (x, y, width, height) in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Crop {
    /// Left column.
    pub x: u32,
    /// Top row.
    pub y: u32,
    /// Width.
    pub w: u32,
    /// Height.
    pub h: u32,
}

/// Parses `--crop X,Y,W,H` (inside a W×H image), or the default centred square.
pub fn parse_crop(text: Option<&str>, width: u32, height: u32) -> Result<Crop> {
    let Some(text) = text else {
        let side = (width.min(height) / 2).clamp(1, 48);
        return Ok(Crop { x: (width - side) / 2, y: (height - side) / 2, w: side, h: side });
    };
    let v: Option<Vec<u32>> = split_list("--crop", text)?.into_iter().map(|x| x.parse().ok()).collect();
    match v.as_deref() {
        Some(&[x, y, w, h])
            if w > 0
                && h > 0
                && x.checked_add(w).is_some_and(|r| r <= width)
                && y.checked_add(h).is_some_and(|b| b <= height) =>
        {
            Ok(Crop { x, y, w, h })
        }
        _ => {
            Err(Error::input(format!("--crop '{text}': need X,Y,W,H of a non-empty rectangle inside {width}×{height}")))
        }
    }
}

/// One measured render: a CSV row.
#[derive(Clone, Debug)]
pub struct Row {
    /// Index into the methods.
    pub method: usize,
    /// The backend that traced the rays.
    pub backend: String,
    /// The budget (spp or seconds).
    pub budget: f64,
    /// Seed of the render.
    pub seed: u64,
    /// Samples per pixel rendered (reached, for a time budget).
    pub spp: u32,
    /// Seconds spent rendering (not building the BVH).
    pub seconds: f64,
    /// Rays traced.
    pub rays: u64,
    /// Errors against the reference.
    pub errors: Errors,
}

/// Everything a comparison measured, for the charts and the grid.
pub struct Outcome {
    /// The methods, in `--methods` order.
    pub methods: Vec<Method>,
    /// The budgets.
    pub budgets: Budgets,
    /// One row per (method, budget, seed).
    pub rows: Vec<Row>,
    /// The reference image.
    pub reference: Film,
    /// How the reference was made, for labels.
    pub reference_label: String,
    /// Seed-0 image of each (method, budget index).
    pub images: BTreeMap<(usize, usize), Film>,
    /// Crop of the grid.
    pub crop: Crop,
    /// Title of the charts.
    pub title: String,
}

impl Outcome {
    /// Per method, the mean over seeds at each budget: (budget, mean spp, mean seconds, mean errors).
    pub fn means(&self, method: usize) -> Vec<(f64, f64, f64, Errors)> {
        self.budgets
            .values()
            .into_iter()
            .filter_map(|b| {
                let rows: Vec<&Row> = self.rows.iter().filter(|r| r.method == method && r.budget == b).collect();
                if rows.is_empty() {
                    return None;
                }
                let n = rows.len() as f64;
                let mean = |f: &dyn Fn(&Row) -> f64| rows.iter().map(|r| f(r)).sum::<f64>() / n;
                let e = Errors {
                    rmse: mean(&|r| r.errors.rmse),
                    rel_mse: mean(&|r| r.errors.rel_mse),
                    bias: mean(&|r| r.errors.bias),
                    rel_bias: mean(&|r| r.errors.rel_bias),
                };
                Some((b, mean(&|r| r.spp as f64), mean(&|r| r.seconds), e))
            })
            .collect()
    }
}

/// `embrace compare`: parse, render the reference (or read/reuse it), measure, write.
pub fn run(args: &CompareArgs) -> Result<()> {
    // Everything that can be wrong with the arguments fails before any rendering.
    let methods = parse_methods(
        args.methods
            .as_deref()
            .ok_or_else(|| Error::input("need --methods LIST, e.g. --methods mis/sobol,bsdf/sobol,env/sobol"))?,
    )?;
    let budgets = parse_budgets(args.spp.as_deref(), args.times.as_deref())?;
    if args.seeds == 0 {
        return Err(Error::input("--seeds 0: need at least one seed"));
    }
    crate::cli::check_image_args(args.width, args.height, args.max_depth, args.threads)?;
    if args.reference_spp == Some(0) {
        return Err(Error::input("--reference-spp 0: need at least one sample per pixel"));
    }
    if !(args.target.is_finite() && args.target > 0.0) {
        return Err(Error::input(format!("--target {}: need a positive relative MSE", args.target)));
    }
    let crop = parse_crop(args.crop.as_deref(), args.width, args.height)?;
    crate::plot::load_font()?;
    std::fs::create_dir_all(&args.out).map_err(|e| Error::file(&args.out, format!("cannot create folder: {e}")))?;
    crate::film::check_writable(&args.out.join("results.csv"))?;

    let scene = Scene::load(&args.scene)?;
    let flags = args.environment.clone();
    let (env, env_path, _) = environment_from(&flags, &scene)?;
    let camera = scene.camera(args.camera, args.width as f32 / args.height as f32)?;
    let threads = args.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let ctx = Context { scene: &scene, env: &env, camera, threads, args };

    let (reference, reference_label) = match &args.reference {
        Some(path) => (read_reference(path, args.width, args.height)?, format!("reference {}", path.display())),
        None => {
            let spp = args.reference_spp.unwrap_or(DEFAULT_REFERENCE_SPP);
            (cached_reference(&ctx, &flags, env_path.as_deref(), spp)?, format!("reference mis/sobol, {spp} spp"))
        }
    };

    // One BVH per backend, built once: build time is not part of any method's seconds.
    let mut accels: BTreeMap<String, Box<dyn Accel + '_>> = BTreeMap::new();
    for m in &methods {
        let key = m.backend.clone().unwrap_or_default();
        if let std::collections::btree_map::Entry::Vacant(slot) = accels.entry(key) {
            let a = accel::build(&scene, m.backend.as_deref())?;
            // A throw-away 1-spp render, so that the first measured render does not pay for
            // cold caches and thread start-up.
            ctx.render(a.as_ref(), m, 1, 0)?;
            slot.insert(a);
        }
    }

    let values = budgets.values();
    let mut rows = Vec::new();
    let mut images = BTreeMap::new();
    for (mi, m) in methods.iter().enumerate() {
        let acc = accels[&m.backend.clone().unwrap_or_default()].as_ref();
        for (bi, &b) in values.iter().enumerate() {
            for seed in 0..seeds_for(b, &values, args.seeds) as u64 {
                let (rendered, spp) = match &budgets {
                    Budgets::Spp(_) => (ctx.render(acc, m, b as u32, seed)?, b as u32),
                    Budgets::Times(_) => ctx.render_time(acc, m, b, seed)?,
                };
                let e = errors(&rendered.film.pixels, &reference.pixels);
                if !args.quiet {
                    eprintln!(
                        "compare: {:<22} {:>10} seed {seed}: {spp:>6} spp {:>8.3} s  rmse {:.4e}  relMSE {:.4e}",
                        m.label,
                        budgets.label(b),
                        rendered.seconds,
                        e.rmse,
                        e.rel_mse
                    );
                }
                rows.push(Row {
                    method: mi,
                    backend: acc.name().to_string(),
                    budget: b,
                    seed,
                    spp,
                    seconds: rendered.seconds,
                    rays: rendered.rays.total(),
                    errors: e,
                });
                if seed == 0 {
                    images.insert((mi, bi), rendered.film);
                }
            }
        }
    }

    let stem = args.scene.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let outcome = Outcome {
        methods,
        budgets,
        rows,
        reference,
        reference_label,
        images,
        crop,
        title: format!("{stem}, {}×{}", args.width, args.height),
    };
    let out = &args.out;
    film::write_bytes(&out.join("results.csv"), results_csv(&outcome).as_bytes())?;
    let summary = summary_csv(&outcome, args.target);
    film::write_bytes(&out.join("summary.csv"), summary.as_bytes())?;
    charts::write_charts(&outcome, out)?;
    charts::write_grid(&outcome, &out.join("grid.png"))?;
    if !args.quiet {
        eprint!("{}", summary_table(&outcome, args.target));
        eprintln!(
            "compare: wrote {} (results.csv, summary.csv, error_vs_time.svg/png, error_vs_spp.svg/png, grid.png)",
            out.display()
        );
    }
    Ok(())
}

/// What every render of a comparison shares.
struct Context<'a> {
    scene: &'a Scene,
    env: &'a Environment,
    camera: Camera,
    threads: usize,
    args: &'a CompareArgs,
}

impl Context<'_> {
    fn settings(&self, m: &Method, spp: u32, seed: u64) -> Settings {
        Settings {
            max_depth: self.args.max_depth,
            strategy: m.strategy,
            sampler: m.sampler,
            seed,
            threads: self.threads,
            ..Settings::new(self.camera, self.args.width, self.args.height, spp)
        }
    }

    fn render(&self, acc: &dyn Accel, m: &Method, spp: u32, seed: u64) -> Result<Rendered> {
        Integrator::new(self.scene, acc, self.env, self.settings(m, spp, seed))?.render(&|_, _| {})
    }

    fn render_time(&self, acc: &dyn Accel, m: &Method, seconds: f64, seed: u64) -> Result<(Rendered, u32)> {
        let settings = self.settings(m, time_mode_strata(m.sampler), seed);
        let p = Integrator::new(self.scene, acc, self.env, settings)?.render_time(seconds, &|_, _| {})?;
        Ok((p.rendered, p.spp))
    }
}

/// Reads `--reference`: an OpenEXR of exactly the comparison's size with finite pixels.
fn read_reference(path: &Path, width: u32, height: u32) -> Result<Film> {
    let (w, h, pixels) = film::read_exr(path)?;
    if (w, h) != (width, height) {
        return Err(Error::file(path, format!("reference is {w}×{h}, but the comparison renders {width}×{height}")));
    }
    if pixels.iter().any(|p| !p.is_finite()) {
        return Err(Error::file(path, "reference has non-finite pixels"));
    }
    let n = pixels.len();
    Ok(Film { width: w, height: h, pixels, variance: vec![Rgb::ZERO; n] })
}

/// 64-bit FNV-1a, for cache keys that must be stable across runs and Rust versions.
fn fnv1a(state: u64, bytes: &[u8]) -> u64 {
    bytes.iter().fold(state, |h, &b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

/// The rendered reference (mis/sobol, `spp`, [`REFERENCE_SEED`]), read from the cache in the
/// output folder when an earlier run made it for the same scene file contents, size, camera,
/// depth, environment flags and map contents, and spp; rendered and cached otherwise.
fn cached_reference(ctx: &Context, flags: &EnvFlags, env_path: Option<&Path>, spp: u32) -> Result<Film> {
    let args = ctx.args;
    let read = |p: &Path| std::fs::read(p).map_err(|e| Error::file(p, format!("cannot read: {e}")));
    let mut description = String::new();
    let _ = writeln!(description, "embrace compare reference v1");
    let _ = writeln!(description, "scene {}", args.scene.display());
    let _ = writeln!(
        description,
        "size {}x{} camera {:?} max_depth {}",
        args.width, args.height, args.camera, args.max_depth
    );
    let _ = writeln!(
        description,
        "env {:?} mapping {:?} scale {:?} rotate {:?} sanitize {}",
        env_path.map(|p| p.display().to_string()),
        flags.mapping,
        flags.scale,
        flags.rotate,
        flags.sanitize
    );
    let _ = writeln!(description, "method mis/sobol seed {REFERENCE_SEED} spp {spp}");
    let mut key = fnv1a(0xcbf2_9ce4_8422_2325, description.as_bytes());
    key = fnv1a(key, &read(&args.scene)?);
    if let Some(p) = env_path {
        key = fnv1a(key, &read(p)?);
    }
    let path = args.out.join(format!("reference-{key:016x}.exr"));
    if path.exists() {
        // A damaged or foreign cache file is rendered again rather than trusted.
        if let Ok(film) = read_reference(&path, args.width, args.height) {
            if !args.quiet {
                eprintln!("compare: reusing the cached reference {}", path.display());
            }
            return Ok(film);
        }
    }
    let acc = accel::build(ctx.scene, None)?;
    let m = Method { label: "mis/sobol".into(), strategy: Strategy::Mis, sampler: SamplerKind::Sobol, backend: None };
    let r = Integrator::new(
        ctx.scene,
        acc.as_ref(),
        ctx.env,
        Settings { seed: REFERENCE_SEED, ..ctx.settings(&m, spp, 0) },
    )?
    .render(&|_, _| {})?;
    if !args.quiet {
        eprintln!("compare: rendered the reference ({spp} spp mis/sobol) in {:.2} s → {}", r.seconds, path.display());
    }
    r.film.write_exr(&path)?;
    film::write_bytes(&path.with_extension("txt"), description.as_bytes())?;
    Ok(r.film)
}

/// `results.csv`: a header of [`CSV_COLUMNS`] and one row per (method, budget, seed).
pub fn results_csv(o: &Outcome) -> String {
    let mut s = CSV_COLUMNS.join(",");
    s.push('\n');
    for r in &o.rows {
        let m = &o.methods[r.method];
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{:.6},{},{:.6e},{:.6e},{:.6e},{:.6e}",
            m.label,
            m.strategy.name(),
            m.sampler.name(),
            r.backend,
            o.budgets.kind(),
            r.budget,
            r.seed,
            r.spp,
            r.seconds,
            r.rays,
            r.errors.rmse,
            r.errors.rel_mse,
            r.errors.bias,
            r.errors.rel_bias
        );
    }
    s
}

/// Per method: seconds and spp to reach `target` relative MSE.
fn targets(o: &Outcome, target: f64) -> Vec<(Option<Reach>, Option<Reach>)> {
    (0..o.methods.len())
        .map(|mi| {
            let means = o.means(mi);
            let by_time: Vec<(f64, f64)> = means.iter().map(|p| (p.2, p.3.rel_mse)).collect();
            let by_spp: Vec<(f64, f64)> = means.iter().map(|p| (p.1, p.3.rel_mse)).collect();
            (cost_to_reach(&by_time, target), cost_to_reach(&by_spp, target))
        })
        .collect()
}

/// `summary.csv`: per method, the seconds and spp at which the mean relative MSE reaches
/// `target`, with how each was found ([`Reach::status`]).
pub fn summary_csv(o: &Outcome, target: f64) -> String {
    let mut s = String::from("method,target_rel_mse,seconds_to_target,seconds_status,spp_to_target,spp_status\n");
    for (m, (t, n)) in o.methods.iter().zip(targets(o, target)) {
        let f = |v: Option<Reach>| v.map(|r| format!("{:.6},{}", r.cost(), r.status())).unwrap_or_else(|| ",".into());
        let _ = writeln!(s, "{},{target},{},{}", m.label, f(t), f(n));
    }
    s
}

fn summary_table(o: &Outcome, target: f64) -> String {
    let mut s =
        format!("compare: time and spp to reach relative MSE {target} (≤ at the first budget, ~ extrapolated)\n");
    for (m, (t, n)) in o.methods.iter().zip(targets(o, target)) {
        let f = |v: Option<Reach>, unit: &str| match v {
            Some(r) => {
                let mark = match r {
                    Reach::Interpolated(_) => "",
                    Reach::AtMost(_) => "≤",
                    Reach::Extrapolated(_) => "~",
                };
                format!("{mark}{:.3} {unit}", r.cost())
            }
            None => "-".into(),
        };
        let _ = writeln!(s, "  {:<24} {:>14} {:>14}", m.label, f(t, "s"), f(n, "spp"));
    }
    s
}

/// The output folder's files for a comparison (for callers that list them).
pub fn output_files(dir: &Path) -> Vec<PathBuf> {
    [
        "results.csv",
        "summary.csv",
        "error_vs_time.svg",
        "error_vs_time.png",
        "error_vs_spp.svg",
        "error_vs_spp.png",
        "grid.png",
    ]
    .iter()
    .map(|f| dir.join(f))
    .collect()
}
