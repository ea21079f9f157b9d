//! The command-line front end of larvamech as a library: the config file and its validation
//! ([`config`]), the sweep expansion and row computation ([`sweep_cmd`]), result files
//! ([`output`]), signals ([`signal`]), the explorer's server (`serve`, feature `serve`) and the subcommands the `larvamech` binary dispatches to.
//!
//! It exists so that other front ends (the Python package) reuse the config format, its error
//! messages and the sweep engine instead of re-implementing them.

pub mod config;
mod excerpt;
pub mod modes_cmd;
pub mod output;
#[cfg(feature = "files")]
pub mod parquet_out;
#[cfg(feature = "files")]
pub mod plot;
#[cfg(feature = "files")]
mod readings_view;
#[cfg(feature = "files")]
pub mod reproduce_cmd;
pub mod run_cmd;
#[cfg(feature = "serve")]
pub mod serve;
pub mod signal;
pub mod stdout;
pub mod sweep_cmd;
mod sweep_identity;
