//! Helpers shared by the integration test binaries (each does `mod support;`): running the
//! real `tintlab` binary ([`cli`]), snapshots of a lab database's rows ([`lab`]), driving the
//! terminal app in tmux ([`tmux`]) and opening TUI sessions on a seeded demo lab ([`tui`]).
//! A binary uses what it needs; the rest is allowed to go unused.
#![allow(dead_code)]

pub mod cli;
pub mod lab;
pub mod tmux;
pub mod tui;
