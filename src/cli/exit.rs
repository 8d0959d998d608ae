//! The exit codes of `groan`, for scripts and batch queues: what ended the process, read
//! off the error that ended it (the README lists them).
//!
//! - 0: done (a run finished, a command did what it was asked).
//! - 1: anything else (a file that could not be written, a recording that failed, a
//!   comparison outside its tolerance).
//! - 2: bad input: the command line (clap's own code for it) or the case, a `--set` value
//!   included, or a model the case describes that cannot be set up (a free dof without
//!   mass, a reduction's cutoff below the analysis band).
//! - 3: a run diverged (its results up to the step before are kept).
//! - 4: a run was interrupted (Ctrl-C or SIGTERM): its results so far are kept and its
//!   checkpoint continues it (`groan run --resume DIR`).

use groan::case::CaseError;
use groan::discrete::DiscreteError;
use groan::dynamics::error::{ImplicitError, StepError};
use groan::reduced::ReducedError;

/// Exit code of anything not listed below.
pub const FAILED: u8 = 1;
/// Exit code of bad input (the command line's, the case's).
pub const BAD_INPUT: u8 = 2;
/// Exit code of a run that diverged.
pub const DIVERGED: u8 = 3;
/// Exit code of a run stopped by Ctrl-C or SIGTERM.
pub const INTERRUPTED: u8 = 4;

/// A run stopped by Ctrl-C or SIGTERM, everything written: an error only so that the
/// process ends with [`INTERRUPTED`].
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Interrupted(pub String);

impl Interrupted {
    /// A run stopped at `time` (s), its results and checkpoint in `dir`.
    pub fn run(time: f64, dir: &std::path::Path) -> Interrupted {
        let dir = dir.display();
        Interrupted(format!(
            "the run was interrupted at t = {time:.6} s (Ctrl-C or SIGTERM); its results so far are in {dir} \
             and `groan run --resume {dir}` continues it"
        ))
    }
}

/// The exit code for the error that ended the process: the first error of its chain that
/// is one of the kinds above.
pub fn code(e: &anyhow::Error) -> u8 {
    for cause in e.chain() {
        if cause.is::<Interrupted>() {
            return INTERRUPTED;
        }
        if cause.is::<StepError>() {
            return DIVERGED;
        }
        if cause.is::<CaseError>() || cause.is::<DiscreteError>() || cause.is::<ImplicitError>() {
            return BAD_INPUT;
        }
        if let Some(r) = cause.downcast_ref::<ReducedError>() {
            return match r {
                ReducedError::CutoffBelowBand { .. } | ReducedError::CutoffInfinite | ReducedError::Discrete(_) => {
                    BAD_INPUT
                }
                ReducedError::Modal(_) | ReducedError::Singular(_) => FAILED,
            };
        }
    }
    FAILED
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_kind_of_end_has_its_code_wherever_it_sits_in_the_chain() {
        let case = CaseError {
            file: "c.toml".into(),
            line: Some(3),
            key: "solver.end_time".into(),
            message: "must be positive".into(),
            origin: None,
        };
        assert_eq!(code(&anyhow::Error::new(case.clone())), BAD_INPUT);
        assert_eq!(code(&anyhow::Error::new(case).context("loading the case")), BAD_INPUT);
        let stop = Interrupted::run(0.5, std::path::Path::new("out/x"));
        assert_eq!(code(&anyhow::Error::new(stop)), INTERRUPTED);
        let cutoff = ReducedError::CutoffBelowBand { cutoff_hz: 100.0, band_hz: 600.0 };
        assert_eq!(code(&anyhow::Error::new(cutoff)), BAD_INPUT);
        let diverged = StepError::Diverged {
            scheme: "explicit",
            step: 12,
            time: 1e-3,
            at: groan::fem::system::Location::Reduced(7),
        };
        assert_eq!(code(&anyhow::Error::new(diverged).context("the run")), DIVERGED);
        assert_eq!(code(&anyhow::anyhow!("writing out/x/series.csv: disk full")), FAILED);
    }
}
