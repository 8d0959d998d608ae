//! A run's checkpoint, DIR/checkpoint.json: how the run was set up, the integrator's,
//! the series recorder's state, the worst energy balance so far, and how long series.csv and contact_states.bin were when it was written (the linings'
//! slip is read off the series at the run's end). Read back by `--resume`, which refuses one of another format with what to do.

use anyhow::{Context, Result};
use groan::dynamics::run::IntegratorCheckpoint;
use groan::mesh::brake::RefinementLevel;
use groan::results::series::RecorderState;
use std::path::{Path, PathBuf};

/// Simulated time between checkpoints when a run is not given one, s.
pub const DEFAULT_CHECKPOINT_INTERVAL: f64 = 0.05;

/// A checkpoint.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct Checkpoint {
    #[serde(flatten)]
    pub setup: Setup,
    pub integrator: IntegratorCheckpoint,
    pub recorder: RecorderState,
    pub worst_balance_error: f64,
    pub series_bytes: u64,
    pub states_bytes: u64,
    /// The contact pairs' slave nodes' accumulated slip in their local directions (CSLIP1,
    /// CSLIP2), m (none in checkpoints written before it was kept: it starts from zero).
    #[serde(default)]
    pub contact_slip: Vec<Vec<[f64; 2]>>,
}

/// What a checkpoint keeps of how the run was set up (a resumed run is set up the same).
#[derive(Clone, serde::Serialize, serde::Deserialize)]
pub struct Setup {
    pub case: PathBuf,
    /// The case's step, or the one the run was given, s.
    pub time_step: Option<f64>,
    /// The mesh density the run was given instead of the case's.
    pub refinement: Option<RefinementLevel>,
    /// Simulated time between checkpoints, s (checkpoints written before it was kept
    /// load with the default).
    #[serde(default = "default_checkpoint_interval")]
    pub checkpoint_interval: f64,
    /// The case values the run was given with `--set`, key and value as given (none in
    /// checkpoints written before they were kept).
    #[serde(default)]
    pub values_set: Vec<(String, String)>,
    /// The id of the run's recording, which a resumed run's continuation takes (none in
    /// checkpoints written before it was kept: the continuation gets its own).
    #[serde(default)]
    pub recording_id: Option<String>,
    /// Whether the run writes the fields for ParaView (`--fields vtu`).
    #[serde(default)]
    pub fields: bool,
}

fn default_checkpoint_interval() -> f64 {
    DEFAULT_CHECKPOINT_INTERVAL
}

/// Reads the checkpoint of the run in `dir`.
pub fn read(dir: &Path) -> Result<Checkpoint> {
    let path = dir.join("checkpoint.json");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("reading {} (is {} a run's output folder?)", path.display(), dir.display()))?;
    parse(&text).with_context(|| format!("reading {}", path.display()))
}

/// Parses a checkpoint, refusing one of another format with what to do.
fn parse(text: &str) -> Result<Checkpoint> {
    let value: serde_json::Value = serde_json::from_str(text)?;
    let format = value.get("integrator").and_then(|i| i.get("format")).and_then(|f| f.as_u64());
    if format != Some(groan::dynamics::state::CHECKPOINT_FORMAT as u64) {
        anyhow::bail!(
            "the checkpoint is of format {} and this groan ({}) reads format {}: it was written by another version of groan; resume it with that version, or run the case again",
            format.map_or("1 (before groan kept a format number)".to_string(), |f| f.to_string()),
            env!("CARGO_PKG_VERSION"),
            groan::dynamics::state::CHECKPOINT_FORMAT
        );
    }
    // from the text, not the parsed value: f64s must round-trip to the bit
    Ok(serde_json::from_str(text)?)
}

/// Writes a checkpoint through a temporary file, so that a stop while writing leaves the
/// previous one.
pub fn write(path: &Path, cp: &Checkpoint) -> Result<()> {
    crate::cli::write_atomically(path, &serde_json::to_vec(cp)?).with_context(|| format!("writing {}", path.display()))
}
