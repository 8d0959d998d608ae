//! Bad input: every mistake in a case file or its `.inp` meshes exits non-zero with one
//! message naming the file, the line and the key, never a panic.

mod common;

use std::path::Path;

fn shipped() -> String {
    std::fs::read_to_string(common::case("creep_groan_downhill.toml")).unwrap()
}

/// Writes `text` as a case in a temp dir, runs `groan check` on it and returns stderr.
fn check_fails(text: &str, extra: &[(&str, &str)]) -> String {
    let dir = tempfile::tempdir().unwrap();
    for (name, body) in extra {
        std::fs::write(dir.path().join(name), body).unwrap();
    }
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, text).unwrap();
    let o = common::groan(dir.path(), &["check", path.to_str().unwrap()]);
    let err = common::stderr(&o);
    assert!(!o.status.success(), "groan check accepted the case; stdout:\n{}", common::stdout(&o));
    assert!(!err.contains("panicked"), "groan panicked:\n{err}");
    assert!(err.contains("bad.toml"), "the message does not name the file:\n{err}");
    assert_eq!(err.trim().lines().count(), 1, "one message expected:\n{err}");
    err
}

fn replace(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "test setup: '{from}' not in the case");
    text.replacen(from, to, 1)
}

/// Asserts the message names `key` and the 1-based `line` of the case text containing `marker`.
fn assert_at(err: &str, text: &str, marker: &str, key: &str) {
    let line = text.lines().position(|l| l.contains(marker)).expect("marker in text") + 1;
    assert!(err.contains(&format!("bad.toml:{line}:")), "expected line {line} in:\n{err}");
    assert!(err.contains(key), "expected key '{key}' in:\n{err}");
}

#[test]
fn unknown_key() {
    let t = replace(&shipped(), "density = 7310.0", "density = 7310.0\ndensty = 7310.0");
    let e = check_fails(&t, &[]);
    assert_at(&e, &t, "densty", "materials.disc");
    assert!(e.contains("unknown field"));
}

#[test]
fn missing_density() {
    let t = replace(&shipped(), "density = 7310.0               # kg/m^3\n", "");
    let e = check_fails(&t, &[]);
    assert!(e.contains("missing field `density`") && e.contains("materials.disc"), "{e}");
}

#[test]
fn missing_modulus_and_poisson_ratio() {
    let t = replace(&shipped(), "{ youngs_modulus = 135.0e9, poisson_ratio = 0.23 }", "{ poisson_ratio = 0.23 }");
    let e = check_fails(&t, &[]);
    assert!(e.contains("youngs_modulus"), "{e}");
    let t = replace(&shipped(), "{ youngs_modulus = 135.0e9, poisson_ratio = 0.23 }", "{ youngs_modulus = 135.0e9 }");
    let e = check_fails(&t, &[]);
    assert!(e.contains("poisson_ratio"), "{e}");
}

#[test]
fn missing_friction_coefficient() {
    let t = replace(&shipped(), "static_coefficient = 0.3283, ", "");
    let e = check_fails(&t, &[]);
    assert!(e.contains("static_coefficient") && e.contains("friction_laws"), "{e}");
}

#[test]
fn missing_pressure_and_speed() {
    let t = replace(&shipped(), "magnitude = 8.0e5              # Pa (8 bar; 7.4-8 bar in the road test)\n", "");
    let e = check_fails(&t, &[]);
    assert!(e.contains("magnitude") && e.contains("pressures"), "{e}");
    let t = replace(&shipped(), "velocity = 0.2                 # rad/s at the end of the ramp\n", "");
    let e = check_fails(&t, &[]);
    assert!(e.contains("velocity") && e.contains("prescribed_motions"), "{e}");
}

#[test]
fn wrong_type() {
    let t = replace(&shipped(), "density = 7880.0", "density = \"heavy\"");
    let e = check_fails(&t, &[]);
    assert_at(&e, &t, "\"heavy\"", "materials.backplate.density");
}

#[test]
fn negative_density() {
    let t = replace(&shipped(), "density = 7880.0", "density = -7880.0");
    let e = check_fails(&t, &[]);
    assert_at(&e, &t, "-7880.0", "materials.backplate.density");
}

#[test]
fn negative_stiffness() {
    let t = replace(&shipped(), "stiffness = 22500.0", "stiffness = -22500.0");
    let e = check_fails(&t, &[]);
    assert_at(&e, &t, "-22500.0", "spring_dampers[0].stiffness");
}

#[test]
fn poisson_ratio_out_of_range() {
    let t = replace(&shipped(), "poisson_ratio = 0.27 }", "poisson_ratio = 0.5 }");
    let e = check_fails(&t, &[]);
    assert!(e.contains("materials.backplate.elastic.isotropic.poisson_ratio") && e.contains("(-1, 0.5)"), "{e}");
}

#[test]
fn orthotropic_compliance_not_positive_definite() {
    let t = replace(&shipped(), "nu13 = 0.40", "nu13 = 3.5");
    let e = check_fails(&t, &[]);
    assert!(e.contains("materials.lining.elastic.orthotropic") && e.contains("positive definite"), "{e}");
}

#[test]
fn dynamic_friction_above_static() {
    let t = replace(&shipped(), "dynamic_coefficient = 0.2925", "dynamic_coefficient = 0.35");
    let e = check_fails(&t, &[]);
    assert_at(&e, &t, "dynamic_coefficient = 0.35", "friction_laws.disc_pad.exponential.dynamic_coefficient");
}

#[test]
fn zero_thickness() {
    let t = replace(&shipped(), "lining_thickness = 0.010", "lining_thickness = 0.0");
    let e = check_fails(&t, &[]);
    assert_at(&e, &t, "lining_thickness = 0.0", "brake_corner.lining_thickness");
}

#[test]
fn dimensions_that_make_parts_overlap() {
    // linings overhanging the disc
    let t = replace(&shipped(), "pad_outer_radius = 0.131", "pad_outer_radius = 0.150");
    let e = check_fails(&t, &[]);
    assert_at(&e, &t, "pad_outer_radius = 0.150", "brake_corner.pad_outer_radius");
    // a caliper bridge that cuts the disc rim
    let t = replace(&shipped(), "piston_centre_radius = 0.110", "piston_centre_radius = 0.098");
    let e = check_fails(&t, &[]);
    assert!(e.contains("brake_corner.caliper_bore_wall") && e.contains("clear the disc rim"), "{e}");
}

#[test]
fn dimensions_that_invert_elements() {
    let rig = format!(
        "{}\n[parts.block]\nmesh.annular_sector = {{ radius = [0.1, 0.12], angle = [0.0, 0.5], z = [0.01, 0.0], divisions = [2, 4, 1] }}\nmaterial = \"disc\"\n",
        rig_head()
    );
    let e = check_fails(&rig, &[]);
    assert!(e.contains("parts.block.mesh.annular_sector.z"), "{e}");
}

fn rig_head() -> String {
    "[case]\nname = \"rig\"\n[materials.disc]\ndensity = 7310.0\nelastic.isotropic = { youngs_modulus = 135.0e9, poisson_ratio = 0.23 }\n\
     [solver]\nmethod = \"explicit\"\nend_time = 0.1\ndamping = { rayleigh_alpha = 0.0, rayleigh_beta = 0.0 }\n\
     [output]\nhistory_rate = 1000.0\nmesh_rate = 10.0\n"
        .to_string()
}

#[test]
fn missing_inp_file() {
    let rig = format!("{}\n[parts.pad]\nmesh.inp = {{ file = \"nowhere.inp\" }}\nmaterial = \"disc\"\n", rig_head());
    let e = check_fails(&rig, &[]);
    assert_at(&e, &rig, "nowhere.inp", "parts.pad.mesh.inp.file");
    assert!(e.contains("nowhere.inp") && e.contains("cannot read"), "{e}");
}

#[test]
fn malformed_inp_file() {
    let rig = format!("{}\n[parts.pad]\nmesh.inp = {{ file = \"pad.inp\" }}\nmaterial = \"disc\"\n", rig_head());
    let inp = "*NODE\n1, 0.0, 0.0, 0.0\n2, 1.0, zero, 0.0\n";
    let e = check_fails(&rig, &[("pad.inp", inp)]);
    assert!(e.contains("pad.inp:3:") && e.contains("'zero'"), "{e}");
    let inp = "*NODE\n1, 0,0,0\n*ELEMENT, TYPE=C3D8\n1, 1, 2, 3, 4, 5, 6, 7, 8\n";
    let e = check_fails(&rig, &[("pad.inp", inp)]);
    assert!(e.contains("pad.inp:4:") && e.contains("node 2"), "{e}");
}

#[test]
fn unknown_set_reference() {
    let t = replace(&shipped(), "nodes = \"disc.bolt_holes\"", "nodes = \"disc.bolt_hoels\"");
    let e = check_fails(&t, &[]);
    assert_at(&e, &t, "disc.bolt_hoels", "couplings[0].nodes");
    assert!(e.contains("bolt_holes"), "the message lists the sets the part has: {e}");
}

#[test]
fn toml_syntax_error() {
    let t = replace(&shipped(), "vane_count = 40", "vane_count = = 40");
    let e = check_fails(&t, &[]);
    assert_at(&e, &t, "vane_count = = 40", "");
}

#[test]
fn missing_case_file() {
    let dir = tempfile::tempdir().unwrap();
    let o = common::groan(dir.path(), &["check", "absent.toml"]);
    assert!(!o.status.success());
    assert!(common::stderr(&o).contains("absent.toml"));
    let _ = Path::new(".");
}

#[test]
fn hht_alpha_outside_its_range_or_on_the_explicit_method() {
    let implicit = replace(&shipped(), "method = \"reduced\"", "method = \"implicit\"\nalpha = -0.3333333333333333");
    let t = replace(&implicit, "alpha = -0.3333333333333333", "alpha = -0.5");
    let e = check_fails(&t, &[]);
    assert_at(&e, &t, "alpha = -0.5", "solver.alpha");
    for other in ["explicit", "reduced"] {
        let t = replace(&implicit, "method = \"implicit\"", &format!("method = \"{other}\""));
        let e = check_fails(&t, &[]);
        assert!(e.contains("solver.alpha") && e.contains("only the implicit method"), "{e}");
    }
}

// Issue 17: `groan check` panicked ("capacity overflow") on a generator dimension of 1e308.
// A dimension or division count that would make an absurd mesh is refused before anything
// is allocated, naming the key, its line and the node count it would give.

/// Asserts `err` is the refusal of an absurd mesh: the node count and the limit.
fn assert_too_many_nodes(err: &str) {
    assert!(err.contains("nodes") && err.contains("5,000,000"), "no node count and limit in:\n{err}");
}

#[test]
fn absurd_generator_dimensions_are_refused_with_the_node_count() {
    for (from, to, key) in [
        ("pin_overhang = 0.0065", "pin_overhang = 1e308", "brake_corner.pin_overhang"),
        ("hat_height = 0.040", "hat_height = 1e308", "brake_corner.hat_height"),
        ("disc_outer_radius = 0.138", "disc_outer_radius = 1e308", "brake_corner.disc_outer_radius"),
        ("thread_depth = 0.012", "thread_depth = 1e6", "brake_corner.thread_depth"),
        ("finger_thickness = 0.012", "finger_thickness = 1e5", "brake_corner.finger_thickness"),
        ("element_size = 0.008", "element_size = 1e-6", "brake_corner.element_size"),
        ("element_size = 0.008", "element_size = 5e-324", "brake_corner.element_size"),
        ("vane_count = 40", "vane_count = 1000000000", "brake_corner.vane_count"),
        ("vane_count = 40", "vane_count = 9223372036854775807", "brake_corner.vane_count"),
    ] {
        let t = replace(&shipped(), from, to);
        let e = check_fails(&t, &[]);
        assert_at(&e, &t, to, key);
        assert_too_many_nodes(&e);
    }
}

#[test]
fn absurd_primitive_divisions_are_refused_with_the_node_count() {
    for (mesh, marker, key) in [
        (
            "mesh.box = { origin = [0.0, 0.0, 0.0], size = [0.02, 0.02, 0.01], divisions = [100000, 100000, 100000] }",
            "divisions = [100000",
            "parts.block.mesh.box.divisions",
        ),
        (
            "mesh.box = { origin = [0.0, 0.0, 0.0], size = [0.02, 0.02, 0.01], divisions = [9223372036854775807, 1, 1] }",
            "divisions = [9223372036854775807",
            "parts.block.mesh.box.divisions",
        ),
        (
            "mesh.cylinder = { centre = [0.0, 0.0], z = [0.0, 0.05], radius = 0.01, quarter_divisions = 100000000 }",
            "quarter_divisions = 100000000",
            "parts.block.mesh.cylinder.quarter_divisions",
        ),
        (
            "mesh.cylinder = { centre = [0.0, 0.0], z = [0.0, 0.05], radius = 0.01, inner_radius = 0.005, axial_divisions = 9223372036854775807 }",
            "axial_divisions = 9223372036854775807",
            "parts.block.mesh.cylinder.axial_divisions",
        ),
        (
            "mesh.annular_sector = { radius = [0.1, 0.12], angle = [0.0, 0.5], z = [0.0, 0.01], divisions = [2, 1000000000, 1] }",
            "divisions = [2, 1000000000",
            "parts.block.mesh.annular_sector.divisions",
        ),
    ] {
        let rig = format!("{}\n[parts.block]\n{mesh}\nmaterial = \"disc\"\n", rig_head());
        let e = check_fails(&rig, &[]);
        assert_at(&e, &rig, marker, key);
        assert_too_many_nodes(&e);
    }
}

#[test]
fn parts_each_below_the_node_limit_but_together_above_it_are_refused() {
    // the largest part is named
    let mut rig = rig_head();
    for k in 0..3 {
        rig.push_str(&format!(
            "\n[parts.block_{k}]\nmesh.box = {{ origin = [{k}.0, 0.0, 0.0], size = [0.5, 0.5, 0.5], divisions = [120, 120, {}] }}\nmaterial = \"disc\"\n",
            120 + k
        ));
    }
    let e = check_fails(&rig, &[]);
    assert_at(&e, &rig, "divisions = [120, 120, 122]", "parts.block_2.mesh.box.divisions");
    assert_too_many_nodes(&e);
}

#[test]
fn non_finite_or_negative_dimensions_are_refused() {
    for (from, to, key) in [
        ("pin_overhang = 0.0065", "pin_overhang = inf", "brake_corner.pin_overhang"),
        ("pin_overhang = 0.0065", "pin_overhang = nan", "brake_corner.pin_overhang"),
        ("pin_overhang = 0.0065", "pin_overhang = -0.0065", "brake_corner.pin_overhang"),
        ("accelerometer_y = 0.110", "accelerometer_y = nan", "brake_corner.accelerometer_y"),
        ("accelerometer_x = 0.0", "accelerometer_x = -inf", "brake_corner.accelerometer_x"),
        (
            "position = [0.079, 0.100, -0.05625]",
            "position = [0.079, nan, -0.05625]",
            "reference_points.bushing_1_caliper.position",
        ),
    ] {
        let t = replace(&shipped(), from, to);
        let e = check_fails(&t, &[]);
        assert_at(&e, &t, to, key);
    }
    for (mesh, marker, key) in [
        (
            "mesh.box = { origin = [nan, 0.0, 0.0], size = [0.02, 0.02, 0.01], divisions = [2, 2, 2] }",
            "origin = [nan",
            "parts.block.mesh.box.origin",
        ),
        (
            "mesh.box = { origin = [0.0, 0.0, 0.0], size = [0.02, -0.02, 0.01], divisions = [2, 2, 2] }",
            "size = [0.02, -0.02",
            "parts.block.mesh.box.size",
        ),
        ("mesh.cylinder = { centre = [0.0, inf], z = [0.0, 0.05], radius = 0.01 }", "centre = [0.0, inf]", "parts.block.mesh.cylinder.centre"),
        ("mesh.cylinder = { centre = [0.0, 0.0], z = [0.0, inf], radius = 0.01 }", "z = [0.0, inf]", "parts.block.mesh.cylinder.z"),
        ("mesh.cylinder = { centre = [0.0, 0.0], z = [0.0, 0.05], radius = -0.01 }", "radius = -0.01", "parts.block.mesh.cylinder.radius"),
        (
            "mesh.annular_sector = { radius = [0.1, inf], angle = [0.0, 0.5], z = [0.0, 0.01], divisions = [2, 4, 1] }",
            "radius = [0.1, inf]",
            "parts.block.mesh.annular_sector.radius",
        ),
        (
            "mesh.annular_sector = { radius = [0.1, 0.12], angle = [0.0, 0.5], z = [-inf, 0.01], divisions = [2, 4, 1] }",
            "z = [-inf, 0.01]",
            "parts.block.mesh.annular_sector.z",
        ),
    ] {
        let rig = format!("{}\n[parts.block]\n{mesh}\nmaterial = \"disc\"\n", rig_head());
        let e = check_fails(&rig, &[]);
        assert_at(&e, &rig, marker, key);
    }
}

/// An elastic layer's stiffness, its surfaces and the generator's seal band are checked
/// with file, line and key.
#[test]
fn elastic_layer_and_seal_band_mistakes() {
    let text = replace(&shipped(), "normal_stiffness = 3.0e9", "normal_stiffness = -3.0e9");
    let err = check_fails(&text, &[]);
    assert_at(&err, &text, "normal_stiffness = -3.0e9", "elastic_layers[0].normal_stiffness");
    let text = replace(&shipped(), "slave = \"piston.seal_band\"", "slave = \"piston.bottom\"");
    let err = check_fails(&text, &[]);
    assert!(err.contains("elastic_layers[0].slave") && err.contains("piston_seal"), "{err}");
    let text = replace(&shipped(), "seal_inset = 0.003 ", "seal_inset = 0.02 ");
    let err = check_fails(&text, &[]);
    assert_at(&err, &text, "seal_inset = 0.02", "brake_corner.seal_inset");
    let text = replace(&shipped(), "piston_clearance = 5.0e-5", "piston_clearance = 1e308");
    let err = check_fails(&text, &[]);
    assert_at(&err, &text, "piston_clearance = 1e308", "brake_corner.piston_clearance");
}

#[test]
fn a_run_longer_than_the_series_may_hold_is_refused() {
    // 1e308 s at 5 kHz: rows without end (the recorder would never stop)
    let t = replace(&shipped(), "end_time = 2.2 ", "end_time = 1e308 ");
    let e = check_fails(&t, &[]);
    assert_at(&e, &t, "end_time = 1e308", "solver.end_time");
    assert!(e.contains("series rows") && e.contains("10,000,000"), "{e}");
}

/// Runs `groan run` on a shipped case with `flags` and returns stderr: it must fail, with
/// one message naming the case file, and write no output folder.
fn run_fails(case: &str, flags: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let case = common::case(case);
    let args = [&["run", case.to_str().unwrap(), "--out", "r", "--no-recording"][..], flags].concat();
    let o = common::groan(dir.path(), &args);
    let err = common::stderr(&o);
    assert!(!o.status.success(), "groan run {flags:?} ran; stdout:\n{}", common::stdout(&o));
    assert!(!err.contains("panicked"), "groan panicked:\n{err}");
    assert!(err.contains(case.to_str().unwrap()), "the message does not name the case file:\n{err}");
    assert_eq!(err.trim().lines().count(), 1, "one message expected:\n{err}");
    assert!(!dir.path().join("r").exists(), "{flags:?}: an output folder was made");
    err
}

#[test]
fn a_bad_override_is_checked_by_the_case_rules_and_names_its_flag() {
    // the value itself: the key it stands for, the flag and its value, no line of the file
    for (flags, key, given) in [
        (&["--time-step", "-1"][..], "solver.time_step", "(from --time-step -1.0)"),
        (&["--time-step", "NaN"], "solver.time_step", "(from --time-step NaN)"),
        (&["--time-step", "2.0"], "solver.time_step", "(from --time-step 2.0)"),
        (&["--end-time", "-1"], "solver.end_time", "(from --end-time -1.0)"),
        (&["--end-time", "NaN"], "solver.end_time", "(from --end-time NaN)"),
        (&["--end-time", "1e308"], "solver.end_time", "(from --end-time 1e308)"),
        (&["--mesh-rate", "0"], "output.mesh_rate", "(from --mesh-rate 0.0)"),
    ] {
        let e = run_fails("verification/torsional_chain.toml", flags);
        assert!(e.contains(&format!("torsional_chain.toml: {key} {given}: ")), "{flags:?}: {e}");
    }
    // another key's rule broken by the override: that key's line, and the overrides
    let text = std::fs::read_to_string(common::case("verification/torsional_chain.toml")).unwrap();
    let line = text.lines().position(|l| l.starts_with("time_step =")).unwrap() + 1;
    let e = run_fails("verification/torsional_chain.toml", &["--end-time", "1e-5"]);
    assert!(
        e.contains(&format!(
            "torsional_chain.toml:{line}: solver.time_step (with --end-time 1e-5): must be positive and below end_time"
        )),
        "{e}"
    );
    let e = run_fails("verification/friction_oscillator.toml", &["--method", "implicit"]);
    assert!(e.contains("solver.time_step (with --method implicit): the implicit method needs a time_step"), "{e}");
    let e = run_fails("verification/torsional_chain.toml", &["--refinement", "coarse", "--time-step", "1e-4"]);
    assert!(
        e.contains("brake_corner (with --time-step 0.0001, --refinement coarse): the case has no [brake_corner]"),
        "{e}"
    );
}

#[test]
fn a_set_value_is_checked_as_the_same_value_in_the_file_and_names_its_flag() {
    let case = "verification/friction_oscillator_on_disc.toml";
    for (set, expected) in [
        // a key the case does not have: the nearest it does
        ("solver.end_tme=1", "solver.end_tme (from --set solver.end_tme=1): unknown field `end_tme`"),
        ("solver.end_tme=1", "(nearest keys: end_time)"),
        ("materials.blok.density=1", "materials.blok is not in the file, so the key is likely misspelt: nearest block"),
        ("pressures.3.magnitude=1", "pressures[3].magnitude (from --set pressures[3].magnitude=1): pressures has 1 entry ([0]): there is no [3]"),
        ("solver.end_time.x=1", "solver.end_time is a value, not a table: it has no key x"),
        // a value of the wrong type, as in the file
        ("solver.end_time=abc", "solver.end_time (from --set solver.end_time=abc): invalid type: string \"abc\", expected f64"),
        ("solver.method=quick", "unknown variant `quick`"),
        // out of range: the case's own rule
        ("solver.end_time=-1", "solver.end_time (from --set solver.end_time=-1): must be positive (s)"),
        ("pressures[0].magnitude=nan", "pressures[0].magnitude (from --set pressures[0].magnitude=nan)"),
    ] {
        let e = run_fails(case, &["--set", set]);
        assert!(e.contains(expected), "--set {set}: {e}");
    }
    // bad input's exit code, for a script to tell it from a failed run
    let dir = tempfile::tempdir().unwrap();
    let path = common::case(case);
    let o = common::groan(dir.path(), &["run", path.to_str().unwrap(), "--set", "solver.end_time=-1"]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    // `groan check` takes the same values, to check them before a job is queued
    let o = common::groan(dir.path(), &["check", path.to_str().unwrap(), "--set", "pressures.0.magnitude=-5"]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    assert!(common::stderr(&o).contains("pressures[0].magnitude (from --set pressures[0].magnitude=-5)"));
    let o = common::groan(dir.path(), &["check", path.to_str().unwrap(), "--set", "pressures.0.magnitude=5000"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let o = common::groan(dir.path(), &["run", path.to_str().unwrap(), "--set", "solver.end_time"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(common::stderr(&o).contains("give KEY=VALUE"), "{}", common::stderr(&o));
}

#[test]
fn a_method_given_instead_of_the_files_leaves_the_other_methods_settings_unused() {
    use groan::case::{Method, Override, Setting};
    // the paper's case written for the implicit method (its alpha) and run explicit as
    // the reference path
    let path = common::case("creep_groan_downhill.toml");
    let implicit = replace(&shipped(), "method = \"reduced\"", "method = \"implicit\"\nalpha = -0.3333333333333333");
    let explicit = [Override::new(Setting::Method(Method::Explicit), "--method explicit")];
    let case = groan::case::parse_with(&implicit, &path, &explicit).expect("the paper's case runs explicit");
    assert_eq!(case.solver.method, Method::Explicit);
    // the range still holds
    let t = replace(&implicit, "alpha = -0.3333333333333333", "alpha = -0.5");
    let e = groan::case::parse_with(&t, &path, &explicit).unwrap_err().to_string();
    assert!(e.contains("solver.alpha (with --method explicit): must be in [-1/3, 0]"), "{e}");
}

#[test]
fn friction_memory_out_of_range() {
    let at = "name = \"disc_inner_lining\"\nslave = \"inner_lining.friction_face\"\nmaster = \"disc.friction_inner\"\nenforcement = \"kinematic\"\nfriction = \"disc_pad\"\nfriction_memory = 1.0e-4";
    for bad in ["-1e-4", "nan", "2.0"] {
        let t = replace(&shipped(), at, &at.replace("1.0e-4", bad));
        let e = check_fails(&t, &[]);
        assert_at(&e, &t, &format!("friction_memory = {bad}"), "contacts[0].friction_memory");
    }
}

#[test]
fn friction_memory_on_a_rigid_plane() {
    let text = std::fs::read_to_string(common::case("verification/friction_oscillator.toml")).unwrap();
    let at = "friction = \"classic\"\n";
    let t = replace(&text, at, &format!("{at}friction_memory = 1e-4\n"));
    let e = check_fails(&t, &[]);
    assert!(e.contains("friction_memory") && e.contains("rigid-plane"), "{e}");
}

#[test]
fn negative_or_undefined_activation_gap() {
    let damping = "damping = { rayleigh_alpha = 0.0, rayleigh_beta = 0.0, bulk_viscosity = 0.06 }\n";
    for bad in ["-1e-6", "nan"] {
        let t = replace(&shipped(), damping, &format!("{damping}contact = {{ activation_gap = {bad} }}\n"));
        let e = check_fails(&t, &[]);
        assert_at(&e, &t, "activation_gap", "solver.contact.activation_gap");
    }
}

#[test]
fn absurd_or_doubled_contact_tolerances() {
    let damping = "damping = { rayleigh_alpha = 0.0, rayleigh_beta = 0.0, bulk_viscosity = 0.06 }\n";
    let with = |settings: &str| replace(&shipped(), damping, &format!("{damping}contact = {{ {settings} }}\n"));
    for bad in ["0.0", "-1e-12", "nan", "inf"] {
        let t = with(&format!("compliance_tolerance = {bad}"));
        assert_at(&check_fails(&t, &[]), &t, "compliance_tolerance", "solver.contact.compliance_tolerance");
        let t = with(&format!("velocity_tolerance = {bad}"));
        assert_at(&check_fails(&t, &[]), &t, "velocity_tolerance", "solver.contact.velocity_tolerance");
    }
    let t = with("impulse_tolerance = -1.0");
    assert_at(&check_fails(&t, &[]), &t, "impulse_tolerance", "solver.contact.impulse_tolerance");
    // both ways of giving the step's tolerance at once is a mismatch, not a choice
    // (the default's own value given beside it too: it is given, so it is a second rule)
    for both in [
        "compliance_tolerance = 1e-14, velocity_tolerance = 2e-8",
        "compliance_tolerance = 1e-12, velocity_tolerance = 2e-8",
    ] {
        let e = check_fails(&with(both), &[]);
        assert!(e.contains("keep one of the two"), "{both}: {e}");
    }
}

#[test]
fn tie_touching_on_a_kinematic_pair() {
    let at = "name = \"disc_inner_lining\"\nslave = \"inner_lining.friction_face\"\nmaster = \"disc.friction_inner\"\nenforcement = \"kinematic\"\nfriction = \"disc_pad\"\n";
    let t = replace(&shipped(), at, &format!("{at}tie_touching = true\n"));
    let e = check_fails(&t, &[]);
    assert_at(&e, &t, "tie_touching", "contacts[0].tie_touching");
    assert!(e.contains("only penalty contact"), "{e}");
}

#[test]
fn tie_touching_with_a_turning_part() {
    let at = "master = \"disc.friction_inner\"\nenforcement = \"kinematic\"\n";
    let t = replace(
        &shipped(),
        at,
        "master = \"disc.friction_inner\"\nenforcement = \"penalty\"\npenalty_stiffness = 1e13\ntie_touching = true\n",
    );
    let e = check_fails(&t, &[]);
    assert!(e.contains("contact disc_inner_lining") && e.contains("spin frame"), "{e}");
}

#[test]
fn converged_time_step_not_positive() {
    for bad in ["0.0", "-5e-5", "nan", "inf"] {
        let t = replace(&shipped(), "converged_time_step = 5.0e-5", &format!("converged_time_step = {bad}"));
        let e = check_fails(&t, &[]);
        assert_at(&e, &t, "converged_time_step", "solver.converged_time_step");
        assert!(e.contains("must be positive"), "{e}");
    }
}
