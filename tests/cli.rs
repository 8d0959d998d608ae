//! The command line on the shipped cases: `groan check`, `groan mesh --json`, `--inp`
//! and `--save`, with the recording read back by rerun's decoder.

mod common;

use serde_json::Value;

#[test]
fn check_prints_the_model() {
    let dir = tempfile::tempdir().unwrap();
    for case in ["creep_groan_downhill.toml", "benchmark_no_subsystems.toml"] {
        let o = common::groan(dir.path(), &["check", common::case(case).to_str().unwrap()]);
        assert!(o.status.success(), "{}", common::stderr(&o));
        let out = common::stdout(&o);
        assert!(out.contains(": valid"), "{out}");
        for word in [
            "disc",
            "inner_lining",
            "caliper",
            "anchor",
            "guide_pin_2",
            "disc_inner_lining",
            "static torque",
            "static solution of the stuck brake",
            "piston_seal",
            "pre-run checks passed",
        ] {
            assert!(out.contains(word), "{case}: check output lacks '{word}':\n{out}");
        }
        // friction laws and enforcement as the case file writes them (issue 17, 9g)
        assert!(
            out.contains("kinematic, friction exponential = { static_coefficient = 0.3283, dynamic_coefficient = 0.2925, decay = 81.3 }"),
            "{out}"
        );
        assert!(out.contains("penalty (1e13 Pa/m), friction coulomb = { coefficient = 0.15 }"), "{out}");
        assert!(!out.contains("Some(") && !out.contains("Exponential {"), "Rust's debug form in:\n{out}");
    }
}

#[test]
fn check_runs_the_pre_run_checks_of_the_discretised_model() {
    // a rotor whose inertia is left out: the model builds, but an integrator could not
    // move its free rotation
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(common::case("verification/torsional_chain.toml")).unwrap();
    let text = text.replace("inertia = [0.0, 0.0, 0.01]", "inertia = [0.0, 0.0, 0.0]");
    let case = dir.path().join("massless.toml");
    std::fs::write(&case, text).unwrap();
    let o = common::groan(dir.path(), &["check", case.to_str().unwrap()]);
    assert!(!o.status.success(), "a free rotation without inertia passed the check");
    let err = common::stderr(&o);
    assert!(err.contains("reference point A, dof rz is free but has no mass") && err.contains("an inertia"), "{err}");
}

/// `groan check --json` gives as data what the text prints: parts, connections, contact
/// pairs, each pressure's area and force, and the static solution's normal force of each
/// pair (issue 17, 9g). On the block pressed onto a disc by 2,500 Pa on 4 cm^2, the static
/// solution presses it with exactly that 1 N.
#[test]
fn check_json_gives_pressures_and_the_static_normal_forces() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::case("verification/friction_oscillator_on_disc.toml");
    let o = common::groan(dir.path(), &["check", case.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&common::stdout(&o)).expect("one JSON object");
    assert!(v["parts"].as_array().is_some_and(|p| !p.is_empty()), "{v}");
    assert!(v["connections"].is_array() && v["contacts"][0]["name"] == "block_on_belt", "{v}");
    let p = &v["pressures"][0];
    let (area, force) = (p["area_m2"].as_f64().unwrap(), p["force_n"].as_f64().unwrap());
    assert!((area - 4e-4).abs() < 1e-12 && (force - 1.0).abs() < 1e-9, "{p}");
    let normal = v["clamp_force_n"]["block_on_belt"].as_f64().expect("the pair's static normal force");
    assert!((normal - 1.0).abs() < 1e-6, "static normal force {normal} N against the 1 N load");
    assert_eq!(v["static_solution"]["pairs"][0]["name"], "block_on_belt");
}

#[test]
fn check_defaults_to_the_paper_case() {
    let o = common::groan(&common::root(), &["check"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(common::stdout(&o).contains("case creep_groan_downhill"));
}

#[test]
fn mesh_json_has_the_documented_shape() {
    let o = common::groan(&common::root(), &["mesh", "--json"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).expect("valid JSON");
    let parts = v["parts"].as_object().unwrap();
    assert_eq!(parts.len(), 10);
    let mut total = 0;
    for (name, p) in parts {
        let n = p["nodes"].as_u64().unwrap();
        assert!(n > 0, "{name}");
        total += n;
        assert!(p["elements"]["C3D8I"].as_u64().unwrap() > 0, "{name}");
        assert!(p["elements"]["C3D6"].is_u64(), "{name}");
        assert!(p["min_scaled_jacobian"].as_f64().unwrap() > 0.0, "{name}");
        assert!(p["max_aspect_ratio"].as_f64().unwrap() >= 1.0, "{name}");
    }
    assert_eq!(v["total_nodes"].as_u64().unwrap(), total);
    let sets = v["sets"].as_object().unwrap();
    for s in [
        "disc.friction_inner",
        "disc.friction_outer",
        "inner_lining.friction_face",
        "outer_lining.friction_face",
        "inner_lining.backplate_face",
        "inner_backplate.lining_face",
        "piston.bottom",
        "caliper.cavity",
        "inner_backplate.piston_face",
        "piston.backplate_face",
        "outer_backplate.finger_face",
        "caliper.finger_face",
        "inner_backplate.spring_leading",
        "anchor.spring_outer_trailing",
        "disc.bolt_holes",
        "anchor.pin_holes",
        "guide_pin_1.bushing_centre",
        "guide_pin_2.bushing_centre",
        "caliper.accelerometer",
        "inner_lining.fig18_node_1",
        "inner_lining.fig18_node_5",
    ] {
        assert!(sets.get(s).and_then(Value::as_u64).unwrap_or(0) > 0, "set {s} missing or empty");
    }
    assert_eq!(sets["caliper.accelerometer"], 1);
}

#[test]
fn mesh_part_inp_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let inp = dir.path().join("pad.inp");
    let case = common::case("creep_groan_downhill.toml");
    let o = common::groan(
        dir.path(),
        &["mesh", case.to_str().unwrap(), "--part", "inner_lining", "--inp", inp.to_str().unwrap(), "--json"],
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let n = v["parts"]["inner_lining"]["nodes"].as_u64().unwrap() as usize;
    let text = std::fs::read_to_string(&inp).unwrap();
    for kw in [
        "*NODE",
        "*ELEMENT, TYPE=C3D8I, ELSET=INNER_LINING",
        "*ELASTIC, TYPE=ENGINEERING CONSTANTS",
        "*ORIENTATION",
        "*SOLID SECTION",
        "*SURFACE, NAME=INNER_LINING__FRICTION_FACE",
    ] {
        assert!(text.contains(kw), "{kw} missing from the export");
    }
    let m = groan::mesh::inp::read_mesh(&inp).unwrap();
    assert_eq!(m.nodes.len(), n);
    // a case can take the exported mesh back as a part
    let rig =
        "[case]\nname = \"reimport\"\n[materials.lining]\ndensity = 3080.0\nelastic.isotropic = { youngs_modulus = 15.1e9, poisson_ratio = 0.2 }\n\
         [parts.pad]\nmesh.inp = { file = \"pad.inp\", elset = \"INNER_LINING\" }\nmaterial = \"lining\"\n\
         [solver]\nmethod = \"explicit\"\nend_time = 0.1\ndamping = { rayleigh_alpha = 0.0, rayleigh_beta = 0.0 }\n\
         [output]\nhistory_rate = 1000.0\nmesh_rate = 10.0\n";
    std::fs::write(dir.path().join("rig.toml"), rig).unwrap();
    let o = common::groan(dir.path(), &["mesh", "rig.toml", "--json"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["parts"]["pad"]["nodes"].as_u64().unwrap() as usize, n);
    assert!(v["sets"]["pad.inner_lining__friction_face"].as_u64().unwrap() > 0);
}

#[test]
fn mesh_save_writes_a_readable_recording() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("mesh.rrd");
    let o = common::groan(&common::root(), &["mesh", "--save", rrd.to_str().unwrap()]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(common::stdout(&o).contains("rerun"), "says how to open it");
    let chunks = common::read_rrd(&rrd);
    for part in groan::mesh::brake::PART_NAMES {
        let path = format!("/brake/{part}");
        let c = chunks.iter().find(|c| c.entity == path).unwrap_or_else(|| panic!("{path} missing"));
        assert!(c.is_static);
        assert!(c.components.iter().any(|d| d.contains("triangle_indices")), "{path}: {:?}", c.components);
    }
    for s in ["/sets/disc/bolt_holes", "/sets/inner_lining/friction_face", "/sets/caliper/accelerometer"] {
        assert!(chunks.iter().any(|c| c.entity == s), "{s} missing");
    }
    // the properties every recording carries
    for p in ["/__properties/case", "/__properties/case_file", "/__properties/version"] {
        assert!(chunks.iter().any(|c| c.entity == p), "{p} missing");
    }
}

#[test]
fn unknown_part_is_an_error() {
    let o = common::groan(&common::root(), &["mesh", "--part", "rotor"]);
    assert!(!o.status.success());
    let e = common::stderr(&o);
    assert!(e.contains("rotor") && e.contains("disc") && !e.contains("panicked"), "{e}");
}

#[test]
fn run_writes_the_time_history_and_balances_energy() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::root().join("cases/verification/friction_oscillator.toml");
    let o = common::groan(dir.path(), &["run", case.to_str().unwrap(), "--end-time", "0.1", "--out", "res"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let text = common::stdout(&o);
    assert!(text.contains("finished at t = 0.100"), "{text}");
    let csv = std::fs::read_to_string(dir.path().join("res/series.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(header[0], "time [s]");
    assert!(
        header.iter().all(|h| h.ends_with(']') && h.contains(" [")),
        "every column reads `name [unit]`: {header:?}"
    );
    // 2 kHz history over 0.1 s
    assert!((199..=202).contains(&(lines.len() - 1)), "{} rows", lines.len() - 1);
    let col =
        |name: &str| header.iter().position(|h| h.starts_with(name)).unwrap_or_else(|| panic!("no column {name}"));
    let last: Vec<f64> = lines.last().unwrap().split(',').map(|v| v.parse().unwrap()).collect();
    let (w, err) = (last[col("external work")], last[col("energy balance error")]);
    assert!((err / w).abs() < 0.01, "balance error {err} of {w}");
    // the rigid-plane pair's normal force: the block's 1 N
    assert!((last[col("block_on_belt normal force")] - 1.0).abs() < 0.02);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("res/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["ended"], "finished");
    assert!(summary["steps"].as_u64().unwrap() > 100_000);
    assert!(summary["energy_balance_error"].as_f64().unwrap() < 0.01);
    assert!(summary["first_slip_time_s"].is_null(), "a rigid-plane pair is no lining");
    // stages come from the caliper accelerometer, which this rig has not
    assert_eq!(summary["stages"].as_array().map(|a| a.len()), Some(0));
    assert!(summary["stages_note"].as_str().unwrap().contains("no channel `accelerometer acceleration x`"));
    // the per-node contact states: the 4 slave nodes once, then per sample the time and
    // a state byte and an f32 pressure per node
    let nodes = std::fs::read_to_string(dir.path().join("res/contact_nodes.csv")).unwrap();
    assert_eq!(nodes.lines().count(), 1 + 4);
    let bin = std::fs::read(dir.path().join("res/contact_states.bin")).unwrap();
    let samples = lines.len() - 1;
    assert_eq!(bin.len(), samples * (8 + 4 * 5));
    let last_rec = &bin[bin.len() - 28..];
    let t = f64::from_le_bytes(last_rec[..8].try_into().unwrap());
    assert!((t - last[0]).abs() < 1e-9, "record time {t} vs series {}", last[0]);
    let p = f32::from_le_bytes(last_rec[9..13].try_into().unwrap());
    assert!(last_rec[8] <= 2 && (p - 2500.0).abs() < 100.0, "state {} pressure {p}", last_rec[8]);
}

#[test]
fn ctrl_c_stops_a_run_and_keeps_the_history() {
    stop_a_run_with("-INT");
}

#[test]
fn sigterm_stops_a_run_as_ctrl_c_does() {
    // what a batch queue sends at the end of a job's time
    stop_a_run_with("-TERM");
}

/// Runs the ring rig, stops it with `signal` once rows are written, and checks that every
/// written row is whole, the recording complete and a checkpoint written at the stop.
fn stop_a_run_with(signal: &str) {
    let dir = tempfile::tempdir().unwrap();
    let case = common::root().join("cases/verification/friction_oscillator_on_disc.toml");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_groan"))
        .args(["run", case.to_str().unwrap(), "--out", "res"])
        .current_dir(dir.path())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let history = dir.path().join("res/series.csv");
    // wait until the run has written some rows, then interrupt it
    let t0 = std::time::Instant::now();
    while std::fs::metadata(&history).map(|m| m.len()).unwrap_or(0) < 20_000 && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let status = std::process::Command::new("kill").args([signal, &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let o = child.wait_with_output().unwrap();
    // the exit code of an interrupted run, for a queue to requeue it
    assert_eq!(o.status.code(), Some(4), "{}", common::stderr(&o));
    let text = common::stdout(&o);
    assert!(text.contains("stopped (Ctrl-C or SIGTERM) at t = "), "{text}");
    let err = common::stderr(&o);
    assert!(err.contains("stopped: the run was interrupted at t = ") && err.contains("--resume res"), "{err}");
    let status: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("res/status.json")).unwrap()).unwrap();
    assert_eq!(status["state"], "stopped", "{status}");
    let csv = std::fs::read_to_string(&history).unwrap();
    let rows = csv.lines().count() - 1;
    assert!(rows > 10, "{rows} rows kept");
    // every row whole: the file ends with a complete line
    assert!(csv.ends_with('\n'));
    let columns = csv.lines().next().unwrap().split(',').count();
    assert!(csv.lines().skip(1).all(|l| l.split(',').count() == columns), "a partial row");
    // the recording is complete and readable, with every row that was written
    assert!(text.contains("recording: "), "{text}");
    let chunks = common::read_rrd(&dir.path().join("res/friction_oscillator_on_disc.rrd"));
    let logged = common::rows(&chunks, "/plots/energies");
    assert_eq!(logged, rows);
    // the stop is a checkpoint: it saw every row
    let checkpoint: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("res/checkpoint.json")).unwrap()).unwrap();
    assert_eq!(checkpoint["series_bytes"].as_u64().unwrap(), csv.len() as u64);
}

#[test]
fn a_free_rotation_without_inertia_is_refused_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(common::root().join("cases/verification/torsional_chain.toml")).unwrap();
    let text = text.replace("inertia = [0.0, 0.0, 0.01]", "inertia = [0.0, 0.0, 0.0]");
    std::fs::write(dir.path().join("chain.toml"), text).unwrap();
    let o = common::groan(dir.path(), &["run", "chain.toml", "--end-time", "0.01"]);
    assert!(!o.status.success());
    let err = common::stderr(&o);
    assert!(err.contains("reference point A, dof rz") && err.contains("inertia"), "{err}");
}

#[test]
fn run_reports_what_mass_scaling_adds_and_shifts() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(common::root().join("cases/verification/cantilever_step.toml")).unwrap();
    let text = text.replace("[solver]\n", "[solver]\nmass_scaling_time_step = 4.0e-6\n");
    std::fs::write(dir.path().join("scaled.toml"), text).unwrap();
    let o = common::groan(dir.path(), &["run", "scaled.toml", "--end-time", "0.0005"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let out = common::stdout(&o);
    assert!(out.contains("mass scaling to 4.00e-6 s: 80 elements"), "{out}");
    assert!(out.contains("    beam: +"), "added mass per part: {out}");
    // the first bending mode, 210.4 Hz unscaled, drops with the added mass
    assert!(out.contains("mode 210.") && out.contains("%)"), "mode shift: {out}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/cantilever_step/summary.json")).unwrap())
            .unwrap();
    assert!(summary["added_mass_fraction"].as_f64().unwrap() > 1.0);
}

#[test]
fn a_resumed_implicit_run_continues_to_the_same_bits() {
    // HHT-alpha with exact contact on the turning ring: the contact forces, maps and the
    // compliance matrix in use must survive the checkpoint
    let dir = tempfile::tempdir().unwrap();
    let case = common::root().join("cases/verification/friction_oscillator_on_disc.toml");
    let case = case.to_str().unwrap();
    let implicit = ["--method", "implicit", "--time-step", "1e-4"];
    let args = |end: &'static str, out: &'static str| -> Vec<&str> {
        [&["run", case, "--end-time", end, "--out", out][..], &implicit[..]].concat()
    };
    let whole = common::groan(dir.path(), &args("0.08", "whole"));
    assert!(whole.status.success(), "{}", common::stderr(&whole));
    assert!(common::stdout(&whole).contains("implicit HHT-alpha -0.3333"), "{}", common::stdout(&whole));
    let first = common::groan(dir.path(), &[&args("0.04", "legs")[..], &["--checkpoint-interval", "0.01"]].concat());
    assert!(first.status.success(), "{}", common::stderr(&first));
    let second = common::groan(dir.path(), &["run", "--resume", "legs", "--end-time", "0.08"]);
    assert!(second.status.success(), "{}", common::stderr(&second));
    assert!(common::stdout(&second).contains("resuming at t = 0.040"), "{}", common::stdout(&second));
    for f in ["series.csv", "contact_states.bin"] {
        let a = std::fs::read(dir.path().join("whole").join(f)).unwrap();
        let b = std::fs::read(dir.path().join("legs").join(f)).unwrap();
        assert!(a.len() > 100, "{f} is empty");
        assert!(a == b, "{f} differs after the resume ({} vs {} bytes)", a.len(), b.len());
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("legs/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["integrator"]["method"], "implicit HHT-alpha, exact contact");
    assert_eq!(summary["time_step_s"], 1e-4);
    // the block slides and sticks again in these 0.08 s
    assert!(summary["stick_slip_cycles"].as_u64().unwrap() >= 1, "{summary}");
}

#[test]
fn a_resumed_run_continues_to_the_same_bits() {
    // kinematic two-body contact with sticking and sliding, a spin-framed ring and a
    // penalty-free rig: the whole state must survive the checkpoint
    let dir = tempfile::tempdir().unwrap();
    let case = common::root().join("cases/verification/friction_oscillator_on_disc.toml");
    let case = case.to_str().unwrap();
    let whole = common::groan(dir.path(), &["run", case, "--end-time", "0.06", "--out", "whole"]);
    assert!(whole.status.success(), "{}", common::stderr(&whole));
    // the same run in two legs: to 0.03 s, then resumed to 0.06 s
    let first = common::groan(
        dir.path(),
        &["run", case, "--end-time", "0.03", "--out", "legs", "--checkpoint-interval", "0.01"],
    );
    assert!(first.status.success(), "{}", common::stderr(&first));
    let second = common::groan(dir.path(), &["run", "--resume", "legs", "--end-time", "0.06"]);
    assert!(second.status.success(), "{}", common::stderr(&second));
    assert!(common::stdout(&second).contains("resuming at t = 0.030"), "{}", common::stdout(&second));
    // the resumed leg keeps the first leg's checkpoint interval (not the default 0.05 s)
    assert!(common::stdout(&second).contains("a checkpoint every 0.01 s"), "{}", common::stdout(&second));
    let checkpoint: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("legs/checkpoint.json")).unwrap()).unwrap();
    assert_eq!(checkpoint["checkpoint_interval"], 0.01);
    for f in ["series.csv", "contact_states.bin", "contact_nodes.csv"] {
        let a = std::fs::read(dir.path().join("whole").join(f)).unwrap();
        let b = std::fs::read(dir.path().join("legs").join(f)).unwrap();
        assert!(a.len() > 100, "{f} is empty");
        assert!(a == b, "{f} differs after the resume ({} vs {} bytes)", a.len(), b.len());
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("legs/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["resumed"], true);
    // the continuation's recording is the same recording, so that `rerun rrd merge` of the
    // two files is one
    let first = common::recording_ids(&dir.path().join("legs/friction_oscillator_on_disc.rrd"));
    let second = common::recording_ids(&dir.path().join("legs/friction_oscillator_on_disc_from_0.0300s.rrd"));
    assert_eq!(first.len(), 1);
    assert_eq!(first, second);
    assert_ne!(first, common::recording_ids(&dir.path().join("whole/friction_oscillator_on_disc.rrd")));
}

#[test]
fn rows_lie_on_the_output_grid_whatever_the_solver_step() {
    // issue 17, 9a: 20 kHz rows from an explicit run at 1.19e-6 s (42 steps a row) fell on
    // the solver's steps, so their spacing varied by 2% and the run's own analysis
    // refused its series
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(common::case("verification/friction_stability_growing.toml")).unwrap();
    assert!(text.contains("history_rate = 2000.0"));
    let case = dir.path().join("fast_rows.toml");
    std::fs::write(&case, text.replace("history_rate = 2000.0", "history_rate = 20000.0")).unwrap();
    let o = common::groan(
        dir.path(),
        &["run", case.to_str().unwrap(), "--end-time", "0.06", "--out", "rows", "--no-recording"],
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
    let series = std::fs::read_to_string(dir.path().join("rows/series.csv")).unwrap();
    let times: Vec<f64> =
        series.lines().skip(1).map(|l| l.split(',').next().unwrap().parse::<f64>().unwrap()).collect();
    assert!(times.len() > 1000, "{} rows", times.len());
    for (k, t) in times.iter().enumerate() {
        let grid = (k + 1) as f64 * 5e-5;
        assert!((t - grid).abs() < 1e-9, "row {k} at {t} s, the grid's time is {grid} s");
    }
    let summary = std::fs::read_to_string(dir.path().join("rows/summary.json")).unwrap();
    assert!(!summary.contains("evenly spaced"), "{summary}");
}

#[test]
fn a_checkpoint_of_another_format_is_refused_with_its_version() {
    // a checkpoint as groan wrote them before the format number: the integrator's state
    // under its scheme's name
    let dir = tempfile::tempdir().unwrap();
    let case = common::root().join("cases/verification/torsional_chain.toml");
    let case = case.to_str().unwrap();
    let run = common::groan(dir.path(), &["run", case, "--end-time", "0.01", "--out", "old", "--no-recording"]);
    assert!(run.status.success(), "{}", common::stderr(&run));
    let path = dir.path().join("old/checkpoint.json");
    let mut checkpoint: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let state = checkpoint["integrator"]["state"].clone();
    checkpoint["integrator"] = serde_json::json!({ "explicit": state });
    std::fs::write(&path, serde_json::to_string(&checkpoint).unwrap()).unwrap();
    let resumed = common::groan(dir.path(), &["run", "--resume", "old", "--end-time", "0.02"]);
    assert!(!resumed.status.success(), "an old checkpoint was taken");
    let err = common::stderr(&resumed);
    assert!(err.contains("format 1") && err.contains("reads format 2") && err.contains("run the case again"), "{err}");
}

#[test]
fn compare_checks_the_implicit_path_against_the_explicit_reference() {
    // the block on the turning ring, 0.04 s on both paths (the case's explicit step and
    // HHT-alpha at 1e-4 s), then the implicit run checked against the explicit one
    let dir = tempfile::tempdir().unwrap();
    let case = common::root().join("cases/verification/friction_oscillator_on_disc.toml");
    let case = case.to_str().unwrap();
    let explicit = common::groan(dir.path(), &["run", case, "--end-time", "0.04", "--out", "exp", "--no-recording"]);
    assert!(explicit.status.success(), "{}", common::stderr(&explicit));
    let implicit = common::groan(
        dir.path(),
        &[
            "run",
            case,
            "--end-time",
            "0.04",
            "--out",
            "imp",
            "--no-recording",
            "--method",
            "implicit",
            "--time-step",
            "1e-4",
        ],
    );
    assert!(implicit.status.success(), "{}", common::stderr(&implicit));
    // a run against itself differs nowhere
    let same = common::groan(dir.path(), &["compare", "exp", "exp", "--json"]);
    assert!(same.status.success(), "{}", common::stderr(&same));
    let c: Value = serde_json::from_str(&common::stdout(&same)).unwrap();
    let quantities = c["quantities"].as_array().unwrap();
    assert!(quantities.len() >= 5, "{c}");
    assert!(quantities.iter().all(|q| q["whole_span"] == 0.0), "{c}");
    assert!(c.as_object().unwrap().contains_key("parting_s") && c["parting_s"].is_null(), "never parts: {c}");
    // the two paths: the block's slide within 1e-3 of its largest displacement
    let o = common::groan(dir.path(), &["compare", "exp", "imp", "--json", "--at", "0.02"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let c: Value = serde_json::from_str(&common::stdout(&o)).unwrap();
    let q = |name: &str| c["quantities"].as_array().unwrap().iter().find(|q| q["name"] == name).unwrap().clone();
    let slide = q("block_on_belt lining tangential displacement");
    assert!(slide["whole_span"].as_f64().unwrap() < 1e-3, "{slide}");
    let v = &slide["values"][0];
    assert_eq!(v[0], 0.02);
    assert!((v[1].as_f64().unwrap() - v[2].as_f64().unwrap()).abs() < 1e-6, "{v}");
    assert!((c["end_s"].as_f64().unwrap() - 0.04).abs() < 1e-3, "{c}");
    assert!(c["reference"]["first_slip_s"].as_f64().is_some(), "the block slides from the start");
    assert!(c["parting_s"].is_null(), "the paths' slip speeds stay together: {c}");
    // the table names every quantity; a tolerance tighter than the paths agree fails
    // and names what departs
    let table = common::groan(dir.path(), &["compare", "exp", "imp", "--quantity", "clamp force"]);
    assert!(common::stdout(&table).contains("block_on_belt clamp force [N]"), "{}", common::stdout(&table));
    let strict = common::groan(dir.path(), &["compare", "exp", "imp", "--tolerance", "1e-9"]);
    assert!(!strict.status.success());
    assert!(common::stderr(&strict).contains("depart by more than 1e-9 of their peak"), "{}", common::stderr(&strict));
    let loose =
        common::groan(dir.path(), &["compare", "exp", "imp", "--quantity", "displacement", "--tolerance", "0.01"]);
    assert!(loose.status.success(), "{}", common::stderr(&loose));
    // several runs: an ensemble, each against the reference, side by side with the spread
    let ensemble = common::groan(dir.path(), &["compare", "exp", "exp", "imp"]);
    assert!(ensemble.status.success(), "{}", common::stderr(&ensemble));
    let text = common::stdout(&ensemble);
    assert!(text.contains("2 runs against the reference exp") && text.contains("spread of all 3"), "{text}");
    let e = common::groan(dir.path(), &["compare", "exp", "exp", "imp", "--json"]);
    let c: Value = serde_json::from_str(&common::stdout(&e)).unwrap();
    let members = c["members"].as_array().unwrap();
    assert_eq!(members.len(), 3, "{c}");
    assert_eq!(members[2]["path"], "imp");
    let first = c["spread"]["first slip [s]"].as_array().unwrap();
    let slips: Vec<f64> = members.iter().map(|m| m["stick_slip"]["first_slip_s"].as_f64().unwrap()).collect();
    assert_eq!(first[0].as_f64().unwrap(), slips.iter().copied().fold(f64::INFINITY, f64::min), "{c}");
    assert_eq!(first[1].as_f64().unwrap(), slips.iter().copied().fold(f64::NEG_INFINITY, f64::max), "{c}");
    // what is not a run says what to give
    let none = common::groan(dir.path(), &["compare", "exp", "nowhere"]);
    assert!(!none.status.success());
    assert!(common::stderr(&none).contains("has no series.csv"), "{}", common::stderr(&none));
}

#[test]
fn run_takes_another_mesh_density_and_names_its_folder_after_it() {
    // the paper's case on the coarse mesh, 10 implicit steps of the pressure ramp
    let dir = tempfile::tempdir().unwrap();
    let case = common::case("creep_groan_downhill.toml");
    let o = common::groan(
        dir.path(),
        &["run", case.to_str().unwrap(), "--refinement", "coarse", "--end-time", "0.0005", "--cache", "cache"],
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
    let path = dir.path().join("out/creep_groan_downhill_coarse/summary.json");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(summary["refinement"], "coarse");
    assert_eq!(summary["steps"], 10);
    let nodes = summary["nodes"].as_u64().unwrap();
    assert!((5_000..14_000).contains(&nodes), "{nodes} nodes");
    for k in 1..=5 {
        let m = summary["friction_ratio_max"][format!("lining_node_{k}")].as_f64().unwrap();
        assert!((0.0..=0.3283 + 1e-9).contains(&m), "node {k}: {m}");
    }
}

#[test]
fn a_run_saves_a_recording_with_its_series_contact_maps_mesh_frames_and_properties() {
    let dir = tempfile::tempdir().unwrap();
    // the paper's case with mesh frames every 0.5 ms
    let text = std::fs::read_to_string(common::root().join("cases/creep_groan_downhill.toml")).unwrap();
    let text = text.replace("mesh_rate = 100.0", "mesh_rate = 2000.0");
    assert!(text.contains("mesh_rate = 2000.0"));
    let case = dir.path().join("creep_groan_downhill.toml");
    std::fs::write(&case, text).unwrap();
    let o = common::groan(
        &common::root(),
        &[
            "run",
            case.to_str().unwrap(),
            "--end-time",
            "0.004",
            "--out",
            dir.path().join("r").to_str().unwrap(),
            "--cache",
            dir.path().join("cache").to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
    let out = common::stdout(&o);
    assert!(out.contains("recording: ") && out.contains("creep_groan_downhill.rrd"), "{out}");
    let chunks = common::read_rrd(&dir.path().join("r/creep_groan_downhill.rrd"));
    let entities: std::collections::BTreeSet<&str> = chunks.iter().map(|c| c.entity.as_str()).collect();
    for e in [
        "/brake/disc",
        "/brake/caliper",
        "/contact/inner_lining/state",
        "/contact/outer_lining/pressure",
        "/plots/velocities",
        "/plots/energies",
        "/plots/caliper",
        "/plots/friction",
        "/__properties/case",
        "/__properties/solver",
    ] {
        assert!(entities.contains(e), "no {e} in {entities:?}");
    }
    // every series row, sample for sample: the series.csv rows
    let csv = std::fs::read_to_string(dir.path().join("r/series.csv")).unwrap();
    let rows = csv.lines().count() - 1;
    let logged = common::rows_on(&chunks, "/plots/energies", "sim_time");
    assert_eq!(logged, rows);
    // a plot's series in one entity (a viewer slows with hundreds): the 131 columns in 8
    let plots = entities.iter().filter(|e| e.starts_with("/plots/")).count();
    assert!(csv.lines().next().unwrap().split(',').count() > 100 && plots == 8, "{plots} plot entities");
    assert!(entities.len() < 60, "{} entities: {entities:?}", entities.len());
    // the mesh frames: every 0.5 ms from t = 0, less those the run says it dropped
    let said = out.split(" mesh frames").next().unwrap().rsplit(", ").next().unwrap().to_string();
    let (kept, of) = said.split_once(" of ").unwrap();
    let (kept, of): (usize, usize) = (kept.parse().unwrap(), of.parse().unwrap());
    assert_eq!(of, 9, "{out}");
    let drawn: usize = chunks
        .iter()
        .filter(|c| {
            c.entity == "/brake/caliper" && !c.is_static && c.components.iter().any(|d| d.contains("vertex_colors"))
        })
        .map(|c| c.rows)
        .sum();
    assert_eq!(drawn, kept + 1, "the mesh frames and the undeformed skin at t = 0");
    // lining nodes change state as the pressure comes on
    let rrd0 = dir.path().join("r/creep_groan_downhill.rrd");
    let states = common::read_values(&rrd0, "/contact/inner_lining/state", "Points2D:class_ids", "sim_time");
    assert_eq!(states.len(), rows, "a contact frame a sample");
    let changed = (0..states[0].1.len()).filter(|&k| states.iter().any(|s| s.1[k] != states[0].1[k])).count();
    assert!(changed > 0, "no inner lining node changed state in 4 ms");
    assert!(states.iter().flat_map(|s| &s.1).all(|&c| c <= 2.0), "class ids are separated / stick / slip");
    // and value for value (series.csv prints 10 digits)
    let rrd = dir.path().join("r/creep_groan_downhill.rrd");
    let energies = common::read_values(&rrd, "/plots/energies", "Scalars:scalars", "sim_time");
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').map(|h| h.split(" [").next().unwrap()).collect();
    let (_, members) =
        groan::output::rerun_run::plot_entities(&header).into_iter().find(|(g, _)| *g == "energies").unwrap();
    assert!(members.contains(&header.iter().position(|h| *h == "external work").unwrap()));
    assert_eq!(energies.len(), rows);
    for (line, (t, v)) in csv.lines().skip(1).zip(&energies) {
        let cells: Vec<f64> = line.split(',').map(|c| c.parse().unwrap()).collect();
        assert!((t.unwrap() - cells[0]).abs() < 1e-9, "time {t:?} against {}", cells[0]);
        assert_eq!(v.len(), members.len());
        for (x, &k) in v.iter().zip(&members) {
            assert!((x - cells[k]).abs() <= 1e-9 * cells[k].abs().max(1e-12), "{x} against {}", cells[k]);
        }
    }
}

#[test]
fn compare_runs_both_cases_into_one_recording_each_under_its_prefix() {
    let dir = tempfile::tempdir().unwrap();
    let rigs = common::root().join("cases/verification");
    let o = common::groan(
        dir.path(),
        &[
            "run",
            rigs.join("friction_oscillator.toml").to_str().unwrap(),
            "--compare",
            rigs.join("stick_hold.toml").to_str().unwrap(),
            "--end-time",
            "0.02",
            "--out",
            "cmp",
        ],
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
    let out = common::stdout(&o);
    assert!(out.contains("run 1 of 2: friction_oscillator") && out.contains("run 2 of 2: stick_hold"), "{out}");
    for d in ["cmp/friction_oscillator/series.csv", "cmp/stick_hold/series.csv"] {
        assert!(dir.path().join(d).is_file(), "{d}");
    }
    let chunks = common::read_rrd(&dir.path().join("cmp/friction_oscillator_vs_stick_hold.rrd"));
    for run in ["friction_oscillator", "stick_hold"] {
        let csv = std::fs::read_to_string(dir.path().join(format!("cmp/{run}/series.csv"))).unwrap();
        let rows = csv.lines().count() - 1;
        // each run's series under its prefix, every row
        let logged = common::rows(&chunks, &format!("/{run}/plots/energies"));
        assert_eq!(logged, rows, "{run}");
        assert!(chunks.iter().any(|c| c.entity == format!("/__properties/{run}_case")), "{run}'s case text");
    }
    // nothing outside the two prefixes but the properties
    assert!(chunks.iter().all(|c| c.entity.starts_with("/friction_oscillator")
        || c.entity.starts_with("/stick_hold")
        || c.entity.starts_with("/__properties")));
}

#[test]
fn spawn_without_a_viewer_says_how_to_get_one_and_saves_instead() {
    let dir = tempfile::tempdir().unwrap();
    let rig = common::root().join("cases/verification/friction_oscillator.toml");
    // a PATH with no `rerun` on it
    let empty = dir.path().join("bin");
    std::fs::create_dir_all(&empty).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_groan"))
        .args(["run", rig.to_str().unwrap(), "--end-time", "0.01", "--out", "r", "--spawn"])
        .current_dir(dir.path())
        .env("PATH", &empty)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    let out = common::stdout(&o);
    assert!(out.contains("pip install rerun-sdk==0.36.3") && out.contains("--web-viewer"), "{out}");
    assert!(out.contains("saving the recording to"), "{out}");
    let rrd = dir.path().join("r/friction_oscillator.rrd");
    assert!(!common::read_rrd(&rrd).is_empty(), "the saved recording decodes");
}

#[test]
fn the_reduced_path_runs_caches_its_modes_and_resumes_to_the_same_bits() {
    // the turning ring at the velocity level: the modes are built and cached by the first
    // run, read by the others; the contact's forces, maps and compliance matrix survive
    // the checkpoint
    let dir = tempfile::tempdir().unwrap();
    let case = common::root().join("cases/verification/friction_oscillator_on_disc.toml");
    let case = case.to_str().unwrap();
    let reduced = ["--method", "reduced", "--time-step", "1e-4", "--cache", "cache"];
    let args = |end: &'static str, out: &'static str| -> Vec<&str> {
        [&["run", case, "--end-time", end, "--out", out][..], &reduced[..]].concat()
    };
    let whole = common::groan(dir.path(), &args("0.08", "whole"));
    assert!(whole.status.success(), "{}", common::stderr(&whole));
    let text = common::stdout(&whole);
    assert!(text.contains("modes below 5000 Hz") && text.contains("built and cached in"), "{text}");
    let first = common::groan(dir.path(), &[&args("0.04", "legs")[..], &["--checkpoint-interval", "0.01"]].concat());
    assert!(first.status.success(), "{}", common::stderr(&first));
    assert!(common::stdout(&first).contains("read from the cache"), "{}", common::stdout(&first));
    let second = common::groan(dir.path(), &["run", "--resume", "legs", "--end-time", "0.08", "--cache", "cache"]);
    assert!(second.status.success(), "{}", common::stderr(&second));
    assert!(common::stdout(&second).contains("resuming at t = 0.040"), "{}", common::stdout(&second));
    for f in ["series.csv", "contact_states.bin"] {
        let a = std::fs::read(dir.path().join("whole").join(f)).unwrap();
        let b = std::fs::read(dir.path().join("legs").join(f)).unwrap();
        assert!(a.len() > 100, "{f} is empty");
        assert!(a == b, "{f} differs after the resume ({} vs {} bytes)", a.len(), b.len());
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("legs/summary.json")).unwrap()).unwrap();
    assert!(summary["integrator"]["method"].as_str().unwrap().starts_with("reduced"), "{summary}");
    assert!(summary["stick_slip_cycles"].as_u64().unwrap() >= 1, "{summary}");
}

#[test]
fn a_step_longer_than_the_cases_converged_step_runs_with_a_warning_naming_it() {
    // the turning ring on the reduced path, its case saying it was checked converged at 5e-5 s
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(common::case("verification/friction_oscillator_on_disc.toml")).unwrap();
    let text = text.replace("[solver]\n", "[solver]\nconverged_time_step = 5.0e-5\n");
    std::fs::write(dir.path().join("ring.toml"), text).unwrap();
    let run = |dt: &str, out: &str| {
        let args = ["run", "ring.toml", "--method", "reduced", "--time-step", dt, "--end-time", "0.002", "--out", out];
        common::groan(dir.path(), &[&args[..], &["--cache", "cache", "--no-recording"]].concat())
    };
    let summary = |out: &str| -> Value {
        serde_json::from_str(&std::fs::read_to_string(dir.path().join(out).join("summary.json")).unwrap()).unwrap()
    };
    let long = run("1e-4", "long");
    assert!(long.status.success(), "{}", common::stderr(&long));
    let err = common::stderr(&long);
    assert!(
        err.contains("warning: the time step 1.000e-4 s is longer than this case's converged step 5.000e-5 s"),
        "{err}"
    );
    let s = summary("long");
    assert_eq!(s["converged_time_step_s"], 5e-5);
    assert!(s["step_warning"].as_str().is_some_and(|w| w.contains("converged_time_step")), "{s}");
    // at the converged step, and below it, no warning
    for (dt, out) in [("5e-5", "at"), ("2.5e-5", "below")] {
        let o = run(dt, out);
        assert!(o.status.success(), "{}", common::stderr(&o));
        assert!(!common::stderr(&o).contains("converged step"), "{}", common::stderr(&o));
        assert!(summary(out)["step_warning"].is_null());
    }
}

#[test]
fn a_batch_log_gets_plain_progress_lines_and_a_status_file_to_poll() {
    // stderr is a pipe here, as in a queue's log: lines, not a bar
    let dir = tempfile::tempdir().unwrap();
    let case = common::root().join("cases/verification/friction_oscillator_on_disc.toml");
    let o = common::groan(dir.path(), &["run", case.to_str().unwrap(), "--end-time", "0.03", "--out", "res"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let err = common::stderr(&o);
    assert!(!err.contains('\x1b') && !err.contains('\r'), "terminal control characters in a log:\n{err}");
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("progress: t = ")).collect();
    assert!(lines.len() >= 2, "a line at the start and one at the end:\n{err}");
    assert!(lines[0].contains("of 0.03 s") && lines[0].contains("steps/s"), "{}", lines[0]);
    let last = lines.last().unwrap();
    assert!(last.starts_with("progress: t = 0.03000 s of 0.03 s (100.0%)") && last.contains("finished"), "{last}");
    let read = |f: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("res").join(f)).unwrap()).unwrap()
    };
    let (status, summary) = (read("status.json"), read("summary.json"));
    assert_eq!(status["state"], "finished", "{status}");
    assert_eq!(status["steps"], summary["steps"]);
    assert_eq!(status["fraction_done"], 1.0);
    assert!(status["pid"].as_u64().is_some() && status["updated_utc"].as_str().unwrap().ends_with('Z'), "{status}");
    // the first slip so far, at the end: the summary's
    assert!(summary["first_slip_time_s"].as_f64().is_some(), "{summary}");
    assert_eq!(status["first_slip_time_s"], summary["first_slip_time_s"]);
    assert!(last.contains(&format!("first slip {:.4} s", summary["first_slip_time_s"].as_f64().unwrap())), "{last}");
    // no temporary file left beside it
    assert!(!dir.path().join("res/status.json.partial").exists());
}

#[test]
fn a_run_on_one_thread_gives_the_bits_of_a_run_on_every_core() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::root().join("cases/verification/friction_oscillator_on_disc.toml");
    let case = case.to_str().unwrap();
    let one = common::groan(dir.path(), &["--threads", "1", "run", case, "--end-time", "0.02", "--out", "one"]);
    assert!(one.status.success(), "{}", common::stderr(&one));
    let all = common::groan(dir.path(), &["run", case, "--end-time", "0.02", "--out", "all", "--threads", "64"]);
    assert!(all.status.success(), "{}", common::stderr(&all));
    for f in ["series.csv", "contact_states.bin"] {
        let a = std::fs::read(dir.path().join("one").join(f)).unwrap();
        assert!(a.len() > 100 && a == std::fs::read(dir.path().join("all").join(f)).unwrap(), "{f} differs");
    }
    let zero = common::groan(dir.path(), &["--threads", "0", "run", case]);
    assert_eq!(zero.status.code(), Some(2), "{}", common::stderr(&zero));
}

#[test]
fn a_set_value_runs_and_is_kept_in_the_summary_the_recording_and_the_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::root().join("cases/verification/friction_oscillator_on_disc.toml");
    let case = case.to_str().unwrap();
    let set = ["--set", "solver.end_time=0.02", "--set", "pressures.0.magnitude=5000.0"];
    let o = common::groan(
        dir.path(),
        &[&["run", case, "--out", "res", "--checkpoint-interval", "0.01"][..], &set].concat(),
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(common::stdout(&o).contains("finished at t = 0.020000 s"), "{}", common::stdout(&o));
    let read = |f: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("res").join(f)).unwrap()).unwrap()
    };
    let summary = read("summary.json");
    let given = serde_json::json!({ "solver.end_time": "0.02", "pressures[0].magnitude": "5000.0" });
    assert_eq!(summary["case_values_set"], given, "{summary}");
    assert_eq!(
        read("checkpoint.json")["values_set"],
        serde_json::json!([["solver.end_time", "0.02"], ["pressures[0].magnitude", "5000.0"]])
    );
    let chunks = common::read_rrd(&dir.path().join("res/friction_oscillator_on_disc.rrd"));
    assert!(chunks.iter().any(|c| c.entity == "/__properties/case_values_set"), "the recording does not say");
    // the pressure is the set one: the clamp differs from the file's
    let plain = common::groan(dir.path(), &["run", case, "--out", "plain", "--end-time", "0.02", "--no-recording"]);
    assert!(plain.status.success(), "{}", common::stderr(&plain));
    let clamp = |d: &str| {
        let r = groan::records::read_csv(&dir.path().join(d).join("series.csv")).unwrap();
        *r.channel("block_on_belt clamp force").unwrap().values.last().unwrap()
    };
    assert!(
        (clamp("res") / clamp("plain") - 5000.0 / pressure(case)).abs() < 1e-3,
        "{} {}",
        clamp("res"),
        clamp("plain")
    );
    // a resumed run is set up as it was started: with the set values
    let resumed = common::groan(dir.path(), &["run", "--resume", "res", "--end-time", "0.03"]);
    assert!(resumed.status.success(), "{}", common::stderr(&resumed));
    assert_eq!(read("summary.json")["case_values_set"], given);
    assert!(common::stdout(&resumed).contains("finished at t = 0.030000 s"), "{}", common::stdout(&resumed));
}

/// The file's magnitude of a case's first pressure, Pa.
fn pressure(case: &str) -> f64 {
    let c = groan::case::load(std::path::Path::new(case)).unwrap();
    c.pressures[0].magnitude
}

#[test]
fn export_writes_wav_files_with_their_scale_and_a_uff58_file_that_read_back_as_the_series() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::root().join("cases/verification/friction_oscillator_on_disc.toml");
    let run = common::groan(dir.path(), &["run", case.to_str().unwrap(), "--end-time", "0.05", "--out", "res"]);
    assert!(run.status.success(), "{}", common::stderr(&run));
    let speed = "block_on_belt lining tangential velocity";
    let clamp = "block_on_belt clamp force";
    let args = [
        "export",
        "res",
        "--wav",
        speed,
        "--rate",
        "8000",
        "--uff",
        clamp,
        "block_on_belt lining tangential velocity [m/s]",
    ];
    let o = common::groan(dir.path(), &args);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let series = groan::records::read_csv(&dir.path().join("res/series.csv")).unwrap();
    let out = dir.path().join("res/export");
    // the WAV: four samples a series row, the row's value at every fourth, in the sidecar's scale
    let sidecar: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join(format!("{}.wav.json", speed.replace(' ', "_")))).unwrap(),
    )
    .unwrap();
    let scale = sidecar["full_scale"].as_f64().unwrap();
    let names = [format!("{speed} [m/s]")];
    let wav =
        groan::records::read_wav(&out.join(format!("{}.wav", speed.replace(' ', "_"))), &names, &[scale]).unwrap();
    assert_eq!(wav.rate, 8000.0);
    let v = &series.channel(speed).unwrap().values;
    let peak = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(peak <= scale && scale <= 5.0 * peak, "full scale {scale} for a peak of {peak}");
    for (i, x) in v.iter().enumerate() {
        let y = wav.channels[0].values[4 * i];
        assert!((x - y).abs() < 1e-6 * scale, "row {i}: {x} vs {y}");
    }
    assert!(sidecar["read_back"].as_str().unwrap().contains(&format!("--calibration {scale}")), "{sidecar}");
    // the UFF58 file: both channels as written in series.csv, at its rate and start
    let uff = groan::records::uff58::read(&out.join("series.uff")).unwrap();
    assert_eq!(uff.len(), 2);
    for (c, name) in uff.iter().zip([clamp, speed]) {
        assert_eq!(c.channel.name, name);
        assert_eq!((c.start, c.rate), (series.start, series.rate));
        let s = &series.channel(name).unwrap().values;
        let peak = s.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(s.iter().zip(&c.channel.values).all(|(a, b)| (a - b).abs() <= 1e-10 * peak), "{name}");
    }
    assert_eq!(uff[0].channel.unit, "N");
    // `groan analyze` reads it
    let a = common::groan(dir.path(), &["analyze", "res/export/series.uff", "--json"]);
    assert!(a.status.success(), "{}", common::stderr(&a));
    assert!(common::stdout(&a).contains(clamp), "{}", common::stdout(&a));
    // binary: the same values to the bit
    let b = common::groan(dir.path(), &["export", "res", "--uff", clamp, "--binary"]);
    assert!(b.status.success(), "{}", common::stderr(&b));
    let binary = groan::records::uff58::read(&out.join("series.uff")).unwrap();
    assert_eq!(binary[0].channel.values, series.channel(clamp).unwrap().values);
    // a lining's slip speed: the lining's speed less the disc's
    let slip = common::groan(dir.path(), &["export", "res", "--uff", "block_on_belt slip speed [m/s]"]);
    assert!(slip.status.success(), "{}", common::stderr(&slip));
    let slip = groan::records::uff58::read(&out.join("series.uff")).unwrap();
    let disc = &series.channel("block_on_belt disc tangential velocity").unwrap().values;
    assert_eq!((slip[0].channel.name.as_str(), slip[0].channel.unit.as_str()), ("block_on_belt slip speed", "m/s"));
    assert!(slip[0]
        .channel
        .values
        .iter()
        .zip(v.iter().zip(disc))
        .all(|(s, (l, d))| (s - (l - d)).abs() <= 1e-10 * peak));
    // a channel the series does not have names those it has
    let bad = common::groan(dir.path(), &["export", "res", "--wav", "caliper"]);
    assert!(!bad.status.success());
    assert!(common::stderr(&bad).contains("no channel `caliper`") && common::stderr(&bad).contains(clamp));
}

/// The pad pressed on the turning ring to 0.11 s, with a recording and the fields for
/// ParaView at 200 Hz: it sticks, then slips at 0.094 s. Run once for the tests that read
/// it: the folder and the command's output.
fn pad_on_ring_run() -> &'static (tempfile::TempDir, std::process::Output) {
    static RUN: std::sync::OnceLock<(tempfile::TempDir, std::process::Output)> = std::sync::OnceLock::new();
    RUN.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let case = common::root().join("cases/verification/pad_on_ring.toml");
        let args = ["run", case.to_str().unwrap(), "--end-time", "0.11", "--out", "res"];
        let o = common::groan(dir.path(), &[&args[..], &["--fields", "vtu", "--mesh-rate", "200"]].concat());
        assert!(o.status.success(), "{}", common::stderr(&o));
        (dir, o)
    })
}

#[test]
fn the_progress_lines_first_slip_is_the_summarys_where_a_lining_sticks_first() {
    let (dir, o) = pad_on_ring_run();
    let read = |f: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("res").join(f)).unwrap()).unwrap()
    };
    let slip = read("summary.json")["first_slip_time_s"].as_f64().unwrap();
    assert!(slip > 0.05, "the pad slips at once ({slip} s): no test of the watcher");
    assert_eq!(read("status.json")["first_slip_time_s"].as_f64(), Some(slip));
    let err = common::stderr(o);
    let last = err.lines().rfind(|l| l.starts_with("progress: ")).unwrap();
    assert!(last.ends_with(&format!("first slip {slip:.4} s")), "{last}");
}

/// A VTU file's piece, read back by vtkio.
fn read_vtu(path: &std::path::Path) -> vtkio::model::UnstructuredGridPiece {
    let vtk = vtkio::Vtk::import(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let vtkio::model::DataSet::UnstructuredGrid { pieces, .. } = vtk.data else { panic!("not a grid") };
    pieces[0].load_piece_data(None).unwrap()
}

/// A point data array of a VTU piece, as f64.
fn point_data(piece: &vtkio::model::UnstructuredGridPiece, name: &str) -> Vec<f64> {
    piece
        .data
        .point
        .iter()
        .find_map(|a| match a {
            vtkio::model::Attribute::DataArray(d) if d.name == name => d.data.cast_into::<f64>(),
            _ => None,
        })
        .unwrap_or_else(|| panic!("no point data {name}"))
}

#[test]
fn the_fields_for_paraview_hold_the_runs_contact_states_and_slip() {
    let (dir, _) = pad_on_ring_run();
    let res = dir.path().join("res");
    let index = std::fs::read_to_string(res.join("pad_on_ring.pvd")).unwrap();
    let frames = groan::output::vtu_fields::read_index(&index);
    // a frame every 5 ms from the first step to 0.11 s
    assert!((22..=24).contains(&frames.len()), "{} frames", frames.len());
    assert!(frames.windows(2).all(|w| w[1].0 > w[0].0) && frames.last().unwrap().0 <= 0.11 + 1e-9);
    // the slave nodes (1-based numbers) and their areas
    let nodes: Vec<(usize, [f64; 3], f64)> = std::fs::read_to_string(res.join("contact_nodes.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            let f = |i: usize| v[i].parse::<f64>().unwrap();
            (v[1].parse().unwrap(), [f(2), f(3), f(4)], f(5))
        })
        .collect();
    let bin = std::fs::read(res.join("contact_states.bin")).unwrap();
    let record = 8 + 5 * nodes.len();
    let records: Vec<&[u8]> = bin.chunks(record).collect();
    let (mut compared, mut slipping) = (0, 0);
    for (t, file) in &frames {
        let piece = read_vtu(&res.join(file));
        let (status, press, x) =
            (point_data(&piece, "CSTATUS"), point_data(&piece, "CPRESS"), piece.points.cast_into::<f64>().unwrap());
        // the undeformed mesh, numbered as contact_nodes.csv numbers the nodes
        for (n, p, _) in &nodes {
            assert!((0..3).all(|d| (x[3 * (n - 1) + d] - p[d]).abs() < 1e-12), "node {n}");
        }
        // zero off the slave face
        let on: std::collections::HashSet<usize> = nodes.iter().map(|n| n.0 - 1).collect();
        assert!((0..status.len()).filter(|i| !on.contains(i)).all(|i| status[i] == 0.0 && press[i] == 0.0));
        // the record of the same step in contact_states.bin (rows fall due at steps of 6.25 us)
        let Some(rec) = records.iter().find(|r| {
            let rt = f64::from_le_bytes(r[..8].try_into().unwrap());
            rt <= t + 1e-12 && t - rt < 6.25e-6 - 1e-12
        }) else {
            continue;
        };
        compared += 1;
        for (k, (n, _, _)) in nodes.iter().enumerate() {
            let ours = rec[8 + 5 * k];
            let abaqus = [0.0, 2.0, 1.0][ours as usize];
            assert_eq!(status[n - 1], abaqus, "node {n} at {t} s: contact_states.bin says {ours}");
            let p = f32::from_le_bytes(rec[9 + 5 * k..13 + 5 * k].try_into().unwrap());
            assert_eq!(press[n - 1], p as f64, "node {n} at {t} s");
            slipping += (ours == 2) as usize;
        }
    }
    assert!(compared >= 10 && slipping > 0, "{compared} frames had a record of their step, {slipping} slipping nodes");
    // the last frame's slip: the pad's nodes' mean slip vector is as long as the series'
    // relative velocity integrates to. Not to the bit: only sliding nodes accumulate slip
    // (a sticking node's speed is zero), while the series' velocities are the pad's mean,
    // low-pass filtered; measured 7.7e-5 m against 8.4e-5 m. The nodes slip in differing
    // directions (the mean of their slips' lengths is 2.0e-4 m), so the test takes the
    // vectors' mean.
    let piece = read_vtu(&res.join(&frames.last().unwrap().1));
    let (s1, s2) = (point_data(&piece, "CSLIP1"), point_data(&piece, "CSLIP2"));
    let mean = |v: &[f64]| nodes.iter().map(|(n, _, _)| v[n - 1]).sum::<f64>() / nodes.len() as f64;
    let mean_slip = mean(&s1).hypot(mean(&s2));
    let csv = std::fs::read_to_string(res.join("series.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| h.starts_with(name)).unwrap();
    let (disc, lining) = (col("pad_on_ring disc tangential velocity"), col("pad_on_ring lining tangential velocity"));
    let rows: Vec<Vec<f64>> = csv.lines().skip(1).map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    let t_end = frames.last().unwrap().0;
    let relative = rows
        .windows(2)
        .filter(|w| w[1][0] <= t_end)
        .map(|w| 0.5 * (w[0][lining] - w[0][disc] + w[1][lining] - w[1][disc]) * (w[1][0] - w[0][0]))
        .sum::<f64>()
        .abs();
    assert!(relative > 1e-5, "the pad hardly slid: {relative} m");
    assert!((mean_slip - relative).abs() < 0.15 * relative, "CSLIP {mean_slip} m against the series' {relative} m");
    // the pressure and shear over the slave face give the series' clamp force and friction
    // ratio once the pad is pressed (the series is low-pass filtered: measured within 0.3%
    // and 4.4% from 0.05 s)
    for (t, file) in frames.iter().filter(|f| f.0 > 0.05) {
        let piece = read_vtu(&res.join(file));
        let (c1, c2, press) =
            (point_data(&piece, "CSHEAR1"), point_data(&piece, "CSHEAR2"), point_data(&piece, "CPRESS"));
        let sum = |v: &[f64]| nodes.iter().map(|(n, _, a)| v[n - 1] * a).sum::<f64>();
        let (clamp, ratio) = (sum(&press), sum(&c1).hypot(sum(&c2)) / sum(&press));
        let row = rows.iter().min_by(|a, b| (a[0] - t).abs().total_cmp(&(b[0] - t).abs())).unwrap();
        let (series_clamp, series_ratio) =
            (row[col("pad_on_ring clamp force")], row[col("pad_on_ring friction ratio")]);
        assert!(
            (clamp - series_clamp).abs() < 0.01 * series_clamp,
            "clamp {clamp} N against the series' {series_clamp} N at {t} s"
        );
        assert!(
            (ratio - series_ratio).abs() < 0.05 * series_ratio,
            "friction ratio {ratio} against the series' {series_ratio} at {t} s"
        );
    }
}
