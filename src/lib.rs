//! embrace: a Monte Carlo path tracer for image-based lighting.
//!
//! The integrator and every sampler are ours; ray intersection goes through [`accel`], which hides
//! whether Intel Embree or the pure-Rust `obvhs` BVH answers the query.

pub mod accel;
pub mod auto;
pub mod bench;
pub mod bsdf;
pub mod checkpoint;
pub mod choice;
pub mod cli;
pub mod compare;
pub mod env;
pub mod error;
pub mod fastmath;
pub mod film;
pub mod integrator;
pub mod job;
pub mod light;
pub mod metrics;
pub mod partial;
pub mod plot;
pub mod sampling;
pub mod scene;
pub mod stop;

/// Linear Rec.709 RGB radiance or reflectance.
pub type Rgb = glam::Vec3;

/// Rec.709 luminance: Y = 0.2126 R + 0.7152 G + 0.0722 B.
pub fn luminance(c: Rgb) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}
