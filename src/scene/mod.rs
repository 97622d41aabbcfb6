//! scene (placeholder; see issues)
