//! The one list of figures: each id and the function that makes it, in the paper's order.
//!
//! Adding a figure is one file under `figures/` (a `pub(crate) fn(&Ctx) -> Result<Figure, Error>`)
//! and one line in [`FIGURES`].

use crate::common::{Ctx, Memo};
use crate::figures::{convergence, fig3, fig4, fig5, fig5c, fig6, fig6b, fig7, fig7c};
use crate::{Error, Figure, ReproduceParams};
use std::sync::atomic::AtomicBool;

/// Makes one figure from the parameters, stopping early with [`Error::Cancelled`] when asked.
pub(crate) type FigureFn = fn(&Ctx<'_>) -> Result<Figure, Error>;

/// Every figure, in the paper's order.
const FIGURES: &[(&str, FigureFn)] = &[
    ("fig3a", fig3::fig3a),
    ("fig3b", fig3::fig3b),
    ("fig3c", fig3::fig3c),
    ("fig4a", fig4::fig4a),
    ("fig4b", fig4::fig4b),
    ("fig4c", fig4::fig4c),
    ("fig5a", fig5::fig5a),
    ("fig5b", fig5::fig5b),
    ("fig5c", fig5c::fig5c),
    ("fig6", fig6::fig6),
    ("fig6b", fig6b::fig6b),
    ("fig7a", fig7::fig7a),
    ("fig7b", fig7::fig7b),
    ("fig7c", fig7c::fig7c),
    ("convergence", convergence::convergence),
];

/// The ids of every figure, in order.
pub fn figure_ids() -> Vec<&'static str> {
    FIGURES.iter().map(|(id, _)| *id).collect()
}

/// One reproduction: the figures regenerated through it share the runs they have in common
/// (Figs. 5B and 5C; 6, 7A and 7C; the readings of each claim), so regenerating every figure
/// through one `Reproduction` computes each run once. Dropping it frees what it remembered.
#[derive(Default)]
pub struct Reproduction {
    memo: Memo,
}

impl Reproduction {
    /// A reproduction that has computed nothing yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Regenerates one figure, checking `cancel` throughout: once it is set (from a signal
    /// handler, another thread, a web request), the computation stops within about a second and
    /// returns [`Error::Cancelled`]. A bad parameter is [`Error::Param`], an unknown id
    /// [`Error::UnknownFigure`]; the parameters are validated before any work starts.
    pub fn run_figure(
        &self,
        id: &str,
        p: &ReproduceParams,
        cancel: &AtomicBool,
    ) -> Result<Figure, Error> {
        let f = FIGURES
            .iter()
            .find(|(name, _)| *name == id)
            .map(|(_, f)| f)
            .ok_or_else(|| Error::UnknownFigure {
                id: id.to_string(),
                known: figure_ids().join(", "),
            })?;
        p.validate()?;
        let ctx = Ctx::new(p, cancel, &self.memo);
        ctx.check()?;
        // The figure, then each of its claims under every reading that matters for it.
        crate::readings::with_readings(*f, &ctx)
    }
}

/// Regenerates one figure on its own (nothing shared with other calls):
/// [`Error::UnknownFigure`] for an unknown id, [`Error::Param`] for a parameter that is not
/// allowed (checked before any work starts).
pub fn run_figure(id: &str, p: &ReproduceParams) -> Result<Figure, Error> {
    run_figure_cancellable(id, p, &AtomicBool::new(false))
}

/// Regenerates one figure on its own, checking `cancel` throughout (see
/// [`Reproduction::run_figure`]).
pub fn run_figure_cancellable(
    id: &str,
    p: &ReproduceParams,
    cancel: &AtomicBool,
) -> Result<Figure, Error> {
    Reproduction::new().run_figure(id, p, cancel)
}

/// Regenerates every figure, in order, through one [`Reproduction`].
pub fn all_figures(p: &ReproduceParams) -> Result<Vec<Figure>, Error> {
    let r = Reproduction::new();
    let cancel = AtomicBool::new(false);
    figure_ids()
        .into_iter()
        .map(|id| r.run_figure(id, p, &cancel))
        .collect()
}
