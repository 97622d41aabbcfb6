//! integrator (placeholder; see issues)
