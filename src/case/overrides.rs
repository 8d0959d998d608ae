//! Values given instead of a case file's (a command line's `--time-step`, a resumed run's
//! checkpoint): applied to the parsed case before it is validated, so that the validation
//! checks them by its own rules, and its errors say where such a value came from.

use super::{Case, CaseError, Locator, Method};
use crate::mesh::brake::{Refinement, RefinementLevel};

/// A case value that can be given instead of the file's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Setting {
    /// `solver.end_time`, s.
    EndTime(f64),
    /// `solver.time_step`, s.
    TimeStep(f64),
    /// `solver.method`.
    Method(Method),
    /// `brake_corner.refinement`, as a named level.
    Refinement(RefinementLevel),
    /// `output.mesh_rate`, Hz.
    MeshRate(f64),
}

impl Setting {
    /// The dotted key of the case the value stands for.
    pub fn key(&self) -> &'static str {
        match self {
            Setting::EndTime(_) => "solver.end_time",
            Setting::TimeStep(_) => "solver.time_step",
            Setting::Method(_) => "solver.method",
            Setting::Refinement(_) => "brake_corner.refinement",
            Setting::MeshRate(_) => "output.mesh_rate",
        }
    }
}

/// A value given instead of the case file's, and where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    pub setting: Setting,
    /// What gave it, as an error names it: `--time-step -1`, `the checkpoint's time step`.
    pub origin: String,
}

impl Override {
    pub fn new(setting: Setting, origin: impl Into<String>) -> Override {
        Override { setting, origin: origin.into() }
    }
}

/// Puts the overrides into the case (not yet validated); an error only when one has no
/// place in it (a refinement for a case without a brake corner).
pub(super) fn apply(case: &mut Case, overrides: &[Override], loc: &Locator) -> Result<(), CaseError> {
    for o in overrides {
        match o.setting {
            Setting::EndTime(t) => case.solver.end_time = t,
            Setting::TimeStep(dt) => case.solver.time_step = Some(dt),
            Setting::Method(m) => case.solver.method = m,
            Setting::MeshRate(r) => case.output.mesh_rate = r,
            Setting::Refinement(r) => match case.brake_corner.as_mut() {
                Some(g) => g.refinement = Refinement::Level(r),
                None => return Err(loc.error("brake_corner", "the case has no [brake_corner] table to refine")),
            },
        }
    }
    Ok(())
}
