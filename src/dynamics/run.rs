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

/// Steps `ex` to `end_time` (s), calling `sample` with the state after the first step and
/// then every `interval` (s) of simulated time, and checking `stop` before every step.
/// A divergence returns its error after the samples up to the last good step.
pub fn run_explicit(
    ex: &mut Explicit,
    end_time: f64,
    interval: f64,
    stop: &AtomicBool,
    mut sample: impl FnMut(&Explicit),
) -> Result<SpanEnd, ExplicitError> {
    let mut next = ex.time;
    while ex.time < end_time {
        if stop.load(Ordering::Relaxed) {
            return Ok(SpanEnd::Stopped);
        }
        ex.step()?;
        if ex.time >= next {
            sample(ex);
            next += interval;
        }
    }
    Ok(SpanEnd::Finished)
}
