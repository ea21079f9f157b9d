//! Every claim under every reading, and the sensitivity figures (fig5c, fig6b, fig7c), on
//! reduced grids.

use larvamech_experiments::{NumList, ReproduceParams, Table, run_figure};

fn table<'a>(fig: &'a larvamech_experiments::Figure, name: &str) -> &'a Table {
    fig.tables
        .iter()
        .find(|t| t.name == name)
        .unwrap_or_else(|| panic!("{} has no table {name}", fig.id))
}

fn column(t: &Table, name: &str) -> usize {
    t.columns
        .iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("{} has no column {name}", t.name))
}

/// The text of column `c` of row `r`, or the number.
fn text(t: &Table, r: usize, c: usize) -> String {
    match t.text.iter().find(|(col, _)| *col == c) {
        Some((_, cells)) => cells[r].clone(),
        None => t.rows[r][c].to_string(),
    }
}

fn small() -> ReproduceParams {
    ReproduceParams {
        fig7_root_step: 0.05,
        fig7c_d: NumList(vec![0.1]),
        fig7c_gamma_fb: NumList(vec![0.4]),
        link: larvamech::Topology::Rigid,
        fig7c_compressions: NumList(vec![2.0]),
        fig7c_windows: NumList(vec![20.0, 30.0]),
        fig7_window: 30.0,
        ..ReproduceParams::default()
    }
}

#[test]
fn fig7c_row_under_fig7a_reading_is_fig7a_root() {
    let p = small();
    // Fig. 7A at window 30 runs each gain straight to 30; Fig. 7C reads window 30 on the way
    // on from window 20. Each `run_figure` is a reproduction of its own (nothing shared), so
    // each route computes its own.
    let a = run_figure("fig7a", &p).unwrap();
    let c = run_figure("fig7c", &p).unwrap();
    let roots = table(&a, "fig7a_roots");
    let root_a = roots
        .rows
        .iter()
        .find(|r| r[0] == 0.1)
        .expect("the d = 0.1 row")[1];
    let t = table(&c, "fig7c_roots");
    let (topo, win, beta) = (
        column(t, "topology"),
        column(t, "window"),
        column(t, "beta_zero"),
    );
    let row = (0..t.rows.len())
        .find(|&r| text(t, r, topo) == "rigid" && t.rows[r][win] == 30.0)
        .expect("the rigid, window 30 row");
    assert!(root_a.is_finite(), "Fig. 7A has a root under its reading");
    assert_eq!(t.rows[row][beta].to_bits(), root_a.to_bits());
}

#[test]
fn every_claim_carries_its_readings_and_the_default_among_them() {
    let p = ReproduceParams {
        fig4_t_end: 20.0,
        link: larvamech::Topology::Rigid,
        ..ReproduceParams::default()
    };
    let fig = run_figure("fig4a", &p).unwrap();
    for c in &fig.claims {
        assert_eq!(c.readings.len(), 4 * 2 * 3, "{}", c.id);
        let default = c
            .readings
            .iter()
            .find(|r| {
                r.reading
                    == vec![
                        ("link".to_string(), "rigid".to_string()),
                        ("gamma_fb".to_string(), "0.4".to_string()),
                        ("compression".to_string(), "2".to_string()),
                    ]
            })
            .expect("the default reading is one of them");
        assert_eq!(default.holds, c.holds);
        assert_eq!(default.measured, c.measured);
    }
}

#[test]
fn the_rigid_link_keeps_tail_and_head_velocities_equal_in_figs_4a_and_6() {
    let p = ReproduceParams {
        fig4_t_end: 20.0,
        link: larvamech::Topology::Rigid,
        ..ReproduceParams::default()
    };
    for (id, name) in [("fig4a", "fig4a_runs"), ("fig6", "fig6_runs")] {
        let fig = run_figure(id, &p).unwrap();
        let t = table(&fig, name);
        let gap = column(t, "max_tail_head_velocity_gap");
        let rigid_rows: Vec<usize> = match t.columns.iter().position(|c| c == "topology") {
            Some(topo) => (0..t.rows.len())
                .filter(|&r| text(t, r, topo) == "rigid")
                .collect(),
            // Fig. 6's runs are all of the reading's link, rigid by default.
            None => (0..t.rows.len()).collect(),
        };
        assert!(!rigid_rows.is_empty());
        for r in rigid_rows {
            assert_eq!(t.rows[r][gap], 0.0, "{id} row {r}");
        }
    }
}

#[test]
fn friction_broadens_the_lowest_peak_less_as_the_drive_grows() {
    let p = ReproduceParams {
        fig5_cycles: 40.0,
        fig5_dt: 1e-2,
        fig5c_points: 41,
        ..ReproduceParams::default()
    };
    let fig = run_figure("fig5c", &p).unwrap();
    let t = table(&fig, "fig5c_widths");
    let (topo, amp, ratio) = (
        column(t, "topology"),
        column(t, "amplitude"),
        column(t, "ratio"),
    );
    for link in ["rigid", "ring"] {
        let rows: Vec<(f64, f64)> = (0..t.rows.len())
            .filter(|&r| text(t, r, topo) == link)
            .map(|r| (t.rows[r][amp], t.rows[r][ratio]))
            .collect();
        assert_eq!(rows.len(), 5, "{link}");
        // Where the drive moves the body against friction at all, the broadening falls with F
        // towards none. (At F = 1 the rigid pair, twice the friction of one node, is barely
        // moved: it has no peak with friction, and its ratio is empty.)
        let defined: Vec<&(f64, f64)> = rows.iter().filter(|r| r.1.is_finite()).collect();
        assert!(defined.len() >= 4, "{link}: {rows:?}");
        assert!(
            defined.windows(2).all(|w| w[1].1 < w[0].1),
            "{link}: {rows:?}"
        );
        assert!(
            defined.iter().all(|r| r.1 > 1.0),
            "{link}: friction always broadens: {rows:?}"
        );
    }
}

#[test]
fn the_smallest_sustaining_gain_falls_as_the_start_compression_grows() {
    // The default grid (the test build is optimised: a few seconds): shorter runs or a coarser
    // gain grid move the thresholds by a grid step and can break the order.
    let p = ReproduceParams::default();
    let fig = run_figure("fig6b", &p).unwrap();
    let t = table(&fig, "fig6b_thresholds");
    let (topo, c, beta) = (
        column(t, "topology"),
        column(t, "compression"),
        column(t, "beta_min"),
    );
    for link in ["rigid", "ring", "ring-passive-link", "open"] {
        let rows: Vec<(f64, f64)> = (0..t.rows.len())
            .filter(|&r| text(t, r, topo) == link)
            .map(|r| (t.rows[r][c], t.rows[r][beta]))
            .collect();
        assert_eq!(rows.len(), 5, "{link}");
        assert!(rows.iter().all(|r| r.1.is_finite()), "{link}: {rows:?}");
        assert!(rows.windows(2).all(|w| w[0].0 < w[1].0), "{link}: {rows:?}");
        let falls = rows.windows(2).all(|w| w[1].1 <= w[0].1);
        if link == "ring-passive-link" {
            // Measured, not assumed: without its muscle the spring link needs a little more gain
            // from c = 1.35 than from c = 1.2 (0.085 and 0.08 on the default grid); overall the
            // threshold still falls from the smallest to the largest start.
            assert!(!falls && rows[4].1 < rows[0].1, "{link}: {rows:?}");
        } else {
            assert!(falls, "{link}: {rows:?}");
        }
    }
}
