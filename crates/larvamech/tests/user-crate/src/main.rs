//! A user of larvamech, outside its workspace.

use larvamech::{Controller, Model, ModelParams, RunSettings, Simulation, State, Termination};

/// A delayed reflex of the user's own: each muscle pulls in proportion to how fast its segment
/// was shortening `delay` time units ago. The memory is a ring buffer of past strain rates, one
/// row per step of the delay, plus the write position.
struct DelayedReflex {
    gain: f64,
    rows: usize,
}

impl DelayedReflex {
    fn segments(&self, memory: &[f64]) -> usize {
        (memory.len() - 1) / self.rows
    }
}

impl Controller for DelayedReflex {
    fn memory_len(&self, model: &Model) -> usize {
        self.rows * model.segments().len() + 1
    }

    fn tensions(&self, _: &Model, _: f64, _: &[f64], _: &[f64], memory: &[f64], u: &mut [f64]) {
        // The oldest row is the one about to be overwritten.
        let s = self.segments(memory);
        let row = memory[memory.len() - 1] as usize;
        for (j, uj) in u.iter_mut().enumerate() {
            *uj = -self.gain * memory[row * s + j];
        }
    }

    fn advance(&self, model: &Model, _: f64, _: f64, _: &[f64], v: &[f64], memory: &mut [f64]) {
        let s = self.segments(memory);
        let last = memory.len() - 1;
        let row = memory[last] as usize;
        for (j, seg) in model.segments().iter().enumerate() {
            memory[row * s + j] = v[seg.head] - v[seg.tail];
        }
        memory[last] = ((row + 1) % self.rows) as f64;
    }
}

/// What a front end keeps: an owned run.
struct App {
    simulation: Simulation<'static>,
}

fn main() {
    let params: ModelParams = serde_json::from_str(
        r#"{ "body": { "nodes": 11, "topology": "rigid" },
             "friction": { "gamma": 0.9, "gamma_fb": 0.4, "gamma_ks": 0.1 },
             "muscle_limit": 0.1 }"#,
    )
    .expect("model parameters");
    let settings: RunSettings =
        serde_json::from_str(r#"{ "scheme": "symplectic", "dt": 0.001, "t_end": 60 }"#)
            .expect("run settings");
    let model = Model::new(params).expect("valid model");
    let mut x = vec![0.0; 11];
    x[0] = -2.0;
    x[10] = -2.0;
    let initial = State::new(&model, x, vec![0.0; 11]).expect("valid state");
    let reflex = DelayedReflex {
        gain: 0.2,
        rows: 50,
    };
    let mut app = App {
        simulation: Simulation::owning(model, Box::new(reflex), initial, settings)
            .expect("valid run"),
    };
    let mut t = 0.0;
    while !app.simulation.is_finished() {
        t += 5.0;
        app.simulation.advance_to(t);
    }
    assert_eq!(app.simulation.termination(), Some(&Termination::Completed));
    let steps = app.simulation.tally().steps;
    let memory = app.simulation.state().memory.clone();
    let result = app.simulation.finish();
    // The write position went round once per step taken: the memory was advanced once a step.
    assert_eq!(memory[memory.len() - 1] as u64, steps % 50);
    println!(
        "{}",
        serde_json::json!({
            "steps": steps,
            "movements": result.movements(),
            "displacement": result.centre_of_mass_displacement,
            "termination": result.termination,
        })
    );
}
