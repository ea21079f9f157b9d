//! Why a figure could not be made.

use larvamech::ParamError;

/// Why a figure could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter of the reproduction, or a model, state or run built from it, is not allowed.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// No figure has this id.
    #[error("unknown figure `{id}`: expected one of {known}")]
    UnknownFigure {
        /// The id asked for.
        id: String,
        /// The known ids, comma-separated.
        known: String,
    },
    /// The caller asked the computation to stop (e.g. Ctrl-C); nothing was made.
    #[error("cancelled")]
    Cancelled,
}
