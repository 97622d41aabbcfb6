//! accel (placeholder; see issues)
