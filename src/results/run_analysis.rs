//! The analyses of a run's recorded series, the same whether `groan run` just wrote it or
//! `groan report` reads it back: the linings' first macroscopic slip (the rule of
//! [`super::slip`]), the stages of the caliper acceleration in X (the paper's
//! Fig. 23, from which its stages A and B are read), the paper's stage A (the first
//! double-period stage) and stage B (the last single-period stage), and the caliper
//! acceleration's rms along each axis after the first slip (the paper: X largest, Y
//! smallest).

use crate::records::{Record, RecordError};
use crate::signal::analysis::{analyze_channel, first_of, last_of, ChannelAnalysis, Settings};
use crate::signal::stages::{Stage, StageKind};

/// The caliper accelerometer's channels in a run's series (the case's probe named
/// `accelerometer`), X, Y, Z.
pub const CALIPER_ACCELERATION: [&str; 3] =
    ["accelerometer acceleration x", "accelerometer acceleration y", "accelerometer acceleration z"];

/// What the analyses find in a run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunAnalysis {
    /// The first macroscopic slip of any lining, s.
    pub first_slip_s: Option<f64>,
    /// The caliper acceleration in X, analysed over the whole run.
    pub caliper_x: ChannelAnalysis,
    /// The first double-period stage.
    pub stage_a: Option<Stage>,
    /// The last single-period stage.
    pub stage_b: Option<Stage>,
    /// Root mean square of the caliper acceleration in X, Y, Z after the first slip (over
    /// the whole run when it never slipped), m/s^2.
    pub caliper_rms: [f64; 3],
}

impl RunAnalysis {
    /// The axes ordered from the largest caliper acceleration to the smallest ("X > Z > Y").
    pub fn axis_order(&self) -> String {
        let mut axes = [(self.caliper_rms[0], 'X'), (self.caliper_rms[1], 'Y'), (self.caliper_rms[2], 'Z')];
        axes.sort_by(|a, b| b.0.total_cmp(&a.0));
        axes.iter().map(|a| a.1.to_string()).collect::<Vec<_>>().join(" > ")
    }
}

/// Each lining's macroscopic slip over the samples from `from` to `to` (s) of a run's
/// series: every lining with a `<lining> disc tangential velocity` and a `<lining>
/// lining tangential velocity` column, by name.
pub fn lining_slips(series: &Record, from: f64, to: f64) -> Vec<(String, super::slip::SlipTracker)> {
    let mut out = Vec::new();
    for disc in series.channels.iter().filter(|c| c.name.ends_with(" disc tangential velocity")) {
        let lining = disc.name.trim_end_matches(" disc tangential velocity");
        let Ok(l) = series.channel(&format!("{lining} lining tangential velocity")) else { continue };
        let mut tracker = super::slip::SlipTracker::default();
        for (i, t) in series.samples_within(from, to) {
            if let (Some(&d), Some(&v)) = (disc.values.get(i), l.values.get(i)) {
                tracker.push(t, d, v);
            }
        }
        out.push((lining.to_string(), tracker));
    }
    out
}

/// The first macroscopic slip of any lining in a run's series, s.
pub fn first_slip(series: &Record) -> Option<f64> {
    lining_slips(series, f64::NEG_INFINITY, f64::INFINITY).iter().filter_map(|(_, t)| t.first_slip).reduce(f64::min)
}

/// Analyses a run's series.
pub fn analyze_run(series: &Record) -> Result<RunAnalysis, RecordError> {
    let first_slip = first_slip(series);
    let settings = Settings::for_rate(series.rate);
    let x = series.channel(CALIPER_ACCELERATION[0])?;
    let caliper_x = analyze_channel(&x.name, &x.unit, &x.values, series.rate, series.start, &settings);
    let from = first_slip.map_or(0, |t| (((t - series.start) * series.rate).max(0.0) as usize).min(series.len()));
    let mut caliper_rms = [0.0; 3];
    for (r, name) in caliper_rms.iter_mut().zip(CALIPER_ACCELERATION) {
        let v = &series.channel(name)?.values;
        let span = if from + 1 < v.len() { &v[from..] } else { &v[..] };
        *r = crate::signal::rms(span);
    }
    Ok(RunAnalysis {
        first_slip_s: first_slip,
        stage_a: first_of(&caliper_x.stages, StageKind::DoublePeriod).cloned(),
        stage_b: last_of(&caliper_x.stages, StageKind::SinglePeriod).cloned(),
        caliper_x,
        caliper_rms,
    })
}
