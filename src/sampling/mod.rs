//! The sampling toolkit: warps, discrete and continuous distributions, sample generators,
//! estimators and a chi-square goodness-of-fit harness that other modules test against.

pub mod chi2;
pub mod continuous;
pub mod convergence;
pub mod distribution;
pub mod distribution2d;
pub mod estimator;
pub mod sampler;
pub mod warp;
pub mod xorshift;

pub use continuous::{
    measure_rejection_efficiency, rejection_sample, Exponential, LinearDensity, PowerDensity, RejectionEfficiency,
    Tabulated2D,
};
pub use distribution::{AliasTable, Distribution1D, PiecewiseConstant1D, ONE_MINUS_EPSILON};
pub use distribution2d::{Distribution2D, FlatDistribution2D};
pub use estimator::Estimate;
pub use sampler::{PixelSampler, Sampler, SamplerKind};
pub use warp::{
    concentric_disk_pdf, cos_lobe_pdf, cosine_hemisphere_pdf, square_to_concentric_disk, square_to_cos_lobe,
    square_to_cosine_hemisphere, square_to_uniform_hemisphere, square_to_uniform_sphere, uniform_hemisphere_pdf,
    uniform_sphere_pdf, Frame,
};
