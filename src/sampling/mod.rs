//! Sampling: what the renderer draws its samples with, and apart from it ([`study`]) the
//! lecture's other methods, kept for study and comparison.
//!
//! The renderer's part: the per-pixel sample generators of `--sampler` ([`sampler`], built on
//! the hashes and permutations of [`hash`], the Halton digits of [`radical_inverse`] and the
//! Sobol' points of [`sobol`]), the discrete distributions that importance-sample environment
//! maps ([`distribution`]: a CDF inverted by bisection; [`distribution2d`]: marginal then
//! conditional; [`bilinear`]: a point inside a texel in proportion to a bilinear look-up), the
//! warps to the sphere, hemisphere, Phong lobe and disk with their pdfs ([`warp`]); and for
//! tests, the chi-square goodness-of-fit harness every sampling routine is checked with
//! ([`chi2`]) and a tiny deterministic generator for test inputs ([`xorshift`]).

pub mod bilinear;
pub mod chi2;
pub mod distribution;
pub mod distribution2d;
pub mod hash;
pub mod radical_inverse;
pub mod sampler;
pub mod sobol;
pub mod study;
pub mod warp;
pub mod xorshift;

pub use distribution::{Distribution1D, ONE_MINUS_EPSILON};
pub use distribution2d::{CellDraw, Distribution2D};
pub use sampler::{PixelSampler, SampleState, Sampler, SamplerKind, Sequence};
pub use warp::Frame;
