//! One module per subcommand: validated arguments in, library calls, rendered output out.

pub mod batch;
pub mod bench;
pub mod bench_cold;
pub mod bench_tdcr;
pub mod ctr;
pub mod ctr_servo;
pub mod demo;
pub mod robot_args;
pub mod solve;
pub mod tdcr;
