//! Benchmark (not a test): steps per second of the explicit and implicit integrators on
//! the default brake's mesh. Contact is not yet in these integrators for surface pairs,
//! so the model's contact pairs are dropped here (the parts stay joined by their ties,
//! couplings, springs and bushings); the numbers measure the linear system's cost.
//!
//! Run with `cargo bench --bench transient`.

use groan::case;
use groan::dynamics::explicit::Explicit;
use groan::dynamics::implicit::Implicit;
use groan::model::Model;
use std::time::Instant;

fn main() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let c = case::load(&root.join("cases/creep_groan_downhill.toml")).expect("default case");
    let mut m = Model::build(&c).expect("model");
    m.contacts.clear();
    let elements: usize = m.assembly.parts.iter().map(|p| p.elements.len()).sum();
    println!("default brake without contact pairs: {} nodes, {elements} elements", m.assembly.node_count());
    let t = Instant::now();
    let mut ex = Explicit::new(&m, None).expect("explicit");
    println!(
        "explicit: set-up {:.2} s, {} reduced dofs, stable step {:.3e} s",
        t.elapsed().as_secs_f64(),
        ex.dofs(),
        ex.stable_dt
    );
    let steps = 2000;
    let t = Instant::now();
    for _ in 0..steps {
        ex.step().expect("step");
    }
    let s = t.elapsed().as_secs_f64();
    println!(
        "  {steps} steps in {s:.2} s: {:.0} steps/s, {:.2e} element updates/s; the paper's 2.2 s at this step would take {:.0} min",
        steps as f64 / s,
        elements as f64 * steps as f64 / s,
        2.2 / ex.dt / (steps as f64 / s) / 60.0
    );
    let dt = 2.0e-5;
    let t = Instant::now();
    let mut im = Implicit::new(&m, dt, -0.05).expect("implicit");
    println!(
        "implicit HHT-alpha (alpha -0.05, dt {dt:e} s): set-up and factorisation {:.2} s",
        t.elapsed().as_secs_f64()
    );
    let steps = 200;
    let t = Instant::now();
    for _ in 0..steps {
        im.step();
    }
    let s = t.elapsed().as_secs_f64();
    println!(
        "  {steps} steps in {s:.2} s: {:.1} steps/s; the paper's 2.2 s would take {:.1} min",
        steps as f64 / s,
        2.2 / dt / (steps as f64 / s) / 60.0
    );
}
