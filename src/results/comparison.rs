//! Two runs' series side by side over their common span: how a faster path (the implicit
//! step against the explicit reference) or another mesh (fine against default) agrees
//! with a reference run of the same case. For each quantity: the largest difference as a
//! fraction of the reference's largest magnitude, up to the reference's breakaway and
//! over the whole span, where it happens, and both values at chosen times. For the
//! stick-slip: each run's first macroscopic slip and, after it, the strongest line of the
//! lining's slip speed, the repetition frequency of the caliper's motion in X (YIN on the
//! velocity integrated from the accelerometer, as `groan analyze` does; none while the
//! motion is aperiodic) and the lining's returns to sticking (which count the ringing
//! after each slip too, so their rate can be a multiple of the stick-slip frequency).
//! After breakaway two runs that agree in every force drift apart in phase, so the
//! differences there measure the stick-slip's timing; its frequency and cycle rate are
//! what to compare. Where they part is reported too ([`Comparison::parting_s`]): the
//! stick-slip of the brake amplifies any difference (on the coarse brake a change of the
//! contact solver's tolerance alone parts two runs at the same step 22-303 ms after
//! first slip, by the step; BENCHMARKS.md), so a quantity taken beyond it is one of a
//! trajectory no finer step can pin down.

use crate::records::{within, Channel, Record};
use crate::signal::period::{repetition, PeriodSearch};
use crate::signal::phase::from_acceleration;
use crate::signal::spectrum::{stft, Frames, Window};

/// The quantities compared unless others are asked for: channels whose names end with one
/// of these (forces and torques, energies, the linings' motion and stick, the caliper's
/// displacement). Accelerations are left out: their kHz content differs between paths
/// that agree in every force.
pub const DEFAULT_QUANTITIES: [&str; 14] = [
    "clamp force",
    "normal force",
    "brake torque",
    "SD1 torque",
    "SD2 torque",
    "SD3 torque",
    " friction ratio",
    "sticking fraction",
    "lining tangential displacement",
    "lining tangential velocity",
    "accelerometer displacement x",
    "accelerometer displacement z",
    "strain energy",
    "friction dissipation",
];

/// The drift high-pass applied to the caliper's integrated acceleration, Hz (as
/// `groan analyze`).
const HIGH_PASS_HZ: f64 = 5.0;

/// One quantity of both runs.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct QuantityComparison {
    pub name: String,
    pub unit: String,
    /// The reference's largest magnitude over the span, the quantity's unit.
    pub reference_peak: f64,
    /// The largest |run - reference| up to the reference's first slip (the whole span if
    /// it never slipped), as a fraction of `reference_peak` (of [`NEGLIGIBLE`] when that
    /// is smaller).
    pub before_slip: f64,
    /// The largest |run - reference| over the whole span, as a fraction of
    /// `reference_peak`, and its time, s.
    pub whole_span: f64,
    pub whole_span_at_s: f64,
    /// (time s, reference, run) at the times asked for.
    pub values: Vec<(f64, f64, f64)>,
}

/// A run's stick-slip within the span.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StickSlip {
    /// The first macroscopic slip of any lining, s.
    pub first_slip_s: Option<f64>,
    /// The first time any lining's unfiltered relative speed crossed the slip threshold,
    /// s (see [`super::slip`]).
    pub first_excursion_s: Option<f64>,
    /// The largest number of returns to sticking of a lining after it.
    pub cycles: usize,
    /// Those cycles over the time from the first slip to the span's end, Hz.
    pub cycle_rate_hz: Option<f64>,
    /// The caliper's repetition frequency in X from the first slip to the span's end, Hz
    /// (none when the span after it is shorter than two periods of 20 Hz or the motion
    /// does not repeat itself).
    pub caliper_fundamental_hz: Option<f64>,
    /// The strongest line, 20-500 Hz, of the slip speed (lining minus disc at the
    /// friction radius) of the lining that slipped first, from its first slip to the
    /// span's end (one Hann window over it, the peak interpolated between bins), Hz.
    pub slip_speed_line_hz: Option<f64>,
    /// The same line over 20 to 200 ms after the first slip only (issue 18's measure of
    /// the first stick-slip: before the motion may part between runs), Hz (none when
    /// the span ends sooner).
    pub first_stick_slip_line_hz: Option<f64>,
    /// The rms about its mean of that lining's slip speed from its first slip to the
    /// span's end, in the analysis band (the slip rule's Gaussian of gain 1/2 at 600 Hz
    /// over the whole record), m/s.
    pub slip_speed_rms: Option<f64>,
    /// The rms about its mean of the caliper acceleration in X from the first slip to the
    /// span's end, in the same band, m/s^2 (none without the accelerometer's channel).
    pub caliper_acceleration_rms: Option<f64>,
}

/// The window after a first slip over which [`StickSlip::first_stick_slip_line_hz`] is
/// taken, s.
pub const FIRST_STICK_SLIP_WINDOW: (f64, f64) = (0.02, 0.2);

/// What [`compare`] finds.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Comparison {
    /// The common span, s.
    pub start_s: f64,
    pub end_s: f64,
    pub quantities: Vec<QuantityComparison>,
    pub reference: StickSlip,
    pub run: StickSlip,
    /// Where the runs' slip speeds part, s: the start of the first [`PARTING_BIN`] of the
    /// span over which the rms of the difference of the reference's first-slipping
    /// lining's slip speed (the same lining of the run) exceeds [`PARTING_FRACTION`] of
    /// the reference's rms slip speed from its first slip to the span's end; none when
    /// the reference does not slip, the run lacks the lining, or they never part.
    pub parting_s: Option<f64>,
}

/// The bins over which [`Comparison::parting_s`] looks at the runs' difference, s.
pub const PARTING_BIN: f64 = 0.005;

/// The share of the reference's rms slip speed after its first slip by which two runs
/// differ where they part ([`Comparison::parting_s`]).
pub const PARTING_FRACTION: f64 = 0.5;

impl Comparison {
    /// The quantities whose largest difference up to breakaway exceeds `tolerance` (a
    /// fraction of the reference's peak).
    pub fn exceeding(&self, tolerance: f64) -> Vec<&QuantityComparison> {
        self.quantities.iter().filter(|q| q.before_slip > tolerance).collect()
    }
}

/// A comparison that cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ComparisonError {
    #[error("the runs do not overlap in time (reference {a0}-{a1} s, run {b0}-{b1} s)")]
    NoOverlap { a0: f64, a1: f64, b0: f64, b1: f64 },
    #[error("no quantity of the reference matches {what} in both runs (the series' headers name them)")]
    NoQuantities { what: String },
}

/// The magnitude (SI) below which a reference's quantity counts as zero: differences are
/// taken as a fraction of it when the reference's peak is smaller (a friction ratio of a
/// node that never touches holds filter round-off of 1e-16 in one run and 1e-321 in
/// another, which should not read as a difference of 1e22).
pub const NEGLIGIBLE: f64 = 1e-12;

/// The value of a channel sampled from `start` at `rate` at time `t`, linearly
/// interpolated (clamped to the record).
fn at(record: &Record, c: &Channel, t: f64) -> f64 {
    let x = ((t - record.start) * record.rate).max(0.0);
    // on a sample (to rounding), its value
    let x = if (x - x.round()).abs() < 1e-9 { x.round() } else { x };
    let i = (x.floor() as usize).min(c.values.len().saturating_sub(1));
    let j = (i + 1).min(c.values.len() - 1);
    let w = (x - i as f64).clamp(0.0, 1.0);
    c.values[i] * (1.0 - w) + c.values[j] * w
}

/// The lining of a run that slipped first: its name, its first slip (s) and its slip
/// speed at every sample of the record (m/s; none without its channels).
struct FirstLining {
    name: String,
    first_slip: f64,
    slip: Option<Vec<f64>>,
}

/// The stick-slip of a run between `start` and `end` (s), and its first-slipping lining.
fn stick_slip(record: &Record, start: f64, end: f64) -> (StickSlip, Option<FirstLining>) {
    let slips = super::run_analysis::lining_slips(record, start, end);
    let first = slips.iter().filter_map(|l| l.slip.first_slip).reduce(f64::min);
    let first_excursion_s = slips.iter().filter_map(|l| l.first_excursion).reduce(f64::min);
    let cycles = slips.iter().map(|l| l.slip.cycles).max().unwrap_or(0);
    let samples_between = |c: &Channel, f: f64, to: f64| -> Vec<f64> {
        record.samples_within(f, to).filter_map(|(i, _)| c.values.get(i).copied()).collect()
    };
    let samples_from = |c: &Channel, f: f64| samples_between(c, f, end);
    let first_lining = slips.iter().filter_map(|l| Some((l, l.slip.first_slip?))).min_by(|a, b| a.1.total_cmp(&b.1));
    // the first-slipping lining's slip speed over the whole record
    let slip = first_lining.and_then(|(l, _)| super::run_analysis::slip_speed(record, &l.lining));
    let slip = &slip;
    let line_between = |from: f64, to: f64| {
        let x: Vec<f64> = record.samples_within(from, to).filter_map(|(i, _)| slip.as_ref()?.get(i).copied()).collect();
        strongest_line(&x, record.rate, 20.0, 500.0)
    };
    let first_of_lining = first_lining.map(|(_, t)| t);
    let slip_speed_line_hz = first_of_lining.and_then(|f| line_between(f, end));
    let (w0, w1) = FIRST_STICK_SLIP_WINDOW;
    let first_stick_slip_line_hz =
        first_of_lining.filter(|f| f + w1 <= end + 0.5 / record.rate).and_then(|f| line_between(f + w0, f + w1));
    let sigma = crate::signal::filter::gaussian_sigma_for_half_gain(super::slip::SLIP_BAND_HZ, record.rate);
    let band_rms = |values: &[f64], from: f64| -> Option<f64> {
        let band = crate::signal::filter::gaussian_smooth(values, sigma);
        let x: Vec<f64> = record.samples_within(from, end).filter_map(|(i, _)| band.get(i).copied()).collect();
        (x.len() >= 2).then(|| crate::signal::rms(&x))
    };
    let slip_speed_rms = first_of_lining.and_then(|f| band_rms(slip.as_ref()?, f));
    let caliper_acceleration_rms =
        first.and_then(|f| band_rms(&record.channel(super::run_analysis::CALIPER_ACCELERATION[0]).ok()?.values, f));
    let after = first.map(|f| end - f).filter(|d| *d > 0.0);
    let caliper_fundamental_hz = first.and_then(|f| {
        let x = samples_from(record.channel(super::run_analysis::CALIPER_ACCELERATION[0]).ok()?, f);
        let v = from_acceleration(&x, record.rate, HIGH_PASS_HZ).ok()?.velocity;
        repetition(&v, record.rate, &PeriodSearch::default()).ok().flatten().map(|r| r.fundamental_hz)
    });
    let events = StickSlip {
        first_slip_s: first,
        first_excursion_s,
        cycles,
        cycle_rate_hz: after.map(|d| cycles as f64 / d),
        caliper_fundamental_hz,
        slip_speed_line_hz,
        first_stick_slip_line_hz,
        slip_speed_rms,
        caliper_acceleration_rms,
    };
    let lining = first_lining.map(|(l, f)| FirstLining { name: l.lining.clone(), first_slip: f, slip: slip.clone() });
    (events, lining)
}

/// The slip speed (lining minus disc, m/s) of `lining` at the times `times` (s),
/// interpolated; none when the record lacks the lining's channels.
fn slip_speed_at(record: &Record, lining: &str, times: &[f64]) -> Option<Vec<f64>> {
    let disc = record.channel(&format!("{lining} disc tangential velocity")).ok()?;
    let pad = record.channel(&format!("{lining} lining tangential velocity")).ok()?;
    Some(times.iter().map(|&t| at(record, pad, t) - at(record, disc, t)).collect())
}

/// Where two runs' slip speeds part ([`Comparison::parting_s`]), over `start`-`end` (s),
/// on the reference's samples, given the reference's first-slipping lining.
fn parting(reference: &Record, lining: &FirstLining, run: &Record, start: f64, end: f64) -> Option<f64> {
    let own = lining.slip.as_ref()?;
    let (times, a): (Vec<f64>, Vec<f64>) =
        reference.samples_within(start, end).filter_map(|(i, t)| Some((t, *own.get(i)?))).unzip();
    let b = slip_speed_at(run, &lining.name, &times)?;
    let first = lining.first_slip;
    let after: Vec<f64> = times.iter().zip(&a).filter(|(t, _)| **t >= first).map(|(_, v)| *v).collect();
    if after.is_empty() {
        return None;
    }
    let scale = (after.iter().map(|v| v * v).sum::<f64>() / after.len() as f64).sqrt();
    let bin = |t: f64| ((t - start) / PARTING_BIN + 1e-9).floor() as usize;
    let mut sums: Vec<(f64, usize)> = vec![(0.0, 0); bin(end) + 1];
    for ((t, x), y) in times.iter().zip(&a).zip(&b) {
        let s = &mut sums[bin(*t)];
        s.0 += (x - y) * (x - y);
        s.1 += 1;
    }
    sums.iter()
        .position(|&(s, n)| n > 0 && (s / n as f64).sqrt() > PARTING_FRACTION * scale)
        .map(|k| start + k as f64 * PARTING_BIN)
}

/// The frequency of the strongest spectral line of `x` (sampled at `rate`, Hz) between
/// `low` and `high` Hz: one Hann window over the whole of it, the peak placed between
/// bins by a parabola through the log amplitudes; none for fewer than two periods of
/// `low` or no line inside the band.
fn strongest_line(x: &[f64], rate: f64, low: f64, high: f64) -> Option<f64> {
    if (x.len() as f64) < 2.0 * rate / low {
        return None;
    }
    let frames = Frames { window: Window::Hann, length: x.len(), overlap: 0.0 };
    let s = stft(x, rate, 0.0, &frames).ok()?;
    let a = s.frame(0);
    let df = s.frequencies[1];
    let band = |k: usize| (low..=high).contains(&s.frequencies[k]);
    let k = (1..a.len() - 1).filter(|&k| band(k)).max_by(|&i, &j| a[i].total_cmp(&a[j]))?;
    // a line at the band's edge rising out of it is not a line inside the band
    if !band(k - 1) && a[k - 1] > a[k] || !band(k + 1) && a[k + 1] > a[k] {
        return None;
    }
    let (l, c, r) = (a[k - 1].max(1e-300).ln(), a[k].max(1e-300).ln(), a[k + 1].max(1e-300).ln());
    let den = l - 2.0 * c + r;
    let shift = if den < 0.0 { (0.5 * (l - r) / den).clamp(-0.5, 0.5) } else { 0.0 };
    Some((k as f64 + shift) * df)
}

/// Compares `run` with `reference` from their common start (or `span.0`, s, if later) to
/// the earlier of their ends (or `span.1`, s, if earlier), on the reference's samples,
/// for the channels both have whose names contain one of `patterns` (end with one of
/// [`DEFAULT_QUANTITIES`] when empty; every common channel for `["*"]`), with the values
/// at the times `at_times` (s) inside the span. A quantity that is zero throughout the
/// reference is compared in its own unit instead of as a fraction.
pub fn compare(
    reference: &Record,
    run: &Record,
    span: (Option<f64>, Option<f64>),
    at_times: &[f64],
    patterns: &[String],
) -> Result<Comparison, ComparisonError> {
    let last = |r: &Record| r.start + r.len().saturating_sub(1) as f64 / r.rate;
    let start = reference.start.max(run.start).max(span.0.unwrap_or(f64::NEG_INFINITY));
    let end = last(reference).min(last(run)).min(span.1.unwrap_or(f64::INFINITY));
    if !(end > start) {
        return Err(ComparisonError::NoOverlap {
            a0: reference.start,
            a1: last(reference),
            b0: run.start,
            b1: last(run),
        });
    }
    let wanted = |name: &str| {
        if patterns.is_empty() {
            DEFAULT_QUANTITIES.iter().any(|q| name.ends_with(q))
        } else {
            patterns.iter().any(|p| p == "*" || name.contains(p.as_str()))
        }
    };
    let (ref_events, ref_lining) = stick_slip(reference, start, end);
    let (run_events, _) = stick_slip(run, start, end);
    let slip = ref_events.first_slip_s.unwrap_or(end);
    let samples: Vec<(usize, f64)> = reference.samples_within(start, end).collect();
    let mut quantities = Vec::new();
    for c in reference.channels.iter().filter(|c| wanted(&c.name)) {
        let Some(o) = run.channels.iter().find(|o| o.name == c.name) else { continue };
        let peak = samples.iter().map(|&(i, _)| c.values[i].abs()).fold(0.0, f64::max);
        let scale = peak.max(NEGLIGIBLE);
        let (mut before, mut whole, mut whole_at) = (0.0f64, 0.0f64, start);
        for &(i, t) in &samples {
            let d = (at(run, o, t) - c.values[i]).abs() / scale;
            if t <= slip {
                before = before.max(d);
            }
            if d > whole {
                (whole, whole_at) = (d, t);
            }
        }
        let values = at_times
            .iter()
            .filter(|&&t| within(t, start, end))
            .map(|&t| (t, at(reference, c, t), at(run, o, t)))
            .collect();
        quantities.push(QuantityComparison {
            name: c.name.clone(),
            unit: c.unit.clone(),
            reference_peak: peak,
            before_slip: before,
            whole_span: whole,
            whole_span_at_s: whole_at,
            values,
        });
    }
    if quantities.is_empty() {
        let what = if patterns.is_empty() { DEFAULT_QUANTITIES.join(", ") } else { patterns.join(", ") };
        return Err(ComparisonError::NoQuantities { what });
    }
    let parting_s = ref_lining.and_then(|l| parting(reference, &l, run, start, end));
    Ok(Comparison { start_s: start, end_s: end, quantities, reference: ref_events, run: run_events, parting_s })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// A run of a lining creeping with the disc, then sliding in stick-slip at `f` Hz from
    /// `slip` s, the caliper ringing at `f`, sampled at `rate` to `end`; `scale` scales the
    /// clamp force.
    fn run(rate: f64, end: f64, slip: f64, f: f64, scale: f64) -> Record {
        let n = (end * rate) as usize + 1;
        let t: Vec<f64> = (0..n).map(|i| i as f64 / rate).collect();
        let disc: Vec<f64> = t.iter().map(|_| 0.01).collect();
        // sticking 70% of each period, then slipping back at -0.02 m/s
        let lining: Vec<f64> =
            t.iter().map(|&t| if t > slip && ((t - slip) * f).fract() > 0.7 { -0.02 } else { 0.01 }).collect();
        let clamp: Vec<f64> = t.iter().map(|&t| scale * 1875.0 * t).collect();
        let accel: Vec<f64> =
            t.iter().map(|&t| if t > slip { 50.0 * (2.0 * PI * f * (t - slip)).sin() } else { 0.0 }).collect();
        let ch = |name: &str, unit: &str, values: Vec<f64>| Channel { name: name.into(), unit: unit.into(), values };
        Record {
            source: "test".into(),
            start: 0.0,
            rate,
            channels: vec![
                ch("inner disc tangential velocity", "m/s", disc),
                ch("inner lining tangential velocity", "m/s", lining),
                ch("inner clamp force", "N", clamp),
                ch("accelerometer acceleration x", "m/s^2", accel),
            ],
        }
    }

    #[test]
    fn a_run_compared_with_itself_differs_nowhere_and_finds_its_stick_slip() {
        let a = run(5000.0, 0.8, 0.6, 80.0, 1.0);
        let c = compare(&a, &a, (None, None), &[0.2, 0.7], &[]).unwrap();
        assert_eq!(c.quantities.len(), 2, "clamp force and lining velocity");
        assert!(c.quantities.iter().all(|q| q.whole_span == 0.0 && q.before_slip == 0.0));
        let slip = c.reference.first_slip_s.unwrap();
        assert!((slip - 0.6).abs() < 0.01, "{slip}");
        // 0.2 s of 80 Hz stick-slip: 16 returns to sticking
        assert!((15..=16).contains(&c.reference.cycles), "{}", c.reference.cycles);
        let f0 = c.reference.caliper_fundamental_hz.unwrap();
        assert!((f0 - 80.0).abs() < 1.0, "{f0}");
        let line = c.reference.slip_speed_line_hz.unwrap();
        assert!((line - 80.0).abs() < 1.0, "{line}");
        // the first stick-slip's window, 20-200 ms after first slip: not inside this span,
        // inside a longer one
        assert_eq!(c.reference.first_stick_slip_line_hz, None);
        let long = run(5000.0, 0.9, 0.6, 80.0, 1.0);
        let first = compare(&long, &long, (None, None), &[], &[]).unwrap().reference.first_stick_slip_line_hz.unwrap();
        assert!((first - 80.0).abs() < 1.0, "{first}");
        assert_eq!(c.parting_s, None, "a run never parts from itself");
        // the slip speed: 0 for 70% of each period, -0.03 m/s for 30%: rms about the mean
        // 0.03 sqrt(0.21) = 13.7 mm/s, a little less in the 600 Hz band; the caliper's
        // 50 m/s^2 sine 35.4 m/s^2
        let s = c.reference.slip_speed_rms.unwrap();
        assert!((0.0125..0.0138).contains(&s), "{s}");
        let a = c.reference.caliper_acceleration_rms.unwrap();
        assert!((a - 50.0 / 2f64.sqrt()).abs() < 0.5, "{a}");
        let clamp = c.quantities.iter().find(|q| q.name == "inner clamp force").unwrap();
        assert_eq!(clamp.values, vec![(0.2, 375.0, 375.0), (0.7, 1312.5, 1312.5)]);
    }

    #[test]
    fn a_scaled_force_and_another_frequency_show_as_such() {
        let a = run(5000.0, 0.8, 0.6, 80.0, 1.0);
        let b = run(5000.0, 0.75, 0.6, 95.0, 1.01);
        let c = compare(&a, &b, (None, None), &[], &["clamp".into()]).unwrap();
        assert!((c.end_s - 0.75).abs() < 1e-9, "the common span ends with the shorter run");
        let q = &c.quantities[0];
        // 1% of a force that reaches 1406.25 N in the span, largest at its end
        assert!((q.reference_peak - 1406.25).abs() < 1e-6);
        assert!((q.whole_span - 0.01).abs() < 1e-9, "{}", q.whole_span);
        assert!((q.whole_span_at_s - 0.75).abs() < 1e-9);
        // up to the reference's slip (0.609 s) the difference is 1% of the force then
        let slip = c.reference.first_slip_s.unwrap();
        assert!((q.before_slip - 0.01 * slip / 0.75).abs() < 1e-4, "{}", q.before_slip);
        assert_eq!(c.exceeding(0.005).len(), 1);
        assert!(c.exceeding(0.02).is_empty());
        // from 0.3 s on, the span starts there
        let later = compare(&a, &b, (Some(0.3), Some(0.5)), &[], &["clamp".into()]).unwrap();
        assert_eq!((later.start_s, later.end_s), (0.3, 0.5));
        assert!((later.quantities[0].whole_span - 0.01).abs() < 1e-9);
        let f0 = c.run.caliper_fundamental_hz.unwrap();
        assert!((f0 - 95.0).abs() < 1.5, "{f0}");
        let line = c.run.slip_speed_line_hz.unwrap();
        assert!((line - 95.0).abs() < 2.0, "{line}");
    }

    #[test]
    fn runs_part_where_their_slip_speeds_differ_by_half_the_stick_slip() {
        let a = run(5000.0, 0.9, 0.6, 80.0, 1.0);
        // another frequency parts within the first period after the slip
        let other = compare(&a, &run(5000.0, 0.9, 0.6, 95.0, 1.0), (None, None), &[], &[]).unwrap();
        let p = other.parting_s.unwrap();
        assert!((0.6..0.6125).contains(&p), "{p}");
        // the same run with its lining half a period late from 0.75 s: parts there
        let mut late = a.clone();
        let lining = late.channels.iter_mut().find(|c| c.name == "inner lining tangential velocity").unwrap();
        let shift = (0.5 / 80.0 * 5000.0) as usize;
        let from = (0.75 * 5000.0) as usize;
        for i in (from..lining.values.len()).rev() {
            lining.values[i] = lining.values[i - shift];
        }
        let c = compare(&a, &late, (None, None), &[], &[]).unwrap();
        let p = c.parting_s.unwrap();
        assert!((0.745..=0.76).contains(&p), "{p}");
        // differences far below the stick-slip's own never part them
        let mut near = a.clone();
        let lining = near.channels.iter_mut().find(|c| c.name == "inner lining tangential velocity").unwrap();
        lining.values.iter_mut().enumerate().for_each(|(i, v)| *v += 1e-4 * (i as f64).sin());
        assert_eq!(compare(&a, &near, (None, None), &[], &[]).unwrap().parting_s, None);
    }

    #[test]
    fn a_quantity_zero_in_both_runs_agrees_and_one_zero_only_in_the_reference_does_not() {
        // a node that never touches: filter round-off in one run, a denormal in the other
        let with = |v: f64| {
            let mut r = run(5000.0, 0.8, 0.6, 80.0, 1.0);
            let n = r.len();
            r.channels.push(Channel { name: "node friction ratio".into(), unit: "1".into(), values: vec![v; n] });
            r
        };
        let pick = ["node friction ratio".to_string()];
        let c = compare(&with(4.3e-321), &with(-1.7e-16), (None, None), &[], &pick).unwrap();
        assert!(c.quantities[0].whole_span < 1e-3, "{}", c.quantities[0].whole_span);
        let c = compare(&with(0.0), &with(0.3), (None, None), &[], &pick).unwrap();
        assert!(c.quantities[0].whole_span > 1e9, "{}", c.quantities[0].whole_span);
    }

    #[test]
    fn what_cannot_be_compared_says_why() {
        let a = run(5000.0, 0.2, 0.6, 80.0, 1.0);
        let mut b = a.clone();
        b.start = 1.0;
        assert!(matches!(compare(&a, &b, (None, None), &[], &[]), Err(ComparisonError::NoOverlap { .. })));
        let e = compare(&a, &a, (None, None), &[], &["bogus".into()]).unwrap_err();
        assert!(e.to_string().contains("bogus"), "{e}");
        // a run that never slips has no stick-slip to report
        let c = compare(&a, &a, (None, None), &[], &[]).unwrap();
        assert_eq!(c.reference.first_slip_s, None);
        assert_eq!(
            (c.reference.cycles, c.reference.cycle_rate_hz, c.reference.caliper_fundamental_hz),
            (0, None, None)
        );
        assert_eq!((c.reference.slip_speed_rms, c.reference.caliper_acceleration_rms), (None, None));
    }
}
