//! Rendering each method at each budget and seed (an auto method's pilots within its budget)
//! and measuring its error against the reference: the rows and images of an [`Outcome`].

use std::collections::BTreeMap;

use super::method::{settings_for, Method};
use super::plan::{seeds_for, Budgets, Crop, Plan};
use super::reference::REFERENCE;
use super::CompareArgs;
use crate::accel::{self, Accel, Backend};
use crate::error::Result;
use crate::film::Film;
use crate::integrator::{Budget, Flow, Progressive, Strategy, Work};
use crate::job::{AutoRequest, RenderJob};
use crate::metrics::{errors, Errors};
use crate::sampling::SamplerKind;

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

/// One BVH per backend the methods use, built once (build time is not part of any method's
/// seconds) and warmed up by a throw-away 1-spp render, so that the first measured render does
/// not pay for cold caches and thread start-up.
pub(super) fn build_accels<'a>(
    job: &'a RenderJob,
    methods: &[Method],
) -> Result<BTreeMap<Backend, Box<dyn Accel + 'a>>> {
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
    let mut rendered = p.rendered(false);
    if m.denoise {
        // The denoiser's seconds are part of the method's: it is what the image cost.
        let t = std::time::Instant::now();
        rendered.film = crate::film::denoise::denoise_film(&p.sums, &rendered.film)?;
        rendered.seconds += t.elapsed().as_secs_f64();
    }
    Ok((Progressive { rendered, spp }, mean_spp, chosen))
}

/// The CSV rows of every (method, budget, seed) and each (method, budget)'s seed-0 image.
pub(super) type Measured = (Vec<Row>, BTreeMap<(usize, usize), Film>);

/// Renders every (method, budget, seed) and measures it against `reference`.
pub(super) fn measure(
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
