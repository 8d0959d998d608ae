//! The reduced-order model (issue 18, point 2) against the full model: its modes with the
//! contact stuck and open, on a small two-body rig.

mod common;

use groan::case;
use groan::discrete::Discretised;
use groan::fem::element::Formulation;
use groan::fem::system::ContactState;
use groan::modal::problem::model_modes_with;
use groan::model::Model;
use groan::reduced::{stuck_rows, Reduced, ReducedError, ReductionSettings};

/// A soft block pressed on a plate held at its bottom, both deformable, one kinematic
/// contact pair (`SIDEWAYS` marks where the block may be held sideways).
const RIG: &str = r#"
[case]
name = "two_blocks"
[materials.rubberish]
density = 2000.0
elastic.isotropic = { youngs_modulus = 2.0e7, poisson_ratio = 0.3 }
[parts.plate]
mesh.box = { origin = [-0.02, -0.02, -0.004], size = [0.04, 0.04, 0.004], divisions = [8, 8, 2], element = "C3D8I" }
material = "rubberish"
[[boundaries]]
name = "plate_held"
target = "plate.zmin"
dofs = ["x", "y", "z"]
[parts.block]
mesh.box = { origin = [-0.01, -0.01, 0.0], size = [0.02, 0.02, 0.006], divisions = [4, 4, 2], element = "C3D8I" }
material = "rubberish"
SIDEWAYS
[friction_laws.classic]
static_dynamic = { static_coefficient = 0.4, dynamic_coefficient = 0.3 }
[[contacts]]
name = "block_on_plate"
slave = "block.zmin"
master = "plate.zmax"
enforcement = "kinematic"
friction = "classic"
[amplitudes.press]
time = [0.0, 0.01]
value = [0.0, 1.0]
[[pressures]]
name = "normal_load"
surface = "block.zmax"
magnitude = 2.0e4
amplitude = "press"
[solver]
method = "implicit"
time_step = 1.0e-5
end_time = 0.01
damping = { rayleigh_alpha = 0.0, rayleigh_beta = 0.0 }
[output]
history_rate = 1000.0
mesh_rate = 10.0
"#;

/// The block held sideways on two faces (the frictionless static solution needs it; it
/// is free to press and tilt).
const SIDEWAYS: &str = r#"
[[boundaries]]
name = "block_x"
target = "block.xmin"
dofs = ["x"]
[[boundaries]]
name = "block_y"
target = "block.ymin"
dofs = ["y"]
"#;

/// The rig, with the block floating sideways or held there.
fn rig_text(held_sideways: bool) -> String {
    RIG.replace("SIDEWAYS\n", if held_sideways { SIDEWAYS } else { "" })
}

/// The model of a case file's text.
fn model_of(text: &str) -> Model {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("rig.toml");
    std::fs::write(&p, text).unwrap();
    Model::build(&case::load(&p).unwrap()).unwrap()
}

fn rig_model_held(held_sideways: bool) -> Model {
    model_of(&rig_text(held_sideways))
}

/// A pair's static load through the reduction equals the full model's: its normal force
/// and each node's, to 1e-6 of the force.
fn assert_same_load(f: &groan::statics::PairLoad, r: &groan::statics::PairLoad) {
    assert!((r.normal_force_n / f.normal_force_n - 1.0).abs() < 1e-6);
    assert_eq!(f.pressing_nodes, r.pressing_nodes);
    for (a, b) in f.node_forces.iter().zip(&r.node_forces) {
        assert_eq!(a.0, b.0);
        assert!((a.1 - b.1).abs() < 1e-6 * f.normal_force_n, "node {}: {} vs {}", a.0, a.1, b.1);
    }
}

fn rig_model() -> Model {
    rig_model_held(false)
}

#[test]
fn reduced_modes_match_the_full_model_with_the_contact_open_and_stuck() {
    let model = rig_model();
    let mut disc = Discretised::build(&model, None).unwrap();
    // the full model's modes, contact stuck and open
    let full_stuck: Vec<f64> = model_modes_with(&model, 12, Formulation::Condensed, ContactState::Stuck)
        .unwrap()
        .iter()
        .map(|m| m.frequency_hz)
        .collect();
    let full_open: Vec<f64> = model_modes_with(&model, 18, Formulation::Condensed, ContactState::Open)
        .unwrap()
        .iter()
        .map(|m| m.frequency_hz)
        .collect();
    // keep the modes up to six times the highest stuck mode compared
    let check_hz = full_stuck[5];
    let settings = ReductionSettings { cutoff_hz: 6.0 * check_hz, ..ReductionSettings::default() };
    let red = Reduced::build(&disc, &settings).unwrap();
    let open = red.frequencies_hz();
    eprintln!("{} modes below {:.0} Hz of {} free dofs", red.modes(), settings.cutoff_hz, disc.free.len());
    // open: the kept modes are the full model's (the floating block's rigid modes at 0)
    for (i, (&a, &b)) in full_open.iter().zip(&open).enumerate() {
        eprintln!("open mode {}: full {a:.2} Hz, reduced {b:.2} Hz", i + 1);
        if a > 1.0 {
            assert!((b / a - 1.0).abs() < 1e-6, "open mode {}: {b} vs {a}", i + 1);
        } else {
            assert!(b < 1.0, "open mode {} is rigid in the full model: {b} Hz", i + 1);
        }
    }
    // stuck: the block tied to the plate through the residual flexibility
    let rows = stuck_rows(&mut disc);
    assert_eq!(rows.len(), 3 * 25, "every slave node of the block's bottom is paired");
    let stuck = red.constrained_frequencies(&disc, &rows).unwrap();
    let mut worst = 0.0f64;
    for (i, (&a, &b)) in full_stuck.iter().zip(&stuck).enumerate().take(6) {
        let d = b / a - 1.0;
        eprintln!("stuck mode {}: full {a:.3} Hz, reduced {b:.3} Hz ({:+.4}%)", i + 1, 100.0 * d);
        worst = worst.max(d.abs());
    }
    assert!(worst < 1e-3, "a stuck mode moved by {:.3}%", 100.0 * worst);
}

#[test]
fn a_cutoff_below_the_analysis_band_is_an_error_naming_both() {
    let model = rig_model();
    let disc = Discretised::build(&model, None).unwrap();
    let Err(e) = Reduced::build(&disc, &ReductionSettings { cutoff_hz: 300.0, ..ReductionSettings::default() }) else {
        panic!("a 300 Hz cutoff was accepted")
    };
    assert!(matches!(e, ReducedError::CutoffBelowBand { .. }));
    let text = e.to_string();
    assert!(text.contains("300 Hz") && text.contains("600 Hz"), "{text}");
    for bad in [f64::NAN, -1.0, f64::INFINITY] {
        let r = Reduced::build(&disc, &ReductionSettings { cutoff_hz: bad, ..ReductionSettings::default() });
        assert!(r.is_err(), "cutoff {bad} accepted");
    }
}

#[test]
fn groan_reduce_reports_the_reduction_and_refuses_a_cutoff_below_the_band() {
    let dir = tempfile::tempdir().unwrap();
    let rig = dir.path().join("rig.toml");
    std::fs::write(&rig, rig_text(true)).unwrap();
    let rig = rig.to_str().unwrap();
    let o = common::groan(dir.path(), &["reduce", rig, "--cutoff", "20000", "--verify", "3000"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let out = common::stdout(&o);
    assert!(out.contains("modes below 20000 Hz") && out.contains("largest difference with the contact stuck"), "{out}");
    let o = common::groan(dir.path(), &["reduce", rig, "--cutoff", "100"]);
    let e = common::stderr(&o);
    assert!(!o.status.success() && !e.contains("panicked"), "{e}");
    assert!(e.contains("100 Hz") && e.contains("600 Hz"), "{e}");
}

#[test]
fn the_static_solution_through_the_reduction_is_the_full_models() {
    use groan::statics::{StaticSettings, StuckBrake};
    let model = rig_model_held(true);
    let disc = Discretised::build(&model, None).unwrap();
    // a cutoff that keeps few of the modes: the statics must not depend on it
    let red = Reduced::build(&disc, &ReductionSettings { cutoff_hz: 3000.0, ..ReductionSettings::default() }).unwrap();
    assert!(red.modes() < disc.free.len() / 4, "{} modes", red.modes());
    let full = StuckBrake::solve(&model, &disc).unwrap();
    let reduced = StuckBrake::solve_reduced(&model, &disc, &red, &StaticSettings::default()).unwrap();
    let (f, r) = (&full.pairs[0], &reduced.pairs[0]);
    eprintln!("normal force: full {} N, reduced {} N, {} modes", f.normal_force_n, r.normal_force_n, red.modes());
    // 2e4 Pa on 20 x 20 mm
    assert!((f.normal_force_n - 8.0).abs() < 1e-6 * 8.0, "{}", f.normal_force_n);
    assert_same_load(f, r);
}

/// The plate as a disc that turns about z: the static clamp with the plate turned through
/// the paper's 0.22 rad, so that the block presses on the plate's material that has come
/// under it (mid-face, where unturned it sits on the plate's nodes), through the
/// reduction as on the full model.
#[test]
fn the_static_solution_with_the_disc_turned_is_the_full_models_there_too() {
    use groan::statics::{StaticSettings, StuckBrake};
    let text = rig_text(true).replace(
        "material = \"rubberish\"\n[[boundaries]]\nname = \"plate_held\"",
        "material = \"rubberish\"\nspin_axis = [0.0, 0.0, 1.0]\n[[boundaries]]\nname = \"plate_held\"",
    );
    assert!(text.contains("spin_axis"));
    let model = model_of(&text);
    let disc = Discretised::build(&model, None).unwrap();
    let red = Reduced::build(&disc, &ReductionSettings { cutoff_hz: 3000.0, ..ReductionSettings::default() }).unwrap();
    let turned = StaticSettings { spin_angle: 0.22, ..StaticSettings::default() };
    let unturned = StuckBrake::solve(&model, &disc).unwrap();
    let full = StuckBrake::solve_with(&model, &disc, &turned).unwrap();
    let reduced = StuckBrake::solve_reduced(&model, &disc, &red, &turned).unwrap();
    let (u, f, r) = (&unturned.pairs[0], &full.pairs[0], &reduced.pairs[0]);
    eprintln!(
        "normal force turned: full {} N, reduced {} N; pressing {} / {} (unturned {})",
        f.normal_force_n, r.normal_force_n, f.pressing_nodes, r.pressing_nodes, u.pressing_nodes
    );
    assert!((f.normal_force_n - 8.0).abs() < 1e-6 * 8.0, "{}", f.normal_force_n);
    assert_same_load(f, r);
    // the turn moved the pressure: the block's nodes no longer sit on the plate's
    let moved = u.node_forces.iter().zip(&f.node_forces).map(|(a, b)| (a.1 - b.1).abs()).fold(0.0, f64::max);
    eprintln!("largest node force moved by the turn: {moved:.3e} N");
    assert!(moved > 1e-4 * f.normal_force_n, "{moved}");
}

#[test]
fn the_reduction_is_cached_reused_and_rebuilt_for_another_model() {
    use groan::reduced::CacheUse;
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("cache").join("rig.reduced");
    let settings = ReductionSettings { cutoff_hz: 3000.0, ..ReductionSettings::default() };
    let model = rig_model();
    let disc = Discretised::build(&model, None).unwrap();
    let (built, used) = Reduced::build_cached(&disc, &settings, Some(&file)).unwrap();
    assert_eq!(used, CacheUse::Written { path: file.clone(), replaced: None });
    let (read, used) = Reduced::build_cached(&disc, &settings, Some(&file)).unwrap();
    assert_eq!(used, CacheUse::Read(file.clone()));
    assert_eq!(built.eigenvalues, read.eigenvalues);
    assert_eq!(built.shapes, read.shapes);
    // the same residual flexibility from the read modes (the factor is made again)
    let b = vec![vec![(disc.free[0], 1.0)]];
    assert_eq!(built.residual_batch(&disc, &b), read.residual_batch(&disc, &b));
    // another model (the block held sideways) is never served the first one's modes
    let other = Discretised::build(&rig_model_held(true), None).unwrap();
    let (_, used) = Reduced::build_cached(&other, &settings, Some(&file)).unwrap();
    match used {
        CacheUse::Written { replaced: Some(why), .. } => assert!(why.contains("another model"), "{why}"),
        u => panic!("{u:?}"),
    }
    // another cutoff, and a damaged file
    let (_, used) = Reduced::build_cached(
        &other,
        &ReductionSettings { cutoff_hz: 4000.0, ..ReductionSettings::default() },
        Some(&file),
    )
    .unwrap();
    assert!(matches!(used, CacheUse::Written { replaced: Some(ref w), .. } if w.contains("cutoff")), "{used:?}");
    std::fs::write(&file, b"GROANRED\x01\x00\x00\x00short").unwrap();
    let (_, used) = Reduced::build_cached(&other, &settings, Some(&file)).unwrap();
    assert!(matches!(used, CacheUse::Written { replaced: Some(_), .. }), "{used:?}");
    // a cache folder that cannot be written: the run goes on without
    let blocked = dir.path().join("blocked");
    std::fs::write(&blocked, b"a file, not a folder").unwrap();
    let (_, used) = Reduced::build_cached(&disc, &settings, Some(&blocked.join("rig.reduced"))).unwrap();
    assert!(matches!(used, CacheUse::NotWritten { .. }), "{used:?}");
}

#[test]
fn rayleigh_damping_projects_onto_the_modes_as_alpha_plus_beta_omega_squared() {
    let text = rig_text(false).replace(
        "damping = { rayleigh_alpha = 0.0, rayleigh_beta = 0.0 }",
        "damping = { rayleigh_alpha = 3.0, rayleigh_beta = 2.0e-6 }",
    );
    let model = model_of(&text);
    let disc = Discretised::build(&model, None).unwrap();
    let red = Reduced::build(&disc, &ReductionSettings { cutoff_hz: 3000.0, ..ReductionSettings::default() }).unwrap();
    let c = red.modal_damping(&disc, None);
    for k in 0..red.modes() {
        for l in 0..red.modes() {
            let want = if k == l { 3.0 + 2.0e-6 * red.eigenvalues[k] } else { 0.0 };
            assert!(
                (c[(k, l)] - want).abs() < 1e-8 * (3.0 + 2.0e-6 * red.eigenvalues[l].abs()),
                "({k}, {l}): {}",
                c[(k, l)]
            );
        }
    }
    // a linear damping of the velocities (here 5 N s/m on every full dof) projects as
    // its quadratic form on the modes: symmetric, and positive on each mode
    let uniform = |v: &[f64], f: &mut [f64]| f.iter_mut().zip(v).for_each(|(f, v)| *f -= 5.0 * v);
    let cb = red.modal_damping(&disc, Some(&uniform));
    for k in 0..red.modes() {
        assert!(cb[(k, k)] > c[(k, k)], "mode {k}");
        for l in 0..red.modes() {
            assert!((cb[(k, l)] - cb[(l, k)]).abs() <= 1e-12 * cb[(k, k)].abs().max(1.0));
        }
    }
}

#[test]
fn the_lumped_reduction_takes_the_explicit_paths_mass_for_its_modes_and_its_cache_file() {
    use groan::fem::assembly::matvec;
    use groan::reduced::transient::ReducedTransient;
    use groan::reduced::ReductionMass;
    let model = rig_model();
    let lumped = ReductionSettings { cutoff_hz: 3000.0, mass: ReductionMass::Lumped };
    let consistent = ReductionSettings { cutoff_hz: 3000.0, ..ReductionSettings::default() };
    let (it, _) = ReducedTransient::new(&model, 1e-5, &lumped, None).unwrap();
    let (reference, _) = ReducedTransient::new(&model, 1e-5, &consistent, None).unwrap();
    let disc = Discretised::build(&model, None).unwrap();
    let m_lumped = groan::discrete::sparse(disc.dofs(), &disc.lumped).unwrap();
    let n = disc.dofs();
    // every kept mode is an eigenpair of K and the lumped mass, of unit lumped modal mass
    for (lambda, shape) in it.reduced.eigenvalues.iter().zip(&it.reduced.shapes) {
        let mut phi = vec![0.0; n];
        for (i, &d) in disc.free.iter().enumerate() {
            phi[d] = shape[i];
        }
        let (mut k, mut m) = (vec![0.0; n], vec![0.0; n]);
        matvec(&disc.k, &phi, &mut k);
        matvec(&m_lumped, &phi, &mut m);
        let free = |v: &[f64]| disc.free.iter().map(|&d| v[d]).collect::<Vec<f64>>();
        let (kf, mf) = (free(&k), free(&m));
        let residual = kf.iter().zip(&mf).map(|(a, b)| (a - lambda * b).powi(2)).sum::<f64>().sqrt();
        // against K phi, or (for the rigid modes, where it vanishes) 1 Hz's omega^2 M phi
        let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
        let scale = norm(&kf) + (2.0 * std::f64::consts::PI).powi(2) * norm(&mf);
        assert!(residual < 1e-6 * scale, "lambda {lambda}: residual {residual} of {scale}");
        let modal_mass: f64 = shape.iter().zip(&mf).map(|(a, b)| a * b).sum();
        assert!((modal_mass - 1.0).abs() < 1e-8, "{modal_mass}");
    }
    // and not the consistent mass's modes: the lowest elastic frequency differs
    let (fl, fc) = (it.reduced.frequencies_hz(), reference.reduced.frequencies_hz());
    let first = |f: &[f64]| f.iter().copied().find(|&f| f > 1.0).unwrap();
    eprintln!("lowest elastic mode: lumped {} Hz, consistent {} Hz", first(&fl), first(&fc));
    assert!((first(&fl) / first(&fc) - 1.0).abs() > 1e-3);
    // the two reductions are cached apart (each named by its own model's hash too)
    let folder = std::path::Path::new("/cache");
    let name = |s: &ReductionSettings, disc: &Discretised| {
        let f = groan::reduced::cache::file_in(folder, "rig", disc, s);
        f.file_name().unwrap().to_str().unwrap().to_string()
    };
    let (c, l) = (name(&consistent, &reference.disc), name(&lumped, &it.disc));
    let free = reference.disc.free.len();
    assert!(
        c.starts_with(&format!("rig-{free}-3000Hz-"))
            && c.ends_with(".reduced")
            && c.len() == format!("rig-{free}-3000Hz-").len() + 16,
        "{c}"
    );
    assert!(l.starts_with(&format!("rig-{free}-3000Hz-lumped-")), "{l}");
}

/// Point 5's own stick-slip rig at its shipped settings (the reduced path at 6.25e-6 s)
/// against its explicit run, before breakaway (first slip near 0.09 s): the pad's
/// tangential displacement as the spring loads (at 0.03 s and 0.05 s; measured 0.16% and
/// 0.04% apart) and the mean clamp force over 20-50 ms (measured 0.007% apart). The
/// reduced run also says what it could not solve: the pad's nodes carry no mass of their
/// own in the reduction, so at this step the paper's law weakens faster with a node's slip
/// than the node stiffens (weakening ratio 16 measured), and the sweeps stop above their
/// tolerance in about a third of the steps; the run warns of it, the explicit one (its
/// nodes have mass) has no such steps. The implicit path's run (to 0.05 s, 10 s) reports
/// its own count the same way.
#[test]
fn the_pad_on_ring_rig_follows_its_explicit_run_before_breakaway() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::case("verification/pad_on_ring.toml");
    let cache = dir.path().join("cache");
    let mut series = Vec::new();
    for method in ["explicit", "reduced", "implicit"] {
        let out = dir.path().join(method);
        let o = common::groan(
            dir.path(),
            &[
                "run",
                case.to_str().unwrap(),
                "--method",
                method,
                "--end-time",
                "0.05",
                "--out",
                out.to_str().unwrap(),
                "--no-recording",
                "--cache",
                cache.to_str().unwrap(),
            ],
        );
        assert!(o.status.success(), "{method}: {}", common::stderr(&o));
        series.push(groan::records::read_csv(&out.join("series.csv")).unwrap());
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
        let unsolved = summary["unsolved_contact_steps"].as_u64();
        let warned = common::stderr(&o).contains("the friction problem stopped above the solver's tolerance");
        assert_eq!(unsolved.is_some(), warned, "{method}: the summary ({unsolved:?}) and the warning ({warned}) agree");
        if method == "reduced" {
            let ratio = summary["step_profile"]["weakening ratio of a step's sliding nodes, largest"].as_f64().unwrap();
            eprintln!("reduced: weakening ratio up to {ratio:.2}, {unsolved:?} steps unsolved of 8000");
            assert!(ratio > 1.0 && unsolved.is_some_and(|n| n > 0), "{ratio}, {unsolved:?}");
        } else if method == "explicit" {
            assert_eq!(unsolved, None, "the explicit path leaves none to 0.05 s");
        } else {
            // the full-order implicit path counts them too (its nodes have mass: fewer as
            // its step shortens; BENCHMARKS.md, "The weakening ratio")
            assert!(summary["contact_weakening_ratio"].as_f64().is_some(), "the implicit path gives its ratio");
        }
    }
    let at = |r: &groan::records::Record, name: &str, t: f64| -> f64 {
        let c = r.channel(name).unwrap();
        let (i, _) = r.samples_within(t - 1e-6, t + 1e-6).next().unwrap();
        c.values[i]
    };
    let mean = |r: &groan::records::Record, name: &str| -> f64 {
        let c = r.channel(name).unwrap();
        let v: Vec<f64> = r.samples_within(0.02, 0.05).map(|(i, _)| c.values[i]).collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (ex, red) = (&series[0], &series[1]);
    let shift = "pad_on_ring lining tangential displacement";
    for t in [0.03, 0.05] {
        let (a, b) = (at(ex, shift, t), at(red, shift, t));
        eprintln!("tangential displacement at {t} s: explicit {a:.6e} m, reduced {b:.6e} m");
        assert!(a.abs() > 1e-4 && (b / a - 1.0).abs() < 0.01, "{t} s: {a} vs {b}");
    }
    let clamp = "pad_on_ring clamp force";
    let (a, b) = (mean(ex, clamp), mean(red, clamp));
    eprintln!("mean clamp force 20-50 ms: explicit {a:.4} N, reduced {b:.4} N");
    assert!((a - 200.0).abs() < 0.5 && (b / a - 1.0).abs() < 1e-3, "{a} vs {b}");
}

/// Runs the pad-on-ring rig in `dir` as `name`, with `contact` (an inline table of
/// `[solver] contact` settings) and the `groan run` flags `args`: the run's output, and
/// its summary when it finished.
fn run_rig_with_contact(
    dir: &std::path::Path,
    name: &str,
    contact: &str,
    args: &[&str],
) -> (std::process::Output, std::path::PathBuf, serde_json::Value) {
    let (from, to) = contact_setting(contact);
    run_rig_changed(dir, name, &[(from, &to)], args)
}

/// The `groan run` flags of the rig on the reduced path at 2.5e-5 s to `end_time` (s),
/// its modes cached in `cache`.
fn reduced_rig_args<'a>(cache: &'a std::path::Path, end_time: &'a str) -> [&'a str; 8] {
    ["--method", "reduced", "--time-step", "2.5e-5", "--end-time", end_time, "--cache", cache.to_str().unwrap()]
}

/// The change of the rig's case text that gives it `[solver.contact]` settings `contact`
/// (an inline table), beside its damping.
fn contact_setting(contact: &str) -> (&'static str, String) {
    const DAMPING: &str = "damping = { rayleigh_alpha = 0.0, rayleigh_beta = 1.0e-6 }\n";
    (DAMPING, format!("{DAMPING}contact = {contact}\n"))
}

/// Runs the pad-on-ring rig in `dir` as `name`, each `(from, to)` of `changes` replaced in
/// its case text, with the `groan run` flags `args` (as [`run_rig_with_contact`]).
fn run_rig_changed(
    dir: &std::path::Path,
    name: &str,
    changes: &[(&str, &str)],
    args: &[&str],
) -> (std::process::Output, std::path::PathBuf, serde_json::Value) {
    let mut text = std::fs::read_to_string(common::case("verification/pad_on_ring.toml")).unwrap();
    for (from, to) in changes {
        assert!(text.contains(from), "the rig's case has no {from:?}");
        text = text.replace(from, to);
    }
    let case = dir.join(format!("{name}.toml"));
    std::fs::write(&case, text).unwrap();
    let out = dir.join(name);
    let mut all = vec!["run", case.to_str().unwrap(), "--out", out.to_str().unwrap(), "--no-recording"];
    all.extend_from_slice(args);
    let o = common::groan(dir, &all);
    assert!(o.status.success(), "{name}: {}", common::stderr(&o));
    let summary = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    (o, out, summary)
}

/// The sweeps' descent update (`[solver.contact] node_update = "descent"`) on the rig at
/// 2.5e-5 s through its press: on a law that weakens with speed it leaves far fewer steps
/// unsolved than the reference update (216 against 15 of 600 when measured; BENCHMARKS.md,
/// "The weakening bound"), and both runs press the pad alike.
#[test]
fn the_descent_update_leaves_fewer_of_the_rigs_steps_unsolved() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let mut runs = Vec::new();
    for update in ["iterate", "descent"] {
        let args = reduced_rig_args(&cache, "0.015");
        let (_, out, summary) =
            run_rig_with_contact(dir.path(), update, &format!("{{ node_update = \"{update}\" }}"), &args);
        let unsolved = summary["unsolved_contact_steps"].as_u64().unwrap_or(0);
        let series = groan::records::read_csv(&out.join("series.csv")).unwrap();
        let clamp = *series.channel("pad_on_ring clamp force").unwrap().values.last().unwrap();
        eprintln!("{update}: {unsolved} of 600 steps unsolved, clamp {clamp:.3} N");
        runs.push((unsolved, clamp));
    }
    let ((iterate, clamp_i), (descent, clamp_d)) = (runs[0], runs[1]);
    assert!(iterate > 100, "the reference update leaves many unsolved: {iterate}");
    assert!(4 * descent < iterate, "descent {descent} against {iterate}");
    assert!((clamp_d / clamp_i - 1.0).abs() < 1e-3, "clamp {clamp_d} against {clamp_i}");
}

/// The explicit path counts the steps whose impulse sweeps stopped at their cap with a
/// relative velocity still changing: with one sweep a step the rig's pressed pad leaves
/// many, the run warns, and the summary gives no weakening ratio (the explicit path
/// solves its nodes one at a time).
#[test]
fn the_explicit_path_counts_the_steps_its_impulse_sweeps_leave() {
    let dir = tempfile::tempdir().unwrap();
    let (o, _, summary) = run_rig_with_contact(
        dir.path(),
        "one_sweep",
        "{ impulse_max_sweeps = 1 }",
        &["--method", "explicit", "--end-time", "0.012"],
    );
    let unsolved = summary["unsolved_contact_steps"].as_u64().unwrap_or(0);
    assert!(unsolved > 100, "{unsolved}");
    assert!(summary["unsolved_contact_largest_residual_m"].as_f64().unwrap() > 0.0);
    assert!(common::stderr(&o).contains("the friction problem stopped above the solver's tolerance"));
    assert!(summary.get("contact_weakening_ratio").is_none(), "no ratio on the explicit path");
}

/// The rig's case change that gives its lining pair a friction memory of 2e-4 s.
const MEMORY: (&str, &str) = ("friction = \"disc_pad\"\n", "friction = \"disc_pad\"\nfriction_memory = 2.0e-4\n");

/// The friction memory (`[[contacts]] friction_memory`, README "The friction memory"):
/// with tau = 2e-4 s on the rig the weakening bound of every step stays below 1 at 2.5e-5
/// s, so every step's friction problem is solved, and the reduced path's first slip lies
/// within 2 ms of the explicit path's with the same memory (measured 0.0782 against
/// 0.0776 s at 1.25e-5 s, BENCHMARKS.md "The friction memory"), where without it no step
/// agreed (the rig's first slip moved 10-30 ms between steps).
#[test]
fn with_a_friction_memory_every_step_is_solved_and_the_reduced_path_follows_the_explicit_one() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let cache = cache.to_str().unwrap();
    let run = |name: &str, method: &[&str]| {
        run_rig_changed(dir.path(), name, &[MEMORY], &[method, &["--end-time", "0.1", "--cache", cache]].concat()).2
    };
    let coarse = run("reduced_25", &["--method", "reduced", "--time-step", "2.5e-5"]);
    assert_eq!(coarse["unsolved_contact_steps"].as_u64().unwrap_or(0), 0, "{coarse}");
    let bound = coarse["contact_weakening_bound"].as_f64().unwrap();
    assert!(bound < 1.0, "weakening bound {bound}");
    let reduced = run("reduced_125", &["--method", "reduced", "--time-step", "1.25e-5"]);
    let explicit = run("explicit", &["--method", "explicit"]);
    let slip = |s: &serde_json::Value| s["first_slip_time_s"].as_f64().expect("the pad slips before 0.1 s");
    let (r, e) = (slip(&reduced), slip(&explicit));
    eprintln!("first slip: reduced {r} s, explicit {e} s; bound {bound}");
    assert!((r - e).abs() < 2e-3, "reduced {r} s against explicit {e} s");
}

/// The reduced path's friction solvers on the rig with its friction memory, at 2.5e-5 s
/// through its first slip: the Newton solver with its kept factor of the stuck nodes'
/// blocks (the default), the Newton solver factoring each step's Jacobian (the reference
/// of the kept factor) and the Gauss-Seidel sweeps alone (the reference of the Newton
/// solver) give the same run to the solvers' tolerance: the same first slip, the pad's
/// shift before it within 1e-6 and its slip speed after it alike.
#[test]
fn the_reduced_paths_solvers_give_the_same_rig_run() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let args = reduced_rig_args(&cache, "0.1");
    let mut runs = Vec::new();
    for (name, contact) in [
        ("kept_factor", "{}"),
        ("each_step", "{ stick_factor = false }"),
        ("sweeps", "{ velocity_solver = \"gauss_seidel\" }"),
    ] {
        let (from, to) = contact_setting(contact);
        let (_, out, summary) = run_rig_changed(dir.path(), name, &[MEMORY, (from, &to)], &args);
        let series = groan::records::read_csv(&out.join("series.csv")).unwrap();
        let profile = &summary["step_profile"];
        eprintln!(
            "{name}: first slip {}, stick factorizations {}, Newton factorizations a step {}",
            summary["first_slip_time_s"],
            profile["factorizations of the stuck nodes' blocks"],
            profile["Newton factorizations a step"]
        );
        runs.push((summary, series));
    }
    let slip = |s: &serde_json::Value| s["first_slip_time_s"].as_f64().expect("the pad slips before 0.1 s");
    let value = |r: &groan::records::Record, name: &str, t: f64| -> f64 {
        let c = r.channel(name).unwrap();
        let (i, _) = r.samples_within(t - 1e-6, t + 1e-6).next().unwrap();
        c.values[i]
    };
    let shift = "pad_on_ring lining tangential displacement";
    let (kept, _) = &runs[0];
    let kept_factors = kept["step_profile"]["factorizations of the stuck nodes' blocks"].as_f64().unwrap();
    assert!(kept_factors > 0.0 && kept_factors < 100.0, "the kept factor serves many steps: {kept_factors} of 4000");
    for (summary, series) in &runs[1..] {
        assert!((slip(summary) - slip(kept)).abs() < 1e-4, "{} against {}", slip(summary), slip(kept));
        let (a, b) = (value(&runs[0].1, shift, 0.05), value(series, shift, 0.05));
        assert!((b / a - 1.0).abs() < 1e-6, "shift at 0.05 s: {b} against {a}");
    }
}

/// The activation gap (`[solver.contact] activation_gap`): the rig's pad starts 50 um
/// above the ring and is pressed onto it. With the default (1e-5 m) its nodes join the
/// step's friction problem only once their free-motion gap is within 10 um, before they
/// touch (no node taken in penetrating); with `inf` every paired node is in from the
/// first step. The runs are the same to the solver's tolerance (with the friction memory,
/// so that every step's problem has one solution).
#[test]
fn nodes_join_the_friction_problem_before_they_touch_and_change_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let args = reduced_rig_args(&cache, "0.015");
    let mut runs = Vec::new();
    for gap in ["1e-5", "inf"] {
        let (from, to) = contact_setting(&format!("{{ activation_gap = {gap} }}"));
        let changes = [
            ("origin = [-0.01, -0.01, 0.0]", "origin = [-0.01, -0.01, 5.0e-5]"),
            ("position = [0.0, 0.0, 0.006]", "position = [0.0, 0.0, 0.00605]"),
            MEMORY,
            (from, to.as_str()),
        ];
        let (_, out, summary) = run_rig_changed(dir.path(), &format!("gap_{gap}"), &changes, &args);
        let profile = &summary["step_profile"];
        let deepest = profile["deepest gap of a node taken in, m"].as_f64().unwrap();
        let taken = profile["nodes taken into a step's problem"].as_f64().unwrap();
        let series = groan::records::read_csv(&out.join("series.csv")).unwrap();
        let last = |name: &str| *series.channel(name).unwrap().values.last().unwrap();
        let values =
            ["pad_on_ring clamp force", "pad_on_ring brake torque", "pad_on_ring lining tangential velocity"].map(last);
        eprintln!("activation gap {gap}: {taken} nodes taken in, deepest start gap {deepest:.3e} m, {values:?}");
        assert_eq!(taken, 25.0, "the pad's 25 nodes are taken in once each");
        runs.push((deepest, values));
    }
    let ((near, a), (all, b)) = (runs[0], runs[1]);
    assert!((all - 5e-5).abs() < 1e-9, "with inf every node is in from the start, at its 50 um gap: {all}");
    assert!((0.0..2e-5).contains(&near), "taken in within 20 um and not penetrating: {near}");
    assert!(a[0] > 100.0, "the pad is pressed: {a:?}");
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() <= 1e-6 * x.abs().max(1e-3), "{a:?} against {b:?}");
    }
}

/// The step-scaled tolerance (`[solver.contact] velocity_tolerance`) reaches the reduced
/// path's solver: on the rig at 2.5e-5 s, 4e-8 m/s is the fixed 1e-12 m to the bit, so the
/// two runs write the same series; 4e-4 m/s (1e-8 m a step) is a looser solve, and the
/// series differ.
#[test]
fn a_velocity_tolerance_sets_the_steps_tolerance_on_the_reduced_path() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let args = reduced_rig_args(&cache, "0.01");
    let series = |name: &str, contact: &str| {
        let (from, to) = contact_setting(contact);
        let (_, out, summary) = run_rig_changed(dir.path(), name, &[MEMORY, (from, to.as_str())], &args);
        assert_eq!(summary["ended"], "finished", "{summary}");
        std::fs::read_to_string(out.join("series.csv")).unwrap()
    };
    let fixed = series("fixed", "{ compliance_tolerance = 1.0e-12 }");
    let rate = series("rate", "{ velocity_tolerance = 4.0e-8 }");
    let loose = series("loose", "{ velocity_tolerance = 4.0e-4 }");
    assert!(fixed == rate, "4e-8 m/s at 2.5e-5 s is 1e-12 m");
    assert!(fixed != loose, "a tolerance 1e4 times looser changes the series");
}

/// The residual flexibility's columns, corrected for the kept modes over runs of rows for
/// a whole batch at once, are the kept reference's (each column mode after mode over its
/// whole length) to the bit: forces at one dof, at several and none (the rig has no
/// driven dofs; both paths leave those out by the same filter).
#[test]
fn residual_columns_in_runs_of_rows_are_the_references_to_the_bit() {
    let model = rig_model_held(true);
    let disc = Discretised::build(&model, None).unwrap();
    let red = Reduced::build(&disc, &ReductionSettings { cutoff_hz: 3000.0, ..ReductionSettings::default() }).unwrap();
    let (free, pos) = (&disc.free, &disc.free_position);
    // more free dofs than one run of rows (512)
    assert!(free.len() > 600 && red.modes() > 4, "{} free dofs, {} modes", free.len(), red.modes());
    let mut batch: Vec<Vec<(usize, f64)>> = (0..9).map(|k| vec![(free[k * free.len() / 9], 1.0)]).collect();
    batch.push(vec![(free[3], 0.25), (free[free.len() - 1], -2.0), (free[free.len() / 2 + 7], 1e-3)]);
    batch.push(vec![(free[11], 0.5)]);
    batch.push(vec![]);
    let fast = red.residual_columns(free, pos, &batch);
    let reference = red.residual_columns_reference(free, pos, &batch);
    assert_eq!(fast.len(), reference.len());
    for (j, (a, b)) in fast.iter().zip(&reference).enumerate() {
        assert_eq!(a.len(), b.len());
        assert!(a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()), "column {j}");
        assert!(j == batch.len() - 1 || a.iter().any(|x| *x != 0.0), "column {j} is zero");
    }
}
