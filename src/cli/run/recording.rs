//! The Rerun recording of a run: where it goes (a file, a viewer started from PATH, a
//! running viewer), the layout it draws, and its logger thread
//! ([`groan::output::rerun_run`]) fed the solver's frames over a bounded channel.

use super::prepare::Prepared;
use anyhow::{Context, Result};
use groan::dynamics::state::State;
use groan::output::rerun_run::{self, ContactMap, RunLayout, Target};
use groan::results::frames::Frame;
use groan::results::series::SeriesRecorder;
use std::path::PathBuf;

/// Where a run's Rerun recording goes.
#[derive(Debug, Clone, PartialEq)]
pub enum Recording {
    /// DIR/<case>.rrd (DIR/<case>_from_<t>s.rrd for a resumed run).
    Default,
    Save(PathBuf),
    /// The `rerun` viewer on PATH, else saved as by default.
    Spawn,
    Connect(String),
    None,
}

/// Whether a viewer can be started here: `rerun` on PATH and, on Linux, a display.
fn viewer_available() -> Result<(), String> {
    let on_path = std::env::var_os("PATH")
        .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join("rerun").is_file() || d.join("rerun.exe").is_file()));
    if !on_path {
        return Err(
            "no `rerun` viewer on PATH (install it with `pip install rerun-sdk==0.36.3`, then open the saved file with `rerun FILE.rrd`, or `rerun --web-viewer FILE.rrd` and a browser)"
                .into(),
        );
    }
    if cfg!(target_os = "linux")
        && std::env::var_os("DISPLAY").is_none()
        && std::env::var_os("WAYLAND_DISPLAY").is_none()
    {
        return Err(
            "no display for the viewer's window (open the saved file with `rerun --web-viewer FILE.rrd` and a browser; the viewer is `pip install rerun-sdk==0.36.3`)"
                .into(),
        );
    }
    Ok(())
}

/// Where `recording` goes, `default_path` giving the file for the default and for a
/// `--spawn` that finds no viewer (it says why); none for `--no-recording`.
pub fn target_of(recording: &Recording, default_path: impl FnOnce() -> PathBuf) -> Option<Target> {
    match recording {
        Recording::None => None,
        Recording::Default => Some(Target::Save(default_path())),
        Recording::Save(p) => Some(Target::Save(p.clone())),
        Recording::Connect(url) => Some(Target::Connect(url.clone())),
        Recording::Spawn => Some(match viewer_available() {
            Ok(()) => Target::Spawn,
            Err(why) => {
                let p = default_path();
                println!("  --spawn: {why}; saving the recording to {} instead", p.display());
                Target::Save(p)
            }
        }),
    }
}

/// A recording a run logs to under its prefix ("" when it is the run's own; several runs
/// share one under theirs).
pub struct SharedRecording {
    pub rec: rerun::RecordingStream,
    pub target: Target,
    pub prefix: String,
}

/// The run's recording with its logger thread started: a share of one another run also
/// logs to, else one of its own as `recording` says (none for `--no-recording`); `state`
/// is the integrator's first (a resumed run's recording is named after its time).
pub fn start(
    recording: &Recording,
    shared: Option<SharedRecording>,
    run: &Prepared,
    recorder: &SeriesRecorder,
    state: &State,
    resumed: bool,
) -> Result<Option<Logger>> {
    let m = &run.model;
    let default_path = || {
        run.dir.join(if resumed {
            format!("{}_from_{:.4}s.rrd", m.name, state.time)
        } else {
            format!("{}.rrd", m.name)
        })
    };
    let shared = match shared {
        Some(sh) => Some(sh),
        None => match target_of(recording, default_path) {
            Some(target) => {
                let runs = [(String::new(), m.name.clone())];
                let rec = rerun_run::open(&target, &format!("{} run", m.name), &runs, Some(&run.recording_id))?;
                Some(SharedRecording { rec, target, prefix: String::new() })
            }
            None => None,
        },
    };
    match shared {
        Some(sh) => {
            let layout = run_layout(run, recorder, state.dt, &sh)?;
            Ok(Some(Logger::start(sh.target, sh.rec, layout)))
        }
        None => Ok(None),
    }
}

/// The recording's logger thread and the sending end of its channel. Dropping it (an
/// early return on an error) closes the channel and waits for the logger, so that the
/// recording is complete however the run ends.
pub struct Logger {
    target: Target,
    tx: Option<crossbeam_channel::Sender<Frame>>,
    handle: Option<std::thread::JoinHandle<Result<rerun_run::Logged, groan::output::OutputError>>>,
}

impl Logger {
    pub fn start(target: Target, rec: rerun::RecordingStream, layout: RunLayout) -> Logger {
        let (tx, rx) = crossbeam_channel::bounded::<Frame>(256);
        Logger { target, tx: Some(tx), handle: Some(rerun_run::spawn_logger(rec, layout, rx)) }
    }

    /// Sends a frame, waiting while the channel is full.
    pub fn send(&self, f: Frame) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(f);
        }
    }

    /// Sends a frame if there is room; false if it was dropped.
    pub fn offer(&self, f: Frame) -> bool {
        self.tx.as_ref().is_some_and(|tx| !matches!(tx.try_send(f), Err(crossbeam_channel::TrySendError::Full(_))))
    }

    /// Closes the channel and waits for the logger.
    pub fn finish(mut self) -> Result<(Target, rerun_run::Logged)> {
        self.tx.take();
        let handle = self.handle.take().context("the logger was already finished")?;
        let logged = handle.join().map_err(|_| anyhow::anyhow!("the recording's logger thread panicked"))??;
        Ok((self.target.clone(), logged))
    }
}

impl Drop for Logger {
    fn drop(&mut self) {
        self.tx.take();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// What the recording draws of a run: its series' columns, the parts' skins, the linings'
/// contact maps, and the properties that explain the recording.
fn run_layout(run: &Prepared, recorder: &SeriesRecorder, dt: f64, to: &SharedRecording) -> Result<RunLayout> {
    let (m, case_path, end) = (&run.model, &run.case_path, run.end);
    let asm = &m.assembly;
    let parts = asm
        .names
        .iter()
        .zip(&asm.parts)
        .zip(&asm.node_offsets)
        .map(|((name, part), &first)| (name.clone(), groan::output::rerun_mesh::Skin::of(part), first))
        .collect();
    let contacts = recorder
        .lining_maps(m)
        .into_iter()
        .map(|(pair, points)| ContactMap {
            entity: m.contacts[pair].name.strip_prefix("disc_").unwrap_or(&m.contacts[pair].name).to_string(),
            pair,
            points,
        })
        .collect();
    let case_text = std::fs::read_to_string(case_path).with_context(|| format!("reading {}", case_path.display()))?;
    // what sets each method's accuracy besides the step
    let scheme = match m.solver.method {
        groan::case::Method::Explicit => format!("bulk viscosity {}", m.solver.damping.bulk_viscosity),
        groan::case::Method::Implicit => format!("HHT alpha {}", m.solver.hht_alpha()),
        groan::case::Method::Reduced => format!(
            "modes below {} Hz, contact solver {:?}",
            m.solver.reduction.cutoff_hz, m.solver.contact.velocity_solver
        ),
    };
    let solver = format!(
        "method {:?}, time step {dt:e} s, {scheme}, end {end} s, {} nodes, output {} Hz, mesh frames {} Hz, deformation scale {}",
        m.solver.method,
        asm.node_count(),
        m.output.history_rate,
        m.output.mesh_rate,
        m.output.deformation_scale
    );
    Ok(RunLayout {
        title: format!("{} run", m.name),
        prefix: to.prefix.clone(),
        live: !matches!(to.target, Target::Save(_)),
        rate: m.output.history_rate,
        end_time: end,
        columns: recorder.columns().iter().map(|c| (c.name.clone(), c.unit.to_string())).collect(),
        parts,
        contacts,
        properties: vec![
            ("case".into(), case_text),
            ("case_file".into(), case_path.display().to_string()),
            ("version".into(), groan::output::version()),
            ("solver".into(), solver),
            (
                "case_values_set".into(),
                run.values_set.iter().map(|(k, v)| format!("{k} = {v}")).collect::<Vec<_>>().join("\n"),
            ),
        ],
    })
}
