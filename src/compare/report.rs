//! What a comparison writes: `results.csv`, `summary.csv` (the cost of each method to reach
//! the target error), the charts and grid, and the summary table on stderr.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::measure::Outcome;
use super::{charts, CompareArgs};
use crate::error::Result;
use crate::film;
use crate::metrics::{cost_to_reach, Reach};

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

/// Writes the CSVs, charts and grid into `--out`, and the summary table on stderr.
pub fn write_outcome(outcome: &Outcome, args: &CompareArgs) -> Result<()> {
    let out = &args.out;
    film::write_bytes(&out.join("results.csv"), results_csv(outcome).as_bytes())?;
    let summary = summary_csv(outcome, args.target_error);
    film::write_bytes(&out.join("summary.csv"), summary.as_bytes())?;
    charts::write_charts(outcome, out)?;
    charts::write_grid(outcome, &args.display, &out.join("grid.png"))?;
    if !args.quiet {
        eprint!("{}", summary_table(outcome, args.target_error));
        eprintln!(
            "compare: wrote {} (results.csv, summary.csv, error_vs_time.svg/png, error_vs_spp.svg/png, grid.png)",
            out.display()
        );
    }
    Ok(())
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
