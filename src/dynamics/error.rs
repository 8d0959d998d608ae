//! Why an integrator could not start, step or resume: the implicit integrator's set-up,
//! a step's divergence (with where and when), a checkpoint that does not fit.

use crate::contact::pairing::PairError;
use crate::discrete::DiscreteError;
use crate::fem::system::Location;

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

/// Why the implicit integrator could not start.
#[derive(Debug, thiserror::Error)]
pub enum ImplicitError {
    #[error(transparent)]
    Discrete(#[from] DiscreteError),
    #[error("alpha = {0} is outside [-1/3, 0]")]
    Alpha(f64),
}

/// Why a checkpoint cannot be resumed here.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("the checkpoint is of another model ({dofs} dofs and {slaves} contact nodes; this case has {here_dofs} and {here_slaves}): resume it with the case and refinement it was written with")]
    OtherModel { dofs: usize, slaves: usize, here_dofs: usize, here_slaves: usize },
    #[error("the checkpoint's step {step:e} s is not this run's {here:e} s")]
    OtherStep { step: f64, here: f64 },
    #[error("the checkpoint is of an {found} run; this run is {here}")]
    OtherScheme { found: &'static str, here: &'static str },
    #[error("the checkpoint's alpha does not fit this case: {found} in the checkpoint, {here} here")]
    OtherAlpha { found: f64, here: f64 },
    /// One of the scheme's extras has another length than this model's.
    #[error("the checkpoint's {what} does not fit this case: {found} values in the checkpoint, {here} here")]
    OtherLength { what: &'static str, found: usize, here: usize },
    #[error("the checkpoint's contact forces do not fit this case: other slave nodes")]
    OtherSlaveNodes,
    #[error("the checkpoint is of another reduction ({found}; this run has {here}): resume with the cutoff it was written with")]
    OtherReduction { found: String, here: String },
    #[error("the checkpoint's contact pairs do not fit this case: {found} in the checkpoint, {here} in the case")]
    OtherPairCount { found: usize, here: usize },
    #[error("the checkpoint's contact pairs do not fit this case: contact {name} is of another kind")]
    OtherPairKind { name: String },
    #[error("the checkpoint's contact pair does not fit this case: {name}: {why}")]
    OtherPair { name: String, why: PairError },
}
