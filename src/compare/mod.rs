//! `embrace compare`: renders each method (strategy/sampler[/backend]) at each budget (samples
//! per pixel or seconds) and seed, measures seconds, rays and error against a reference, and
//! writes a CSV, a summary, error charts and an image grid into the output folder.
//!
//! It reaches the integrator through [`crate::job`], as `render` does: one job (scene,
//! environment, settings) whose settings each method and seed vary. A comparison is planned
//! (`plan.rs`: methods in `method.rs`), measured against its reference (`reference.rs`,
//! `measure.rs`) and reported (`report.rs`, `charts.rs`).

mod charts;
mod measure;
mod method;
mod plan;
mod reference;
mod report;

pub use crate::metrics;
pub use crate::metrics::{cost_to_reach, errors, Errors, Reach, REL_EPS};
pub use measure::{Outcome, Row};
pub use method::Method;
pub use plan::{budgets, seeds_for, Budgets, Crop};
pub use reference::{DEFAULT_REFERENCE_SPP, REFERENCE, REFERENCE_SEED};
pub use report::{output_files, results_csv, summary_csv, CSV_COLUMNS};

use std::path::PathBuf;

use clap::Args;

use crate::error::{Error, Result};
use crate::integrator::Budget;
use crate::job::{EnvironmentOptions, ImageOptions, RenderJob, RenderOptions, TraceOptions};
use measure::{build_accels, measure};
use method::parse_method;
use plan::{parse_seconds, parse_spp, Plan};
use reference::{cached_reference, read_reference};
pub use report::write_outcome;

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
    /// Comma-separated methods strategy/sampler[/backend][+adaptive][+denoise], e.g.
    /// mis/sobol,bsdf/random/obvhs,mis/sobol+adaptive,mis/sobol+denoise,auto/auto (auto: chosen
    /// by pilot renders within each budget; +adaptive: --noise-threshold with the budget as cap
    /// or time; +denoise: the image denoised, cargo feature `denoise`);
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
    /// Exposure and tone curve of the image grid.
    #[command(flatten)]
    pub display: crate::film::DisplayOptions,
    /// Crop of the image grid as X,Y,W,H [default: a centred square of side min(W,H)/2, at most 48].
    #[arg(long, value_name = "X,Y,W,H", value_delimiter = ',')]
    pub crop: Option<Vec<u32>>,
    /// Relative MSE whose time and spp the summary interpolates (`--target` is the camera's).
    #[arg(long = "target-error", value_name = "RELMSE", default_value_t = 0.05)]
    pub target_error: f64,
    /// No per-render lines on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

/// `embrace compare`: parse, render the reference (or read/reuse it), measure, write.
pub fn run(args: &CompareArgs) -> Result<()> {
    write_outcome(&outcome(args)?, args)
}

/// The comparison measured (the reference cached in `--out`), its files not yet written.
pub fn outcome(args: &CompareArgs) -> Result<Outcome> {
    let plan = Plan::new(args)?;
    crate::plot::load_font()?;
    std::fs::create_dir_all(&args.out).map_err(|e| Error::file(&args.out, format!("cannot create folder: {e}")))?;
    crate::film::check_writable(&args.out.join("results.csv"))?;

    let render = RenderOptions { trace: args.trace.clone(), ..Default::default() };
    let job = RenderJob::load(&args.scene, &args.image, &args.environment, &render, Budget::Spp(1))?;
    let given = match &args.reference {
        Some(path) => {
            Some((read_reference(path, args.image.width, args.image.height)?, format!("reference {}", path.display())))
        }
        None => None,
    };
    // Whatever --quiet says, as render does (once nothing can refuse the comparison's inputs):
    // what the scene lost, or what was done to its map.
    for line in job.notes() {
        eprintln!("embrace: {line}");
    }
    let (reference, reference_label) = match given {
        Some(r) => r,
        None => {
            let spp = args.reference_spp.unwrap_or(DEFAULT_REFERENCE_SPP);
            (cached_reference(&job, args, spp)?, format!("reference {REFERENCE}, {spp} spp"))
        }
    };
    let accels = build_accels(&job, &plan.methods)?;
    let (rows, images) = measure(&job, &accels, &plan, &reference, args)?;

    let stem = args.scene.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    Ok(Outcome {
        methods: plan.methods,
        budgets: plan.budgets,
        rows,
        reference,
        reference_label,
        images,
        crop: plan.crop,
        title: format!("{stem}, {}×{}", args.image.width, args.image.height),
    })
}
