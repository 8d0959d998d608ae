//! The consumer side of a run: the solver's thread only produces frames
//! ([`groan::results::frames`]), and the sinks take them off it, each on a thread of its
//! own fed over a bounded channel. The records thread writes series.csv and
//! contact_states.bin ([`groan::output::series_csv`], [`groan::output::contact_states`])
//! and writes the checkpoints the solver asks for (in the
//! channel's order, so that a checkpoint sees every row sent before it); the recording's
//! logger ([`super::recording::Logger`]) draws the same frames.

use super::checkpoint::{self, Checkpoint, Setup};
use super::recording::Logger;
use anyhow::{Context, Result};
use groan::discrete::Discretised;
use groan::dynamics::run::IntegratorCheckpoint;
use groan::model::Model;
use groan::output::contact_states::{self, ContactStates};
use groan::output::series_csv::SeriesCsv;
use groan::output::vtu_fields::FieldsWriter;
use groan::results::frames::Frame;
use groan::results::series::{RecorderState, SeriesRecorder};
use std::path::{Path, PathBuf};

/// What the records thread is sent.
enum ToRecords {
    Frame(Frame),
    /// Write a checkpoint with what the solver's thread keeps.
    Checkpoint(Box<SolverState>),
}

/// What the solver's thread gives a checkpoint: the integrator's and the series
/// recorder's states, the worst energy balance error so far and the slave nodes'
/// accumulated slip (m).
pub struct SolverState {
    pub integrator: IntegratorCheckpoint,
    pub recorder: RecorderState,
    pub worst: f64,
    pub contact_slip: Vec<Vec<[f64; 2]>>,
}

/// The records a run keeps on disk as it goes.
pub struct Records {
    series: SeriesCsv,
    states: ContactStates,
    /// The fields for ParaView, when the run writes them.
    fields: Option<FieldsWriter>,
    setup: Setup,
    checkpoint_path: PathBuf,
}

impl Records {
    /// The records of a run in `dir`: new files (series.csv with its header,
    /// contact_nodes.csv, contact_states.bin), or a resumed run's continued from its
    /// checkpoint's lengths.
    pub fn open(
        dir: &Path,
        m: &Model,
        disc: &Discretised,
        areas: &[Vec<f64>],
        recorder: &SeriesRecorder,
        setup: Setup,
        resumed: Option<&Checkpoint>,
    ) -> Result<Records> {
        let series_path = dir.join("series.csv");
        let states_path = dir.join("contact_states.bin");
        let (series, states) = match resumed {
            Some(cp) => (
                SeriesCsv::reopen(&series_path, cp.series_bytes)?,
                ContactStates::reopen(&states_path, cp.states_bytes)?,
            ),
            None => {
                let series = SeriesCsv::create(&series_path, recorder.columns())?;
                contact_states::write_contact_nodes(m, disc, areas, &dir.join("contact_nodes.csv"))?;
                let states = ContactStates::create(&states_path)?;
                (series, states)
            }
        };
        Ok(Records { series, states, fields: None, setup, checkpoint_path: dir.join("checkpoint.json") })
    }

    /// The records with the fields series of a run that writes one.
    pub fn with_fields(mut self, fields: Option<FieldsWriter>) -> Records {
        self.fields = fields;
        self
    }

    fn take(&mut self, message: ToRecords) -> Result<()> {
        match message {
            ToRecords::Frame(frame) => {
                self.series.take(&frame)?;
                self.states.take(&frame)?;
                if let Some(f) = &mut self.fields {
                    f.take(&frame)?;
                }
            }
            ToRecords::Checkpoint(solver) => {
                let SolverState { integrator, recorder, worst, contact_slip } = *solver;
                let series_bytes = self.series.flush()?;
                let states_bytes = self.states.flush()?;
                let cp = Checkpoint {
                    setup: self.setup.clone(),
                    integrator,
                    recorder,
                    worst_balance_error: worst,
                    series_bytes,
                    states_bytes,
                    contact_slip,
                };
                checkpoint::write(&self.checkpoint_path, &cp)?;
            }
        }
        Ok(())
    }

    /// Takes every message until the channel closes, then flushes the files; the first
    /// error (after it, the messages are only drained, so that the solver does not
    /// wait on a sink that writes nothing).
    fn take_all(mut self, messages: crossbeam_channel::Receiver<ToRecords>) -> Result<()> {
        let mut failed = None;
        for message in messages {
            if failed.is_none() {
                failed = self.take(message).err();
            }
        }
        match failed {
            Some(e) => Err(e),
            None => {
                self.series.flush()?;
                self.states.flush()?;
                Ok(())
            }
        }
    }
}

/// The solver's end of the sinks: the records thread, and the logger when the run is
/// recorded. Dropping it (an early return on an error) closes the channels and waits for
/// both threads, so that what they were sent is written however the run ends.
pub struct Sinks {
    records: Option<crossbeam_channel::Sender<ToRecords>>,
    handle: Option<std::thread::JoinHandle<Result<()>>>,
    logger: Option<Logger>,
}

impl Sinks {
    /// Starts the records thread beside the logger.
    pub fn start(records: Records, logger: Option<Logger>) -> Sinks {
        let (tx, rx) = crossbeam_channel::bounded::<ToRecords>(256);
        let handle = std::thread::spawn(move || records.take_all(rx));
        Sinks { records: Some(tx), handle: Some(handle), logger }
    }

    /// Whether a recording takes the frames too (mesh frames are only its).
    pub fn recorded(&self) -> bool {
        self.logger.is_some()
    }

    /// Sends the records a fields frame, waiting while they are behind: never dropped.
    pub fn send_fields(&self, frame: Frame) {
        if let Some(tx) = &self.records {
            let _ = tx.send(ToRecords::Frame(frame));
        }
    }

    /// Sends a frame to every sink, waiting while one is behind: never dropped.
    pub fn send(&self, frame: Frame) {
        if let Some(l) = &self.logger {
            l.send(frame.clone());
        }
        if let Some(tx) = &self.records {
            let _ = tx.send(ToRecords::Frame(frame));
        }
    }

    /// Offers the recording a mesh frame; false if it was dropped (the logger is behind).
    pub fn offer_mesh(&self, frame: Frame) -> bool {
        self.logger.as_ref().is_some_and(|l| l.offer(frame))
    }

    /// Asks for a checkpoint after what was sent so far.
    pub fn checkpoint(&self, solver: SolverState) {
        if let Some(tx) = &self.records {
            let _ = tx.send(ToRecords::Checkpoint(Box::new(solver)));
        }
    }

    /// Closes the records' channel and waits for their thread: the records with every
    /// file flushed, or the first error writing them. The logger stays open.
    pub fn finish_records(&mut self) -> Result<()> {
        self.records.take();
        let handle = self.handle.take().context("the records were already finished")?;
        handle.join().map_err(|_| anyhow::anyhow!("the records' thread panicked"))?
    }

    /// The logger, to send the last events and finish it.
    pub fn take_logger(&mut self) -> Option<Logger> {
        self.logger.take()
    }
}

impl Drop for Sinks {
    fn drop(&mut self) {
        self.records.take();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}
