//! The solver's thread: steps the integrator to the end and only produces frames from its
//! states, for the sinks ([`super::sinks`]) to take off it. After every step the series
//! recorder filters the state and gives the rows that fell due; each row goes out with
//! the contact states of its step, the mesh at the case's mesh rate when the run is
//! recorded, and a checkpoint request at the interval and at the end. The thread keeps
//! the worst energy balance error and the run's progress ([`super::progress`]).

use super::prepare::Prepared;
use super::progress::Progress;
use super::sinks::{Sinks, SolverState};
use groan::dynamics::error::StepError;
use groan::dynamics::run::{run_span, SpanEnd, Stepper};
use groan::results::contact_fields::{slave_directions, SlipAccumulator};
use groan::results::frames::{contact_frame, fields_frame, mesh_frame, Frame};
use groan::results::series::SeriesRecorder;
use std::sync::atomic::AtomicBool;

/// How the span went.
pub struct Produced {
    pub result: Result<SpanEnd, StepError>,
    /// The largest energy balance error, as a fraction of the external work, after the
    /// first 5% of the run.
    pub worst: f64,
    /// The step count and the wall clock when this span started.
    pub steps_before: u64,
    pub started: std::time::Instant,
    /// Mesh frames the recording could not take.
    pub mesh_dropped: usize,
}

/// Runs the span from the integrator's state; `areas` are each contact pair's nodes'
/// tributary areas (m^2); `resumed`: the balance error a resumed run had reached (its
/// series so far is in the run's folder), None for a new run, and the slave nodes'
/// accumulated slip it had reached (m; empty: none).
pub fn produce(
    ex: &mut dyn Stepper,
    recorder: &mut SeriesRecorder,
    sinks: &Sinks,
    run: &Prepared,
    areas: &[Vec<f64>],
    resumed: (Option<f64>, Vec<Vec<[f64; 2]>>),
    stop: &AtomicBool,
) -> Produced {
    let (resumed, slip) = resumed;
    let mut worst = resumed.unwrap_or(0.0);
    let nodes: Vec<Vec<usize>> = (0..areas.len()).map(|k| ex.discretised().contact_nodes(k)).collect();
    let mut slip = SlipAccumulator::new(slave_directions(&run.model, &nodes), ex.state().time, slip);
    let end = run.end;
    let scale = run.model.output.deformation_scale;
    let mesh_interval = 1.0 / run.model.output.mesh_rate;
    // a resumed run's first frame is the first after its checkpoint's, which the run had
    let mut next_mesh = match resumed {
        None => ex.state().time,
        Some(_) => ((ex.state().time / mesh_interval + 1e-6).floor() + 1.0) * mesh_interval,
    };
    let mut mesh_dropped = 0usize;
    let mut next_checkpoint = ex.state().time + run.checkpoint_interval;
    let mut progress = Progress::start(run, ex.state().time, ex.state().steps, recorder.columns(), resumed.is_some());
    let started = std::time::Instant::now();
    let steps_before = ex.state().steps;
    let result = run_span(ex, end, stop, |ex| {
        let state = ex.state();
        let rows = recorder.record(ex.discretised(), state);
        slip.step(state.time, &state.contact);
        if !rows.is_empty() {
            let e = state.energies;
            if e.external_work.abs() > 0.0 && state.time > 0.05 * end {
                worst = worst.max((e.balance_error() / e.external_work).abs());
            }
        }
        progress.step(state.time, state.steps, &rows);
        for row in rows {
            // the contact states of the step the row was taken at or before, on the row's time
            let contact = contact_frame(state, areas, row[0]);
            sinks.send(Frame::Series(row));
            sinks.send(contact);
        }
        // as the series' grid: a step within a millionth of an interval of a frame's time
        // is its (the solver's time is a sum of steps), and the next time comes from its
        // index, so that the frames do not drift off the rows' steps
        if (sinks.recorded() || run.fields) && state.time + 1e-6 * mesh_interval >= next_mesh {
            next_mesh = ((next_mesh / mesh_interval + 1e-6).floor() + 1.0) * mesh_interval;
            let full = ex.full_state();
            // a mesh frame is dropped when the logger is behind, a fields frame never
            if sinks.recorded() && !sinks.offer_mesh(mesh_frame(ex.discretised(), &full, scale)) {
                mesh_dropped += 1;
            }
            if run.fields {
                sinks.send_fields(fields_frame(ex.discretised(), &full, &slip, areas));
            }
        }
        if state.time >= next_checkpoint {
            next_checkpoint += run.checkpoint_interval;
            sinks.checkpoint(SolverState {
                integrator: ex.checkpoint(),
                recorder: recorder.state(),
                worst,
                contact_slip: slip.slip.clone(),
            });
        }
    });
    let (state, message) = match &result {
        Ok(SpanEnd::Finished) => ("finished", None),
        Ok(SpanEnd::Stopped) => ("stopped", None),
        Err(e) => ("diverged", Some(e.to_string())),
    };
    progress.end(ex.state().time, ex.state().steps, state, message);
    if result.is_ok() {
        // the end (or a stop) is a checkpoint too, so that a run can be continued
        sinks.checkpoint(SolverState {
            integrator: ex.checkpoint(),
            recorder: recorder.state(),
            worst,
            contact_slip: slip.slip.clone(),
        });
    }
    Produced { result, worst, steps_before, started, mesh_dropped }
}
