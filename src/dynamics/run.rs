//! Driving an integrator over a span: steps until the end time, a stop request (Ctrl-C)
//! or a divergence, handing every step's state to the caller at the output rate. The
//! caller keeps what it was handed; a stop or a divergence ends the span at the last good
//! step, so the results so far stay whole.

use super::explicit::{Explicit, ExplicitError};
use std::sync::atomic::{AtomicBool, Ordering};

/// How a span ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpanEnd {
    /// The end time was reached.
    Finished,
    /// A stop was requested (Ctrl-C); the state is that of the last step.
    Stopped,
}

/// Steps `ex` to `end_time` (s), calling `after_step` after every step (a recorder
/// filters and samples there), and checking `stop` before every step. A divergence
/// returns its error; what `after_step` kept up to the last good step stays whole.
pub fn run_explicit(
    ex: &mut Explicit,
    end_time: f64,
    stop: &AtomicBool,
    mut after_step: impl FnMut(&Explicit),
) -> Result<SpanEnd, ExplicitError> {
    while ex.time < end_time {
        if stop.load(Ordering::Relaxed) {
            return Ok(SpanEnd::Stopped);
        }
        ex.step()?;
        after_step(ex);
    }
    Ok(SpanEnd::Finished)
}
