//! Modes of the assembled model (contact stuck) and `groan modes` on cases and `.inp`
//! files, including the errors a user can run into.

mod common;

use groan::case;
use groan::fem::element::Formulation;
use groan::modal::problem::model_modes;
use groan::model::Model;
use serde_json::Value;

#[test]
fn condensed_c3d8i_moves_the_stuck_assemblys_modes_below_500_hz_by_less_than_half_a_percent() {
    let c = case::load(&common::case("creep_groan_downhill.toml")).unwrap();
    let m = Model::build(&c).unwrap();
    let full = model_modes(&m, 8, Formulation::Full).unwrap();
    let cond = model_modes(&m, 8, Formulation::Condensed).unwrap();
    let mut compared = 0;
    for (a, b) in full.iter().zip(&cond) {
        if a.frequency_hz > 0.0 && a.frequency_hz < 500.0 {
            let d = b.frequency_hz / a.frequency_hz - 1.0;
            eprintln!(
                "mode {}: full {:.3} Hz, condensed {:.3} Hz ({:+.3}%), {}",
                a.index,
                a.frequency_hz,
                b.frequency_hz,
                100.0 * d,
                a.dominant
            );
            assert!(d.abs() < 0.005, "mode {} moved by {:.3}%", a.index, 100.0 * d);
            compared += 1;
        }
    }
    assert!(compared >= 3, "only {compared} modes below 500 Hz");
}

#[test]
fn the_benchmark_assembly_has_no_mechanism() {
    let c = case::load(&common::case("benchmark_no_subsystems.toml")).unwrap();
    let m = Model::build(&c).unwrap();
    let modes = model_modes(&m, 4, Formulation::Condensed).unwrap();
    assert!(
        modes.iter().all(|r| r.frequency_hz > 1.0),
        "{:?}",
        modes.iter().map(|r| r.frequency_hz).collect::<Vec<_>>()
    );
}

const RIG: &str = r#"
[case]
name = "rig"
[materials.steel]
density = 7850.0
elastic.isotropic = { youngs_modulus = 210.0e9, poisson_ratio = 0.3 }
[parts.beam]
mesh.box = { origin = [0.0, 0.0, 0.0], size = [0.1, 0.01, 0.01], divisions = [10, 1, 1] }
material = "steel"
[[boundaries]]
name = "clamp"
target = "beam.xmin"
dofs = ["x", "y", "z"]
[solver]
method = "explicit"
end_time = 0.01
damping = { rayleigh_alpha = 0.0, rayleigh_beta = 0.0 }
[output]
history_rate = 1000.0
mesh_rate = 10.0
"#;

fn write(dir: &std::path::Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

#[test]
fn modes_json_lists_index_frequency_and_dominant_part() {
    let dir = tempfile::tempdir().unwrap();
    let rig = write(dir.path(), "rig.toml", RIG);
    let o = common::groan(dir.path(), &["modes", &rig, "--count", "4", "--json"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 4);
    for (i, m) in modes.iter().enumerate() {
        assert_eq!(m["index"].as_u64().unwrap() as usize, i + 1);
        assert!(m["frequency_hz"].as_f64().unwrap() > 100.0);
        assert_eq!(m["dominant"], "beam");
    }
    // free-free: six rigid modes listed as 0 Hz, as CalculiX lists them
    let free =
        RIG.replace("[[boundaries]]\nname = \"clamp\"\ntarget = \"beam.xmin\"\ndofs = [\"x\", \"y\", \"z\"]\n", "");
    let rig = write(dir.path(), "free.toml", &free);
    let o = common::groan(dir.path(), &["modes", &rig, "--count", "8", "--json"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let f: Vec<f64> = v["modes"].as_array().unwrap().iter().map(|m| m["frequency_hz"].as_f64().unwrap()).collect();
    assert!(f[..6].iter().all(|&x| x == 0.0) && f[6] > 100.0, "{f:?}");
}

#[test]
fn modes_of_an_inp_model_use_its_frequency_step() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::case("creep_groan_downhill.toml");
    let inp = dir.path().join("pin.inp");
    let o = common::groan(
        dir.path(),
        &["mesh", case.to_str().unwrap(), "--part", "guide_pin_1", "--inp", inp.to_str().unwrap()],
    );
    assert!(o.status.success());
    let mut text = std::fs::read_to_string(&inp).unwrap();
    text.push_str("*BOUNDARY\nGUIDE_PIN_1__THREAD, 1, 3\n*STEP\n*FREQUENCY\n3\n*NODE PRINT, NSET=NALL\nU\n*END STEP\n");
    std::fs::write(&inp, &text).unwrap();
    let o = common::groan(dir.path(), &["modes", inp.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(common::stderr(&o).contains("NODE PRINT"), "skipped output request is reported");
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 3);
    assert!(modes[0]["frequency_hz"].as_f64().unwrap() > 1000.0, "clamped pin");
    assert_eq!(modes[0]["dominant"], "guide_pin_1");
}

fn fails(dir: &std::path::Path, args: &[&str]) -> String {
    let o = common::groan(dir, args);
    let e = common::stderr(&o);
    assert!(!o.status.success(), "accepted: {}", common::stdout(&o));
    assert!(!e.contains("panicked"), "{e}");
    e
}

#[test]
fn modal_bad_input_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    // more modes than the model has dofs
    let rig = write(dir.path(), "rig.toml", RIG);
    let e = fails(dir.path(), &["modes", &rig, "--count", "100000"]);
    assert!(e.contains("100000 modes") && e.contains("at most"), "{e}");
    // a massless reference point left free with nothing holding it
    let floating = format!("{RIG}\n[reference_points.loose]\nposition = [0.0, 0.0, 0.0]\nfree_dofs = [\"rz\"]\n");
    let f = write(dir.path(), "floating.toml", &floating);
    let e = fails(dir.path(), &["modes", &f]);
    assert!(e.contains("reference point loose, dof rz") && e.contains("neither mass nor stiffness"), "{e}");
    // .inp: unknown element type, missing material, missing section
    let nodes = "*NODE\n1,0,0,0\n2,1,0,0\n3,1,1,0\n4,0,1,0\n5,0,0,1\n6,1,0,1\n7,1,1,1\n8,0,1,1\n";
    let bad_type = write(dir.path(), "t.inp", &format!("{nodes}*ELEMENT, TYPE=C3D20R, ELSET=E\n1,1,2,3,4,5,6,7,8\n"));
    let e = fails(dir.path(), &["modes", &bad_type]);
    assert!(e.contains("t.inp:10:") && e.contains("C3D20R"), "{e}");
    let el = "*ELEMENT, TYPE=C3D8, ELSET=E\n1,1,2,3,4,5,6,7,8\n";
    let no_mat = write(dir.path(), "m.inp", &format!("{nodes}{el}*SOLID SECTION, ELSET=E, MATERIAL=STEEL\n"));
    let e = fails(dir.path(), &["modes", &no_mat]);
    assert!(e.contains("m.inp:12:") && e.contains("material steel"), "{e}");
    let no_sec =
        write(dir.path(), "s.inp", &format!("{nodes}{el}*MATERIAL, NAME=STEEL\n*ELASTIC\n2e11, 0.3\n*DENSITY\n7800\n"));
    let e = fails(dir.path(), &["modes", &no_sec]);
    assert!(e.contains("SOLID SECTION"), "{e}");
    let zero_rho = write(dir.path(), "z.inp", &format!("{nodes}{el}*MATERIAL, NAME=STEEL\n*ELASTIC\n2e11, 0.3\n*DENSITY\n0\n*SOLID SECTION, ELSET=E, MATERIAL=STEEL\n"));
    let e = fails(dir.path(), &["modes", &zero_rho]);
    assert!(e.contains("density"), "{e}");
    let unsupported = write(dir.path(), "u.inp", &format!("{nodes}{el}*EQUATION\n2\n1,1,1.0,2,1,-1.0\n"));
    let e = fails(dir.path(), &["modes", &unsupported]);
    assert!(e.contains("u.inp:12:") && e.contains("*EQUATION"), "{e}");
}

#[test]
fn modes_save_writes_each_mode_on_the_mode_timeline() {
    let dir = tempfile::tempdir().unwrap();
    let rig = write(dir.path(), "rig.toml", RIG);
    let rrd = dir.path().join("modes.rrd");
    let o = common::groan(dir.path(), &["modes", &rig, "--count", "3", "--save", rrd.to_str().unwrap()]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let chunks = common::read_rrd(&rrd);
    assert!(chunks.iter().any(|c| c.entity == "/brake/beam" && c.is_static), "static topology");
    let frames = common::rows(&chunks, "/brake/beam");
    assert_eq!(frames as i64, 3 * groan::output::rerun_modes::STEPS_PER_MODE, "one row per step of every mode");
    let texts: usize = chunks.iter().filter(|c| c.entity == "/modes/current").map(|c| c.rows).sum();
    assert_eq!(texts, 3);
    assert!(chunks
        .iter()
        .filter(|c| c.entity == "/brake/beam" && !c.is_static)
        .all(|c| c.timelines.contains(&"mode".to_string())));
    // the conventions of every recording: properties that explain it
    for p in ["/__properties/case", "/__properties/case_file", "/__properties/version", "/__properties/modes"] {
        assert!(chunks.iter().any(|c| c.entity == p), "{p} missing");
    }
}

#[test]
fn a_floating_part_in_a_fixed_model_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let two = format!(
        "{RIG}\n[parts.loose_block]\nmesh.box = {{ origin = [0.0, 0.05, 0.0], size = [0.01, 0.01, 0.01], divisions = [1, 1, 1] }}\nmaterial = \"steel\"\n"
    );
    let f = write(dir.path(), "two.toml", &two);
    let e = fails(dir.path(), &["modes", &f]);
    assert!(e.contains("rigid-body mode of loose_block") && e.contains("lacks a constraint"), "{e}");
    let o = common::groan(dir.path(), &["modes", &f, "--allow-rigid", "--json"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
}
