//! The per-node contact files of a run: `contact_nodes.csv` once (every contact pair's
//! slave nodes: pair, node, position, tributary area), and `contact_states.bin` written as
//! the run goes, a sink of its contact frames ([`Frame::Contact`]): a record a series row,
//! the row's time (f64), then for every pair's nodes in the order of contact_nodes.csv a
//! state byte (0 separated, 1 stick, 2 slip) and the contact pressure (f32, Pa), all
//! little-endian. A resumed run continues the file from a checkpoint's length.

use super::OutputError;
use crate::discrete::Discretised;
use crate::model::Model;
use crate::results::frames::Frame;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes contact_nodes.csv: `areas` are each pair's nodes' tributary areas, m^2.
pub fn write_contact_nodes(m: &Model, disc: &Discretised, areas: &[Vec<f64>], path: &Path) -> Result<(), OutputError> {
    let mut text = String::from("pair,node,x [m],y [m],z [m],area [m^2]\n");
    for (k, c) in m.contacts.iter().enumerate() {
        for (n, a) in disc.contact_nodes(k).into_iter().zip(&areas[k]) {
            let x = crate::model::node_position(&m.assembly, n);
            let pair = super::csv_cell(&c.name);
            text.push_str(&format!("{pair},{},{:.9e},{:.9e},{:.9e},{a:.6e}\n", n + 1, x.x, x.y, x.z));
        }
    }
    std::fs::write(path, text).map_err(OutputError::file("writing", path))
}

/// A contact frame as one record of contact_states.bin (nothing for another frame).
pub fn record(frame: &Frame) -> Vec<u8> {
    let Frame::Contact { time, states, pressures } = frame else { return Vec::new() };
    let mut rec = Vec::with_capacity(8 + 5 * states.iter().map(Vec::len).sum::<usize>());
    rec.extend_from_slice(&time.to_le_bytes());
    for (st, pr) in states.iter().zip(pressures) {
        for (s, p) in st.iter().zip(pr) {
            rec.push(*s);
            rec.extend_from_slice(&p.to_le_bytes());
        }
    }
    rec
}

/// The open contact_states.bin.
pub struct ContactStates {
    path: PathBuf,
    file: std::io::BufWriter<std::fs::File>,
}

impl ContactStates {
    /// Creates the file, empty.
    pub fn create(path: &Path) -> Result<ContactStates, OutputError> {
        Ok(ContactStates { path: path.to_path_buf(), file: super::create(path)? })
    }

    /// Opens the file to continue it after its first `len` bytes (a checkpoint's).
    pub fn reopen(path: &Path, len: u64) -> Result<ContactStates, OutputError> {
        Ok(ContactStates { path: path.to_path_buf(), file: super::reopen(path, len)? })
    }

    /// Writes a contact frame's record; other frames are not its.
    pub fn take(&mut self, frame: &Frame) -> Result<(), OutputError> {
        if !matches!(frame, Frame::Contact { .. }) {
            return Ok(());
        }
        self.file.write_all(&record(frame)).map_err(OutputError::file("writing", &self.path))
    }

    /// Flushes what was written; the file's length, bytes.
    pub fn flush(&mut self) -> Result<u64, OutputError> {
        super::flush(&mut self.file, &self.path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_is_the_time_then_a_state_byte_and_a_pressure_a_node() {
        let frame =
            Frame::Contact { time: 0.5, states: vec![vec![1, 2], vec![0]], pressures: vec![vec![1e5, 2e5], vec![0.0]] };
        let rec = record(&frame);
        assert_eq!(rec.len(), 8 + 3 * 5);
        assert_eq!(f64::from_le_bytes(rec[..8].try_into().unwrap()), 0.5);
        assert_eq!((rec[8], f32::from_le_bytes(rec[9..13].try_into().unwrap())), (1, 1e5));
        assert_eq!((rec[13], f32::from_le_bytes(rec[14..18].try_into().unwrap())), (2, 2e5));
        assert_eq!(rec[18], 0);
        assert!(record(&Frame::Series(vec![0.5])).is_empty());
    }
}
