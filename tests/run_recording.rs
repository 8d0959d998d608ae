//! A run's recording when the solver blows up: the logger thread is fed the series and
//! mesh frames of a diverging explicit run, the channel is closed at the error as
//! `groan run` closes it, and the saved file decodes with every row sent and the event
//! that says where the run stopped.

mod common;

use groan::dynamics::explicit::Explicit;
use groan::dynamics::transient::Transient;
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
    ex.dt = 10.0 * plain.stable_dt;
    let mut recorder = SeriesRecorder::new(&m, &ex);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("blow_up.rrd");
    let target = Target::Save(path.clone());
    let rec = rerun_run::open(&target, "blow-up", &[(String::new(), m.name.clone())]).unwrap();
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
                if let Some(row) = recorder.record(&ex) {
                    tx.send(Frame::Series(row)).unwrap();
                    sent += 1;
                }
                if ex.steps.is_multiple_of(20) {
                    let _ = tx.try_send(mesh_frame(&ex, 1.0));
                }
            }
            Err(e) => break e,
        }
        assert!(ex.steps < 100_000, "did not diverge");
    };
    tx.send(Frame::Event { time: ex.time(), text: format!("the solver stopped: {err}") }).unwrap();
    drop(tx);
    let logged = logger.join().unwrap().unwrap();
    assert!(sent > 0, "the run wrote rows before it blew up");
    assert_eq!(logged.series_rows, sent);
    assert_eq!(logged.events, 1);
    // the file decodes to the end, every row in it
    let chunks = common::read_rrd(&path);
    let column = &recorder.columns()[1].name;
    let entity = format!("/plots/{}/{}", rerun_run::plot_group(column), groan::output::entity_name(column));
    let rows: usize = chunks.iter().filter(|c| c.entity == entity && !c.is_static).map(|c| c.rows).sum();
    assert_eq!(rows, sent, "{entity}");
    assert!(chunks.iter().any(|c| c.entity == "/events" && !c.is_static));
}
