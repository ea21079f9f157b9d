//! What several figures share, so that a new figure is one file that composes these:
//!
//! * `run` — [`Ctx`] (the parameters and the cancellation flag every figure is given) and the
//!   cancellable drivers `simulate`, `run_one` and `run_many` (the batched engine where it
//!   applies);
//! * `build` — friction, body layouts, run settings, the Fig. 4A start, grids;
//! * `feedback` — the positive-feedback body of Figs. 6–7 and its energy change ΔE;
//! * `resonance` — the driven body of Fig. 5, its mean drive power and normal-mode frequencies;
//! * `measure` — measurements on trajectories and curves (episodes, continuous locomotion,
//!   peaks and widths, roots);
//! * `present` — series, panels and tables.

mod build;
mod feedback;
mod measure;
mod present;
mod resonance;
mod run;

pub(crate) use build::{body, friction, head_compressed, linspace, settings};
pub(crate) use feedback::{FeedbackCase, delta_e, feedback_run};
pub(crate) use measure::{continuous, episode_starts, first_root, fwhm, peaks};
pub(crate) use present::{
    energy_maps, fmt_list, lines, long_table, offset_displacements, param, series,
};
pub(crate) use resonance::{FIG5_ZETAS, mode_frequencies, power_curves};
pub(crate) use run::{Ctx, Memo, run_many, run_one, simulate};
