//! tintlab: the application crate. It holds the command line, the terminal UI and the glue
//! between the numerical core crates (`crates/optics`, ...) and the I/O crates (storage,
//! balance, sheets). Nothing numerical is implemented here.

pub mod bench;
pub mod cli;
pub mod clock;
pub mod config;
pub mod demo;
pub mod errors;
pub mod logging;
pub mod paths;
pub mod recipe_record;
pub mod shipped;
pub mod tui;
