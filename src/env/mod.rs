//! Environment maps: loading, mappings, lookups and luminance importance sampling (SPEC section 3).

pub mod mapping;

pub use mapping::Mapping;
