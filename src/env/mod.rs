//! env (placeholder; see issues)
