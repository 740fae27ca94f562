//! Shooting solver (placeholder module, filled in by the shooting work).
