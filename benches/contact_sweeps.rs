//! Benchmark (not a test): the implicit step's friction problem on pad-like grids of
//! 484 to 2,916 nodes (the default mesh pairs about 480 nodes, the fine mesh 2,844), its
//! block Gauss-Seidel sweeps on one thread and split over two, with the wall time a sweep
//! and a check that both give the same bits; then the wall time of the diagnostics a step
//! may add on the solution: its weakening ratio (the sliding nodes) and bound (every
//! pressed node), each beside a sweep's.
//!
//! Run with `cargo bench --bench contact_sweeps` (GROAN_SIDES: grid sides, default
//! 22,38,54).

use groan::contact::compliance::{solve_on, Constraint};
use groan::contact::friction::FrictionLaw;
use groan::contact::newton::{weakening_bound, weakening_ratio};
use groan::contact::settings::ContactSettings;
use groan::contact::State;
use groan::mesh::Point;
use nalgebra::Matrix3;
use std::time::Instant;

/// A side x side grid of nodes 2 mm apart with a smooth (exponential) compliance kernel,
/// pressed 1 um into contact with a tilt that lifts one edge and dragged by a motion that
/// grows across it: part sticks, part slips, an edge separates.
fn pad(side: usize) -> (Vec<Constraint>, Vec<Matrix3<f64>>) {
    let xs: Vec<(f64, f64)> =
        (0..side * side).map(|i| (0.002 * (i % side) as f64, 0.002 * (i / side) as f64)).collect();
    let width = 0.002 * side as f64;
    let law = FrictionLaw::Exponential { static_coefficient: 0.3283, dynamic_coefficient: 0.2925, decay: 81.3 };
    let cs = xs
        .iter()
        .map(|&(x, _)| Constraint {
            terms: Vec::new(),
            normal: Point::z(),
            free_motion: Point::new(2e-7 * x / width, 0.5e-7, -1e-6 + 1.5e-6 * x / width),
            applied: Point::new(0.0, 0.0, 1.0),
            law: Some(law.into()),
            compliance: 0.0,
            stretch: Point::zeros(),
            end_velocity: None,
        })
        .collect();
    let n = xs.len();
    let mut h = vec![Matrix3::zeros(); n * n];
    for k in 0..n {
        for l in 0..n {
            let r = ((xs[k].0 - xs[l].0).powi(2) + (xs[k].1 - xs[l].1).powi(2)).sqrt();
            let w = 1e-8 * (-r / 0.02).exp();
            h[k * n + l] = Matrix3::new(w, 0.0, 0.1 * w, 0.0, w, 0.0, 0.1 * w, 0.0, 1.5 * w);
        }
    }
    (cs, h)
}

fn main() {
    let sides: Vec<usize> = std::env::var("GROAN_SIDES")
        .ok()
        .map(|v| v.split(',').filter_map(|s| s.trim().parse().ok()).collect())
        .unwrap_or(vec![22, 38, 54]);
    for side in sides {
        let (cs, h) = pad(side);
        let n = cs.len();
        let mut runs = Vec::new();
        for split in [false, true] {
            let t = Instant::now();
            let s = solve_on(&cs, &h, 5e-5, split, &ContactSettings::default());
            let wall = t.elapsed().as_secs_f64();
            runs.push((wall, s));
        }
        let (one, two) = (&runs[0], &runs[1]);
        let same = one.1.forces == two.1.forces && one.1.sweeps == two.1.sweeps;
        println!(
            "{n} nodes (H {:.0} MB): {} sweeps; one thread {:.2} ms a sweep, two {:.2} ms ({:.2}x); same bits: {same}",
            (n * n * 72) as f64 / 1e6,
            one.1.sweeps,
            1e3 * one.0 / one.1.sweeps as f64,
            1e3 * two.0 / two.1.sweeps as f64,
            one.0 / two.0
        );
        assert!(same, "the split sweeps must give the same bits");
        let sweep = one.0 / one.1.sweeps as f64;
        let t = Instant::now();
        let ratio = weakening_ratio(&cs, &h, &one.1, 5e-5);
        let ratio_wall = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let bound = weakening_bound(&cs, &h, &one.1, 5e-5);
        let bound_wall = t.elapsed().as_secs_f64();
        println!(
            "    {} sliding, {} pressed: weakening ratio {ratio:.3} in {:.2} ms ({:.1} sweeps), bound {bound:.3} in {:.2} ms ({:.1} sweeps)",
            one.1.states.iter().filter(|s| s.state == State::Slip).count(),
            one.1.states.iter().filter(|s| s.state != State::Separated).count(),
            1e3 * ratio_wall,
            ratio_wall / sweep,
            1e3 * bound_wall,
            bound_wall / sweep
        );
    }
}
