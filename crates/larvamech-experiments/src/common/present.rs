//! Turning numbers into what a figure shows: series, line panels, long tables, parameter rows,
//! offset displacement plots and energy heat maps.

use crate::{Panel, Series, Table};
use larvamech::Trajectory;

pub(crate) fn fmt_list(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x}"))
        .collect::<Vec<_>>()
        .join(", ")
}

pub(crate) fn param(name: &str, value: impl ToString) -> (String, String) {
    (name.to_string(), value.to_string())
}

pub(crate) fn lines(title: &str, x_label: &str, y_label: &str, series: Vec<Series>) -> Panel {
    Panel::Lines {
        title: title.into(),
        x_label: x_label.into(),
        y_label: y_label.into(),
        series,
        x_bands: vec![],
        x_marks: vec![],
        log_y: false,
        log_x: false,
    }
}

pub(crate) fn series(name: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Series {
    Series {
        name: name.into(),
        x,
        y,
    }
}

/// A table of series sharing one x column layout: `(series, x, y)` long format.
pub(crate) fn long_table(name: &str, x_name: &str, y_name: &str, all: &[Series]) -> Table {
    let mut rows = Vec::new();
    for (k, s) in all.iter().enumerate() {
        for (x, y) in s.x.iter().zip(&s.y) {
            rows.push(vec![k as f64, *x, *y]);
        }
    }
    Table {
        name: name.into(),
        columns: vec!["series".into(), x_name.into(), y_name.into()],
        rows,
        text: vec![],
    }
}

/// Every node's displacement against time, node `i` offset by `spacing·i`.
pub(crate) fn offset_displacements(tr: &Trajectory, label: &str, spacing: f64) -> Vec<Series> {
    (0..tr.nodes)
        .map(|i| {
            series(
                format!("{label} node {i}"),
                tr.t.clone(),
                (0..tr.len())
                    .map(|k| tr.x_at(k)[i] + spacing * i as f64)
                    .collect(),
            )
        })
        .collect()
}

/// Heat maps of each segment's elastic energy and each node's kinetic energy over a run, and
/// the tables behind them (`{id}_elastic`, `{id}_kinetic`), at most ~600 time columns.
pub(crate) fn energy_maps(tr: &Trajectory, id: &str) -> (Vec<Panel>, Vec<Table>) {
    let stride = (tr.len() / 600).max(1);
    let cols: Vec<usize> = (0..tr.len()).step_by(stride).collect();
    let t: Vec<f64> = cols.iter().map(|&k| tr.t[k]).collect();
    let u_rows: Vec<Vec<f64>> = (0..tr.segments)
        .map(|j| {
            cols.iter()
                .map(|&k| {
                    let x = tr.x_at(k);
                    let s = x[(j + 1) % tr.nodes] - x[j];
                    0.5 * s * s
                })
                .collect()
        })
        .collect();
    let k_rows: Vec<Vec<f64>> = (0..tr.nodes)
        .map(|i| cols.iter().map(|&k| 0.5 * tr.v_at(k)[i].powi(2)).collect())
        .collect();
    let table = |name: String, prefix: &str, rows: &[Vec<f64>]| Table {
        name,
        columns: std::iter::once("t".to_string())
            .chain((0..rows.len()).map(|i| format!("{prefix}{i}")))
            .collect(),
        rows: (0..t.len())
            .map(|c| {
                std::iter::once(t[c])
                    .chain(rows.iter().map(|r| r[c]))
                    .collect()
            })
            .collect(),
        text: vec![],
    };
    let tables = vec![
        table(format!("{id}_elastic"), "U", &u_rows),
        table(format!("{id}_kinetic"), "K", &k_rows),
    ];
    let heatmap = |title: &str, y_label: &str, values: Vec<Vec<f64>>, label: &str| Panel::Heatmap {
        title: title.into(),
        x_label: "time (t_c)".into(),
        y_label: y_label.into(),
        x: t.clone(),
        columns: vec![],
        rows: (0..values.len()).map(|r| r.to_string()).collect(),
        values,
        value_label: label.into(),
    };
    let panels = vec![
        heatmap("Elastic energy U_j", "segment", u_rows, "U"),
        heatmap("Kinetic energy K_i", "node", k_rows, "K"),
    ];
    (panels, tables)
}
