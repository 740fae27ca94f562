//! Resolved-rate servoing (placeholder, filled below).
