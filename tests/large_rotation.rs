//! Large rotation: a free ring turns through 1 rad without strain, its nodes on their
//! circles (the spin frame), and a block sticks and slips on a turning ring as on a belt.

mod common;

use groan::case;
use groan::dynamics::explicit::Explicit;
use groan::mesh::Point;
use groan::model::Model;

fn rig(name: &str) -> Model {
    let c = case::load(&common::root().join("cases/verification").join(name)).expect("rig loads");
    Model::build(&c).expect("rig builds")
}

/// Spins the free ring at `omega` about z through `angle`; returns the largest
/// equivalent strain sqrt(2 U / (E V)) of the strain energy U, the worst distance of a node from its exactly turned position
/// relative to the outer radius, the relative change of the kinetic energy and the
/// ring's mean angle at the end.
fn spin(model: &Model, omega: f64, angle: f64) -> (f64, f64, f64, f64) {
    let mut ex = Explicit::new(model, None).unwrap();
    ex.set_initial_velocity(|x| Point::new(-omega * x.y, omega * x.x, 0.0));
    ex.step().unwrap();
    let ke0 = ex.state.energies.kinetic;
    let mut worst_strain: f64 = 0.0;
    while ex.state.time < angle / omega {
        ex.step().unwrap();
        // E = 1.25e11 Pa, V = pi (0.1^2 - 0.04^2) 0.01 m^3
        let (e, v) = (1.25e11, std::f64::consts::PI * (0.01 - 0.0016) * 0.01);
        worst_strain = worst_strain.max((2.0 * ex.state.energies.strain.abs() / (e * v)).sqrt());
    }
    let phi = omega * ex.state.time;
    let (c, s) = (phi.cos(), phi.sin());
    let x0 = &model.assembly.parts[0].nodes;
    let worst_place = ex
        .disc
        .positions(&ex.state.q)
        .iter()
        .zip(x0)
        .map(|(x, p)| (x - Point::new(c * p.x - s * p.y, s * p.x + c * p.y, p.z)).norm() / 0.1)
        .fold(0.0, f64::max);
    let ke_change = (ex.state.energies.kinetic / ke0 - 1.0).abs();
    let mean_angle = ex.disc.kinematics.spin_angles(&ex.state.q)[0].unwrap_or(f64::NAN);
    (worst_strain, worst_place, ke_change, mean_angle - phi)
}

#[test]
fn a_free_ring_turns_through_one_radian_without_strain() {
    let m = rig("free_spin.toml");
    let (strain, place, ke, angle_error) = spin(&m, 50.0, 1.0);
    eprintln!(
        "equivalent strain {strain:.2e}; node off its turned place {place:.2e} of the radius; kinetic energy change {ke:.2e}; mean angle error {angle_error:.2e} rad"
    );
    // round-off: u^T K u of a turned ring (|u| ~ 0.1 m, K ~ 1e9 N/m) sums terms of 1e8 J
    // that cancel to about 1e-16 of each: an equivalent strain of order 1e-8; a turn read
    // as strain would be of order 1 - cos(1) = 0.46
    assert!(strain < 1e-6, "equivalent strain {strain:e}");
    assert!(place < 1e-9, "a node left its circle by {place:e} of the radius");
    assert!(ke < 1e-9, "kinetic energy changed by {ke:e}");
    assert!(angle_error.abs() < 1e-9, "mean angle off by {angle_error:e} rad");
}

#[test]
fn without_the_spin_axis_the_nodes_leave_their_circles() {
    let mut m = rig("free_spin.toml");
    m.spin_axes[0] = None;
    let (strain, place, _, _) = spin(&m, 50.0, 1.0);
    eprintln!("without a spin frame: equivalent strain {strain:.2e}, node off its place {place:.3} of the radius");
    assert!(place > 0.3, "small-displacement nodes run along their tangents");
}

#[test]
fn a_block_sticks_and_slips_on_a_turning_ring_as_on_a_belt() {
    use groan::contact::State;
    let m = rig("friction_oscillator_on_disc.toml");
    let mut ex = Explicit::new(&m, m.solver.time_step).unwrap();
    let x_dof = ex.disc.reference_dof(&m, "holder", 0).unwrap();
    let (stick_exact, slip_exact, amp_exact, x_mean) = common::oscillator_cycle();
    let mut samples: Vec<(f64, bool, f64)> = Vec::new();
    let mut worst: f64 = 0.0;
    while ex.state.time < m.solver.end_time {
        ex.step().unwrap();
        // the block as a whole is held while any of its nodes sticks: the nodes at the
        // outer radius carry more of the tangential load (the ring's speed grows with
        // the radius, so the held block turns with it) and let go first
        let held = ex.state.contact[0].iter().any(|c| c.state == State::Stick);
        samples.push((ex.state.time - ex.state.dt, held, ex.disc.full_value(&ex.state.q, x_dof)));
        let e = ex.state.energies;
        if ex.state.time > 0.05 {
            worst = worst.max((e.balance_error() / e.external_work).abs());
        }
    }
    let turned = ex.disc.kinematics.spin_angles(&ex.state.q)[0].unwrap();
    let settled: Vec<&(f64, bool, f64)> = samples.iter().filter(|s| s.0 > 0.15).collect();
    let states: Vec<(f64, bool)> = samples.iter().map(|s| (s.0, s.1)).collect();
    let (sticks, slips) = common::stick_slip_intervals(&states, 0.15, 1e-3);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (stick, slip) = (mean(&sticks), mean(&slips));
    let x_min = settled.iter().map(|s| s.2).fold(f64::INFINITY, f64::min);
    let amp = x_mean - x_min;
    eprintln!(
        "ring turned {turned:.3} rad; stick {:.3} vs {:.3} ms; slip {:.3} vs {:.3} ms; amplitude {:.4} vs {:.4} mm ({} sticks, {} slips); energy balance {:.3}%",
        1e3 * stick,
        1e3 * stick_exact,
        1e3 * slip,
        1e3 * slip_exact,
        1e3 * amp,
        1e3 * amp_exact,
        sticks.len(),
        slips.len(),
        100.0 * worst
    );
    assert!(turned < -0.25, "the ring turns through a large angle");
    assert!(sticks.len() >= 3 && slips.len() >= 3, "too few cycles");
    assert!((stick / stick_exact - 1.0).abs() < 0.02, "stick time");
    assert!((slip / slip_exact - 1.0).abs() < 0.02, "slip time");
    assert!((amp / amp_exact - 1.0).abs() < 0.02, "amplitude");
    assert!(worst < 0.01, "energy balance");
}
