//! Collocation solver (placeholder module, filled in by the collocation work).
