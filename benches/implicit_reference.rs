//! Benchmark (not a test) and reference check: the implicit path (HHT-alpha -1/3 with
//! exact contact on the compliance of its factor) against the explicit reference path on
//! the default brake, over the same span. Prints, every millisecond, each contact pair's
//! total normal force, friction ratio |sum f_t| / sum f_n and sticking fraction, and the
//! kinetic and strain energies, implicit / explicit, then the wall time of each path.
//!
//! Run with `cargo bench --bench implicit_reference` (span and implicit step in seconds
//! from GROAN_SPAN, default 0.01, and GROAN_STEP, default 5e-5).

use groan::contact::{NodeContact, State};
use groan::dynamics::explicit::Explicit;
use groan::dynamics::implicit::Implicit;
use groan::mesh::Point;
use std::time::Instant;

/// Per contact pair: total normal force (N), friction ratio, sticking fraction.
fn measures(states: &[Vec<NodeContact>]) -> Vec<(f64, f64, f64)> {
    states
        .iter()
        .map(|s| {
            let fn_sum: f64 = s.iter().map(|c| c.normal_force).sum();
            let ft: Point = s.iter().map(|c| c.friction_force).sum();
            let stick = s.iter().filter(|c| c.state == State::Stick).count() as f64 / s.len().max(1) as f64;
            (fn_sum, if fn_sum > 0.0 { ft.norm() / fn_sum } else { 0.0 }, stick)
        })
        .collect()
}

fn env(name: &str, default: f64) -> f64 {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn main() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let span = env("GROAN_SPAN", 0.01);
    let dt = env("GROAN_STEP", 5e-5);
    let c = groan::case::load(&root.join("cases/creep_groan_downhill.toml")).expect("default case");
    let m = groan::model::Model::build(&c).expect("model");
    let names: Vec<&str> = m.contacts.iter().map(|c| c.name.as_str()).collect();
    let t = Instant::now();
    let mut im = Implicit::new(&m, dt, -1.0 / 3.0).expect("implicit");
    let setup = t.elapsed().as_secs_f64();
    let mut samples = Vec::new();
    let (mut sweeps, mut build, mut solve, mut paired) = (0usize, 0.0, 0.0, 0usize);
    let t = Instant::now();
    while im.state.time < span - 1e-12 {
        im.step().unwrap();
        sweeps = sweeps.max(im.contact.sweeps.0);
        paired = paired.max(im.contact.timing.0);
        build += im.contact.timing.1;
        solve += im.contact.timing.2;
        if ((im.state.time / 1e-3).round() * 1e-3 - im.state.time).abs() < 0.5 * dt {
            samples.push((im.state.time, measures(&im.state.contact), im.state.energies));
        }
    }
    let wall = t.elapsed().as_secs_f64();
    let per = wall / im.state.steps as f64;
    println!(
        "implicit, HHT-alpha -1/3 at {dt:e} s: set-up {setup:.1} s; {} steps in {wall:.1} s ({per:.3} s a step: compliance matrix {:.3} s, sweeps {:.3} s, the rest {:.3} s); at most {paired} paired nodes, {sweeps} sweeps, {} compliance columns; numerical dissipation {:.3e} J of {:.3e} J external work; the paper's 2.2 s at this step: {:.0} min",
        im.state.steps,
        build / im.state.steps as f64,
        solve / im.state.steps as f64,
        per - (build + solve) / im.state.steps as f64,
        im.contact.compliance_columns(),
        im.state.energies.balance_error(),
        im.state.energies.external_work,
        2.2 / dt * per / 60.0
    );
    println!("per pair: normal force N, friction ratio, sticking fraction (implicit / explicit)");
    println!("pairs: {}", names.join(", "));
    let t = Instant::now();
    let mut ex = Explicit::new(&m, None).expect("explicit");
    let mut k = 0;
    let mut worst_force: f64 = 0.0;
    while ex.state.time < span - 1e-12 {
        ex.step().expect("explicit step");
        if k < samples.len() && ex.state.time >= samples[k].0 - 1e-12 {
            let e = measures(&ex.state.contact);
            let (time, i, ie) = &samples[k];
            let row: Vec<String> = i
                .iter()
                .zip(&e)
                .map(|(a, b)| format!("{:.1}/{:.1} {:.4}/{:.4} {:.2}/{:.2}", a.0, b.0, a.1, b.1, a.2, b.2))
                .collect();
            for (a, b) in i.iter().zip(&e) {
                if b.0 > 100.0 {
                    worst_force = worst_force.max((a.0 / b.0 - 1.0).abs());
                }
            }
            println!(
                "t {time:.4} s | {} | kinetic {:.3e}/{:.3e} J strain {:.3e}/{:.3e} J",
                row.join(" | "),
                ie.kinetic,
                ex.state.energies.kinetic,
                ie.strain,
                ex.state.energies.strain
            );
            k += 1;
        }
    }
    let wall_ex = t.elapsed().as_secs_f64();
    println!(
        "explicit at {:.3e} s: {} steps in {wall_ex:.1} s; largest difference of a pair's normal force (above 100 N): {:.2}%; implicit / explicit wall time {:.3}",
        ex.state.dt,
        ex.state.steps,
        100.0 * worst_force,
        (wall + setup) / wall_ex
    );
}
