//! sampling (placeholder; see issues)
