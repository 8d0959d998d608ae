//! A run set up before anything is integrated: its case read with the values the run
//! takes instead of the file's (the command line's, or a resumed run's checkpoint's), so
//! that the case's own validation checks them; the model built from it; the end time, the
//! checkpoint interval and the output folder.

use super::checkpoint::{Checkpoint, Setup, DEFAULT_CHECKPOINT_INTERVAL};
use super::RunOptions;
use anyhow::{Context, Result};
use groan::case::{Case, Method, Override, Setting};
use groan::dynamics::run::IntegratorCheckpoint;
use groan::mesh::brake::RefinementLevel;
use groan::model::Model;
use std::path::PathBuf;

/// A run set up.
pub struct Prepared {
    pub case_path: PathBuf,
    pub case: Case,
    pub model: Model,
    /// The mesh density the run was given instead of the case's.
    pub refinement: Option<RefinementLevel>,
    /// The case values it was given with `--set` (key, value), in their order.
    pub values_set: Vec<(String, String)>,
    /// The id of its recording: a resumed run's is the one it continues.
    pub recording_id: String,
    /// Whether it writes the fields for ParaView (DIR/<case>.pvd and DIR/fields/).
    pub fields: bool,
    /// The end of the run, s (the case's, or the one it was given).
    pub end: f64,
    /// Simulated time between checkpoints, s.
    pub checkpoint_interval: f64,
    /// Where the results go (made).
    pub dir: PathBuf,
}

impl Prepared {
    /// What the run's checkpoints keep of it.
    pub fn setup(&self) -> Setup {
        Setup {
            case: std::fs::canonicalize(&self.case_path).unwrap_or(self.case_path.clone()),
            time_step: self.model.solver.time_step,
            refinement: self.refinement,
            checkpoint_interval: self.checkpoint_interval,
            values_set: self.values_set.clone(),
            recording_id: Some(self.recording_id.clone()),
            fields: self.fields,
        }
    }
}

/// Sets a run up as the options (and, resuming, its checkpoint) say.
pub fn prepare(opts: &RunOptions, resumed: Option<&Checkpoint>) -> Result<Prepared> {
    let case_path = resumed.map_or(opts.case.clone(), |c| c.setup.case.clone());
    let refinement = resumed.map_or(opts.refinement, |r| r.setup.refinement);
    let values_set = resumed.map_or(opts.values_set.clone(), |r| r.setup.values_set.clone());
    let recording_id = resumed.and_then(|r| r.setup.recording_id.clone()).unwrap_or_else(new_recording_id);
    let fields = opts.fields || resumed.is_some_and(|r| r.setup.fields);
    let case = groan::case::load_with(&case_path, &overrides(opts, resumed))?;
    let model = Model::build(&case)?;
    let end = model.solver.end_time;
    // a resumed run keeps the interval it was started with unless given another
    let checkpoint_interval = opts
        .checkpoint_interval
        .or(resumed.map(|r| r.setup.checkpoint_interval))
        .unwrap_or(DEFAULT_CHECKPOINT_INTERVAL);
    if checkpoint_interval.is_nan() || checkpoint_interval <= 0.0 {
        anyhow::bail!("--checkpoint-interval must be positive (got {checkpoint_interval})");
    }
    let dir = match (&opts.resume, &opts.out) {
        (Some(d), _) => d.clone(),
        (None, Some(d)) => d.clone(),
        (None, None) => PathBuf::from("out").join(match refinement {
            Some(r) => format!("{}_{}", model.name, serde_json::to_value(r)?.as_str().unwrap_or("refined")),
            None => model.name.clone(),
        }),
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    Ok(Prepared { case_path, case, model, refinement, values_set, recording_id, fields, end, checkpoint_interval, dir })
}

/// The values a run takes instead of its case file's: a resumed run's scheme, step and
/// mesh density and `--set` values from its checkpoint (those it was started with), else
/// the command line's;
/// the end time and the mesh rate from the command line.
fn overrides(opts: &RunOptions, resumed: Option<&Checkpoint>) -> Vec<Override> {
    let method_name = |m: Method| match m {
        Method::Explicit => "explicit",
        Method::Implicit => "implicit",
        Method::Reduced => "reduced",
    };
    let level_name = |r: RefinementLevel| match r {
        RefinementLevel::Coarse => "coarse",
        RefinementLevel::Default => "default",
        RefinementLevel::Fine => "fine",
    };
    let mut out = Vec::new();
    match resumed {
        Some(cp) => {
            let method = match cp.integrator {
                IntegratorCheckpoint::Explicit(_) => Method::Explicit,
                IntegratorCheckpoint::Implicit(_) => Method::Implicit,
                IntegratorCheckpoint::Reduced(_) => Method::Reduced,
            };
            out.push(Override::new(
                Setting::Method(method),
                format!("the checkpoint's method {}", method_name(method)),
            ));
            if let Some(dt) = cp.setup.time_step {
                out.push(Override::new(Setting::TimeStep(dt), format!("the checkpoint's time step {dt:?}")));
            }
            if let Some(r) = cp.setup.refinement {
                out.push(Override::new(
                    Setting::Refinement(r),
                    format!("the checkpoint's refinement {}", level_name(r)),
                ));
            }
            for (key, value) in &cp.setup.values_set {
                let setting = Setting::Value { key: key.clone(), value: value.clone() };
                out.push(Override::new(setting, format!("the checkpoint's --set {key}={value}")));
            }
        }
        None => {
            if let Some(m) = opts.method {
                out.push(Override::new(Setting::Method(m), format!("--method {}", method_name(m))));
            }
            if let Some(dt) = opts.time_step {
                out.push(Override::new(Setting::TimeStep(dt), format!("--time-step {dt:?}")));
            }
            if let Some(r) = opts.refinement {
                out.push(Override::new(Setting::Refinement(r), format!("--refinement {}", level_name(r))));
            }
            for (key, value) in &opts.values_set {
                let setting = Setting::Value { key: key.clone(), value: value.clone() };
                out.push(Override::new(setting, format!("--set {key}={value}")));
            }
        }
    }
    if let Some(t) = opts.end_time {
        out.push(Override::new(Setting::EndTime(t), format!("--end-time {t:?}")));
    }
    if let Some(r) = opts.mesh_rate {
        out.push(Override::new(Setting::MeshRate(r), format!("--mesh-rate {r:?}")));
    }
    out
}

/// A recording id no other run has: the wall clock in nanoseconds and the process.
fn new_recording_id() -> String {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
    format!("groan_{nanos:x}_{:x}", std::process::id())
}
