//! The energy balance on every shipped case (issue 4c): external work (pressures, the
//! reactions of prescribed motions, moving planes) = kinetic + strain (penalty springs
//! included) + viscous (Rayleigh, dampers, bulk viscosity) + contact dissipation, within
//! 1% of the external work, over a short span of each case (the brake cases: their
//! first 1,500 explicit steps, 0.36 ms of the pressure ramp, with every contact pair);
//! and the default brake run twice, its parallel loops included, to the same bits.

mod common;

use groan::case;
use groan::dynamics::explicit::Explicit;
use groan::model::Model;

fn cases() -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for dir in ["cases", "cases/verification"] {
        for e in std::fs::read_dir(common::root().join(dir)).expect("cases folder") {
            let p = e.expect("entry").path();
            if p.extension().is_some_and(|x| x == "toml") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn every_shipped_case_balances_its_energy_within_one_percent() {
    let mut report = Vec::new();
    for path in cases() {
        let c = case::load(&path).expect("case loads");
        let m = Model::build(&c).expect("case builds");
        let mut ex = Explicit::new(&m, m.solver.time_step).expect("explicit set-up");
        let end = m.solver.end_time.min(1500.0 * ex.state.dt);
        let mut worst: f64 = 0.0;
        while ex.state.time < end {
            ex.step().expect("step");
            let e = ex.state.energies;
            // once the loads have done work worth measuring against
            let scale = e.external_work.abs();
            if ex.state.time > 0.2 * end && scale > 0.0 {
                worst = worst.max(e.balance_error().abs() / scale);
            }
        }
        let e = ex.state.energies;
        report.push(format!(
            "{:<40} {:>8} steps  W_ext {:.3e} J  error {:.4}%",
            path.file_name().unwrap().to_string_lossy(),
            ex.state.steps,
            e.external_work,
            100.0 * worst
        ));
        assert!(worst < 0.01, "{}: energy balance error {:.3}% of the external work", path.display(), 100.0 * worst);
    }
    eprintln!("{}", report.join("\n"));
}

#[test]
fn the_default_brake_runs_to_the_same_bits_twice() {
    let c = case::load(&common::root().join("cases/creep_groan_downhill.toml")).unwrap();
    let m = Model::build(&c).unwrap();
    let run = || {
        let mut ex = Explicit::new(&m, None).unwrap();
        for _ in 0..300 {
            ex.step().unwrap();
        }
        (ex.state.q.clone(), ex.state.energies, ex.state.contact.clone())
    };
    let (a, ea, sa) = run();
    let (b, eb, sb) = run();
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()), "displacements differ between runs");
    assert_eq!(ea, eb);
    for (x, y) in sa.iter().flatten().zip(sb.iter().flatten()) {
        assert_eq!(x.state, y.state);
        assert_eq!(x.normal_force.to_bits(), y.normal_force.to_bits());
    }
}

/// HHT-alpha's account on every shipped case: the numerical dissipation comes from the
/// step's own energy identity, not as the remainder, so the balance is a check of the
/// step (the loads, the contact forces and the reactions each computed on their own).
/// The brake cases on their coarse mesh at their own step over the first 10 ms (the
/// pressure ramp closing every contact), the rigs at 1e-4 s over 300 steps.
#[test]
fn every_shipped_case_balances_its_energy_under_hht_alpha() {
    use groan::dynamics::implicit::Implicit;
    use groan::mesh::brake::{Refinement, RefinementLevel};
    let mut report = Vec::new();
    for path in cases() {
        let mut c = case::load(&path).expect("case loads");
        let brake = c.brake_corner.is_some();
        if let Some(g) = c.brake_corner.as_mut() {
            g.refinement = Refinement::Level(RefinementLevel::Coarse);
        }
        let m = Model::build(&c).expect("case builds");
        let (dt, steps) = if brake { (m.solver.time_step.expect("an implicit step"), 200) } else { (1e-4, 300) };
        let mut im = Implicit::new(&m, dt, m.solver.hht_alpha()).expect("implicit set-up");
        let end = m.solver.end_time.min(steps as f64 * dt);
        let mut worst: f64 = 0.0;
        while im.state.time < end - 1e-6 * dt {
            im.step().expect("step");
            let e = im.state.energies;
            let scale = e.external_work.abs();
            if im.state.time > 0.2 * end && scale > 0.0 {
                worst = worst.max(e.balance_error().abs() / scale);
            }
        }
        let e = im.state.energies;
        report.push(format!(
            "{:<40} {:>6} steps  W_ext {:.3e} J  numerical {:.3e} J  error {:.2e}",
            path.file_name().unwrap().to_string_lossy(),
            im.state.steps,
            e.external_work,
            e.numerical,
            worst
        ));
        assert!(worst < 1e-6, "{}: energy balance error {:.3e} of the external work", path.display(), worst);
    }
    eprintln!("{}", report.join("\n"));
}

/// The reduced path's account on the brake cases (coarse mesh, their own step, the first
/// 10 ms: the pressure ramp closing every contact): within 0.5% of the external work
/// (issue 18's bound; 5e-6 measured), and the linings' stuck nodes end every step at rest
/// relative to the disc to the sweeps' tolerance (1.6e-8 m/s measured, against 2 x 1e-12 m
/// / 5e-5 s).
#[test]
fn the_brake_cases_balance_their_energy_on_the_reduced_path() {
    use groan::mesh::brake::{Refinement, RefinementLevel};
    use groan::reduced::transient::ReducedTransient;
    use groan::reduced::ReductionSettings;
    for path in cases() {
        let mut c = case::load(&path).expect("case loads");
        let Some(g) = c.brake_corner.as_mut() else { continue };
        g.refinement = Refinement::Level(RefinementLevel::Coarse);
        let m = Model::build(&c).expect("case builds");
        let dt = m.solver.time_step.expect("a step");
        let (mut it, _) = ReducedTransient::new(&m, dt, &ReductionSettings::default(), None).expect("reduced set-up");
        let end = 200.0 * dt;
        let (mut worst, mut stuck): (f64, f64) = (0.0, 0.0);
        while it.state.time < end - 1e-6 * dt {
            it.step().expect("step");
            let e = it.state.energies;
            if it.state.time > 0.2 * end {
                worst = worst.max(e.balance_error().abs() / e.external_work.abs());
            }
            stuck = stuck.max(it.stuck_speed);
        }
        let e = it.state.energies;
        eprintln!(
            "{}: {} modes, W_ext {:.4e} J, friction {:.3e} J (impact {:.3e} J), balance error {:.2e} of it; stuck nodes' largest end-of-step speed {:.2e} m/s",
            path.file_name().unwrap().to_string_lossy(),
            it.reduced.modes(),
            e.external_work,
            e.friction,
            e.impact,
            worst,
            stuck
        );
        assert!(worst < 5e-3, "{}: energy balance error {:.3e} of the external work", path.display(), worst);
        // the sweeps stop once no node's h v changes by more than the tolerance (m)
        let bound = 2.0 * m.solver.contact.compliance_tolerance / dt;
        assert!(stuck < bound, "{}: a stuck node ends a step at {stuck:.3e} m/s (bound {bound:.1e})", path.display());
    }
}

/// The reduced path's step on its observed entries against the same step on full
/// vectors (its reference, R F solved at full length every step), on the coarse default
/// brake over its first 200 steps (10 ms of the pressure ramp, every pair in contact):
/// the same contact forces and full vectors (formed on demand) to the sweeps' tolerance,
/// the same external work and dissipation, and energies that differ only by what the
/// full vectors' 1/2 v^T M v and 1/2 q^T K q count of the massless residual (its
/// kinetic energy, and s R M R).
#[test]
fn the_reduced_paths_observed_step_matches_its_full_vector_reference() {
    use groan::mesh::brake::{Refinement, RefinementLevel};
    use groan::reduced::transient::ReducedTransient;
    use groan::reduced::ReductionSettings;
    let mut c = case::load(&common::root().join("cases/creep_groan_downhill.toml")).expect("case loads");
    c.brake_corner.as_mut().expect("a brake").refinement = Refinement::Level(RefinementLevel::Coarse);
    let m = Model::build(&c).expect("case builds");
    let dt = m.solver.time_step.expect("a step");
    let build = |full: bool| {
        let (mut it, _) = ReducedTransient::new(&m, dt, &ReductionSettings::default(), None).expect("reduced set-up");
        it.full_vectors = full;
        it
    };
    let (mut fast, mut full) = (build(false), build(true));
    let rel = |a: &[f64], b: &[f64]| -> f64 {
        let top = b.iter().fold(0.0f64, |x, y| x.max(y.abs())).max(1e-300);
        a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max) / top
    };
    let (mut dq, mut dv, mut df, mut dw, mut dd, mut de): (f64, f64, f64, f64, f64, f64) = Default::default();
    for k in 0..200 {
        fast.step().expect("observed step");
        full.step().expect("full step");
        if k % 20 == 19 {
            let st = fast.full_state();
            dq = dq.max(rel(&st.q, &full.state.q));
            dv = dv.max(rel(&st.v, &full.state.v));
        }
        let forces = |it: &ReducedTransient| -> Vec<f64> {
            it.state.contact.iter().flatten().flat_map(|s| [s.normal_force, s.friction_force.norm()]).collect()
        };
        df = df.max(rel(&forces(&fast), &forces(&full)));
        if k < 20 {
            // the first millisecond's work is too small to measure against
            continue;
        }
        let (a, b) = (fast.state.energies, full.state.energies);
        dw = dw.max((a.external_work - b.external_work).abs() / b.external_work.abs().max(1e-300));
        dd = dd.max((a.friction + a.viscous - b.friction - b.viscous).abs() / b.external_work.abs().max(1e-300));
        de = de.max((a.kinetic + a.strain - b.kinetic - b.strain).abs() / b.external_work.abs().max(1e-300));
    }
    eprintln!(
        "observed against full vectors over 200 steps: q {dq:.2e}, v {dv:.2e}, contact forces {df:.2e} (of their largest); \
         external work {dw:.2e}, dissipation {dd:.2e}, kinetic + strain {de:.2e} (of the work)"
    );
    // the two differ by round-off, which the contact's sweeps (to 1e-12 m) carry into
    // the forces at their tolerance: 2e-7 of the largest measured, 8e-9 in q, 4e-7 in v
    // (small while the linings stick); kinetic + strain by the residual's kinetic energy,
    // 3e-5 of the work measured
    assert!(dq < 1e-6 && dv < 1e-5, "full vectors differ: q {dq:.3e}, v {dv:.3e}");
    // (where round-off sends one of the two to the Gauss-Seidel fallback, the forces
    // differ by that solver's accuracy, 4e-5 of them on the pad problem of the unit tests)
    assert!(df < 1e-4, "contact forces differ by {df:.3e} of their largest");
    assert!(dw < 1e-6 && dd < 1e-6, "external work {dw:.3e} / dissipation {dd:.3e} differ");
    assert!(de < 1e-3, "kinetic + strain differ by {de:.3e} of the work");
}
