//! One module per subcommand: validated arguments in, library calls, rendered output out.

pub mod batch;
pub mod bench;
pub mod ctr;
pub mod demo;
pub mod solve;
