//! Drawing a [`Figure`] of the experiments crate as SVG and PNG with plotters.
//!
//! Text is rendered with the DejaVu Sans font shipped in `assets/` (registered with plotters'
//! `ab_glyph` backend), so no system font library is needed.

use larvamech_experiments::{Figure, Panel};
use miette::{Result, miette};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const PANEL_HEIGHT: u32 = 380;
const WIDTH: u32 = 960;

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is compiled in; failing to parse it is a build defect, caught by the tests.
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .unwrap_or_else(|_| panic!("the bundled font does not parse"));
    });
}

/// Draws `fig` into `svg` and `png`.
pub fn draw(fig: &Figure, svg: &Path, png: &Path) -> Result<()> {
    register_font();
    let height = PANEL_HEIGHT * fig.panels.len().max(1) as u32;
    {
        let root = SVGBackend::new(svg, (WIDTH, height)).into_drawing_area();
        paint(fig, &root).map_err(|e| miette!("drawing {}: {e}", svg.display()))?;
        root.present()
            .map_err(|e| miette!("writing {}: {e}", svg.display()))?;
    }
    {
        let root = BitMapBackend::new(png, (WIDTH, height)).into_drawing_area();
        paint(fig, &root).map_err(|e| miette!("drawing {}: {e}", png.display()))?;
        root.present()
            .map_err(|e| miette!("writing {}: {e}", png.display()))?;
    }
    Ok(())
}

type DrawResult<DB> =
    std::result::Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn paint<DB: DrawingBackend>(fig: &Figure, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let areas = root.split_evenly((fig.panels.len().max(1), 1));
    for (panel, area) in fig.panels.iter().zip(&areas) {
        match panel {
            Panel::Lines { .. } => lines(panel, area)?,
            Panel::Heatmap { .. } => heatmap(panel, area)?,
        }
    }
    Ok(())
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 {
        return (lo - 0.5, hi + 0.5);
    }
    let pad = 0.04 * (hi - lo);
    (lo - pad, hi + pad)
}

fn lines<DB: DrawingBackend>(panel: &Panel, area: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
    let Panel::Lines {
        title,
        x_label,
        y_label,
        series,
        x_bands,
        x_marks,
        log_y,
        log_x,
    } = panel
    else {
        return Ok(());
    };
    // A log axis is drawn as log10 of the positive values.
    let transform = |y: f64| {
        if *log_y {
            if y > 0.0 { y.log10() } else { f64::NAN }
        } else {
            y
        }
    };
    let transform_x = |x: f64| {
        if *log_x {
            if x > 0.0 { x.log10() } else { f64::NAN }
        } else {
            x
        }
    };
    let (x0, x1) = range(
        series
            .iter()
            .flat_map(|s| s.x.iter().map(|&x| transform_x(x)))
            .chain(
                x_bands
                    .iter()
                    .flat_map(|b| [transform_x(b.0), transform_x(b.1)]),
            ),
    );
    let (y0, y1) = range(
        series
            .iter()
            .flat_map(|s| s.y.iter().map(|&y| transform(y))),
    );
    let y_desc = if *log_y {
        format!("log10 {y_label}")
    } else {
        y_label.clone()
    };
    let x_desc = if *log_x {
        format!("log10 {x_label}")
    } else {
        x_label.clone()
    };
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(38)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(x_desc.as_str())
        .y_desc(y_desc.as_str())
        .label_style(("sans-serif", 13))
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    for (k, (lo, hi, label)) in x_bands.iter().enumerate() {
        let colour = Palette99::pick(k).mix(0.18);
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(transform_x(*lo), y0), (transform_x(*hi), y1)],
                colour.filled(),
            )))?
            .label(label.clone())
            .legend(move |(x, y)| {
                Rectangle::new(
                    [(x, y - 5), (x + 14, y + 5)],
                    Palette99::pick(k).mix(0.3).filled(),
                )
            });
    }
    for &m in x_marks {
        let m = transform_x(m);
        chart.draw_series(DashedLineSeries::new(
            [(m, y0), (m, y1)],
            4,
            4,
            BLACK.mix(0.35).stroke_width(1),
        ))?;
    }
    let legend = series.len() <= 8;
    for (k, s) in series.iter().enumerate() {
        let colour = Palette99::pick(k).to_rgba();
        let points: Vec<(f64, f64)> =
            s.x.iter()
                .zip(&s.y)
                .map(|(&x, &y)| (transform_x(x), transform(y)))
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect();
        if *log_x {
            // Discrete data (a convergence study): mark every point.
            chart.draw_series(points.iter().map(|&p| Circle::new(p, 3, colour.filled())))?;
        }
        let drawn = chart.draw_series(LineSeries::new(points, colour.stroke_width(2)))?;
        if legend {
            drawn.label(s.name.clone()).legend(move |(x, y)| {
                PathElement::new([(x, y), (x + 18, y)], colour.stroke_width(2))
            });
        }
    }
    if legend || !x_bands.is_empty() {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .label_font(("sans-serif", 12))
            .position(legend_position(
                series,
                &transform_x,
                &transform,
                (x0, x1),
                (y0, y1),
                series.len() + x_bands.len(),
            ))
            .draw()?;
    }
    Ok(())
}

/// The legend corner (or side) that hides the fewest data points: each candidate box is about
/// 45% of the width and one line per entry high, in the panel's own coordinates.
fn legend_position(
    series: &[larvamech_experiments::Series],
    tx: &dyn Fn(f64) -> f64,
    ty: &dyn Fn(f64) -> f64,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    entries: usize,
) -> SeriesLabelPosition {
    let height = (0.075 * entries as f64).min(0.9);
    let (w, h) = (0.45, height);
    let candidates = [
        (SeriesLabelPosition::UpperRight, 1.0 - w, 1.0 - h),
        (SeriesLabelPosition::UpperLeft, 0.0, 1.0 - h),
        (SeriesLabelPosition::LowerRight, 1.0 - w, 0.0),
        (SeriesLabelPosition::LowerLeft, 0.0, 0.0),
        (SeriesLabelPosition::MiddleRight, 1.0 - w, 0.5 - h / 2.0),
        (SeriesLabelPosition::MiddleLeft, 0.0, 0.5 - h / 2.0),
    ];
    let points: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.x.iter().zip(&s.y))
        .map(|(&x, &y)| ((tx(x) - x0) / (x1 - x0), (ty(y) - y0) / (y1 - y0)))
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    // Lines between samples count too: sample each segment at a few points.
    let mut probes = points.clone();
    for s in series {
        let p: Vec<(f64, f64)> =
            s.x.iter()
                .zip(&s.y)
                .map(|(&x, &y)| ((tx(x) - x0) / (x1 - x0), (ty(y) - y0) / (y1 - y0)))
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect();
        for pair in p.windows(2) {
            for k in 1..8 {
                let f = k as f64 / 8.0;
                probes.push((
                    pair[0].0 + f * (pair[1].0 - pair[0].0),
                    pair[0].1 + f * (pair[1].1 - pair[0].1),
                ));
            }
        }
    }
    candidates
        .into_iter()
        .min_by_key(|&(_, bx, by)| {
            probes
                .iter()
                .filter(|(x, y)| *x >= bx && *x <= bx + w && *y >= by && *y <= by + h)
                .count()
        })
        .map(|(p, _, _)| p)
        .unwrap_or(SeriesLabelPosition::UpperRight)
}

fn heatmap<DB: DrawingBackend>(panel: &Panel, area: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
    let Panel::Heatmap {
        title,
        x_label,
        y_label,
        x,
        columns,
        rows,
        values,
        value_label,
    } = panel
    else {
        return Ok(());
    };
    let (vmin, vmax) = values
        .iter()
        .flatten()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let (vmin, vmax) = if !vmin.is_finite() {
        (0.0, 1.0)
    } else if vmax - vmin <= 1e-12 * vmax.abs().max(1e-300) {
        (vmin - 0.5, vmax + 0.5)
    } else {
        (vmin, vmax)
    };
    let categorical = x.len() <= 12;
    let (plot_area, bar_area) = area.split_horizontally(WIDTH - 120);
    // Cell edges: midpoints between coordinates.
    let edges: Vec<f64> = if categorical {
        (0..=x.len()).map(|k| k as f64 - 0.5).collect()
    } else {
        let mut e = vec![x[0]];
        e.extend(x.windows(2).map(|w| 0.5 * (w[0] + w[1])));
        e.push(*x.last().unwrap_or(&1.0));
        e
    };
    // Room for the longest row label (about 7 px a character at 13 px), and a label on every
    // `stride`-th column only where the column labels would otherwise overlap.
    let chars = |l: &[String]| l.iter().map(|s| s.chars().count()).max().unwrap_or(0) as u32;
    let y_area = (chars(rows) * 7 + 34).clamp(50, 300);
    let plot_width = (WIDTH - 120).saturating_sub(y_area + 24).max(1);
    let column_width = plot_width / (columns.len() as u32).max(1);
    let stride = (chars(columns) * 7 + 10)
        .div_ceil(column_width.max(1))
        .max(1) as usize;
    let mut chart = ChartBuilder::on(&plot_area)
        .caption(format!("{title} ({value_label})"), ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(38)
        .y_label_area_size(y_area)
        .build_cartesian_2d(
            edges[0]..*edges.last().unwrap_or(&1.0),
            -0.5..rows.len() as f64 - 0.5,
        )?;
    let row_labels = rows.clone();
    let column_labels = columns.clone();
    let x_formatter = move |v: &f64| {
        if column_labels.is_empty() {
            format!("{v}")
        } else {
            let k = v.round();
            if (v - k).abs() < 1e-6 && k >= 0.0 && (k as usize).is_multiple_of(stride) {
                column_labels.get(k as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        }
    };
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(if columns.is_empty() {
            10
        } else {
            columns.len()
        })
        .x_label_formatter(&x_formatter)
        .x_desc(x_label.as_str())
        .y_desc(y_label.as_str())
        .y_labels(rows.len())
        .y_label_formatter(&|y| {
            let k = y.round();
            if (y - k).abs() < 1e-6 && k >= 0.0 {
                row_labels.get(k as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .label_style(("sans-serif", 13))
        .draw()?;
    let colour = |v: f64| {
        if v.is_finite() {
            viridis((v - vmin) / (vmax - vmin))
        } else {
            RGBColor(0, 0, 0)
        }
    };
    chart.draw_series(values.iter().enumerate().flat_map(|(r, row)| {
        let edges = &edges;
        row.iter().enumerate().map(move |(c, &v)| {
            Rectangle::new(
                [(edges[c], r as f64 - 0.5), (edges[c + 1], r as f64 + 0.5)],
                colour(v).filled(),
            )
        })
    }))?;
    if categorical {
        chart.draw_series(values.iter().enumerate().flat_map(|(r, row)| {
            row.iter().enumerate().map(move |(c, &v)| {
                let text = if v.is_finite() {
                    format!("{v:.3}")
                } else {
                    "none".to_string()
                };
                let style = TextStyle::from(("sans-serif", 14).into_font()).color(
                    if v.is_finite() && v > 0.5 * (vmin + vmax) {
                        &BLACK
                    } else {
                        &WHITE
                    },
                );
                Text::new(text, (c as f64 - 0.2, r as f64), style)
            })
        }))?;
    }
    // Colour bar.
    let mut bar = ChartBuilder::on(&bar_area)
        .margin_top(40)
        .margin_bottom(50)
        .margin_right(8)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, vmin..vmax)?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(5)
        .label_style(("sans-serif", 11))
        .draw()?;
    let steps = 64;
    bar.draw_series((0..steps).map(|k| {
        let a = vmin + (vmax - vmin) * k as f64 / steps as f64;
        let b = vmin + (vmax - vmin) * (k + 1) as f64 / steps as f64;
        Rectangle::new([(0.0, a), (1.0, b)], colour(0.5 * (a + b)).filled())
    }))?;
    Ok(())
}

/// The viridis colour map, interpolated between nine of its stops; `t` is clamped into [0, 1].
fn viridis(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (STOPS.len() - 1) as f64;
    let k = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - k as f64;
    let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}
