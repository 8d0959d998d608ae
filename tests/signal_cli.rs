//! `groan analyze` and `groan report` on files: a synthetic road test as CSV and WAV (JSON
//! output, calibration, the recording read back), a saved run beside it, the paper table,
//! and every kind of bad input as a clear error.

mod common;

use common::{glued_record, Lcg, RATE};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::Path;

/// A road test: the glued stick-slip record as the caliper's X acceleration, a
/// microphone that hears it through a gain plus noise, and a pressure at 8 bar.
fn write_road_test(path: &Path) {
    let x = glued_record(5);
    let mut rng = Lcg(9);
    let mut s = String::from("time [s],caliper_x [m/s^2],microphone [Pa],brake pressure [Pa]\n");
    for (i, v) in x.iter().enumerate() {
        let t = i as f64 / RATE;
        writeln!(s, "{t:.6},{v:.6e},{:.6e},{:.1}", 0.2 * v + 0.002 * rng.gauss(), 8e5 + 100.0 * rng.gauss()).unwrap();
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn analyze_prints_stages_and_coherence_as_json_and_saves_a_recording() {
    let dir = tempfile::tempdir().unwrap();
    write_road_test(&dir.path().join("road.csv"));
    let o = common::groan(
        dir.path(),
        &["analyze", "road.csv", "--channel", "caliper_x", "--channel", "microphone", "--json", "--save", "road.rrd"],
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let ch = v["channels"].as_array().unwrap();
    assert_eq!(ch.len(), 2);
    assert_eq!(ch[0]["name"], "caliper_x");
    let kinds: Vec<&str> = ch[0]["stages"].as_array().unwrap().iter().map(|s| s["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds, ["single-period", "double-period", "aperiodic", "quiet"]);
    let f0 = ch[0]["fundamental_hz"].as_f64().unwrap();
    assert!((f0 - 86.0).abs() < 1.0, "{f0}");
    let st = &ch[0]["stages"][1];
    assert!((st["fundamental_hz"].as_f64().unwrap() - 40.0).abs() < 1.0);
    assert!((st["start_s"].as_f64().unwrap() - 0.6).abs() < 0.05 && (st["end_s"].as_f64().unwrap() - 1.2).abs() < 0.05);
    // the microphone hears the caliper: coherent at the stick-slip's orders
    let c = &v["coherence"].as_array().unwrap()[0];
    assert_eq!((c["a"].as_str(), c["b"].as_str()), (Some("caliper_x"), Some("microphone")));
    let (f, val) = (c["frequency_hz"].as_array().unwrap(), c["value"].as_array().unwrap());
    assert_eq!(f.len(), val.len());
    let at = |hz: f64| {
        let k = f.iter().position(|x| (x.as_f64().unwrap() - hz).abs() < 2.6).unwrap();
        val[k].as_f64().unwrap()
    };
    assert!(at(80.0) > 0.9 && at(40.0) > 0.9, "coherence at 80 Hz {}, 40 Hz {}", at(80.0), at(40.0));
    let chunks = common::read_rrd(&dir.path().join("road.rrd"));
    for entity in [
        "/road_test/plots/caliper_x",
        "/road_test/spectrogram/caliper_x",
        "/road_test/phase/caliper_x",
        "/road_test/level/microphone",
        "/road_test/events",
        "/coherence/caliper_x_vs_microphone",
    ] {
        assert!(
            chunks.iter().any(|c| c.entity == entity),
            "no {entity} in {:?}",
            chunks.iter().map(|c| &c.entity).collect::<Vec<_>>()
        );
    }
    // every sample of the channel, on the time timeline
    let rows = common::rows_on(&chunks, "/road_test/plots/caliper_x", "time");
    assert_eq!(rows, glued_record(5).len());
}

/// A road test of two channels: the caliper's X acceleration and a microphone hearing it.
fn write_two_channels(path: &Path) {
    let x = glued_record(5);
    let mut rng = Lcg(11);
    let mut s = String::from("time [s],caliper_x [m/s^2],microphone [Pa]\n");
    for (i, v) in x.iter().enumerate() {
        writeln!(s, "{:.6},{v:.6e},{:.6e}", i as f64 / RATE, 0.2 * v + 0.002 * rng.gauss()).unwrap();
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn two_channels_analysed_report_their_coherence_without_asking() {
    let dir = tempfile::tempdir().unwrap();
    write_two_channels(&dir.path().join("two.csv"));
    // a CSV of two channels, none named: the pair's coherence, as JSON and as text
    let o = common::groan(dir.path(), &["analyze", "two.csv", "--json"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let coh = v["coherence"].as_array().unwrap();
    assert_eq!(coh.len(), 1, "{coh:?}");
    assert_eq!((coh[0]["a"].as_str(), coh[0]["b"].as_str()), (Some("caliper_x"), Some("microphone")));
    let o = common::groan(dir.path(), &["analyze", "two.csv"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(
        common::stdout(&o).contains("coherence caliper_x / microphone: highest in 20-500 Hz"),
        "{}",
        common::stdout(&o)
    );
    // two of three channels named: their pair alone
    write_road_test(&dir.path().join("road.csv"));
    let o = common::groan(
        dir.path(),
        &["analyze", "road.csv", "--channel", "microphone", "--channel", "caliper_x", "--json"],
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let coh = v["coherence"].as_array().unwrap();
    assert_eq!(coh.len(), 1, "{coh:?}");
    assert_eq!((coh[0]["a"].as_str(), coh[0]["b"].as_str()), (Some("microphone"), Some("caliper_x")));
    // three channels, none named: no pair unless asked
    let o = common::groan(dir.path(), &["analyze", "road.csv", "--json"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert_eq!(v["coherence"].as_array().unwrap().len(), 0);
    // two channels too short for a coherence estimate: the analyses still report, saying why
    let short = "time [s],a [m/s^2],b [m/s^2]\n0.0000,1,2\n0.0002,2,1\n0.0004,3,0\n";
    std::fs::write(dir.path().join("short.csv"), short).unwrap();
    let o = common::groan(dir.path(), &["analyze", "short.csv"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(common::stdout(&o).contains("coherence a / b: none: a coherence estimate"), "{}", common::stdout(&o));
}

#[test]
fn a_wav_is_named_and_calibrated_and_a_run_goes_beside_it() {
    let dir = tempfile::tempdir().unwrap();
    let spec =
        hound::WavSpec { channels: 2, sample_rate: 5000, bits_per_sample: 16, sample_format: hound::SampleFormat::Int };
    let mut w = hound::WavWriter::create(dir.path().join("road.wav"), spec).unwrap();
    let x = glued_record(6);
    for (i, v) in x.iter().enumerate() {
        // the caliper at 1/2.4 of full scale a unit, the microphone a sine of half full scale
        w.write_sample((v * 32767.0 / 2.4) as i16).unwrap();
        w.write_sample((0.5 * 32767.0 * (2.0 * std::f64::consts::PI * 86.0 * i as f64 / RATE).sin()) as i16).unwrap();
    }
    w.finalize().unwrap();
    // a saved run: its caliper accelerometer the same record, 0.2 ms apart
    let run = dir.path().join("run");
    std::fs::create_dir(&run).unwrap();
    let mut s = String::from("time [s],accelerometer acceleration x [m/s^2],accelerometer acceleration y [m/s^2],accelerometer acceleration z [m/s^2]\n");
    for (i, v) in x.iter().enumerate() {
        writeln!(s, "{:.6},{v:.6e},{:.6e},{:.6e}", (i + 1) as f64 / RATE, 0.1 * v, 0.5 * v).unwrap();
    }
    std::fs::write(run.join("series.csv"), s).unwrap();
    let o = common::groan(
        dir.path(),
        &[
            "analyze",
            "road.wav",
            "--names",
            "caliper_x [m/s^2],microphone [Pa]",
            "--calibration",
            "2.4,10",
            "--json",
            "--save",
            "both.rrd",
            "--with-run",
            "run",
        ],
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert_eq!(v["channels"][0]["unit"], "m/s^2");
    // full scale 2.4 m/s^2 and a sample of 1/2.4 of full scale a unit: the record's own rms
    let rms = v["channels"][0]["rms"].as_f64().unwrap();
    let want = groan::signal::rms(&x);
    assert!((rms - want).abs() < 0.01 * want, "{rms} against {want}");
    // half full scale at 10 Pa full scale: a 5 Pa sine
    let mic = v["channels"][1]["rms"].as_f64().unwrap();
    assert!((mic - 5.0 / 2f64.sqrt()).abs() < 0.01, "{mic}");
    let chunks = common::read_rrd(&dir.path().join("both.rrd"));
    for entity in ["/road_test/plots/caliper_x", "/run/plots/accelerometer_acceleration_x", "/run/events"] {
        assert!(chunks.iter().any(|c| c.entity == entity), "no {entity}");
    }
    // the recording explains itself: the tool, the record, the settings, the run
    for p in ["/__properties/version", "/__properties/record", "/__properties/analysis", "/__properties/run"] {
        assert!(chunks.iter().any(|c| c.entity == p), "no {p}");
    }
}

#[test]
fn report_prints_the_paper_table_from_saved_runs() {
    let dir = tempfile::tempdir().unwrap();
    let x = glued_record(7);
    for (name, subsystems) in [("paper", true), ("bench", false)] {
        let run = dir.path().join(name);
        std::fs::create_dir(&run).unwrap();
        let mut s = String::from(
            "time [s],disc_inner_lining disc tangential velocity [m/s],disc_inner_lining lining tangential velocity [m/s],accelerometer acceleration x [m/s^2],accelerometer acceleration y [m/s^2],accelerometer acceleration z [m/s^2]\n",
        );
        for (i, v) in x.iter().enumerate() {
            let t = (i + 1) as f64 / RATE;
            // the lining held until 0.3 s, then sliding 10 mm/s behind the disc
            let disc = 0.02 * t;
            let lining = if t < 0.3 { disc } else { disc - 0.01 };
            writeln!(s, "{t:.6},{disc:.6e},{lining:.6e},{v:.6e},{:.6e},{:.6e}", 0.2 * v, 0.5 * v).unwrap();
        }
        std::fs::write(run.join("series.csv"), s).unwrap();
        let summary = serde_json::json!({
            "case": name, "subsystems": subsystems, "end_time_s": 2.3, "refinement": "coarse",
            "integrator": {"method": "reduced: modes propagated exactly"}, "time_step_s": 5e-5,
            "friction_ratio_max": {"disc_inner_lining": 0.31, "lining_node_1": 0.3283}
        });
        std::fs::write(run.join("summary.json"), summary.to_string()).unwrap();
    }
    let o = common::groan(dir.path(), &["report", "paper", "bench"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let out = common::stdout(&o);
    let line = |what: &str| {
        out.lines().find(|l| l.starts_with(what)).unwrap_or_else(|| panic!("no {what}:\n{out}")).to_string()
    };
    // the first row heads the columns: the paper's, then each run's case
    let head = line("run");
    assert!(out.starts_with(&head) && head.contains("paper") && head.ends_with("bench (benchmark)"), "{out}");
    assert!(line("mesh, path, step").contains("coarse mesh, reduced at 5e-5 s"), "{out}");
    assert!(line("first slip").contains("0.300 s"), "{out}");
    assert!(
        line("stage A").contains("0.60-1.20 s double-period 40.0 Hz") || line("stage A").contains("double-period 40."),
        "{out}"
    );
    assert!(line("stage B").contains("single-period 86."), "{out}");
    assert!(line("benchmark fundamental").contains("86."), "{out}");
    assert!(line("caliper acceleration axes").contains("X > Z > Y"), "{out}");
    assert!(line("friction maximum, single node").contains("0.3283"), "{out}");
    // the paper's column, from the embedded assets/paper_values.toml
    for (what, paper) in [
        ("simulated", "2.2 s"),
        ("first slip", "0.6 s"),
        ("stage A", "0.9-1.6 s double-period 34 Hz"),
        ("stage B", "1.8-2.2 s single-period 78 Hz"),
        ("benchmark fundamental", "96 Hz (single-period)"),
        ("caliper acceleration axes", "X largest, Y smallest"),
        ("friction maximum, single node", "0.328 "),
        ("friction maximum, lining", "0.31 "),
    ] {
        assert!(line(what).contains(paper), "no `{paper}` in the paper's column:\n{out}");
    }
}

/// Runs `groan analyze` on a file with `text`; returns stderr, checking a clean failure.
fn analyze_fails(name: &str, text: &[u8], extra: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join(name), text).unwrap();
    let mut args = vec!["analyze", name];
    args.extend_from_slice(extra);
    let o = common::groan(dir.path(), &args);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

#[test]
fn bad_records_are_clear_errors() {
    let good = "time [s],a [m/s^2]\n0.0000,1\n0.0002,2\n0.0004,3\n";
    let err = analyze_fails("r.csv", b"time [s],a [m/s^2]\n0.0000,1\n0.0002,\n0.0004,3\n", &[]);
    assert!(err.contains("r.csv:3: column `a` has no value"), "{err}");
    let err = analyze_fails("r.csv", b"time [s],a [m/s^2]\n0.0000,1\n0.0002,1,5e\n", &[]);
    assert!(err.contains("r.csv:3: 3 value(s)"), "{err}");
    let err = analyze_fails("r.csv", b"time [s],a [m/s^2]\n0.0000,1\n0.0002,one\n0.0004,3\n", &[]);
    assert!(err.contains("r.csv:3: column `a`: `one` is not a finite number"), "{err}");
    let err = analyze_fails("r.csv", b"time [s],a [m/s^2]\n0.0000,1\n0.0002,2\n0.0004,3\n0.0010,4\n0.0012,5\n", &[]);
    assert!(err.contains("r.csv:5: the time step is 6.000000e-4 s"), "{err}");
    let err = analyze_fails("r.csv", good.as_bytes(), &["--channel", "b"]);
    assert!(err.contains("no channel `b`") && err.contains("`a`"), "{err}");
    let err = analyze_fails("r.csv", good.as_bytes(), &["--names", "x"]);
    assert!(err.contains("--names and --calibration are for WAV"), "{err}");
    // a WAV with a header and no samples
    let dir = tempfile::tempdir().unwrap();
    let spec =
        hound::WavSpec { channels: 1, sample_rate: 5000, bits_per_sample: 16, sample_format: hound::SampleFormat::Int };
    hound::WavWriter::create(dir.path().join("empty.wav"), spec).unwrap().finalize().unwrap();
    let text = std::fs::read(dir.path().join("empty.wav")).unwrap();
    let err = analyze_fails("empty.wav", &text, &[]);
    assert!(err.contains("the WAV file has no samples"), "{err}");
    let err = analyze_fails("bad.wav", b"RIFF not a wav", &[]);
    assert!(err.contains("bad.wav"), "{err}");
    // a record too short for stages still reports, saying why
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("short.csv"), good).unwrap();
    let o = common::groan(dir.path(), &["analyze", "short.csv"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(
        common::stdout(&o).contains("no stages: stage detection needs at least 1000 samples"),
        "{}",
        common::stdout(&o)
    );
}

#[test]
fn the_shipped_road_test_record_shows_a_creep_groans_stages_and_its_generator_remakes_it() {
    let dir = tempfile::tempdir().unwrap();
    let asset = common::root().join("assets/road_test/synthetic_creep_groan.csv");
    let o = common::groan(dir.path(), &["analyze", asset.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&common::stdout(&o)).unwrap();
    let expected = [
        ("quiet", 0.0, 0.5, None),
        ("aperiodic", 0.5, 1.1, None),
        ("double-period", 1.1, 1.9, Some(40.0)),
        ("single-period", 1.9, 2.7, Some(86.0)),
        ("quiet", 2.7, 3.2, None),
    ];
    for channel in v["channels"].as_array().unwrap() {
        let stages = channel["stages"].as_array().unwrap();
        assert_eq!(stages.len(), expected.len(), "{channel}");
        for (s, (kind, start, end, f)) in stages.iter().zip(expected) {
            assert_eq!(s["kind"], kind, "{s}");
            assert!((s["start_s"].as_f64().unwrap() - start).abs() < 0.03, "{s}");
            assert!((s["end_s"].as_f64().unwrap() - end).abs() < 0.03, "{s}");
            if let Some(f) = f {
                assert!((s["fundamental_hz"].as_f64().unwrap() - f).abs() < 0.5, "{s}");
            }
        }
    }
    assert!(v["coherence"][0]["value"].as_array().is_some_and(|c| !c.is_empty()), "{v}");
    // the file is what its generator writes (where Python 3 is installed)
    let script = common::root().join("assets/road_test/make_road_test.py");
    let out = dir.path().join("again.csv");
    match std::process::Command::new("python3").arg(&script).arg(&out).status() {
        Ok(s) if s.success() => {
            assert!(
                std::fs::read(&out).unwrap() == std::fs::read(&asset).unwrap(),
                "the generator writes another file"
            );
        }
        _ => eprintln!("python3 not found: the generator was not rerun"),
    }
}
