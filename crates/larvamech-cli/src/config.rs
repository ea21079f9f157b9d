//! The TOML config of `larvamech run`: its format, its defaults, and its resolution into the
//! library's validated nouns (model, controller, initial state, run settings).
//!
//! Unknown keys are errors (`deny_unknown_fields`), never ignored. Range checks are the
//! library's; this module only maps each library [`Field`] back to where it sits in the file, so
//! that the error points at the value.

use larvamech::{
    BodyParams, Controller, DimensionalParams, Drive, Field, FrictionParams, Model, ModelParams,
    ParamError, Passive, PositiveFeedback, RunSettings, State,
};
use miette::{Diagnostic, NamedSource, SourceSpan};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The longest a parser's message may be when shown: TOML's messages quote the offending value,
/// which a hostile file can make megabytes long.
const MESSAGE_MAX: usize = 400;

/// A whole config file. Every table is optional; omitted values take the defaults of the
/// paper's Fig. 4A case (docs/model.md §6).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// `[body]`: node count, topology (default `rigid`, the paper's text) and pinned nodes.
    #[serde(default)]
    pub body: BodyParams,
    /// `[friction]` (nondimensional; exclusive with `[dimensional]`)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<FrictionParams>,
    /// `[damping]` (nondimensional; exclusive with `[dimensional]`)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<DampingConfig>,
    /// `[dimensional]`: physical parameters, reduced to `ζ, γ, γ_fb, γ_ks, d` (docs/model.md §2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dimensional: Option<DimensionalParams>,
    /// `[initial]`
    #[serde(default)]
    pub initial: InitialConfig,
    /// `[control]`
    #[serde(default)]
    pub control: ControlConfig,
    /// `[[drive]]`, zero or more.
    #[serde(default, rename = "drive", skip_serializing_if = "Vec::is_empty")]
    pub drives: Vec<Drive>,
    /// `[run]`: scheme, time step, duration, recording and stopping.
    #[serde(default)]
    pub run: RunSettings,
}

/// `[damping]`
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct DampingConfig {
    /// `ζ` (default 0).
    pub zeta: f64,
}

/// `[initial]`
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct InitialConfig {
    /// Displacements (default zeros).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub x: Option<Vec<f64>>,
    /// Velocities (default zeros).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub v: Option<Vec<f64>>,
}

/// Which controller drives the muscles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ControlKind {
    /// No muscle activity.
    #[default]
    None,
    /// Positive feedback of strain rate, `u = clamp(-β ṡ, 0, d)`.
    Feedback,
}

/// `[control]`
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ControlConfig {
    /// `none` (default) or `feedback`.
    pub kind: ControlKind,
    /// Feedback gain `β` (required with `feedback`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub beta: Option<f64>,
    /// Muscle limit `d` (omit, or `inf`, for no saturation).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub d: Option<f64>,
}

/// A config turned into the library's validated nouns.
pub struct Resolved {
    /// The config as resolved, with every default written out (echoed into `summary.json`).
    pub config: Config,
    /// The body.
    pub model: Model,
    /// The controller.
    pub controller: Box<dyn Controller>,
    /// The initial state.
    pub initial: State,
    /// How to run.
    pub settings: RunSettings,
}

/// A config that cannot be used, pointing into the file where it can.
#[derive(Debug, thiserror::Error, Diagnostic)]
#[error("{message}")]
pub struct ConfigError {
    message: String,
    #[source_code]
    source_code: NamedSource<String>,
    #[label("{label}")]
    span: Option<SourceSpan>,
    label: String,
    #[help]
    help: Option<String>,
    /// The offending key's config path (`friction.gamma`, `drive[0].omega`), where known.
    field: Option<String>,
    /// The message without the file and position in front (what `larvamech serve` returns).
    reason: String,
}

// Read by `larvamech serve` only.
#[cfg_attr(not(feature = "serve"), allow(dead_code))]
impl ConfigError {
    /// The offending key's config path, where known.
    pub fn field(&self) -> Option<&str> {
        self.field.as_deref()
    }
    /// The message without the file name and position in front.
    pub fn reason(&self) -> &str {
        &self.reason
    }
}

impl Config {
    /// Reads and parses `path`. Unknown keys, wrong types and TOML syntax errors are reported
    /// with the line and column.
    pub fn load(path: &Path) -> miette::Result<(Config, String)> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| miette::miette!("cannot read the config file {}: {e}", path.display()))?;
        let config = toml::from_str::<Config>(&text).map_err(|e| {
            let (line, col) = e.span().map(|s| line_col(&text, s.start)).unwrap_or((1, 1));
            let excerpt = crate::excerpt::source(
                &path.display().to_string(),
                &text,
                e.span().map(SourceSpan::from),
            );
            ConfigError {
                message: format!(
                    "{}:{line}:{col}: {}",
                    path.display(),
                    crate::excerpt::shorten(e.message().trim_end(), MESSAGE_MAX)
                ),
                span: excerpt.1,
                label: "here".into(),
                source_code: excerpt.0,
                help: Some("see examples/ for commented configs".into()),
                field: None,
                reason: crate::excerpt::shorten(e.message().trim_end(), MESSAGE_MAX),
            }
        })?;
        Ok((config, text))
    }

    /// Builds the model, controller, initial state and settings, validating every value.
    pub fn resolve(mut self, path: &Path, text: &str) -> miette::Result<Resolved> {
        let fail = |e: ParamError| locate(path, text, &e);
        self.check_combinations()
            .map_err(|(path_in_file, message, help)| {
                let (source_code, span) = crate::excerpt::source(
                    &path.display().to_string(),
                    text,
                    span_of(text, &path_in_file),
                );
                ConfigError {
                    span,
                    message: format!("{}: {message}", path.display()),
                    label: "here".into(),
                    source_code,
                    help: Some(help),
                    field: Some(dotted(&path_in_file)),
                    reason: message,
                }
            })?;

        let (friction, zeta, muscle_limit) = match &self.dimensional {
            Some(dim) => {
                let nd = dim.to_nondimensional().map_err(fail)?;
                (nd.friction, nd.zeta, nd.muscle_limit)
            }
            None => {
                let f = *self.friction.get_or_insert_with(FrictionParams::default);
                let z = self.damping.get_or_insert_with(DampingConfig::default).zeta;
                (f, z, self.control.d.unwrap_or(f64::INFINITY))
            }
        };
        let model = Model::new(ModelParams {
            body: self.body.clone(),
            friction,
            zeta,
            muscle_limit,
            drives: self.drives.clone(),
        })
        .map_err(fail)?;

        let n = model.nodes();
        let x = self.initial.x.get_or_insert_with(|| vec![0.0; n]).clone();
        let v = self.initial.v.get_or_insert_with(|| vec![0.0; n]).clone();
        let initial = State::new(&model, x, v).map_err(fail)?;

        let controller: Box<dyn Controller> = match self.control.kind {
            ControlKind::None => Box::new(Passive),
            ControlKind::Feedback => Box::new(
                PositiveFeedback::new(self.control.beta.unwrap_or(f64::NAN)).map_err(fail)?,
            ),
        };
        let settings = self.run;
        settings.validate().map_err(fail)?;
        Ok(Resolved {
            config: self,
            model,
            controller,
            initial,
            settings,
        })
    }

    /// Combinations of keys that make no sense together: (key path, message, help).
    fn check_combinations(&self) -> Result<(), (Vec<Key>, String, String)> {
        use Key::Name as K;
        if self.dimensional.is_some() {
            for (table, present) in [
                ("friction", self.friction.is_some()),
                ("damping", self.damping.is_some()),
            ] {
                if present {
                    return Err((
                        vec![K(table.into())],
                        format!("[{table}] and [dimensional] are both given"),
                        "give either the nondimensional tables or [dimensional], not both".into(),
                    ));
                }
            }
            if self.control.d.is_some() {
                return Err((
                    vec![K("control".into()), K("d".into())],
                    "control.d and [dimensional] are both given".into(),
                    "with [dimensional], give the muscle force limit as dimensional.d".into(),
                ));
            }
        }
        match self.control.kind {
            ControlKind::Feedback if self.control.beta.is_none() => Err((
                vec![K("control".into()), K("kind".into())],
                "control.kind = \"feedback\" needs a gain: control.beta is missing".into(),
                "add e.g. `beta = 0.105` to [control]".into(),
            )),
            ControlKind::None if self.control.beta.is_some() => Err((
                vec![K("control".into()), K("beta".into())],
                "control.beta is given but control.kind is \"none\", so it would be ignored".into(),
                "set `kind = \"feedback\"` in [control], or remove beta".into(),
            )),
            _ if self.run.stop_at_rest && !self.drives.is_empty() => Err((
                vec![K("run".into()), K("stop_at_rest".into())],
                "run.stop_at_rest = true cannot be used with [[drive]]: a driven body does not stay at rest".into(),
                "remove stop_at_rest, or the drives".into(),
            )),
            _ => Ok(()),
        }
    }
}

/// One step of a path into the TOML document.
#[derive(Debug, Clone)]
enum Key {
    Name(String),
    Index(usize),
}

/// Where a library field lives in the file.
fn key_path(field: &Field) -> Vec<Key> {
    use Key::{Index as I, Name as K};
    let k = |s: &str| K(s.to_string());
    let with_index = |table: &str, key: &str, i: &Option<usize>| {
        let mut p = vec![k(table), k(key)];
        p.extend(i.map(I));
        p
    };
    match field {
        Field::Nodes => vec![k("body"), k("nodes")],
        Field::Pinned(i) => with_index("body", "pinned", i),
        Field::Gamma => vec![k("friction"), k("gamma")],
        Field::GammaFb => vec![k("friction"), k("gamma_fb")],
        Field::GammaKs => vec![k("friction"), k("gamma_ks")],
        Field::Zeta => vec![k("damping"), k("zeta")],
        Field::MuscleLimit => vec![k("control"), k("d")],
        Field::Beta => vec![k("control"), k("beta")],
        Field::Drive { index, field } => vec![k("drive"), I(*index), k(field)],
        Field::InitialX(i) => with_index("initial", "x", i),
        Field::InitialV(i) => with_index("initial", "v", i),
        Field::Dt => vec![k("run"), k("dt")],
        Field::TEnd => vec![k("run"), k("t_end")],
        Field::RecordEvery => vec![k("run"), k("record_every")],
        Field::Scheme => vec![k("run"), k("scheme")],
        Field::MaxEvents => vec![k("run"), k("max_events")],
        Field::Dimensional(name) => vec![k("dimensional"), k(name)],
        Field::Other(name) => name.split('.').map(k).collect(),
        // A field of a later library version: its dotted name is its path.
        other => other
            .to_string()
            .split('.')
            .map(|s| Key::Name(s.into()))
            .collect(),
    }
}

/// The span of the deepest part of `path` present in the document.
fn span_of(text: &str, path: &[Key]) -> Option<SourceSpan> {
    let doc = toml::de::DeTable::parse(text).ok()?;
    let root = toml::de::DeValue::Table(doc.into_inner());
    let mut node = &root;
    let mut span = None;
    for key in path {
        let next = match key {
            Key::Name(name) => node.get(name.as_str()),
            Key::Index(i) => node.get(*i),
        };
        match next {
            Some(value) => {
                span = Some(SourceSpan::from(value.span()));
                node = value.get_ref();
            }
            None => break,
        }
    }
    span
}

fn locate(path: &Path, text: &str, e: &ParamError) -> miette::Report {
    let span = span_of(text, &key_path(&e.field));
    let at = span.map(|s| {
        let (line, col) = line_col(text, s.offset());
        format!(":{line}:{col}")
    });
    let (source_code, span) = crate::excerpt::source(&path.display().to_string(), text, span);
    ConfigError {
        message: format!("{}{}: {e}", path.display(), at.unwrap_or_default()),
        span,
        label: e.allowed.clone(),
        source_code,
        help: None,
        field: Some(e.field.to_string()),
        reason: e.to_string(),
    }
    .into()
}

/// A key path written as in messages: `control.kind`, `drive[0]`.
fn dotted(path: &[Key]) -> String {
    let mut out = String::new();
    for key in path {
        match key {
            Key::Name(name) if out.is_empty() => out.push_str(name),
            Key::Name(name) => {
                out.push('.');
                out.push_str(name);
            }
            Key::Index(i) => out.push_str(&format!("[{i}]")),
        }
    }
    out
}

/// 1-based line and column of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rfind('\n')
        .map_or(before.len(), |nl| before.len() - nl - 1)
        + 1;
    (line, col)
}
