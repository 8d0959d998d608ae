//! The reduction's settings (`[solver.reduction]` of a case) and the band they must keep.

/// The top of the analysis band, Hz: a cutoff below it would leave out modes the analyses
/// look at.
pub use crate::signal::ANALYSIS_BAND_TOP_HZ;

/// Settings of the reduction.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReductionSettings {
    /// Modes below this frequency are kept, Hz (default: 5000; at least
    /// [`ANALYSIS_BAND_TOP_HZ`]).
    pub cutoff_hz: f64,
    /// The mass matrix the modes, the driven dofs' inertia and the kinetic energy are
    /// taken with (default: consistent).
    pub mass: ReductionMass,
}

/// The mass matrix of a reduction.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReductionMass {
    /// T^T M T with each element's consistent mass: on a coarse mesh the more accurate
    /// (its frequencies converge from above as the mesh refines, the lumped ones mostly
    /// from below).
    #[default]
    Consistent,
    /// T^T M_lumped T, the row-sum lumped mass of the explicit reference path: the two
    /// paths then integrate the same discrete model, so that a comparison of them
    /// measures the integration and the contact alone.
    Lumped,
}

impl ReductionMass {
    /// The word a case file uses for it.
    pub fn name(self) -> &'static str {
        match self {
            ReductionMass::Consistent => "consistent",
            ReductionMass::Lumped => "lumped",
        }
    }
}

impl Default for ReductionSettings {
    fn default() -> ReductionSettings {
        ReductionSettings { cutoff_hz: 5000.0, mass: ReductionMass::Consistent }
    }
}
