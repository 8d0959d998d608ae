//! One channel through the analyses a stick-slip signal gets, the same for a run's series
//! and a road test's channels: its stages, and the fundamental and harmonic orders of its
//! longest periodic stage. An acceleration's stages are found on its velocity (integrated,
//! drift removed): the events a period are then the loops of its phase diagram, which is
//! how the paper tells double- from single-period motion, and the ringing of the caliper
//! after each slip, strong in the acceleration, is weaker there by the ratio of the mode's
//! frequency to the fundamental. The stage detector's smoothing takes out what is left of
//! it, and the ringing in channels analysed as they are (velocities, sound pressures).

use super::period::{harmonics, PeriodSearch};
use super::spectrum::{Frames, Window};
use super::stages::{segment, Segmentation, Stage, StageKind};

/// The settings of every analysis.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Settings {
    /// Frames of the short-time Fourier transform and of the coherence estimate.
    pub frames: Frames,
    pub segmentation: Segmentation,
    /// Harmonic orders reported (the road test's stage D shows 12).
    pub harmonic_orders: usize,
    /// The high-pass that removes the drift of integrated accelerations, Hz.
    pub phase_high_pass_hz: f64,
    /// Frame of the A-weighted level, s (0.125 s: "fast").
    pub level_frame_s: f64,
}

impl Settings {
    /// Hann frames of 0.2 s (5 Hz bins) overlapping by 3/4, the default segmentation
    /// (20-500 Hz), 12 orders, drift removed below 5 Hz, levels every 0.125 s.
    pub fn for_rate(rate: f64) -> Settings {
        Settings {
            frames: Frames { window: Window::Hann, length: ((0.2 * rate).round() as usize).max(4), overlap: 0.75 },
            segmentation: Segmentation { search: PeriodSearch::default(), ..Segmentation::default() },
            harmonic_orders: 12,
            phase_high_pass_hz: 5.0,
            level_frame_s: 0.125,
        }
    }
}

/// What the analyses say about one channel.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ChannelAnalysis {
    pub name: String,
    pub unit: String,
    /// Root mean square about the mean, the channel's unit.
    pub rms: f64,
    /// The fundamental of the longest periodic stage, Hz.
    pub fundamental_hz: Option<f64>,
    /// The peak amplitudes of its harmonic orders 1, 2, ... over that stage, the
    /// channel's unit.
    pub harmonics: Vec<f64>,
    pub stages: Vec<Stage>,
    /// Why there are no stages (a record shorter than one window), if so.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stages_error: Option<String>,
}

/// Analyses `x`, sampled at `rate` (Hz) from `start` (s).
pub fn analyze_channel(name: &str, unit: &str, x: &[f64], rate: f64, start: f64, s: &Settings) -> ChannelAnalysis {
    let velocity = if is_acceleration(unit) {
        super::phase::from_acceleration(x, rate, s.phase_high_pass_hz).ok().map(|p| p.velocity)
    } else {
        None
    };
    let (stages, stages_error) = match segment(velocity.as_deref().unwrap_or(x), rate, start, &s.segmentation) {
        Ok(st) => (st, None),
        Err(e) => (Vec::new(), Some(e.to_string())),
    };
    let longest = stages
        .iter()
        .filter(|st| st.fundamental_hz.is_some())
        .max_by(|a, b| (a.end_s - a.start_s).total_cmp(&(b.end_s - b.start_s)));
    let (fundamental_hz, harm) = match longest {
        Some(st) => {
            let f0 = st.fundamental_hz.unwrap_or(0.0);
            let (i0, i1) =
                (((st.start_s - start) * rate) as usize, (((st.end_s - start) * rate) as usize).min(x.len()));
            (Some(f0), harmonics(&x[i0..i1], rate, f0, s.harmonic_orders))
        }
        None => (None, Vec::new()),
    };
    ChannelAnalysis {
        name: name.into(),
        unit: unit.into(),
        rms: super::rms(x),
        fundamental_hz,
        harmonics: harm,
        stages,
        stages_error,
    }
}

/// Whether a unit is an acceleration's (m/s^2, g).
pub fn is_acceleration(unit: &str) -> bool {
    matches!(unit.trim(), "m/s^2" | "m/s2" | "m s^-2" | "g")
}

/// The first stage of `kind` (stage A of the paper: the first double-period stage).
pub fn first_of(stages: &[Stage], kind: StageKind) -> Option<&Stage> {
    stages.iter().find(|s| s.kind == kind)
}

/// The last stage of `kind` (stage B of the paper: the last single-period stage).
pub fn last_of(stages: &[Stage], kind: StageKind) -> Option<&Stage> {
    stages.iter().rev().find(|s| s.kind == kind)
}
