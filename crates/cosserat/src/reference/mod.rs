//! Analytic references (placeholder module, filled in by the reference work).
