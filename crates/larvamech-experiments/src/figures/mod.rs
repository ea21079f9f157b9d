//! One file per figure or figure family of the paper (docs/model.md §6), each a
//! `pub(crate) fn(&Ctx) -> Result<Figure, Error>` per figure id, registered in
//! `crate::registry`. Inside a file: what is computed, the claims checked against it, and the
//! figure's panels, tables and prose, in that order where they separate cheaply.
//!
//! * `fig3` — one segment boundary (3A, 3B, 3C);
//! * `fig4` — the passive whole body (4A, 4B, 4C);
//! * `fig5` — resonance (5A, 5B); `fig5c` — the Fig. 5B claim under every drive amplitude;
//! * `fig6` — locomotion under positive feedback; `fig6b` — the smallest sustaining gain by
//!   link and start;
//! * `fig7` — the energy balance of positive feedback (7A, 7B); `fig7c` — the ΔE = 0 gain
//!   under every reading;
//! * `convergence` — the fixed-step schemes against the exact solution.

pub(crate) mod convergence;
pub(crate) mod fig3;
pub(crate) mod fig4;
pub(crate) mod fig5;
pub(crate) mod fig5c;
pub(crate) mod fig6;
pub(crate) mod fig6b;
pub(crate) mod fig7;
pub(crate) mod fig7c;
