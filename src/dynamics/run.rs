//! Driving an integrator over a span: steps until the end time, a stop request (Ctrl-C)
//! or a divergence, handing every step's state to the caller at the output rate. The
//! caller keeps what it was handed; a stop or a divergence ends the span at the last good
//! step, so the results so far stay whole. [`Stepper`] is what a run needs of either
//! integrator, checkpoints included.

use super::error::CheckpointError;
use super::error::StepError;
use super::explicit::Explicit;
use super::implicit::Implicit;
use super::state::State;
use super::state::{Checkpoint, ExplicitExtras, ImplicitExtras};
use crate::discrete::Discretised;
use crate::reduced::transient::ReducedTransient;
use std::sync::atomic::{AtomicBool, Ordering};

/// A checkpoint of either integrator.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[serde(tag = "scheme", rename_all = "lowercase")]
pub enum IntegratorCheckpoint {
    Explicit(Box<Checkpoint<ExplicitExtras>>),
    Implicit(Box<Checkpoint<ImplicitExtras>>),
    Reduced(Box<Checkpoint<crate::reduced::transient::ReducedExtras>>),
}

impl IntegratorCheckpoint {
    /// The scheme's name, as errors give it.
    pub fn scheme(&self) -> &'static str {
        match self {
            IntegratorCheckpoint::Explicit(_) => "explicit",
            IntegratorCheckpoint::Implicit(_) => "implicit",
            IntegratorCheckpoint::Reduced(_) => "reduced",
        }
    }

    /// The checkpoint's state.
    pub fn state(&self) -> &State {
        match self {
            IntegratorCheckpoint::Explicit(c) => &c.state,
            IntegratorCheckpoint::Implicit(c) => &c.state,
            IntegratorCheckpoint::Reduced(c) => &c.state,
        }
    }
}

/// How a span ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpanEnd {
    /// The end time was reached.
    Finished,
    /// A stop was requested (Ctrl-C); the state is that of the last step.
    Stopped,
}

/// The steps whose frictional contact problem the solver left with a residual above its
/// tolerance (the sweeps stopped at their cap), over a span.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnsolvedContact {
    pub steps: usize,
    /// The largest residual left, m.
    pub largest_residual: f64,
    /// The solver's tolerance, m.
    pub tolerance: f64,
    /// The largest weakening ratio of a step's sliding nodes
    /// ([`crate::contact::newton::weakening_ratio`]; above 1 a step's problem is not
    /// monotone); None for the explicit path, whose nodes are solved one at a time.
    pub weakening_ratio: Option<f64>,
    /// The largest weakening bound of a step's pressed nodes
    /// ([`crate::contact::newton::weakening_bound`]: the ratio had they all slid at the
    /// law's steepest slope); None for the explicit path.
    pub weakening_bound: Option<f64>,
}

impl UnsolvedContact {
    /// The counts of a run's `record`, against the solver's `tolerance` (m).
    pub fn of(record: &crate::contact::newton::SolveRecord, tolerance: f64) -> UnsolvedContact {
        UnsolvedContact {
            steps: record.unsolved,
            largest_residual: record.largest_residual,
            tolerance,
            weakening_ratio: Some(record.weakening_ratio),
            weakening_bound: Some(record.weakening_bound),
        }
    }
}

/// What a run needs of an integrator.
pub trait Stepper {
    /// The discretised model it steps.
    fn discretised(&self) -> &Discretised;
    /// The state after the last step.
    fn state(&self) -> &State;
    /// Advances one step.
    fn advance(&mut self) -> Result<(), StepError>;
    fn checkpoint(&self) -> IntegratorCheckpoint;
    /// Continues from a checkpoint of the same case.
    fn resume(&mut self, checkpoint: &IntegratorCheckpoint) -> Result<(), CheckpointError>;
    /// Asks for the full dofs `full_dofs` in every step's state (an integrator that forms
    /// its vectors only where they are read needs to know), before the first step.
    fn observe(&mut self, _full_dofs: &[usize]) {}
    /// Where the steps' wall time went so far (s) and how often the costly parts ran, by
    /// name (empty where the integrator does not time itself).
    fn profile(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }
    /// The state with every entry of its vectors formed (for mesh frames).
    fn full_state(&self) -> std::borrow::Cow<'_, State> {
        std::borrow::Cow::Borrowed(self.state())
    }
    /// The steps left unsolved so far (None where the integrator does not count them).
    fn unsolved_contact(&self) -> Option<UnsolvedContact> {
        None
    }
}

impl Stepper for Explicit {
    fn discretised(&self) -> &Discretised {
        &self.disc
    }
    fn state(&self) -> &State {
        &self.state
    }
    fn advance(&mut self) -> Result<(), StepError> {
        self.step()
    }
    fn checkpoint(&self) -> IntegratorCheckpoint {
        IntegratorCheckpoint::Explicit(Box::new(Explicit::checkpoint(self)))
    }
    fn resume(&mut self, checkpoint: &IntegratorCheckpoint) -> Result<(), CheckpointError> {
        match checkpoint {
            IntegratorCheckpoint::Explicit(c) => self.restore(c),
            other => Err(CheckpointError::OtherScheme { found: other.scheme(), here: "explicit" }),
        }
    }
    fn unsolved_contact(&self) -> Option<UnsolvedContact> {
        // the impulse sweeps' tolerance is a velocity change: as a motion over the step
        let dt = self.state.dt;
        Some(UnsolvedContact {
            steps: self.impulses_unsolved.0,
            largest_residual: self.impulses_unsolved.1,
            tolerance: self.contact.settings.impulse_tolerance * dt,
            weakening_ratio: None,
            weakening_bound: None,
        })
    }
}

impl Stepper for Implicit {
    fn discretised(&self) -> &Discretised {
        &self.disc
    }
    fn state(&self) -> &State {
        &self.state
    }
    fn advance(&mut self) -> Result<(), StepError> {
        self.step()
    }
    fn checkpoint(&self) -> IntegratorCheckpoint {
        IntegratorCheckpoint::Implicit(Box::new(Implicit::checkpoint(self)))
    }
    fn resume(&mut self, checkpoint: &IntegratorCheckpoint) -> Result<(), CheckpointError> {
        match checkpoint {
            IntegratorCheckpoint::Implicit(c) => self.restore(c),
            other => Err(CheckpointError::OtherScheme { found: other.scheme(), here: "implicit" }),
        }
    }
    fn unsolved_contact(&self) -> Option<UnsolvedContact> {
        Some(UnsolvedContact::of(&self.contact.record, self.contact.settings.compliance_tolerance))
    }
}

impl Stepper for ReducedTransient {
    fn discretised(&self) -> &Discretised {
        &self.disc
    }
    fn state(&self) -> &State {
        &self.state
    }
    fn advance(&mut self) -> Result<(), StepError> {
        self.step()
    }
    fn checkpoint(&self) -> IntegratorCheckpoint {
        IntegratorCheckpoint::Reduced(Box::new(ReducedTransient::checkpoint(self)))
    }
    fn resume(&mut self, checkpoint: &IntegratorCheckpoint) -> Result<(), CheckpointError> {
        match checkpoint {
            IntegratorCheckpoint::Reduced(c) => self.restore(c),
            other => Err(CheckpointError::OtherScheme { found: other.scheme(), here: "reduced" }),
        }
    }
    fn observe(&mut self, full_dofs: &[usize]) {
        ReducedTransient::observe(self, full_dofs)
    }
    fn full_state(&self) -> std::borrow::Cow<'_, State> {
        ReducedTransient::full_state(self)
    }
    fn profile(&self) -> Vec<(&'static str, f64)> {
        ReducedTransient::profile(self)
    }
    fn unsolved_contact(&self) -> Option<UnsolvedContact> {
        Some(UnsolvedContact::of(&self.contact.record, self.contact.settings.compliance_tolerance))
    }
}

/// Steps `it` to `end_time` (s), calling `after_step` after every step (a recorder
/// filters and samples there), and checking `stop` before every step. A divergence
/// returns its error; what `after_step` kept up to the last good step stays whole.
pub fn run_span<S: Stepper + ?Sized>(
    it: &mut S,
    end_time: f64,
    stop: &AtomicBool,
    mut after_step: impl FnMut(&S),
) -> Result<SpanEnd, StepError> {
    // a millionth of a step short of the end counts as the end (the time is a sum of steps)
    while it.state().time < end_time - 1e-6 * it.state().dt {
        if stop.load(Ordering::Relaxed) {
            return Ok(SpanEnd::Stopped);
        }
        it.advance()?;
        after_step(it);
    }
    Ok(SpanEnd::Finished)
}
