//! film (placeholder; see issues)
