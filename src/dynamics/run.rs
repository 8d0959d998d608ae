//! Driving an integrator over a span: steps until the end time, a stop request (Ctrl-C)
//! or a divergence, handing every step's state to the caller at the output rate. The
//! caller keeps what it was handed; a stop or a divergence ends the span at the last good
//! step, so the results so far stay whole. [`Stepper`] is what a run needs of either
//! integrator, checkpoints included.

use super::explicit::{Explicit, ExplicitError, ExplicitState};
use super::implicit::{Implicit, ImplicitState};
use super::transient::Transient;
use std::sync::atomic::{AtomicBool, Ordering};

/// How a span ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpanEnd {
    /// The end time was reached.
    Finished,
    /// A stop was requested (Ctrl-C); the state is that of the last step.
    Stopped,
}

/// Why a step failed.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    #[error(transparent)]
    Explicit(#[from] ExplicitError),
    #[error("the implicit solution is no longer finite at step {step}, t = {time:.6} s (the contact problem failed to converge: see the step's sweeps); the results up to the previous step are kept")]
    NotFinite { step: u64, time: f64 },
}

/// An integrator's checkpoint state.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IntegratorState {
    Explicit(Box<ExplicitState>),
    Implicit(Box<ImplicitState>),
}

/// What a run needs of an integrator besides its results ([`Transient`]).
pub trait Stepper: Transient {
    /// Advances one step.
    fn advance(&mut self) -> Result<(), StepError>;
    /// Steps taken since the start of the run.
    fn step_count(&self) -> u64;
    fn checkpoint(&self) -> IntegratorState;
    /// Continues from a checkpoint of the same case.
    fn resume(&mut self, state: &IntegratorState) -> Result<(), String>;
}

impl Stepper for Explicit {
    fn advance(&mut self) -> Result<(), StepError> {
        Ok(self.step()?)
    }
    fn step_count(&self) -> u64 {
        self.steps
    }
    fn checkpoint(&self) -> IntegratorState {
        IntegratorState::Explicit(Box::new(self.state()))
    }
    fn resume(&mut self, state: &IntegratorState) -> Result<(), String> {
        match state {
            IntegratorState::Explicit(s) => self.restore(s),
            IntegratorState::Implicit(_) => Err("the checkpoint is of an implicit run; this case is explicit".into()),
        }
    }
}

impl Stepper for Implicit {
    fn advance(&mut self) -> Result<(), StepError> {
        self.step();
        let e = self.energies;
        if [e.kinetic, e.strain, e.external_work].iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(StepError::NotFinite { step: self.steps, time: self.time })
        }
    }
    fn step_count(&self) -> u64 {
        self.steps
    }
    fn checkpoint(&self) -> IntegratorState {
        IntegratorState::Implicit(Box::new(self.state()))
    }
    fn resume(&mut self, state: &IntegratorState) -> Result<(), String> {
        match state {
            IntegratorState::Implicit(s) => self.restore(s),
            IntegratorState::Explicit(_) => Err("the checkpoint is of an explicit run; this case is implicit".into()),
        }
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
    while it.time() < end_time - 1e-6 * it.step_size() {
        if stop.load(Ordering::Relaxed) {
            return Ok(SpanEnd::Stopped);
        }
        it.advance()?;
        after_step(it);
    }
    Ok(SpanEnd::Finished)
}
