//! The lecture's methods that the renderer does not use, kept for study and comparison; each
//! names the chart, bench or test that shows it:
//! - `continuous.rs`: the transformation method (exponential, power and linear densities by
//!   their inverse CDFs), rejection sampling with its measured efficiency, a tabulated 2D
//!   density — chi-square tests and efficiencies in `tests/sampling_estimators.rs`;
//! - `ziggurat.rs`: the Ziggurat method ("smart rejection") beside both for cos^n —
//!   acceptance rates and ns per sample in `cargo bench --bench sampling` (`cos_power/...`);
//! - `estimator.rs`: plain, importance-sampled, control-variate and stratified estimators with
//!   their standard errors — `tests/sampling_estimators.rs`;
//! - `convergence.rs`: RMSE of each sample generator against N — `docs/convergence.svg`
//!   (`cargo run --release --example convergence`);
//! - `alias.rs`: Vose's alias table against CDF bisection — `cargo bench --bench sampling`;
//! - `piecewise.rs`: the piecewise-constant density of a 1D distribution, and `flat2d.rs`: the
//!   lecture's option 1 for 2D (one flattened CDF) — `tests/sampling_chi2.rs`, and the 2D
//!   options timed in `cargo bench --bench sampling` (`sample_2d/...`).

mod alias;
mod continuous;
pub mod convergence;
pub mod estimator;
mod flat2d;
mod piecewise;
mod ziggurat;

pub use alias::AliasTable;
pub use continuous::{
    measure_rejection_efficiency, rejection_sample, Exponential, LinearDensity, PowerDensity, RejectionEfficiency,
    Tabulated2D, MAX_REJECTION_TRIES,
};
pub use estimator::Estimate;
pub use flat2d::FlatDistribution2D;
pub use piecewise::PiecewiseConstant1D;
pub use ziggurat::{Decreasing, OneMinusPower, Ziggurat, MAX_LAYERS};
