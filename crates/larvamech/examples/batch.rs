//! Runs 64 Fig. 4A bodies of increasing damping through the batched engine and prints how far
//! each travelled: `cargo run --release -p larvamech --example batch`.

use larvamech::batch::run_batch;
use larvamech::*;

#[path = "support/cli.rs"]
mod cli;
use cli::{Args, say};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    Args::new("batch", 0);
    let models: Vec<Model> = (0..64)
        .map(|k| {
            Model::new(ModelParams {
                friction: FrictionParams {
                    gamma_fb: 0.4,
                    ..FrictionParams::default()
                },
                zeta: 0.02 * k as f64,
                ..ModelParams::default()
            })
        })
        .collect::<Result<_, _>>()?;
    let mut x = vec![0.0; 11];
    x[10] = -2.0;
    let states: Vec<State> = models
        .iter()
        .map(|m| State::new(m, x.clone(), vec![0.0; 11]))
        .collect::<Result<_, _>>()?;
    let refs: Vec<&Model> = models.iter().collect();
    let controllers: Vec<&dyn Controller> = vec![&Passive; models.len()];
    let settings = RunSettings {
        t_end: 60.0,
        ..RunSettings::default()
    };
    for (m, r) in models
        .iter()
        .zip(run_batch(&refs, &controllers, &states, settings)?)
    {
        say!(
            "zeta = {:.2}: {} movements, centre of mass {:+.3}",
            m.zeta(),
            r.movements(),
            r.centre_of_mass_displacement
        );
    }
    Ok(())
}
