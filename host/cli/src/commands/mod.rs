//! One file per subcommand: its arguments and what it does.

pub mod controller;
pub mod demo;
pub mod eval;
pub mod generate;
pub mod host;
pub mod import_maskplanner;
pub mod infer;
pub mod replay;
pub mod scenario;
pub mod segment;
pub mod simulate;
pub mod transfer;
pub mod workpiece;
