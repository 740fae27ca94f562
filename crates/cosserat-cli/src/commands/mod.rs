//! One module per subcommand: validated arguments in, library calls, rendered output out.

pub mod batch;
pub mod bench;
pub mod bench_cold;
pub mod bench_tdcr;
pub mod ctr;
pub mod demo;
pub mod solve;
pub mod tdcr;
