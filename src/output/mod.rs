//! Sinks at the edge of the program: Rerun recordings and result files. Nothing below
//! this module knows about them.

pub mod rerun_mesh;
pub mod rerun_modes;
pub mod rerun_run;
pub mod rerun_run_signals;
pub mod rerun_signals;

/// A part of an entity path made of a name (a channel's, a series column's): letters,
/// digits and `_` only.
pub fn entity_name(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect()
}

/// The timeline of a run's recording (simulated time), s.
pub const SIM_TIME: &str = "sim_time";

/// The tool's name and version, as every recording's `version` property gives it.
pub fn version() -> String {
    format!("groan {}", env!("CARGO_PKG_VERSION"))
}

/// Sends a recording's properties (name, text): every groan recording carries the case
/// file's text (`case`), its path (`case_file`), the tool's `version` and what made it (a
/// run's `solver`, a mode set's `modes`), so that a shared .rrd explains itself.
pub fn send_properties(rec: &rerun::RecordingStream, properties: &[(String, String)]) -> Result<(), OutputError> {
    for (name, text) in properties {
        rec.send_property(name.as_str(), &rerun::TextDocument::new(text.clone()))?;
    }
    Ok(())
}

/// A failure writing an output.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error(transparent)]
    Rerun(#[from] rerun::RecordingStreamError),
    #[error("flushing the recording: {0}")]
    Flush(rerun::sink::SinkFlushError),
    #[error(transparent)]
    Io(#[from] std::io::Error),
    #[error("serialising for the recording: {0}")]
    Serialization(#[from] rerun::SerializationError),
}
