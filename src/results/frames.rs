//! What a run sends its sinks as it goes, sample by sample: plain data for the threads
//! that take them off the solver's (the Rerun logger, series.csv, contact_states.bin; the
//! numerical core knows none of them). Series rows and contact states are sent at the
//! output rate and never dropped; mesh frames at the case's mesh rate may be dropped by
//! the sender when the sink falls behind.

use crate::discrete::Discretised;
use crate::dynamics::state::State;
use crate::results::contact_fields::{PairFields, SlipAccumulator};
use crate::signal::stages::Stage;

/// One message from the solver to a sink.
#[derive(Debug, Clone, PartialEq)]
pub enum Frame {
    /// A row of the series, time first, as written to series.csv.
    Series(Vec<f64>),
    /// Every contact pair's slave nodes at a sample: state (0 separated, 1 stick, 2 slip)
    /// and contact pressure, Pa.
    Contact { time: f64, states: Vec<Vec<u8>>, pressures: Vec<Vec<f32>> },
    /// Every global node drawn with its elastic displacement (each part's rigid motion
    /// taken out) magnified (m, f32), and the size of that displacement, m.
    Mesh { time: f64, positions: Vec<[f32; 3]>, elastic: Vec<f32> },
    /// The fields written for ParaView at the mesh rate: every global node's displacement
    /// (m; Abaqus' U, rigid motion included) and every contact pair's slave nodes' contact
    /// output ([`crate::results::contact_fields`]).
    Fields { time: f64, displacement: Vec<[f64; 3]>, contact: Vec<PairFields> },
    /// Something that happened, s.
    Event { time: f64, text: String },
    /// The analysis's stage A (the first double-period stage) and stage B (the last
    /// single-period one), once it has run.
    Stages { a: Option<Stage>, b: Option<Stage> },
}

impl Frame {
    /// The simulated time of the frame, s.
    pub fn time(&self) -> f64 {
        match self {
            Frame::Series(row) => row.first().copied().unwrap_or(0.0),
            Frame::Contact { time, .. }
            | Frame::Mesh { time, .. }
            | Frame::Fields { time, .. }
            | Frame::Event { time, .. } => *time,
            Frame::Stages { a, b } => a.as_ref().or(b.as_ref()).map_or(0.0, |s| s.start_s),
        }
    }
}

/// The contact frame of a state, at `time` (s: a series row's, which may lie before the
/// state's); `areas` are each pair's nodes' tributary areas, m^2.
pub fn contact_frame(ex: &State, areas: &[Vec<f64>], time: f64) -> Frame {
    let mut states = Vec::with_capacity(areas.len());
    let mut pressures = Vec::with_capacity(areas.len());
    for (cs, a) in ex.contact.iter().zip(areas) {
        states.push(
            cs.iter()
                .map(|s| match s.state {
                    crate::contact::State::Separated => 0,
                    crate::contact::State::Stick => 1,
                    crate::contact::State::Slip => 2,
                })
                .collect(),
        );
        pressures.push(cs.iter().zip(a).map(|(s, &a)| s.pressure(a) as f32).collect());
    }
    Frame::Contact { time, states, pressures }
}

/// The mesh frame of a state, the elastic displacement magnified by `scale`.
pub fn mesh_frame(disc: &Discretised, ex: &State, scale: f64) -> Frame {
    let q = &ex.q;
    let p = disc.placement(q);
    let (positions, elastic) =
        p.magnified(q, scale).into_iter().map(|(x, e)| ([x.x as f32, x.y as f32, x.z as f32], e as f32)).unzip();
    Frame::Mesh { time: ex.time, positions, elastic }
}

/// The fields frame of a full state (`Stepper::full_state`): `slip` holds the slave nodes'
/// accumulated slip, `areas` their tributary areas (m^2).
pub fn fields_frame(disc: &Discretised, full: &State, slip: &SlipAccumulator, areas: &[Vec<f64>]) -> Frame {
    let x0 = &disc.kinematics.x0;
    let displacement = disc.positions(&full.q).iter().zip(x0).map(|(x, x0)| (x - x0).into()).collect();
    let contact = full.contact.iter().zip(areas).enumerate().map(|(k, (c, a))| slip.pair_fields(k, c, a)).collect();
    Frame::Fields { time: full.time, displacement, contact }
}
