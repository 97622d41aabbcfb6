//! bsdf (placeholder; see issues)
