//! `embrace compare`: renders each method (strategy/sampler[/backend]) at each budget (samples
//! per pixel or seconds) and seed, measures seconds, rays and error against a reference, and
//! writes a CSV, a summary, error charts and an image grid into the output folder.
//!
//! It reaches the integrator through [`crate::job`], as `render` does: one job (scene,
//! environment, settings) whose settings each method and seed vary.

mod charts;
pub use crate::metrics;

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Args;

use crate::accel::{self, Accel, Backend};
use crate::choice::{parse_pick, Pick};
use crate::error::{Error, Result};
use crate::film::{self, Film};
use crate::integrator::{Adaptive, Budget, Flow, Progressive, Settings, Strategy, Work, MAX_LIGHT_SAMPLES};
use crate::job::AutoRequest;
use crate::job::{EnvironmentOptions, ImageOptions, RenderJob, RenderOptions, TraceOptions};
use crate::sampling::SamplerKind;
use crate::Rgb;

pub use crate::metrics::{cost_to_reach, errors, Errors, Reach, REL_EPS};

/// Samples per pixel of a rendered reference when `--reference-spp` is not given.
pub const DEFAULT_REFERENCE_SPP: u32 = 4096;

/// Seed of the rendered reference: far from the seeds 0..K of the measured renders, so that the
/// reference's own noise is independent of theirs and does not hide their error.
pub const REFERENCE_SEED: u64 = 0x7265_6665_7265_6e63;

/// The method a rendered reference uses.
pub const REFERENCE: Method = Method {
    strategy: Pick::Fixed(Strategy::Mis),
    compensate: true,
    light_samples: 1,
    sampler: Pick::Fixed(SamplerKind::Sobol),
    backend: None,
    adaptive: false,
};

/// `--noise-threshold`'s default: the T of the `+adaptive` methods.
pub const DEFAULT_NOISE_THRESHOLD: f64 = 0.02;

/// Arguments of `embrace compare`: methods × budgets × seeds measured against a reference.
#[derive(Args, Debug, Clone)]
#[command(mut_arg("width", |a| a.default_value("160")), mut_arg("height", |a| a.default_value("120")))]
pub struct CompareArgs {
    /// The scene (.gltf or .glb).
    pub scene: PathBuf,
    /// Reference image (OpenEXR of the same size) instead of rendering one.
    #[arg(long, conflicts_with = "reference_spp")]
    pub reference: Option<PathBuf>,
    /// Samples per pixel of the rendered reference (mis/sobol) [default: 4096].
    #[arg(long)]
    pub reference_spp: Option<u32>,
    /// Comma-separated methods strategy/sampler[/backend][+adaptive], e.g.
    /// mis/sobol,bsdf/random/obvhs,mis/sobol+adaptive,auto/auto (auto: chosen by pilot renders
    /// within each budget; +adaptive: --noise-threshold with the budget as cap or time);
    /// strategy `mis-uncompensated` is `mis` drawing light samples by the map's luminance
    /// (`--no-mis-compensation`), to chart what MIS compensation gains.
    #[arg(long, value_name = "LIST", value_delimiter = ',', value_parser = parse_method)]
    pub methods: Vec<Method>,
    /// The noise threshold T of the +adaptive methods.
    #[arg(long, value_name = "T", default_value_t = DEFAULT_NOISE_THRESHOLD, allow_hyphen_values = true)]
    pub noise_threshold: f64,
    /// Comma-separated sample counts per pixel, e.g. 1,4,16,64.
    #[arg(long, value_name = "LIST", value_delimiter = ',', value_parser = parse_spp, conflicts_with = "times")]
    pub spp: Vec<u32>,
    /// Comma-separated time budgets in seconds (progressive renders), e.g. 0.25,0.5,1,2.
    #[arg(long, value_name = "LIST", value_delimiter = ',', value_parser = parse_seconds, allow_hyphen_values = true)]
    pub times: Vec<f64>,
    /// Seeds per budget in the lower half of the budget range (larger budgets get one).
    #[arg(long, default_value_t = 4)]
    pub seeds: u32,
    /// Output folder for the CSVs, charts, grid and cached reference.
    #[arg(long, default_value = "compare")]
    pub out: PathBuf,
    /// Size and camera.
    #[command(flatten)]
    pub image: ImageOptions,
    /// The `--env*` flags.
    #[command(flatten)]
    pub environment: EnvironmentOptions,
    /// Depth and threads.
    #[command(flatten)]
    pub trace: TraceOptions,
    /// Crop of the image grid as X,Y,W,H [default: a centred square of side min(W,H)/2, at most 48].
    #[arg(long, value_name = "X,Y,W,H", value_delimiter = ',')]
    pub crop: Option<Vec<u32>>,
    /// Relative MSE whose time and spp the summary interpolates.
    #[arg(long, default_value_t = 0.05)]
    pub target: f64,
    /// No per-render lines on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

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

/// One method of `--methods`: a strategy, a sampler (either may be `auto`), optionally a
/// backend, and whether it samples adaptively.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Method {
    /// Light-gathering strategy.
    pub strategy: Pick<Strategy>,
    /// Under `mis`, light samples from the map's compensated distribution (false: its
    /// luminance, strategy label `mis-uncompensated`); see [`Settings::compensate`].
    pub compensate: bool,
    /// Light samples at the first hit (`strategy:N`, e.g. `mis:3`; see [`Settings::light_samples`]).
    pub light_samples: u32,
    /// Sample generator.
    pub sampler: Pick<SamplerKind>,
    /// Intersection backend; None is the first compiled.
    pub backend: Option<Backend>,
    /// `+adaptive`: renders with `--noise-threshold`, the budget being the cap or the time.
    pub adaptive: bool,
}

impl std::fmt::Display for Method {
    /// `strategy[:N]/sampler[/backend][+adaptive]`, the label of charts and CSVs.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.strategy == Pick::Fixed(Strategy::Mis) && !self.compensate {
            write!(f, "{UNCOMPENSATED}")?;
        } else {
            write!(f, "{}", self.strategy)?;
        }
        if self.light_samples != 1 {
            write!(f, ":{}", self.light_samples)?;
        }
        write!(f, "/{}", self.sampler)?;
        if let Some(b) = self.backend {
            write!(f, "/{b}")?;
        }
        if self.adaptive {
            write!(f, "+adaptive")?;
        }
        Ok(())
    }
}

impl std::str::FromStr for Method {
    type Err = Error;

    /// Parses `strategy[:N]/sampler[/backend][+adaptive]`; the error says what is wrong.
    fn from_str(text: &str) -> Result<Self> {
        let text = text.trim();
        let (text, adaptive) = match text.strip_suffix("+adaptive") {
            Some(t) => (t, true),
            None => (text, false),
        };
        let parts: Vec<&str> = text.split('/').map(str::trim).collect();
        if !(2..=3).contains(&parts.len()) || parts.iter().any(|p| p.is_empty()) {
            return Err(Error::input(
                "expected strategy[:N]/sampler[/backend][+adaptive], e.g. mis/sobol, bsdf/random/obvhs, mis:3/sobol, mis/sobol+adaptive or auto/auto",
            ));
        }
        let backend: Option<Backend> = parts.get(2).map(|b| b.parse()).transpose()?;
        if let Some(b) = backend {
            b.check_compiled()?;
        }
        let (name, light_samples) = match parts[0].split_once(':') {
            None => (parts[0], 1),
            Some((name, n)) => match n.trim().parse::<u32>() {
                Ok(n) if (1..=MAX_LIGHT_SAMPLES).contains(&n) => (name.trim(), n),
                _ => {
                    return Err(Error::input(format!(
                        "{}: the light samples after ':' must be a whole number from 1 to {MAX_LIGHT_SAMPLES}",
                        parts[0]
                    )))
                }
            },
        };
        let (strategy, compensate) = if name == UNCOMPENSATED {
            (Pick::Fixed(Strategy::Mis), false)
        } else {
            (parse_pick("strategy", name)?, true)
        };
        let sampler = parse_pick("sampler", parts[1])?;
        Ok(Method { strategy, compensate, light_samples, sampler, backend, adaptive })
    }
}

/// The strategy name of `mis` without MIS compensation in `--methods`.
const UNCOMPENSATED: &str = "mis-uncompensated";

/// `--methods`' item parser.
fn parse_method(text: &str) -> Result<Method> {
    text.parse()
}

/// `--spp`'s item parser: a whole number ≥ 1.
fn parse_spp(text: &str) -> Result<u32> {
    match text.trim().parse::<u32>() {
        Ok(n) if n > 0 => Ok(n),
        _ => Err(Error::input("need a whole number ≥ 1")),
    }
}

/// `--times`' item parser: a positive number of seconds.
fn parse_seconds(text: &str) -> Result<f64> {
    match text.trim().parse::<f64>() {
        Ok(t) if t.is_finite() && t > 0.0 => Ok(t),
        _ => Err(Error::input("need a positive number of seconds")),
    }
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

/// The budgets of `--spp` or `--times` (exactly one list): sorted, repeats removed.
pub fn budgets(spp: &[u32], times: &[f64]) -> Result<Budgets> {
    match (spp.is_empty(), times.is_empty()) {
        (false, false) => Err(Error::input("--spp and --times cannot be used together")),
        (true, true) => Err(Error::input("need a list of budgets: --spp 1,4,16,... or --times 0.5,1,2,...")),
        (false, true) => {
            let mut v = spp.to_vec();
            v.sort_unstable();
            v.dedup();
            Ok(Budgets::Spp(v))
        }
        (true, false) => {
            let mut v = times.to_vec();
            v.sort_by(f64::total_cmp);
            v.dedup();
            Ok(Budgets::Times(v))
        }
    }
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

impl Crop {
    /// `--crop X,Y,W,H` (inside a `width`×`height` image), or the default centred square.
    pub fn new(items: Option<&[u32]>, width: u32, height: u32) -> Result<Crop> {
        let Some(items) = items else {
            let side = (width.min(height) / 2).clamp(1, 48);
            return Ok(Crop { x: (width - side) / 2, y: (height - side) / 2, w: side, h: side });
        };
        match *items {
            [x, y, w, h]
                if w > 0
                    && h > 0
                    && x.checked_add(w).is_some_and(|r| r <= width)
                    && y.checked_add(h).is_some_and(|b| b <= height) =>
            {
                Ok(Crop { x, y, w, h })
            }
            _ => Err(Error::input(format!(
                "--crop {}: need X,Y,W,H of a non-empty rectangle inside {width}×{height}",
                items.iter().map(u32::to_string).collect::<Vec<_>>().join(",")
            ))),
        }
    }
}

/// One measured render: a CSV row.
#[derive(Clone, Debug)]
pub struct Row {
    /// Index into the methods.
    pub method: usize,
    /// The backend that traced the rays.
    pub backend: Backend,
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

/// What `compare` was asked, checked before anything is rendered.
struct Plan {
    methods: Vec<Method>,
    budgets: Budgets,
    crop: Crop,
}

impl Plan {
    /// Everything that can be wrong with the arguments, found before any file is read.
    fn new(args: &CompareArgs) -> Result<Self> {
        if args.methods.is_empty() {
            return Err(Error::input("need --methods LIST, e.g. --methods mis/sobol,bsdf/sobol,env/sobol"));
        }
        for (i, m) in args.methods.iter().enumerate() {
            if args.methods[..i].contains(m) {
                return Err(Error::input(format!("--methods: '{m}' is listed twice")));
            }
        }
        let budgets = budgets(&args.spp, &args.times)?;
        if args.seeds == 0 {
            return Err(Error::input("--seeds 0: need at least one seed"));
        }
        if args.reference_spp == Some(0) {
            return Err(Error::input("--reference-spp 0: need at least one sample per pixel"));
        }
        let t = args.noise_threshold;
        if !(t.is_finite() && t > 0.0 && t <= 1.0) {
            return Err(Error::input(format!("--noise-threshold {t}: need a relative error in (0, 1]")));
        }
        if !(args.target.is_finite() && args.target > 0.0) {
            return Err(Error::input(format!("--target {}: need a positive relative MSE", args.target)));
        }
        let crop = Crop::new(args.crop.as_deref(), args.image.width, args.image.height)?;
        Ok(Plan { methods: args.methods.clone(), budgets, crop })
    }
}

/// `embrace compare`: parse, render the reference (or read/reuse it), measure, write.
pub fn run(args: &CompareArgs) -> Result<()> {
    let plan = Plan::new(args)?;
    crate::plot::load_font()?;
    std::fs::create_dir_all(&args.out).map_err(|e| Error::file(&args.out, format!("cannot create folder: {e}")))?;
    crate::film::check_writable(&args.out.join("results.csv"))?;

    let render = RenderOptions { trace: args.trace.clone(), ..Default::default() };
    let job = RenderJob::load(&args.scene, &args.image, &args.environment, &render, Budget::Spp(1))?;
    let (reference, reference_label) = match &args.reference {
        Some(path) => {
            (read_reference(path, args.image.width, args.image.height)?, format!("reference {}", path.display()))
        }
        None => {
            let spp = args.reference_spp.unwrap_or(DEFAULT_REFERENCE_SPP);
            (cached_reference(&job, args, spp)?, format!("reference {REFERENCE}, {spp} spp"))
        }
    };
    let accels = build_accels(&job, &plan.methods)?;
    let (rows, images) = measure(&job, &accels, &plan, &reference, args)?;

    let stem = args.scene.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let outcome = Outcome {
        methods: plan.methods,
        budgets: plan.budgets,
        rows,
        reference,
        reference_label,
        images,
        crop: plan.crop,
        title: format!("{stem}, {}×{}", args.image.width, args.image.height),
    };
    write_outcome(&outcome, args)
}

/// One BVH per backend the methods use, built once (build time is not part of any method's
/// seconds) and warmed up by a throw-away 1-spp render, so that the first measured render does
/// not pay for cold caches and thread start-up.
fn build_accels<'a>(job: &'a RenderJob, methods: &[Method]) -> Result<BTreeMap<Backend, Box<dyn Accel + 'a>>> {
    let mut accels = BTreeMap::new();
    for m in methods {
        let backend = m.backend.unwrap_or_default();
        if let std::collections::btree_map::Entry::Vacant(slot) = accels.entry(backend) {
            let a = accel::build(&job.scene, backend)?;
            render_method(job, a.as_ref(), &REFERENCE, Budget::Spp(1), 0, None)?;
            slot.insert(a);
        }
    }
    Ok(accels)
}

/// The job's settings for method `m` (auto standing for mis/sobol) at `budget` and `seed`,
/// adaptive to `threshold` when `m` is.
fn settings_for(job: &RenderJob, m: &Method, budget: Budget, seed: u64, threshold: Option<f64>) -> Settings {
    let (strategy, sampler) = (m.strategy.or(Strategy::Mis), m.sampler.or(SamplerKind::Sobol));
    let adaptive = threshold.filter(|_| m.adaptive).map(|threshold| Adaptive { threshold });
    Settings {
        strategy,
        compensate: m.compensate,
        light_samples: m.light_samples,
        sampler,
        seed,
        spp: crate::job::strata(budget, sampler, adaptive.is_some()),
        adaptive,
        ..job.settings.clone()
    }
}

/// A method's render, its mean samples per pixel and, for an auto method, the pilots' choice.
type MethodRender = (Progressive, f64, Option<(Strategy, SamplerKind)>);

/// Renders method `m` at `budget`; an auto method first runs its pilots within the budget
/// (their seconds are part of the render's, and under a time budget come out of it). Returns
/// the render, the mean samples per pixel and, for an auto method, the pilots' choice.
fn render_method(
    job: &RenderJob,
    acc: &dyn Accel,
    m: &Method,
    budget: Budget,
    seed: u64,
    threshold: Option<f64>,
) -> Result<MethodRender> {
    let mut settings = settings_for(job, m, budget, seed, threshold);
    let request = AutoRequest { strategy: m.strategy.is_auto(), sampler: m.sampler.is_auto(), light_samples: false };
    let mut pilot_seconds = 0.0;
    let mut budget = budget;
    let mut chosen = None;
    if request.any() {
        let choice = crate::auto::choose(job, acc, &settings, request, budget)?;
        crate::job::check_cap(budget, choice.sampler, settings.adaptive.is_some())?;
        settings.strategy = choice.strategy;
        settings.sampler = choice.sampler;
        settings.light_samples = choice.light_samples;
        settings.spp = crate::job::strata(budget, choice.sampler, settings.adaptive.is_some());
        pilot_seconds = choice.seconds;
        chosen = Some((choice.strategy, choice.sampler));
        if let Budget::Seconds(t) = budget {
            budget = Budget::Seconds((t - pilot_seconds).max(1e-3));
        }
    }
    let mut p = job.integrator(acc, settings)?.run_from(
        match budget {
            Budget::Spp(n) => Work::Samples { first: 0, end: n },
            Budget::Seconds(t) => Work::Seconds { first: 0, seconds: t },
        },
        None,
        &|_| {},
        &mut |_| Flow::Continue,
    )?;
    p.seconds += pilot_seconds;
    let n = p.sums.pixels.len().max(1) as f64;
    let mean_spp = p.sums.pixels.iter().map(|q| f64::from(q.count)).sum::<f64>() / n;
    let spp = p.sums.max_count();
    Ok((Progressive { rendered: p.rendered(false), spp }, mean_spp, chosen))
}

/// The CSV rows of every (method, budget, seed) and each (method, budget)'s seed-0 image.
type Measured = (Vec<Row>, BTreeMap<(usize, usize), Film>);

/// Renders every (method, budget, seed) and measures it against `reference`.
fn measure(
    job: &RenderJob,
    accels: &BTreeMap<Backend, Box<dyn Accel + '_>>,
    plan: &Plan,
    reference: &Film,
    args: &CompareArgs,
) -> Result<Measured> {
    let values = plan.budgets.values();
    let mut rows = Vec::new();
    let mut images = BTreeMap::new();
    for (mi, m) in plan.methods.iter().enumerate() {
        let backend = m.backend.unwrap_or_default();
        let acc = accels[&backend].as_ref();
        for (bi, &b) in values.iter().enumerate() {
            let budget = match plan.budgets {
                Budgets::Spp(_) => Budget::Spp(b as u32),
                Budgets::Times(_) => Budget::Seconds(b),
            };
            for seed in 0..seeds_for(b, &values, args.seeds) as u64 {
                let (Progressive { rendered, .. }, mean_spp, chosen) =
                    render_method(job, acc, m, budget, seed, Some(args.noise_threshold))?;
                let spp = mean_spp.round() as u32;
                let e = errors(&rendered.film.pixels, &reference.pixels);
                if !args.quiet {
                    eprintln!(
                        "compare: {:<22} {:>10} seed {seed}: {spp:>6} spp {:>8.3} s  rmse {:.4e}  relMSE {:.4e}{}",
                        m.to_string(),
                        plan.budgets.label(b),
                        rendered.seconds,
                        e.rmse,
                        e.rel_mse,
                        chosen.map(|(st, sa)| format!("  (auto: {st}/{sa})")).unwrap_or_default()
                    );
                }
                rows.push(Row {
                    method: mi,
                    backend,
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
    Ok((rows, images))
}

/// Writes the CSVs, charts and grid into `--out`, and the summary table on stderr.
fn write_outcome(outcome: &Outcome, args: &CompareArgs) -> Result<()> {
    let out = &args.out;
    film::write_bytes(&out.join("results.csv"), results_csv(outcome).as_bytes())?;
    let summary = summary_csv(outcome, args.target);
    film::write_bytes(&out.join("summary.csv"), summary.as_bytes())?;
    charts::write_charts(outcome, out)?;
    charts::write_grid(outcome, &out.join("grid.png"))?;
    if !args.quiet {
        eprint!("{}", summary_table(outcome, args.target));
        eprintln!(
            "compare: wrote {} (results.csv, summary.csv, error_vs_time.svg/png, error_vs_spp.svg/png, grid.png)",
            out.display()
        );
    }
    Ok(())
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

/// The rendered reference ([`REFERENCE`], `spp`, [`REFERENCE_SEED`]), read from the cache in the
/// output folder when an earlier run made it for the same scene file contents, size, camera,
/// depth, environment flags and map contents, and spp; rendered and cached otherwise.
fn cached_reference(job: &RenderJob, args: &CompareArgs, spp: u32) -> Result<Film> {
    let flags = &args.environment;
    let read = |p: &Path| std::fs::read(p).map_err(|e| Error::file(p, format!("cannot read: {e}")));
    let mut description = String::new();
    let _ = writeln!(description, "embrace compare reference v1");
    let _ = writeln!(description, "scene {}", args.scene.display());
    let _ = writeln!(
        description,
        "size {}x{} camera {:?} max_depth {}",
        args.image.width, args.image.height, args.image.camera, args.trace.max_depth
    );
    let _ = writeln!(
        description,
        "env {:?} mapping {:?} scale {:?} rotate {:?} sanitize {} filter {}",
        job.environment_file.as_ref().map(|p| p.display().to_string()),
        flags.mapping.map(|m| m.name()),
        flags.scale,
        flags.rotate,
        flags.sanitize,
        flags.filter
    );
    let _ = writeln!(description, "method {REFERENCE} seed {REFERENCE_SEED} spp {spp}");
    let mut key = fnv1a(0xcbf2_9ce4_8422_2325, description.as_bytes());
    key = fnv1a(key, &read(&args.scene)?);
    if let Some(p) = &job.environment_file {
        key = fnv1a(key, &read(p)?);
    }
    let path = args.out.join(format!("reference-{key:016x}.exr"));
    if path.exists() {
        // A damaged or foreign cache file is rendered again rather than trusted.
        if let Ok(film) = read_reference(&path, args.image.width, args.image.height) {
            if !args.quiet {
                eprintln!("compare: reusing the cached reference {}", path.display());
            }
            return Ok(film);
        }
    }
    let acc = accel::build(&job.scene, REFERENCE.backend.unwrap_or_default())?;
    let budget = Budget::Spp(spp);
    let settings = Settings { seed: REFERENCE_SEED, ..settings_for(job, &REFERENCE, budget, 0, None) };
    let r = job.integrator(acc.as_ref(), settings)?.run(budget, &|_| {})?.rendered;
    if !args.quiet {
        eprintln!("compare: rendered the reference ({spp} spp {REFERENCE}) in {:.2} s → {}", r.seconds, path.display());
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
            m,
            m.strategy,
            m.sampler,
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
        let _ = writeln!(s, "{m},{target},{},{}", f(t), f(n));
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
        let _ = writeln!(s, "  {:<24} {:>14} {:>14}", m.to_string(), f(t, "s"), f(n, "spp"));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn methods_parse_auto_and_adaptive_and_print_back() {
        for text in ["mis/sobol", "auto/auto", "mis/sobol+adaptive", "bsdf/auto", "auto/random+adaptive"] {
            let m: Method = text.parse().expect(text);
            assert_eq!(m.to_string(), text);
        }
        let m: Method = "auto/auto".parse().expect("auto/auto");
        assert!(m.strategy.is_auto() && m.sampler.is_auto() && !m.adaptive);
        assert!("mis/sobol+adaptiv".parse::<Method>().is_err());
        assert!("auto".parse::<Method>().is_err());
    }

    #[test]
    fn uncompensated_mis_is_a_method_of_its_own_and_round_trips() {
        let plain: Method = "mis-uncompensated/sobol".parse().expect("parse");
        assert_eq!(
            (plain.strategy, plain.compensate, plain.sampler),
            (Pick::Fixed(Strategy::Mis), false, Pick::Fixed(SamplerKind::Sobol))
        );
        assert_eq!(plain.to_string(), "mis-uncompensated/sobol");
        // A method names its backend only when this binary has that backend.
        #[cfg(feature = "obvhs")]
        assert_eq!(
            "mis-uncompensated/sobol/obvhs".parse::<Method>().expect("parse").to_string(),
            "mis-uncompensated/sobol/obvhs"
        );
        let mis: Method = "mis/sobol".parse().expect("parse");
        assert!(mis.compensate && mis != plain);
        assert_eq!(mis.to_string(), "mis/sobol");
        for text in ["env/random", "bsdf/halton", "mis-uncompensated/random+adaptive"] {
            let m: Method = text.parse().expect("parse");
            assert_eq!(m.to_string(), text);
        }
        assert!("mis-uncompensated".parse::<Method>().is_err());
    }

    #[test]
    fn light_samples_follow_the_strategy_and_round_trip() {
        let m: Method = "mis:3/sobol".parse().expect("parse");
        assert_eq!((m.strategy, m.light_samples), (Pick::Fixed(Strategy::Mis), 3));
        assert_ne!(m, "mis/sobol".parse::<Method>().expect("parse"));
        let with_backend = if cfg!(feature = "obvhs") { "env:2/random/obvhs" } else { "env:2/random" };
        for text in ["mis:3/sobol", with_backend, "mis-uncompensated:4/sobol+adaptive", "auto:2/auto"] {
            let m: Method = text.parse().expect(text);
            assert_eq!(m.to_string(), text);
        }
        // `:1` is the default, printed without it.
        assert_eq!("mis:1/sobol".parse::<Method>().expect("parse").to_string(), "mis/sobol");
        for bad in ["mis:0/sobol", "mis:65/sobol", "mis:x/sobol", "mis:/sobol"] {
            let e = bad.parse::<Method>().expect_err(bad).to_string();
            assert!(e.contains("light samples"), "{bad}: {e}");
        }
    }
}
