//! Transient verification rigs with known answers, each driven by a case under
//! cases/verification/.

mod common;

use groan::case;
use groan::dynamics::explicit::Explicit;
use groan::dynamics::implicit::Implicit;
use groan::dynamics::run::Stepper;
use groan::model::Model;
use groan::reduced::transient::ReducedTransient;
use groan::reduced::ReductionSettings;

fn rig(name: &str) -> Model {
    let c = case::load(&common::root().join("cases/verification").join(name)).expect("rig loads");
    Model::build(&c).expect("rig builds")
}

/// The implicit integrator's step on the rigs, s, and its alpha.
const IMPLICIT_STEP: f64 = 1e-4;
const ALPHA: f64 = -1.0 / 3.0;

/// Both integrators on a rig, by name: central differences at the case's step cap, and
/// HHT-alpha at [`IMPLICIT_STEP`].
fn integrators(m: &Model) -> Vec<(&'static str, Box<dyn Stepper>)> {
    vec![
        ("explicit", Box::new(Explicit::new(m, m.solver.time_step).unwrap())),
        ("implicit", Box::new(Implicit::new(m, IMPLICIT_STEP, ALPHA).unwrap())),
        ("reduced", Box::new(reduced(m, IMPLICIT_STEP))),
    ]
}

/// The reduced path on a rig at step `dt` (s), at the default cutoff, not cached.
fn reduced(m: &Model, dt: f64) -> ReducedTransient {
    ReducedTransient::new(m, dt, &ReductionSettings::default(), None).unwrap().0
}

/// The time of the reported state: the explicit state's velocities, energies and contact
/// are those of the step just closed, one step before its displacements.
fn sample_time(method: &str, it: &dyn Stepper) -> f64 {
    let st = it.state();
    if method == "explicit" {
        st.time - st.dt
    } else {
        st.time
    }
}

/// A full dof's displacement in the integrator's state, m or rad (observed: see
/// [`Stepper::observe`]).
fn dof(it: &dyn Stepper, d: usize) -> f64 {
    it.discretised().full_value(&it.state().q, d)
}

#[test]
fn torsional_chain_rings_at_its_frequency_and_decay() {
    let m = rig("torsional_chain.toml");
    for (method, mut it) in integrators(&m) {
        torsional_chain(&m, method, it.as_mut());
    }
}

fn torsional_chain(m: &Model, method: &str, ex: &mut dyn Stepper) {
    let d = ex.discretised().reference_dof(m, "D", 5).unwrap();
    let a = ex.discretised().reference_dof(m, "A", 5).unwrap();
    ex.observe(&[a, d]);
    let (k, j, c) = (100.0f64, 0.01f64, 0.02f64);
    let wn = (k / j).sqrt();
    let zeta = c / (2.0 * (k * j).sqrt());
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    let mut t = Vec::new();
    let mut phi = Vec::new();
    let mut worst_balance: f64 = 0.0;
    while ex.state().time < m.solver.end_time {
        ex.advance().unwrap();
        t.push(sample_time(method, ex));
        phi.push(dof(ex, a) - dof(ex, d));
        let e = ex.state().energies;
        // after the drive's 1 ms ramp (the account lags by M v a dt / 2 while it
        // accelerates)
        if ex.state().time > 0.005 {
            worst_balance = worst_balance.max((e.balance_error() / e.external_work).abs());
        }
    }
    // zero crossings after the 1 ms ramp
    let mut crossings = Vec::new();
    for i in 1..phi.len() {
        if t[i] > 0.002 && phi[i - 1].signum() != phi[i].signum() {
            let s = phi[i - 1] / (phi[i - 1] - phi[i]);
            crossings.push(t[i - 1] + s * (t[i] - t[i - 1]));
        }
    }
    let half = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let f = 1.0 / (2.0 * half);
    let f_exact = wd / (2.0 * std::f64::consts::PI);
    eprintln!("{method}: frequency {f:.5} Hz vs {f_exact:.5} Hz");
    assert!((f / f_exact - 1.0).abs() < 2e-3, "{method}: frequency {f} vs {f_exact}");
    // decay: peaks of |phi| between crossings
    let mut peaks = Vec::new();
    for w in crossings.windows(2) {
        let p =
            t.iter().zip(&phi).filter(|(ti, _)| **ti > w[0] && **ti < w[1]).map(|(_, p)| p.abs()).fold(0.0, f64::max);
        peaks.push((0.5 * (w[0] + w[1]), p));
    }
    let (t0, p0) = peaks[1];
    let (t1, p1) = peaks[peaks.len() - 2];
    let decay = (p0 / p1).ln() / (t1 - t0);
    eprintln!("{method}: decay rate {decay:.5} 1/s vs zeta omega_n = {:.5} 1/s", zeta * wn);
    assert!((decay / (zeta * wn) - 1.0).abs() < 0.03, "{method}: decay {decay} vs {}", zeta * wn);
    // amplitude v0 / omega_d
    let amp = peaks[0].1 * (zeta * wn * peaks[0].0).exp();
    assert!((amp * wd / 1.0 - 1.0).abs() < 0.03, "{method}: amplitude {amp}");
    eprintln!("{method}: largest energy balance error: {:.4}% of the external work", 100.0 * worst_balance);
    assert!(worst_balance < 0.01, "{method}: energy balance error {worst_balance}");
}

#[test]
fn the_rig_mode_agrees_with_the_modal_solver() {
    let m = rig("torsional_chain.toml");
    let modes = groan::modal::problem::model_modes(&m, 1, groan::fem::element::Formulation::Condensed).unwrap();
    let f = 100.0 / (2.0 * std::f64::consts::PI);
    assert!((modes[0].frequency_hz / f - 1.0).abs() < 1e-9, "{}", modes[0].frequency_hz);
}

#[test]
fn suddenly_loaded_cantilever_swings_about_its_static_deflection() {
    let m = rig("cantilever_step.toml");
    let mut ex = Explicit::new(&m, m.solver.time_step).unwrap();
    assert!(ex.stable_dt > 1e-7 && ex.stable_dt < 1e-5, "stable step {}", ex.stable_dt);
    let tip_node = match m.probes[0].1 {
        groan::model::PointRef::Node(n) => n,
        _ => unreachable!(),
    };
    let dof = 3 * tip_node + 2;
    let static_u = ex.disc.static_solution(0.0).unwrap();
    let w_static = ex.disc.full_value(&static_u, dof);
    assert!(w_static < 0.0, "pressure on the top pushes the tip down");
    let mut w = Vec::new();
    let mut worst: f64 = 0.0;
    while ex.state.time < m.solver.end_time {
        ex.step().unwrap();
        w.push((ex.state.time - ex.state.dt, ex.disc.full_value(&ex.state.q, dof)));
        let e = ex.state.energies;
        // from a tenth of the first period on (the account starts with the load's jump)
        if ex.state.time > 0.00048 {
            worst = worst.max((e.balance_error() / e.external_work).abs());
        }
    }
    let min = w.iter().map(|x| x.1).fold(f64::INFINITY, f64::min);
    let mean = w.iter().map(|x| x.1).sum::<f64>() / w.len() as f64;
    eprintln!(
        "static {w_static:.4e} m, mean {mean:.4e} m, extreme {min:.4e} m; {} steps of {:.3e} s",
        ex.state.steps, ex.state.dt
    );
    assert!((mean / w_static - 1.0).abs() < 0.03, "mean {mean} vs static {w_static}");
    assert!((min / (2.0 * w_static) - 1.0).abs() < 0.05, "extreme {min} vs twice static");
    // the first extreme comes half a first-mode period after the load
    let first =
        (1..w.len() - 1).find(|&i| w[i].1 < 1.5 * w_static && w[i + 1].1 > w[i].1 && w[i - 1].1 > w[i].1).unwrap();
    let t_min = w[first].0;
    let modes = groan::modal::problem::model_modes(&m, 1, groan::fem::element::Formulation::Condensed).unwrap();
    let period = 1.0 / modes[0].frequency_hz;
    eprintln!("first extreme at {t_min:.5} s; half the first-mode period {:.5} s", 0.5 * period);
    assert!((t_min / (0.5 * period) - 1.0).abs() < 0.05, "extreme at {t_min} vs {}", 0.5 * period);
    eprintln!("largest energy balance error {:.4}%", 100.0 * worst);
    assert!(worst < 0.01, "energy balance error {worst}");
}

#[test]
fn friction_oscillator_matches_the_analytical_stick_slip_cycle() {
    friction_oscillator_cycle("friction_oscillator.toml");
}

#[test]
fn two_body_kinematic_contact_matches_the_analytical_stick_slip_cycle() {
    friction_oscillator_cycle("friction_oscillator_two_body.toml");
}

fn friction_oscillator_cycle(case: &str) {
    let m = rig(case);
    for (method, mut it) in integrators(&m) {
        oscillator_cycle(&m, method, it.as_mut());
    }
}

#[test]
fn hht_alpha_matches_the_stick_slip_cycle_on_a_turning_ring() {
    // the ring and the block in their spin frames, as the disc and the linings
    let m = rig("friction_oscillator_on_disc.toml");
    let mut im = Implicit::new(&m, IMPLICIT_STEP, ALPHA).unwrap();
    oscillator_cycle(&m, "implicit", &mut im);
    eprintln!("{} compliance columns", im.contact.compliance_columns());
}

#[test]
fn the_reduced_path_matches_the_stick_slip_cycle_on_a_turning_ring() {
    // the ring's modes in its spin frame, its contact at the velocity level
    let m = rig("friction_oscillator_on_disc.toml");
    let mut it = reduced(&m, IMPLICIT_STEP);
    eprintln!("{} modes below 5 kHz", it.reduced.modes());
    oscillator_cycle(&m, "reduced", &mut it);
}

#[test]
fn the_stick_velocity_correction_stops_the_stuck_nodes_on_the_belt() {
    // position-level sticking leaves a node that sticks after sliding with an end-of-step
    // relative velocity (1 - gamma / beta) v0 + ...: -0.875 of its last one at alpha = -1/3
    use groan::contact::State;
    let mut m = rig("friction_oscillator.toml");
    let belt = nalgebra::Vector3::new(0.05, 0.0, 0.0);
    let mut worst = [0.0f64; 2];
    for (i, corrected) in [false, true].into_iter().enumerate() {
        m.solver.contact.stick_velocity_correction = corrected;
        let mut im = Implicit::new(&m, IMPLICIT_STEP, ALPHA).unwrap();
        let nodes = im.disc.contact_nodes(0);
        let mut sticks = 0;
        while im.state.time < 0.3 {
            im.advance().unwrap();
            for (k, &g) in nodes.iter().enumerate() {
                if im.state.contact[0][k].state == State::Stick && im.state.time > 0.02 {
                    let v = nalgebra::Vector3::from_fn(|c, _| im.disc.full_value(&im.state.v, 3 * g + c));
                    worst[i] = worst[i].max((v - belt).norm());
                    sticks += 1;
                }
            }
        }
        let e = im.state.energies;
        eprintln!(
            "corrected {corrected}: {sticks} node-steps stuck, largest relative speed {:.3e} m/s; stick correction {:.3e} J of {:.3e} J numerical, balance {:.1e} J",
            worst[i],
            e.stick_correction,
            e.numerical,
            e.balance_error()
        );
        assert!(sticks > 100, "too few stuck steps");
        assert!(e.balance_error().abs() < 1e-9 * e.external_work, "energy balance");
    }
    // the correction is solved to 1e-12 m on H: gamma / (beta dt) of it, 5e-8 m/s at 1e-4 s
    assert!(worst[1] < 1e-7, "with the correction: {}", worst[1]);
    assert!(worst[0] > 1e-4, "without it: {}", worst[0]);
}

/// Runs a friction oscillator rig and checks its cycle. The energy balance is taken from
/// 0.05 s on, relative to its value there: a prescribed motion that starts at full speed
/// (a ring) is a velocity jump the work of the first step cannot follow.
fn oscillator_cycle(m: &Model, method: &str, it: &mut dyn Stepper) {
    use groan::contact::State;
    let x_dof = it.discretised().reference_dof(m, "holder", 0).unwrap();
    it.observe(&[x_dof]);
    let mut samples: Vec<(f64, bool, f64)> = Vec::new();
    let mut worst: f64 = 0.0;
    let mut start: Option<(f64, f64)> = None;
    while it.state().time < m.solver.end_time {
        it.advance().unwrap();
        let all_stick = it.state().contact[0].iter().all(|c| c.state == State::Stick);
        samples.push((sample_time(method, it), all_stick, dof(it, x_dof)));
        let e = it.state().energies;
        if it.state().time > 0.05 {
            let (b0, w0) = *start.get_or_insert((e.balance_error(), e.external_work));
            if it.state().time > 0.15 {
                worst = worst.max(((e.balance_error() - b0) / (e.external_work - w0)).abs());
            }
        }
    }
    eprint!("{method}: ");
    // the implicit account closes to round-off: its numerical dissipation is a term of it;
    // the reduced one leaves what the residual's massless motion and the maps' change over
    // a step do not book (1.8e-4 of the work on the two-body rig)
    let balance = match method {
        "explicit" => 0.01,
        "reduced" => 1e-3,
        _ => 1e-4,
    };
    check_cycle(&samples, worst, balance);
}

/// The friction oscillator's stick and slip times and amplitude against the analytical
/// cycle, from (time, all nodes sticking, holder x) samples.
fn check_cycle(samples: &[(f64, bool, f64)], worst: f64, balance: f64) {
    let (stick_exact, slip_exact, amp_exact, x_mean) = common::oscillator_cycle();
    // intervals of sticking and sliding after the first cycle (every run, none merged)
    let settled: Vec<&(f64, bool, f64)> = samples.iter().filter(|s| s.0 > 0.15).collect();
    let states: Vec<(f64, bool)> = samples.iter().map(|s| (s.0, s.1)).collect();
    let (sticks, slips) = common::stick_slip_intervals(&states, 0.15, 0.0);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (stick, slip) = (mean(&sticks), mean(&slips));
    let x_min = settled.iter().map(|s| s.2).fold(f64::INFINITY, f64::min);
    let amp = x_mean - x_min;
    eprintln!(
        "stick {:.3} ms vs {:.3} ms; slip {:.3} ms vs {:.3} ms; amplitude {:.4} mm vs {:.4} mm ({} sticks, {} slips)",
        1e3 * stick,
        1e3 * stick_exact,
        1e3 * slip,
        1e3 * slip_exact,
        1e3 * amp,
        1e3 * amp_exact,
        sticks.len(),
        slips.len()
    );
    eprintln!("largest energy balance error {:.2e} of the external work", worst);
    assert!(sticks.len() >= 3 && slips.len() >= 3, "too few cycles");
    assert!((stick / stick_exact - 1.0).abs() < 0.02, "stick time");
    assert!((slip / slip_exact - 1.0).abs() < 0.02, "slip time");
    assert!((amp / amp_exact - 1.0).abs() < 0.02, "amplitude");
    assert!(worst < balance, "energy balance");
}

/// Growth rate (1/s) of the oscillation about steady sliding, from the peaks of |x - x_eq|
/// in the linear range (before any node sticks, amplitude below 0.2 mm).
fn sliding_growth_rate(m: &Model, name: &str, ex: &mut dyn Stepper) -> (f64, f64) {
    use groan::contact::State;
    let x_dof = ex.discretised().reference_dof(m, "holder", 0).unwrap();
    ex.observe(&[x_dof]);
    let (n, k, v0, mus, mud, d) = (1.0f64, 100.0f64, 0.2f64, 0.4f64, 0.3f64, 5.0f64);
    let x_eq = (mud + (mus - mud) * (-d * v0).exp()) * n / k;
    let mut e = Vec::new();
    while ex.state().time < m.solver.end_time {
        ex.advance().unwrap();
        if ex.state().contact[0].iter().any(|c| c.state == State::Stick) {
            break;
        }
        if ex.state().time > 0.55 {
            e.push((ex.state().time, dof(ex, x_dof) - x_eq));
        }
    }
    let mut peaks = Vec::new();
    for i in 1..e.len().saturating_sub(1) {
        let (a, b, c) = (e[i - 1].1.abs(), e[i].1.abs(), e[i + 1].1.abs());
        if b > a && b >= c && b < 2e-4 && b > 1e-12 {
            peaks.push((e[i].0, b.ln()));
        }
    }
    assert!(peaks.len() >= 4, "{name}: {} peaks in the linear range", peaks.len());
    // least-squares slope of ln(peak) against time
    let np = peaks.len() as f64;
    let (st, sl) = peaks.iter().fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
    let (mt, ml) = (st / np, sl / np);
    let num: f64 = peaks.iter().map(|p| (p.0 - mt) * (p.1 - ml)).sum();
    let den: f64 = peaks.iter().map(|p| (p.0 - mt).powi(2)).sum();
    let c_damper = m.springs[0].damping[0];
    let mass = 8.0e-3;
    let theory = -(c_damper - n * d * (mus - mud) * (-d * v0).exp()) / (2.0 * mass);
    (num / den, theory)
}

#[test]
fn steady_sliding_grows_or_decays_as_the_linearised_damping_says() {
    // The implicit integrator is not checked here: with contact enforced at the position
    // level its block bounces on the belt under the normal load's ramp (the normal force
    // swings between 0 and 3 N where it should rise smoothly to 1 N, at 1e-4 s and at
    // 1e-5 s alike), so it never reaches the steady sliding this rig measures. Contact
    // enforced at the velocity level is the cure (the reduced path's issue).
    for name in ["friction_stability_growing.toml", "friction_stability_decaying.toml"] {
        let m = rig(name);
        for (method, mut it) in integrators(&m).into_iter().filter(|(method, _)| *method == "explicit") {
            let (rate, theory) = sliding_growth_rate(&m, name, it.as_mut());
            eprintln!("{name}, {method}: growth rate {rate:+.2} 1/s, linearised {theory:+.2} 1/s");
            assert_eq!(rate.signum(), theory.signum(), "{name}, {method}: wrong sign");
            assert!((rate / theory - 1.0).abs() < 0.15, "{name}, {method}: rate {rate} vs {theory}");
        }
    }
}

#[test]
fn uniform_pressure_gives_uniform_contact_pressure() {
    let m = rig("uniform_pressure.toml");
    for (method, mut ex) in integrators(&m) {
        let mut worst: f64 = 0.0;
        let mut worst_balance: f64 = 0.0;
        while ex.state().time < m.solver.end_time {
            ex.advance().unwrap();
            if ex.state().time > 0.003 {
                for (c, a) in ex.state().contact[0].iter().zip(ex.discretised().contact_areas(0)) {
                    worst = worst.max((c.pressure(a) / 1.0e6 - 1.0).abs());
                }
            }
            let e = ex.state().energies;
            if ex.state().time > 0.0002 {
                worst_balance = worst_balance.max((e.balance_error() / e.external_work).abs());
            }
        }
        eprintln!("{method}: largest energy balance error {:.3}%", 100.0 * worst_balance);
        assert!(worst_balance < 0.01, "{method}: energy balance {worst_balance}");
        eprintln!(
            "{method}: largest departure of a node's contact pressure from 1 MPa after settling: {:.3}%",
            100.0 * worst
        );
        assert!(worst < 0.01, "{method}: contact pressure departs by {worst}");
    }
}

#[test]
fn the_same_case_run_twice_gives_identical_results() {
    let m = rig("friction_oscillator.toml");
    let run = || {
        let mut ex = Explicit::new(&m, m.solver.time_step).unwrap();
        while ex.state.time < 0.1 {
            ex.step().unwrap();
        }
        (ex.state.q.clone(), ex.state.energies)
    };
    let (a, ea) = run();
    let (b, eb) = run();
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()), "displacements differ between runs");
    assert_eq!(ea, eb);
}

#[test]
fn mass_scaling_reaches_its_target_step_and_reports_what_it_costs() {
    use groan::dynamics::mass_scaling;
    let m = rig("cantilever_step.toml");
    let plain = Explicit::new(&m, None).unwrap();
    let target = 4.0 * plain.stable_dt;
    let plan = mass_scaling::plan(&m, target);
    assert!(plan.scaled_elements > 0);
    let added: f64 = plan.added_mass.iter().sum();
    eprintln!(
        "target {:.3e} s: {} elements scaled, {:.4} kg added to {:.4} kg ({:+.1}%)",
        target,
        plan.scaled_elements,
        added,
        plan.total_mass,
        100.0 * plan.added_fraction()
    );
    let scaled = Explicit::new_scaled(&m, None, Some(&plan)).unwrap();
    eprintln!("stable step {:.3e} s -> {:.3e} s", plain.stable_dt, scaled.stable_dt);
    assert!(scaled.stable_dt > 0.7 * target, "scaled stable step {} vs target {target}", scaled.stable_dt);
    let shift = mass_scaling::modal_shift(&m, &plan, 2, 500.0).unwrap();
    assert!(!shift.is_empty());
    for (a, b) in &shift {
        eprintln!("mode below 500 Hz: {a:.2} Hz -> {b:.2} Hz ({:+.2}%)", 100.0 * (b / a - 1.0));
        assert!(b < a, "added mass lowers the frequency");
    }
    // the scaled frequency follows the added mass: f ~ 1 / sqrt(m) for a uniform scaling
    let expected = 1.0 / (1.0 + plan.added_fraction()).sqrt();
    assert!((shift[0].1 / shift[0].0 / expected - 1.0).abs() < 0.05);
}

#[test]
fn hht_alpha_matches_the_cantilever_and_damps_only_numerically() {
    use groan::dynamics::implicit::Implicit;
    let m = rig("cantilever_step.toml");
    let tip = match m.probes[0].1 {
        groan::model::PointRef::Node(n) => 3 * n + 2,
        _ => unreachable!(),
    };
    let w_static = {
        let ex = Explicit::new(&m, None).unwrap();
        ex.disc.full_value(&ex.disc.static_solution(0.0).unwrap(), tip)
    };
    let period = 1.0
        / groan::modal::problem::model_modes(&m, 1, groan::fem::element::Formulation::Condensed).unwrap()[0]
            .frequency_hz;
    let mut dissipation = Vec::new();
    for alpha in [0.0, -0.1] {
        let mut im = Implicit::new(&m, period / 60.0, alpha).unwrap();
        let mut w = Vec::new();
        let mut max_work: f64 = 0.0;
        while im.state.time < 2.0 * period {
            im.step().unwrap();
            w.push((im.state.time, im.disc.full_value(&im.state.q, tip)));
            max_work = max_work.max(im.state.energies.external_work);
        }
        let mean = w.iter().map(|x| x.1).sum::<f64>() / w.len() as f64;
        let first = (1..w.len() - 1).find(|&i| w[i].1 < 1.5 * w_static && w[i + 1].1 > w[i].1).unwrap();
        // relative to the largest work of the run (the work itself returns near zero each
        // period under a held load); the account closes whatever alpha is
        let e = im.state.energies;
        assert!(e.balance_error().abs() < 1e-9 * max_work, "alpha {alpha}: balance {}", e.balance_error());
        let numerical = e.numerical / max_work;
        eprintln!(
            "alpha {alpha}: mean {:.4e} vs static {:.4e}; first extreme at {:.5} s vs {:.5} s; numerical dissipation {:.4}% of the largest work",
            mean,
            w_static,
            w[first].0,
            0.5 * period,
            100.0 * numerical
        );
        assert!((mean / w_static - 1.0).abs() < 0.05);
        assert!((w[first].0 / (0.5 * period) - 1.0).abs() < 0.05);
        dissipation.push(numerical);
    }
    assert!(dissipation[0].abs() < 0.005, "the trapezoidal rule conserves energy: {}", dissipation[0]);
    assert!(dissipation[1] > dissipation[0], "alpha < 0 dissipates");
}

#[test]
fn penalty_contact_transmits_a_uniform_pressure() {
    let m = rig("penalty_pressure.toml");
    for (method, mut it) in integrators(&m) {
        penalty_pressure(&m, method, it.as_mut());
    }
}

fn penalty_pressure(m: &Model, method: &str, ex: &mut dyn Stepper) {
    let mut worst: f64 = 0.0;
    let mut worst_balance: f64 = 0.0;
    while ex.state().time < m.solver.end_time {
        ex.advance().unwrap();
        if ex.state().time > 0.003 {
            let total: f64 = ex.state().contact[0].iter().map(|c| c.normal_force).sum();
            worst = worst.max((total / (1.0e6 * 0.03 * 0.03) - 1.0).abs());
        }
        let e = ex.state().energies;
        if ex.state().time > 0.0002 {
            worst_balance = worst_balance.max((e.balance_error() / e.external_work).abs());
        }
    }
    let states = &ex.state().contact[0];
    assert_eq!(states.len(), 16);
    assert!(states.iter().all(|c| c.state != groan::contact::State::Separated), "every node in contact");
    // interior nodes (tributary area 1e-4 m^2) carry p A
    let mut interior: Vec<f64> = states.iter().map(|c| c.normal_force).filter(|&f| f > 70.0).collect();
    interior.sort_by(f64::total_cmp);
    eprintln!(
        "{method}: total contact force error {:.4}%, balance {:.3}%, interior node forces {:?}",
        100.0 * worst,
        100.0 * worst_balance,
        interior
    );
    assert!(worst < 0.01, "{method}: total contact force");
    for f in &interior {
        assert!((f / 100.0 - 1.0).abs() < 0.01, "{method}: interior node force {f} N vs 100 N");
    }
    assert!(worst_balance < 0.01, "{method}: energy balance {worst_balance}");
}

#[test]
fn a_load_below_the_static_limit_is_held_without_drift() {
    // explicit: exact to round-off; implicit: the compliance sweeps' tolerance, 1e-12 m a
    // step, over 10,000 steps
    stick_hold("stick_hold.toml", [1e-12, 1e-10]);
}

#[test]
fn a_load_below_the_static_limit_is_held_on_a_deformable_plate() {
    // the Gauss-Seidel tolerance of the two-body impulses, 1e-10 m/s, over the second
    stick_hold("stick_hold_two_body.toml", [1e-10, 1e-10]);
}

/// Every integrator holds a load below the static limit: no node slips after the load is
/// on, and the holder drifts by less than `tolerance` (m; explicit, implicit). The reduced
/// path holds the stuck nodes' end-of-step velocity at zero, not their position: on the
/// deformable plate the block creeps 1.9e-10 m in 0.95 s (2e-14 m a step, a step's mean
/// velocity of the stuck nodes less their end velocity), so it is held to 1e-9 m.
fn stick_hold(case: &str, tolerance: [f64; 2]) {
    use groan::contact::State;
    let m = rig(case);
    for (method, mut ex) in integrators(&m) {
        let x_dof = ex.discretised().reference_dof(&m, "holder", 0).unwrap();
        ex.observe(&[x_dof]);
        let mut x_after_load = None;
        let mut drift: f64 = 0.0;
        while ex.state().time < m.solver.end_time {
            ex.advance().unwrap();
            if ex.state().time > 0.05 {
                assert!(
                    ex.state().contact[0].iter().all(|c| c.state == State::Stick),
                    "{method}: a node slipped at t = {}",
                    ex.state().time
                );
                let x = dof(ex.as_ref(), x_dof);
                let x0 = *x_after_load.get_or_insert(x);
                drift = drift.max((x - x0).abs());
            }
        }
        eprintln!("{method}: largest drift over 0.95 s under 0.3 N < mu_s N = 0.4 N: {drift:.3e} m");
        let tolerance = match method {
            "explicit" => tolerance[0],
            "reduced" => tolerance[1].max(1e-9),
            _ => tolerance[1],
        };
        assert!(drift < tolerance, "{method}: the block crept by {drift} m");
    }
}

#[test]
fn a_diverging_run_stops_with_the_step_time_and_place() {
    let m = rig("cantilever_step.toml");
    // ten times the stable step: central differences blow up
    let plain = Explicit::new(&m, None).unwrap();
    let mut ex = Explicit::new(&m, Some(10.0 * plain.stable_dt)).unwrap();
    ex.state.dt = 10.0 * plain.stable_dt;
    let err = loop {
        if let Err(e) = ex.step() {
            break e;
        }
        assert!(ex.state.steps < 100_000, "did not diverge");
    };
    let msg = err.to_string();
    eprintln!("{msg}");
    assert!(msg.contains("diverged at step") && msg.contains("part beam") && msg.contains("element"), "{msg}");
}
