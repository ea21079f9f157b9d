//! A claim of the paper and what the model says of it.

/// A claim of the paper and what the model says of it.
///
/// Built with [`Claim::new`] and extended with builder methods, so that a claim can carry more
/// (its key numbers, the readings under which it holds) without touching every
/// figure that makes one: the struct is `#[non_exhaustive]`.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Claim {
    /// Short identifier, e.g. `static_band`.
    pub id: String,
    /// The paper's claim, in our words.
    pub statement: String,
    /// What was measured, with the numbers.
    pub measured: String,
    /// Whether the model confirms the claim under the default reading.
    pub holds: bool,
    /// The key numbers behind `measured` and `holds`, by name, unrounded (in the order given).
    pub values: Vec<(String, f64)>,
    /// The claim under every reading that matters for it (docs/model.md §6), filled in by the
    /// registry once the figure is made.
    pub readings: Vec<crate::ReadingVerdict>,
}

impl Claim {
    /// A claim with its verdict and what was measured, and no key numbers yet.
    pub fn new(
        id: impl Into<String>,
        statement: impl Into<String>,
        measured: impl Into<String>,
        holds: bool,
    ) -> Self {
        Claim {
            id: id.into(),
            statement: statement.into(),
            measured: measured.into(),
            holds,
            values: Vec::new(),
            readings: Vec::new(),
        }
    }

    /// Adds a key number, e.g. `("root_d_inf", 0.05495)`.
    pub fn with_value(mut self, name: impl Into<String>, value: f64) -> Self {
        self.values.push((name.into(), value));
        self
    }

    /// The key number `name`, if the claim has one.
    pub fn value(&self, name: &str) -> Option<f64> {
        self.values.iter().find(|(n, _)| n == name).map(|v| v.1)
    }
}
