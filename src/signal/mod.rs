//! Signal analysis for simulated and measured records (the paper's sections 2 and 4):
//! spectra, short-time Fourier transforms and coherence ([`spectrum`]), the repetition
//! period and harmonic orders ([`period`]), segmentation into stick-slip stages
//! ([`stages`]), phase diagrams from accelerations ([`phase`]), A-weighted sound level
//! ([`weighting`]) and the filters they share ([`filter`]). Plain slices of uniformly
//! sampled values in, plain data out: no files, no viewer.

pub mod analysis;
pub mod filter;
pub mod period;
pub mod phase;
pub mod resample;
pub mod spectrum;
pub mod stages;
pub mod weighting;

/// The top of the analysis band of creep groan, Hz (its lines lie at 20-500 Hz): the
/// spectrograms show up to it, a lining's slip is read below it, and a reduced model must
/// keep the modes under it.
pub const ANALYSIS_BAND_TOP_HZ: f64 = 600.0;

/// A request the analyses cannot serve, saying what to change.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SignalError {
    #[error("{what} needs at least {needed} samples, the signal has {got}{hint}")]
    TooShort { what: &'static str, needed: usize, got: usize, hint: String },
    #[error("{what} must be {range} (got {got})")]
    Setting { what: &'static str, range: &'static str, got: f64 },
    #[error("the two signals differ in length ({a} and {b} samples)")]
    Lengths { a: usize, b: usize },
}

/// Checks a setting against a range, for the analyses' parameter checks.
pub(crate) fn check(what: &'static str, got: f64, ok: bool, range: &'static str) -> Result<(), SignalError> {
    if ok && got.is_finite() {
        Ok(())
    } else {
        Err(SignalError::Setting { what, range, got })
    }
}

/// The mean of a slice (0 for an empty one).
pub(crate) fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        0.0
    } else {
        x.iter().sum::<f64>() / x.len() as f64
    }
}

/// Root mean square about the mean.
pub fn rms(x: &[f64]) -> f64 {
    let m = mean(x);
    (x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / x.len().max(1) as f64).sqrt()
}
