//! `larvamech modes`: normal modes of a body (docs/model.md §5).

use crate::say;
use larvamech::{BodyParams, Model, ModelParams, Topology, normal_modes};
use miette::{Result, miette};
use std::process::ExitCode;

/// Normal modes are found from the dense stiffness matrix: memory N² and time N³.
const MAX_MODE_NODES: usize = 2000;

/// Prints the modes of an `nodes`-node body as JSON or as a table.
pub fn modes(nodes: usize, topology: Topology, pinned: Vec<usize>, json: bool) -> Result<ExitCode> {
    if nodes > MAX_MODE_NODES {
        return Err(miette!(
            "--nodes = {nodes} is not allowed: normal modes are computed from the dense N×N stiffness matrix, so at most {MAX_MODE_NODES} nodes"
        ));
    }
    let model = Model::new(ModelParams {
        body: BodyParams {
            nodes,
            topology,
            pinned,
        },
        ..ModelParams::default()
    })
    .map_err(|e| {
        let flag = e.to_string().replacen("body.nodes", "--nodes", 1).replacen(
            "body.pinned",
            "--pinned",
            1,
        );
        miette!("{flag}")
    })?;
    let modes = normal_modes(&model);
    if json {
        let doc = serde_json::json!({ "omega": modes.omega, "shapes": modes.shapes });
        say!("{doc}")?;
        return Ok(ExitCode::SUCCESS);
    }
    say!("normal modes of a {nodes}-node {topology} body (frequencies in units of 1/t_c)")?;
    let mut header = format!("{:>4} {:>10} {:>10} |", "k", "omega", "period");
    for i in 0..nodes {
        header += &format!(" {:>6}", format!("x{i}"));
    }
    say!("{header}")?;
    for (k, (w, shape)) in modes.omega.iter().zip(&modes.shapes).enumerate() {
        let period = if *w > 0.0 {
            format!("{:10.4}", std::f64::consts::TAU / w)
        } else {
            format!("{:>10}", "inf")
        };
        let mut row = format!("{k:>4} {w:10.6} {period} |");
        for v in shape {
            row += &format!(" {v:6.3}");
        }
        say!("{row}")?;
    }
    Ok(ExitCode::SUCCESS)
}
