//! The paper's experiments (Figs. 3–7 of Ross, Lagogiannis & Webb) as functions from parameters
//! to data, and the claims the paper makes, checked against that data.
//!
//! No I/O and no plotting: every figure is a [`Figure`] of [`Panel`]s (named series and heat
//! maps) plus the [`Table`]s behind it; front ends draw and write them. Sweeps run in parallel
//! with rayon and collect in input order, so results do not depend on the thread count.
//!
//! The crate's layout:
//!
//! * [`registry`](crate::registry) — the one list of figure ids and the functions that make
//!   them; the public entry points [`figure_ids`], [`Reproduction`] (figures that share their
//!   runs), [`run_figure`], [`run_figure_cancellable`] and [`all_figures`].
//! * `figures/` — one file per figure or figure family (`fig3.rs` … `fig7.rs`,
//!   `convergence.rs`): what each figure computes, the claims it checks and its prose.
//! * `common/` — what several figures share: building and running the paper's bodies
//!   (with cancellation), grids, measurements on trajectories and curves, tables and panels.
//! * [`Claim`], [`Figure`] and its parts, [`ReproduceParams`], [`Error`].

mod claim;
mod common;
mod error;
mod figure;
mod figures;
mod params;
mod readings;
mod registry;

pub use claim::Claim;
pub use error::Error;
pub use figure::{Figure, Panel, Series, Table};
pub use params::{Allowed, ReproduceParams};
pub use readings::{GainChoice, LINKS, LedgerNorm, NumList, ReadingVerdict, half_maximum_width};
pub use registry::{Reproduction, all_figures, figure_ids, run_figure, run_figure_cancellable};
