//! `series.csv` written as a run goes: a sink of the run's series rows
//! ([`Frame::Series`]), one header row of the recorder's columns
//! ([`crate::results::series`], `name [unit]`), then a row a frame, every value with ten
//! significant digits. A resumed run continues the file from a checkpoint's length.

use super::OutputError;
use crate::results::frames::Frame;
use crate::results::series::Column;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The open series.csv.
pub struct SeriesCsv {
    path: PathBuf,
    file: std::io::BufWriter<std::fs::File>,
}

impl SeriesCsv {
    /// Creates the file with its header row.
    pub fn create(path: &Path, columns: &[Column]) -> Result<SeriesCsv, OutputError> {
        let mut csv = SeriesCsv { path: path.to_path_buf(), file: super::create(path)? };
        let header: Vec<String> = columns.iter().map(|c| super::csv_cell(&c.header())).collect();
        csv.line(&header.join(","))?;
        Ok(csv)
    }

    /// Opens the file to continue it after its first `len` bytes (a checkpoint's).
    pub fn reopen(path: &Path, len: u64) -> Result<SeriesCsv, OutputError> {
        Ok(SeriesCsv { path: path.to_path_buf(), file: super::reopen(path, len)? })
    }

    /// Writes a series frame's row; other frames are not its.
    pub fn take(&mut self, frame: &Frame) -> Result<(), OutputError> {
        let Frame::Series(row) = frame else { return Ok(()) };
        let line: Vec<String> = row.iter().map(|v| format!("{v:.9e}")).collect();
        self.line(&line.join(","))
    }

    /// Flushes what was written; the file's length, bytes.
    pub fn flush(&mut self) -> Result<u64, OutputError> {
        super::flush(&mut self.file, &self.path)
    }

    fn line(&mut self, text: &str) -> Result<(), OutputError> {
        writeln!(self.file, "{text}").map_err(OutputError::file("writing", &self.path))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reopened_file_continues_after_the_length_it_is_given() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("series.csv");
        let columns =
            [Column { name: "time".into(), unit: "s" }, Column { name: "clamp force, inner".into(), unit: "N" }];
        let mut csv = SeriesCsv::create(&path, &columns).unwrap();
        csv.take(&Frame::Series(vec![0.001, 1.5])).unwrap();
        // not a series frame: not written
        csv.take(&Frame::Event { time: 0.001, text: "x".into() }).unwrap();
        let len = csv.flush().unwrap();
        csv.take(&Frame::Series(vec![0.002, 2.5])).unwrap();
        csv.flush().unwrap();
        drop(csv);
        let mut csv = SeriesCsv::reopen(&path, len).unwrap();
        csv.take(&Frame::Series(vec![0.002, 3.5])).unwrap();
        assert_eq!(csv.flush().unwrap(), std::fs::metadata(&path).unwrap().len());
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(
            text,
            "time [s],\"clamp force, inner [N]\"\n1.000000000e-3,1.500000000e0\n2.000000000e-3,3.500000000e0\n"
        );
    }
}
