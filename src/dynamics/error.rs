//! Why a step of an integrator failed, with where and when.

use crate::discrete::Location;

/// Why a step failed.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    #[error("the {scheme} solution diverged at step {step}, t = {time:.6} s, {at}: {}; the results up to the previous step are kept", hint(scheme))]
    Diverged {
        /// "explicit" or "implicit".
        scheme: &'static str,
        step: u64,
        /// Time at the start of the failed step, s.
        time: f64,
        /// Where the solution is worst.
        at: Location,
    },
}

fn hint(scheme: &str) -> &'static str {
    if scheme == "explicit" {
        "the step may exceed the stable step (a penalty or spring stiffness the estimate missed?) or a part is unsupported"
    } else {
        "the contact problem may have failed to converge (see the step's sweeps), or a part is unsupported"
    }
}
