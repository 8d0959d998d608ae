//! Sinks at the edge of the program: Rerun recordings and result files. Nothing below
//! this module knows about them.

pub mod contact_states;
pub mod figures;
pub mod input_deck;
pub mod report_html;
pub mod rerun_mesh;
pub mod rerun_modes;
pub mod rerun_run;
pub mod rerun_run_signals;
pub mod rerun_signals;
pub mod series_csv;
pub mod vtu_fields;

use std::io::Seek;
use std::path::{Path, PathBuf};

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
    /// A fields file (VTU) that could not be written.
    #[error("writing {}: {message}", path.display())]
    Fields { path: PathBuf, message: String },
    /// A result file that could not be created, opened or written.
    #[error("{what} {}: {source}", path.display())]
    File {
        /// `creating`, `writing`, ...
        what: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
}

impl OutputError {
    fn file<'a>(what: &'static str, path: &'a Path) -> impl FnOnce(std::io::Error) -> OutputError + 'a {
        move |source| OutputError::File { what, path: path.to_path_buf(), source }
    }
}

/// A CSV cell: quoted when it holds a comma or a quote.
pub fn csv_cell(s: &str) -> String {
    if s.contains(',') || s.contains('"') {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A result file created empty, buffered.
fn create(path: &Path) -> Result<std::io::BufWriter<std::fs::File>, OutputError> {
    let f = std::fs::File::create(path).map_err(OutputError::file("creating", path))?;
    Ok(std::io::BufWriter::new(f))
}

/// A result file opened to continue it, cut back to `len` bytes (what a checkpoint saw).
fn reopen(path: &Path, len: u64) -> Result<std::io::BufWriter<std::fs::File>, OutputError> {
    let mut f = std::fs::OpenOptions::new().write(true).open(path).map_err(OutputError::file("opening", path))?;
    f.set_len(len).map_err(OutputError::file("cutting back to the checkpoint", path))?;
    f.seek(std::io::SeekFrom::End(0)).map_err(OutputError::file("opening", path))?;
    Ok(std::io::BufWriter::new(f))
}

/// Flushes a result file; its length, bytes.
fn flush(file: &mut std::io::BufWriter<std::fs::File>, path: &Path) -> Result<u64, OutputError> {
    use std::io::Write;
    file.flush().map_err(OutputError::file("writing", path))?;
    file.get_mut().stream_position().map_err(OutputError::file("writing", path))
}
