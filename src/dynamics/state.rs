//! The state every integrator advances (time, step, displacements, velocities, energies,
//! contact), and its checkpoint: that state, what the contact pairs carry between steps,
//! and the few extras of the scheme that made it ([`ExplicitExtras`], [`ImplicitExtras`]),
//! written and taken back the same way for every scheme.

use super::energy::Energies;
use super::error::CheckpointError;
use crate::contact::implicit::ImplicitContactState;
use crate::contact::pairing::PairState;
use crate::contact::ContactPair;
use crate::contact::NodeContact;
use crate::discrete::Discretised;

/// The format of [`Checkpoint`]; a checkpoint of another format is refused.
pub const CHECKPOINT_FORMAT: u32 = 2;

/// A transient state, as every integrator keeps it and the results read it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct State {
    /// Simulated time, s.
    pub time: f64,
    /// Steps taken since the start of the run.
    pub steps: u64,
    /// The step, s.
    pub dt: f64,
    /// Reduced displacements (m, rad) and velocities (m/s, rad/s) at `time`.
    pub q: Vec<f64>,
    pub v: Vec<f64>,
    pub energies: Energies,
    /// Every slave node of every contact pair (the case's order) after the last step.
    pub contact: Vec<Vec<NodeContact>>,
    /// The spin frames' values, when `q` and `v` hold only the entries the integrator
    /// observes (the reduced path's step; the others are NaN): read them through
    /// [`State::placement`] and [`State::spin_rates`]. `None`: full vectors.
    #[serde(skip)]
    pub frames: Option<crate::kinematics::FrameValues>,
}

impl State {
    /// The state at rest at t = 0 for `dofs` reduced dofs and contact pairs of the given
    /// numbers of slave nodes.
    pub fn at_rest(dofs: usize, dt: f64, slaves: impl Iterator<Item = usize>) -> State {
        State {
            time: 0.0,
            steps: 0,
            dt,
            q: vec![0.0; dofs],
            v: vec![0.0; dofs],
            energies: Energies::default(),
            contact: slaves.map(|n| vec![NodeContact::default(); n]).collect(),
            frames: None,
        }
    }

    /// The placement of this state's displacements with its velocities set, the spin
    /// frames from [`State::frames`] where the state has them.
    pub fn placement<'a>(&'a self, disc: &'a Discretised) -> crate::kinematics::Placement<'a> {
        let mut pl = disc.placement(&self.q).with_velocity(&self.v);
        if let Some(f) = &self.frames {
            pl.set_frames(f);
        }
        pl
    }

    /// The turning rate of each part with a spin axis, rad/s, by part.
    pub fn spin_rates(&self, disc: &Discretised) -> Vec<Option<f64>> {
        match &self.frames {
            None => disc.kinematics.spin_angles(&self.v),
            Some(f) => disc.kinematics.part_frame.iter().map(|fr| fr.map(|k| f.rates[k])).collect(),
        }
    }

    /// Whether `other` (a checkpoint's state) fits this one's model and step: the same
    /// dofs, contact pairs and step, to the bit.
    pub fn check_fits(&self, other: &State) -> Result<(), CheckpointError> {
        let shape = |s: &State| (s.q.len(), s.v.len(), s.contact.iter().map(Vec::len).collect::<Vec<_>>());
        if shape(self) != shape(other) {
            return Err(CheckpointError::OtherModel {
                dofs: other.q.len(),
                slaves: other.contact.iter().map(Vec::len).sum(),
                here_dofs: self.q.len(),
                here_slaves: self.contact.iter().map(Vec::len).sum(),
            });
        }
        if other.dt.to_bits() != self.dt.to_bits() {
            return Err(CheckpointError::OtherStep { step: other.dt, here: self.dt });
        }
        Ok(())
    }
}

/// A checkpoint: the state, each contact pair's carried state (none for rigid planes),
/// and the scheme's extras.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Checkpoint<Extras> {
    /// [`CHECKPOINT_FORMAT`] when written.
    pub format: u32,
    pub state: State,
    pub pairs: Vec<Option<PairState>>,
    pub extras: Extras,
}

impl<Extras> Checkpoint<Extras> {
    /// The checkpoint of `state` on `disc` with the scheme's `extras`.
    pub fn new(state: &State, disc: &Discretised, extras: Extras) -> Checkpoint<Extras> {
        Checkpoint {
            format: CHECKPOINT_FORMAT,
            state: state.clone(),
            pairs: disc.contacts.iter().map(|c| c.as_surface().map(|p| p.state())).collect(),
            extras,
        }
    }

    /// Takes the checkpoint's state back into an integrator's `state` and its pairs'
    /// carried states into `disc`, once the state fits (see [`State::check_fits`]) and
    /// `fits`, the scheme's check of its extras, passes; returns the extras for the
    /// scheme to take back.
    pub fn restore_into(
        &self,
        state: &mut State,
        disc: &mut Discretised,
        fits: impl FnOnce(&Extras) -> Result<(), CheckpointError>,
    ) -> Result<&Extras, CheckpointError> {
        state.check_fits(&self.state)?;
        fits(&self.extras)?;
        restore_pairs(disc, &self.pairs)?;
        *state = self.state.clone();
        Ok(&self.extras)
    }
}

/// What the explicit scheme carries besides the [`State`]: the velocities at the last
/// half step and the energy the penalty springs held after the last step.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExplicitExtras {
    pub v_half: Vec<f64>,
    pub last_penalty_energy: f64,
}

/// What the HHT-alpha scheme carries besides the [`State`]: the accelerations, the
/// loads and contact forces of the last step, the products the next step reuses, and
/// what its contact carries (the forces and maps the next step starts from).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImplicitExtras {
    pub alpha: f64,
    pub a: Vec<f64>,
    pub f_prev: Vec<f64>,
    pub fc_applied: Vec<f64>,
    /// K u, C v, M a and M v.
    pub products: [Vec<f64>; 4],
    pub last_penalty_energy: f64,
    /// The driven dofs' reactions at the current step (reduced), N.
    pub reactions: Vec<f64>,
    #[serde(flatten)]
    pub contact: ImplicitContactState,
}

/// Takes back each surface pair's carried state from a checkpoint of the same model.
fn restore_pairs(disc: &mut Discretised, pairs: &[Option<PairState>]) -> Result<(), CheckpointError> {
    if pairs.len() != disc.contacts.len() {
        return Err(CheckpointError::OtherPairCount { found: pairs.len(), here: disc.contacts.len() });
    }
    for (pair, st) in disc.contacts.iter_mut().zip(pairs) {
        match (pair, st) {
            (ContactPair::Surface(p), Some(st)) => {
                p.restore(st).map_err(|why| CheckpointError::OtherPair { name: p.name.clone(), why })?
            }
            (ContactPair::Plane(_), None) => {}
            (pair, _) => return Err(CheckpointError::OtherPairKind { name: pair.name().to_string() }),
        }
    }
    Ok(())
}
