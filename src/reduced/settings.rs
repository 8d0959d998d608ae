//! The reduction's settings (`[solver.reduction]` of a case) and the band they must keep.

/// The top of the analysis band of creep groan, Hz: a cutoff below it would leave out
/// modes the analyses look at.
pub const ANALYSIS_BAND_TOP_HZ: f64 = 600.0;

/// Settings of the reduction.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReductionSettings {
    /// Modes below this frequency are kept, Hz (default: 5000; at least
    /// [`ANALYSIS_BAND_TOP_HZ`]).
    pub cutoff_hz: f64,
}

impl Default for ReductionSettings {
    fn default() -> ReductionSettings {
        ReductionSettings { cutoff_hz: 5000.0 }
    }
}
