//! `groan run`: a transient run of a case with the integrator its solver.method names
//! (the reduced-order path, the shipped cases' method; explicit central differences; or
//! implicit HHT-alpha with exact contact; `--method` overrides), its pre-run report (and a
//! warning if the step is longer than the case's converged step), a progress display, the time series written as it goes
//! (DIR/series.csv, the columns of [`groan::results::series`]), the per-node contact
//! states, DIR/summary.json at the end, and DIR/checkpoint.json at a set simulated-time
//! interval and at the end. `--resume DIR` continues a run from its checkpoint to the same
//! bits as a run that was never interrupted. Ctrl-C (or SIGTERM) stops at the next step,
//! keeps what was written and writes a checkpoint.
//!
//! A run in parts, a file each: the case read with the values the run takes instead of
//! the file's, and the model (prepare.rs); the integrator and its pre-run report
//! (stepper.rs); the solver's thread, which only produces frames (solver.rs); the sinks
//! that take them off it (sinks.rs: series.csv, contact_states.bin and the checkpoints; recording.rs: the Rerun recording); the checkpoint's form
//! (checkpoint.rs); the summary at the end (summary.rs).

mod checkpoint;
mod prepare;
mod progress;
mod recording;
mod sinks;
mod solver;
mod stepper;
mod summary;

pub use recording::Recording;

use anyhow::{Context, Result};
use groan::case::Method;
use groan::mesh::brake::RefinementLevel;
use groan::output::rerun_run::{self, Target};
use groan::output::vtu_fields::FieldsWriter;
use groan::results::series::SeriesRecorder;
use recording::{target_of, SharedRecording};
use sinks::{Records, Sinks};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// What `groan run` was asked.
#[derive(Clone)]
pub struct RunOptions {
    pub case: PathBuf,
    pub end_time: Option<f64>,
    pub out: Option<PathBuf>,
    /// Simulated time between checkpoints, s (None: a resumed run's own, else
    /// [`checkpoint::DEFAULT_CHECKPOINT_INTERVAL`]).
    pub checkpoint_interval: Option<f64>,
    /// Continue the run in this folder from its checkpoint.
    pub resume: Option<PathBuf>,
    /// The integrator, if not the case's.
    pub method: Option<Method>,
    /// The time step, if not the case's, s.
    pub time_step: Option<f64>,
    /// The brake corner's mesh density, if not the case's.
    pub refinement: Option<RefinementLevel>,
    /// Where the recording goes.
    pub recording: Recording,
    /// A second case run after this one, both logged in one recording side by side.
    pub compare: Option<PathBuf>,
    /// Mesh frames a second in the recording instead of the case's output.mesh_rate, Hz.
    pub mesh_rate: Option<f64>,
    /// The reduced method's cache folder (default: the user's).
    pub cache: Option<PathBuf>,
    /// Case values instead of the file's (`--set KEY=VALUE`): the key in the form errors
    /// name keys (`pressures[0].magnitude`), the value as TOML text.
    pub values_set: Vec<(String, String)>,
    /// Write the fields for ParaView at the mesh rate (`--fields vtu`; a resumed run keeps
    /// its own).
    pub fields: bool,
}

/// Runs a case (or resumes one) as the options say; with `compare`, both cases one after
/// the other into one recording, each under `/<case>` (its results in DIR/<case>/, DIR
/// being --out or `out`).
pub fn run(opts: RunOptions) -> Result<()> {
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed));
    }
    let Some(other) = opts.compare.clone() else { return run_one(&opts, None, &stop) };
    let cases = [opts.case.clone(), other];
    let mut labels = Vec::new();
    for path in &cases {
        let name = groan::case::load(path)?.case.name;
        let label = if labels.contains(&name) { format!("{name}_2") } else { name };
        labels.push(label);
    }
    let root = opts.out.clone().unwrap_or_else(|| PathBuf::from("out"));
    std::fs::create_dir_all(&root).with_context(|| format!("creating {}", root.display()))?;
    let default_path = root.join(format!("{}_vs_{}.rrd", labels[0], labels[1]));
    let Some(target) = target_of(&opts.recording, || default_path) else {
        anyhow::bail!("--compare needs a recording (it is where the two runs meet)")
    };
    let runs: Vec<(String, String)> =
        labels.iter().map(|l| (format!("/{}", groan::output::entity_name(l)), l.clone())).collect();
    let rec = rerun_run::open(&target, &format!("{} vs {}", labels[0], labels[1]), &runs, None)?;
    let mut interrupted = None;
    for ((case, (prefix, label)), k) in cases.iter().zip(&runs).zip(0..) {
        if stop.load(Ordering::Relaxed) {
            println!("stopped: {label} not run");
            let why = format!("the comparison was interrupted (Ctrl-C or SIGTERM) before {label} ran");
            interrupted.get_or_insert(anyhow::Error::new(crate::cli::exit::Interrupted(why)));
            break;
        }
        println!("run {} of 2: {label}, logged under {prefix}", k + 1);
        let one = RunOptions {
            case: case.clone(),
            out: Some(root.join(label)),
            resume: None,
            compare: None,
            // the shared recording below, not one of its own
            recording: Recording::None,
            ..opts.clone()
        };
        let shared = SharedRecording { rec: rec.clone(), target: target.clone(), prefix: prefix.clone() };
        match run_one(&one, Some(shared), &stop) {
            // the recording still gets what was logged of both
            Err(e) if e.is::<crate::cli::exit::Interrupted>() => interrupted = Some(e),
            r => r?,
        }
    }
    rec.flush_blocking().map_err(|e| anyhow::anyhow!("flushing the recording: {e}"))?;
    drop(rec);
    if let Target::Save(p) = &target {
        println!(
            "recording of both runs: {}; open it with `rerun {}` (viewer: pip install rerun-sdk==0.36.3)",
            p.display(),
            p.display()
        );
    }
    interrupted.map_or(Ok(()), Err)
}

/// Runs one case (or resumes one), into its own recording or a shared one.
fn run_one(opts: &RunOptions, shared: Option<SharedRecording>, stop: &Arc<AtomicBool>) -> Result<()> {
    let resumed = opts.resume.as_deref().map(checkpoint::read).transpose()?;
    let run = prepare::prepare(opts, resumed.as_ref())?;
    progress::write_status(&run, None);
    let result = run_prepared(opts, shared, stop, &run, resumed);
    if let Err(e) = &result {
        // a stop and a divergence say so in the status the span ended with
        let code = crate::cli::exit::code(e);
        if code != crate::cli::exit::INTERRUPTED && code != crate::cli::exit::DIVERGED {
            progress::write_status(&run, Some(format!("{e:#}")));
        }
    }
    result
}

/// Runs a case set up (its folder made, status.json started).
fn run_prepared(
    opts: &RunOptions,
    shared: Option<SharedRecording>,
    stop: &Arc<AtomicBool>,
    run: &prepare::Prepared,
    resumed: Option<checkpoint::Checkpoint>,
) -> Result<()> {
    let m = &run.model;
    let (mut ex, scaling) = stepper::build(m, &run.case_path, run.end, opts.cache.as_deref())?;
    let mut recorder = SeriesRecorder::new(m, ex.discretised(), ex.state().dt);
    ex.observe(&recorder.observed_dofs(ex.discretised()));
    if let Some(cp) = &resumed {
        ex.resume(&cp.integrator)?;
        recorder.restore(&cp.recorder)?;
        println!(
            "  resuming at t = {:.6} s (step {}), a checkpoint every {} s",
            ex.state().time,
            ex.state().steps,
            run.checkpoint_interval
        );
    }
    let areas: Vec<Vec<f64>> = (0..m.contacts.len()).map(|k| ex.discretised().contact_areas(k)).collect();
    let fields = match (run.fields, &resumed) {
        (false, _) => None,
        (true, None) => Some(FieldsWriter::create(&run.dir, &m.name, m, ex.discretised())?),
        (true, Some(_)) => Some(FieldsWriter::reopen(&run.dir, &m.name, m, ex.discretised(), ex.state().time)?),
    };
    let records = Records::open(&run.dir, m, ex.discretised(), &areas, &recorder, run.setup(), resumed.as_ref())?
        .with_fields(fields);
    let logger = recording::start(&opts.recording, shared, run, &recorder, ex.state(), resumed.is_some())?;
    let mut sinks = Sinks::start(records, logger);
    let worst = resumed.as_ref().map(|cp| cp.worst_balance_error);
    let slip = resumed.as_ref().map(|cp| cp.contact_slip.clone()).unwrap_or_default();
    let produced = solver::produce(ex.as_mut(), &mut recorder, &sinks, run, &areas, (worst, slip), stop);
    sinks.finish_records().with_context(|| format!("writing the results in {}", run.dir.display()))?;
    let ended = summary::Ended {
        run,
        ex: ex.as_ref(),
        recorder: &recorder,
        produced,
        scaling: scaling.as_ref(),
        resumed: resumed.is_some(),
    };
    summary::finish(ended, sinks.take_logger())
}
