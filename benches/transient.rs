//! Benchmark (not a test): steps per second of the explicit integrator on the default
//! brake with its contact pairs (kinematic disc-lining, penalty backplate-piston,
//! backplate-finger, piston-bore) and the disc's spin frame, and of the explicit and
//! HHT-alpha implicit integrators on the same model without contact pairs (the implicit
//! path with contact is timed, against the explicit reference, by the
//! `implicit_reference` bench).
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
    let elements: usize = m.assembly.parts.iter().map(|p| p.elements.len()).sum();
    println!("default brake with contact: {} nodes, {elements} elements", m.assembly.node_count());
    let t = Instant::now();
    let mut ex = Explicit::new(&m, None).expect("explicit");
    println!("explicit: set-up {:.2} s, stable step {:.3e} s", t.elapsed().as_secs_f64(), ex.stable_dt);
    // past the pressure ramp's first steps, so that the linings touch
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
        2.2 / ex.state.dt / (steps as f64 / s) / 60.0
    );
    m.contacts.clear();
    println!("default brake without contact pairs: {} nodes, {elements} elements", m.assembly.node_count());
    let t = Instant::now();
    let mut ex = Explicit::new(&m, None).expect("explicit");
    println!(
        "explicit: set-up {:.2} s, {} reduced dofs, stable step {:.3e} s",
        t.elapsed().as_secs_f64(),
        ex.disc.dofs(),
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
        2.2 / ex.state.dt / (steps as f64 / s) / 60.0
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
        im.step().unwrap();
    }
    let s = t.elapsed().as_secs_f64();
    println!(
        "  {steps} steps in {s:.2} s: {:.1} steps/s; the paper's 2.2 s would take {:.1} min",
        steps as f64 / s,
        2.2 / dt / (steps as f64 / s) / 60.0
    );
}
