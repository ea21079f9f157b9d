//! What a regenerated figure is: panels to draw and the tables behind them, plus the claims it
//! checks. Plain data, so that any front end can draw and write it.

use crate::Claim;

/// A table of named numeric columns (the data behind a figure, written as CSV).
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// File stem, e.g. `fig3a_positions`.
    pub name: String,
    /// Column names.
    pub columns: Vec<String>,
    /// Rows, each as long as `columns`.
    pub rows: Vec<Vec<f64>>,
    /// Text columns: `(column, cells)` gives every row's cell of that column as text (a
    /// topology's name, or an empty cell where a value is missing), in place of its number.
    pub text: Vec<(usize, Vec<String>)>,
}

/// One line of a line plot.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates.
    pub y: Vec<f64>,
}

/// One panel of a figure.
#[derive(Debug, Clone, PartialEq)]
pub enum Panel {
    /// Lines on shared axes.
    Lines {
        /// Panel title.
        title: String,
        /// Axis labels.
        x_label: String,
        /// Axis labels.
        y_label: String,
        /// The lines.
        series: Vec<Series>,
        /// Shaded bands `[lo, hi]` along x, with a label (e.g. the static band).
        x_bands: Vec<(f64, f64, String)>,
        /// Vertical marker lines (e.g. normal-mode frequencies).
        x_marks: Vec<f64>,
        /// Logarithmic y axis.
        log_y: bool,
        /// Logarithmic x axis (drawn with a marker at every point).
        log_x: bool,
    },
    /// A heat map of `values[row][col]` over columns `x` and labelled rows.
    Heatmap {
        /// Panel title.
        title: String,
        /// Axis label of the columns.
        x_label: String,
        /// Axis label of the rows.
        y_label: String,
        /// Column coordinates.
        x: Vec<f64>,
        /// Column labels for a categorical axis (empty: numeric `x`).
        columns: Vec<String>,
        /// Row labels, bottom to top.
        rows: Vec<String>,
        /// Values, `rows × x`; NaN means "none" (drawn black).
        values: Vec<Vec<f64>>,
        /// Colour-bar label.
        value_label: String,
    },
}

/// A figure of the paper, regenerated.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// `fig3a`, `fig4c`, …
    pub id: String,
    /// A one-line title.
    pub title: String,
    /// The paper's caption in our words.
    pub caption: String,
    /// What matches the paper and what differs.
    pub comparison: String,
    /// The parameters used, as `(name, value)`.
    pub parameters: Vec<(String, String)>,
    /// Panels, drawn top to bottom.
    pub panels: Vec<Panel>,
    /// The data behind the panels.
    pub tables: Vec<Table>,
    /// Claims of the paper this figure checks.
    pub claims: Vec<Claim>,
}
