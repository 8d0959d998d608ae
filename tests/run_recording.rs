//! A run's recording when the solver blows up: the logger thread is fed the series and
//! mesh frames of a diverging explicit run, the channel is closed at the error as
//! `groan run` closes it, and the saved file decodes with every row sent and the event
//! that says where the run stopped.

mod common;

use groan::dynamics::explicit::Explicit;
use groan::output::rerun_mesh::Skin;
use groan::output::rerun_run::{self, RunLayout, Target};
use groan::results::frames::{mesh_frame, Frame};
use groan::results::series::SeriesRecorder;

#[test]
fn a_recording_is_complete_and_readable_after_a_solver_error() {
    let c = groan::case::load(&common::root().join("cases/verification/cantilever_step.toml")).unwrap();
    let m = groan::model::Model::build(&c).unwrap();
    // ten times the stable step: central differences blow up
    let plain = Explicit::new(&m, None).unwrap();
    let mut ex = Explicit::new(&m, None).unwrap();
    ex.state.dt = 10.0 * plain.stable_dt;
    let mut recorder = SeriesRecorder::new(&m, &ex.disc, ex.state.dt);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("blow_up.rrd");
    let target = Target::Save(path.clone());
    let rec = rerun_run::open(&target, "blow-up", &[(String::new(), m.name.clone())], None).unwrap();
    let asm = &m.assembly;
    let layout = RunLayout {
        title: "blow-up".into(),
        prefix: String::new(),
        live: false,
        rate: m.output.history_rate,
        end_time: 1.0,
        columns: recorder.columns().iter().map(|c| (c.name.clone(), c.unit.to_string())).collect(),
        parts: asm
            .names
            .iter()
            .zip(&asm.parts)
            .zip(&asm.node_offsets)
            .map(|((n, p), &o)| (n.clone(), Skin::of(p), o))
            .collect(),
        contacts: Vec::new(),
        properties: vec![("version".into(), groan::output::version())],
    };
    let (tx, rx) = crossbeam_channel::bounded::<Frame>(16);
    let logger = rerun_run::spawn_logger(rec, layout, rx);
    let mut sent = 0;
    let err = loop {
        match ex.step() {
            Ok(()) => {
                for row in recorder.record(&ex.disc, &ex.state) {
                    tx.send(Frame::Series(row)).unwrap();
                    sent += 1;
                }
                if ex.state.steps.is_multiple_of(20) {
                    let _ = tx.try_send(mesh_frame(&ex.disc, &ex.state, 1.0));
                }
            }
            Err(e) => break e,
        }
        assert!(ex.state.steps < 100_000, "did not diverge");
    };
    tx.send(Frame::Event { time: ex.state.time, text: format!("the solver stopped: {err}") }).unwrap();
    drop(tx);
    let logged = logger.join().unwrap().unwrap();
    assert!(sent > 0, "the run wrote rows before it blew up");
    assert_eq!(logged.series_rows, sent);
    assert_eq!(logged.events, 1);
    // the file decodes to the end, every row in it
    let chunks = common::read_rrd(&path);
    let column = &recorder.columns()[1].name;
    let entity = format!("/plots/{}", rerun_run::plot_group(column));
    let rows = common::rows(&chunks, &entity);
    assert_eq!(rows, sent, "{entity}");
    assert!(chunks.iter().any(|c| c.entity == "/events" && !c.is_static));
}

#[test]
fn the_signal_views_grow_with_the_run_and_the_stages_land_on_their_own_timeline() {
    use groan::signal::stages::{Stage, StageKind};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("signals.rrd");
    let target = Target::Save(path.clone());
    let rec = rerun_run::open(&target, "signals", &[(String::new(), "synthetic".into())], None).unwrap();
    let columns: Vec<(String, String)> = [
        ("time", "s"),
        ("disc_inner_lining lining tangential displacement", "m"),
        ("disc_inner_lining lining tangential velocity", "m/s"),
        ("accelerometer acceleration x", "m/s^2"),
    ]
    .iter()
    .map(|(n, u)| (n.to_string(), u.to_string()))
    .collect();
    let (rate, end) = (5000.0, 0.6);
    let layout = RunLayout {
        title: "signals".into(),
        prefix: String::new(),
        live: false,
        rate,
        end_time: end,
        columns,
        parts: Vec::new(),
        contacts: Vec::new(),
        properties: Vec::new(),
    };
    let (tx, rx) = crossbeam_channel::bounded::<Frame>(64);
    let logger = rerun_run::spawn_logger(rec, layout, rx);
    // an 80 Hz limit cycle of the lining and a caliper ringing with it
    let n = (end * rate) as usize;
    for i in 1..=n {
        let t = i as f64 / rate;
        let w = 2.0 * std::f64::consts::PI * 80.0;
        let row = vec![t, 20e-6 * (w * t).sin(), 20e-6 * w * (w * t).cos(), 5.0 * (w * t).sin()];
        tx.send(Frame::Series(row)).unwrap();
    }
    let b = Stage { start_s: 0.2, end_s: 0.5, kind: StageKind::SinglePeriod, fundamental_hz: Some(80.0) };
    tx.send(Frame::Stages { a: None, b: Some(b) }).unwrap();
    drop(tx);
    let logged = logger.join().unwrap().unwrap();
    assert!(logged.stages);
    let chunks = common::read_rrd(&path);
    let rows = |e: &str| common::rows(&chunks, e);
    // the spectrogram again every 0.05 s once a 0.2 s frame is full, the phase every 2 ms
    // after the first 50 ms
    let images = rows("/spectrogram/caliper_accel_x");
    assert!((8..=10).contains(&images), "{images} spectrogram images");
    let strips = rows("/phase/lining");
    assert!((270..=277).contains(&strips), "{strips} phase strips");
    // stage B's excerpt on both timelines, stage A's note saying there is none
    let accel = common::read_values(&path, "/stages/B/caliper_accel_x", "Scalars:scalars", "stage_time");
    assert_eq!(accel.len(), 1500, "0.3 s at 5 kHz");
    let first = accel.iter().filter_map(|r| r.0).fold(f64::INFINITY, f64::min);
    assert!(first.abs() < 1e-3, "stage_time starts at the stage's start ({first} s)");
    assert!(chunks
        .iter()
        .filter(|c| c.entity == "/stages/B/caliper_accel_x" && !c.is_static)
        .all(|c| c.timelines.contains(&"sim_time".to_string()) && c.timelines.contains(&"stage_time".to_string())));
    assert!(rows("/stages/B/phase") > 100);
    assert!(chunks.iter().any(|c| c.entity == "/stages/B/spectrum"));
    assert!(chunks.iter().any(|c| c.entity == "/stages/A/about" && c.is_static));
    assert!(!chunks.iter().any(|c| c.entity == "/stages/A/caliper_accel_x"));
}
