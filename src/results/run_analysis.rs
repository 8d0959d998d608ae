//! The analyses of a run's recorded series, the same whether `groan run` just wrote it or
//! `groan report` reads it back: the linings' first macroscopic slip (the rule of
//! [`super::slip`], in the analysis band), the stages of the caliper acceleration in X
//! (the paper's Fig. 23, from which its stages A and B are read), the paper's stage A (the first
//! double-period stage) and stage B (the last single-period stage), and the caliper
//! acceleration's rms along each axis after the first slip (the paper: X largest, Y
//! smallest).

use super::slip::{LiningSlip, SlipTracker, SLIP_BAND_HZ};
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
/// series (the rule of [`super::slip`], the speeds band-limited over the whole record):
/// every lining with a `<lining> disc tangential velocity` and a `<lining> lining
/// tangential velocity` column, by name.
pub fn lining_slips(series: &Record, from: f64, to: f64) -> Vec<LiningSlip> {
    use crate::signal::filter::{gaussian_sigma_for_half_gain, gaussian_smooth};
    let sigma = gaussian_sigma_for_half_gain(SLIP_BAND_HZ, series.rate);
    let mut out = Vec::new();
    for disc in series.channels.iter().filter(|c| c.name.ends_with(" disc tangential velocity")) {
        let lining = disc.name.trim_end_matches(" disc tangential velocity");
        let Ok(l) = series.channel(&format!("{lining} lining tangential velocity")) else { continue };
        let n = disc.values.len().min(l.values.len());
        let relative: Vec<f64> = (0..n).map(|i| l.values[i] - disc.values[i]).collect();
        let (disc_band, relative_band) = (gaussian_smooth(&disc.values[..n], sigma), gaussian_smooth(&relative, sigma));
        let (mut slip, mut raw) = (SlipTracker::default(), SlipTracker::default());
        for (i, t) in series.samples_within(from, to).filter(|&(i, _)| i < n) {
            slip.push(t, disc_band[i], disc_band[i] + relative_band[i]);
            raw.push(t, disc.values[i], l.values[i]);
        }
        out.push(LiningSlip { lining: lining.to_string(), slip, first_excursion: raw.first_slip });
    }
    out
}

/// The slip speed (lining minus disc, m/s) of `lining` at every sample of a run's series;
/// none when the series lacks the lining's channels.
pub fn slip_speed(series: &Record, lining: &str) -> Option<Vec<f64>> {
    let disc = series.channel(&format!("{lining} disc tangential velocity")).ok()?;
    let pad = series.channel(&format!("{lining} lining tangential velocity")).ok()?;
    Some(pad.values.iter().zip(&disc.values).map(|(p, d)| p - d).collect())
}

/// The first macroscopic slip of any lining in a run's series, s.
pub fn first_slip(series: &Record) -> Option<f64> {
    lining_slips(series, f64::NEG_INFINITY, f64::INFINITY).iter().filter_map(|l| l.slip.first_slip).reduce(f64::min)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::records::Channel;

    /// A lining held by a disc at 1 mm/s: from 0.1 s it rings at 2 kHz while it creeps
    /// (bursts of 0.2 ms reaching 1.5 mm/s relative speed), from 0.3 s it slides at 5 mm/s
    /// relative to the disc.
    fn creep_then_slide(rate: f64) -> Record {
        let n = (0.4 * rate) as usize;
        let t = |i: usize| i as f64 / rate;
        let disc = vec![1e-3; n];
        let lining = (0..n)
            .map(|i| {
                let t = t(i);
                let burst = if t > 0.1 && (t * 100.0).fract() < 0.02 { 1.5e-3 } else { 0.0 };
                let ring = burst * (2.0 * std::f64::consts::PI * 2000.0 * t).cos();
                1e-3 - 1e-4 + ring - if t >= 0.3 { 5e-3 } else { 0.0 }
            })
            .collect();
        let channel = |name: &str, values| Channel { name: name.into(), unit: "m/s".into(), values };
        Record {
            source: "series.csv".into(),
            start: 0.0,
            rate,
            channels: vec![
                channel("pad disc tangential velocity", disc),
                channel("pad lining tangential velocity", lining),
            ],
        }
    }

    #[test]
    fn a_lining_slips_when_its_band_limited_speed_leaves_the_disc_not_when_it_rings() {
        let slips = lining_slips(&creep_then_slide(5000.0), f64::NEG_INFINITY, f64::INFINITY);
        assert_eq!(slips.len(), 1);
        let l = &slips[0];
        assert_eq!(l.lining, "pad");
        // the ringing crosses the unfiltered threshold at its first burst
        let excursion = l.first_excursion.unwrap();
        assert!((0.1..0.101).contains(&excursion), "{excursion}");
        // in the band the lining slips at the slide, to a sample, and never returns
        let slip = l.slip.first_slip.unwrap();
        assert!((slip - 0.3).abs() < 4e-4, "{slip}");
        assert_eq!(l.slip.cycles, 0);
        assert_eq!(first_slip(&creep_then_slide(5000.0)), Some(slip));
    }
}
