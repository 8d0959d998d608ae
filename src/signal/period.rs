//! The repetition period of a signal and its harmonic content. The fundamental is one over
//! the shortest lag at which the signal repeats itself (the cumulative mean normalised
//! difference of de Cheveigné and Kawahara's YIN estimator falls below a threshold), not
//! its strongest spectral line: the paper's two-period stage D repeats every 25 ms and has
//! a 40 Hz fundamental although its 80 Hz order is stronger.
//!
//! The events a period (how many stick-slip cycles of different size make up one
//! repetition) tell single-period from double- and multi-period motion. An event is a
//! maximum of the signal smoothed by a Gaussian a fixed fraction of the period wide
//! (standard deviation 0.07 of it in the stage detector), standing out by a fraction of the
//! smoothed signal's range (0.3). The smoothing is there for the caliper's ringing (issue
//! 17): each slip sets a lightly damped mode (damping a few per cent) ringing at four to
//! fifteen times the fundamental, and in the raw signal its first peaks stand out as much
//! as a slip does, so a single-period stick-slip read as multi-period. The Gaussian keeps
//! the orders that shape the slips (orders 1, 2, 3 of the fundamental keep 91, 68 and 42%
//! of their amplitude at 0.07 of the period: enough for the paper's double-period
//! sub-cycles of a third and two thirds of the period) and takes out the ringing (order 4
//! keeps 21%, order 8 0.2%) however lightly it is damped; and a Gaussian cannot create a
//! maximum (scale space), so it never adds an event. Two alternatives were rejected: a
//! higher prominence (events large against the biggest) cannot work, because the ringing
//! right after a large slip stands out more than the small slip of a double period does;
//! and events from the largest jumps depend on whether the channel is a velocity, an
//! acceleration or a sound pressure, where the same slip is a step, a pulse or a doublet.
//! The price: two slips closer than about a quarter of the period count as one.

use super::{check, SignalError};
use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;

/// The search band and acceptance threshold of the period estimate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PeriodSearch {
    /// Lowest fundamental looked for, Hz (sets the longest lag).
    pub min_hz: f64,
    /// Highest fundamental looked for, Hz (sets the shortest lag).
    pub max_hz: f64,
    /// The normalised difference below which a lag counts as a repetition (YIN's
    /// threshold; 0 is an exact repetition, about 1 is no relation).
    pub threshold: f64,
}

impl Default for PeriodSearch {
    /// Creep groan's band, 20-500 Hz; threshold 0.2.
    fn default() -> Self {
        PeriodSearch { min_hz: 20.0, max_hz: 500.0, threshold: 0.2 }
    }
}

/// A repetition found in a signal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Repetition {
    /// One over the repetition period, Hz.
    pub fundamental_hz: f64,
    /// The normalised difference at that period: 0 for an exact repetition.
    pub difference: f64,
}

/// The cumulative mean normalised difference d'(tau) for lags 0..=max_lag, over the first
/// `x.len() - max_lag` samples (FFT cross-correlation, so long records stay cheap).
pub fn normalised_difference(x: &[f64], max_lag: usize) -> Vec<f64> {
    let n = x.len();
    let w = n - max_lag;
    let m = super::mean(x);
    let y: Vec<f64> = x.iter().map(|v| v - m).collect();
    // r(tau) = sum_{j < w} y_j y_{j + tau}
    let size = (n + w).next_power_of_two();
    let mut planner = FftPlanner::new();
    let mut a: Vec<Complex64> = (0..size).map(|i| Complex64::new(if i < n { y[i] } else { 0.0 }, 0.0)).collect();
    let mut b: Vec<Complex64> = (0..size).map(|i| Complex64::new(if i < w { y[i] } else { 0.0 }, 0.0)).collect();
    let fwd = planner.plan_fft_forward(size);
    fwd.process(&mut a);
    fwd.process(&mut b);
    for (p, q) in a.iter_mut().zip(&b) {
        *p *= q.conj();
    }
    planner.plan_fft_inverse(size).process(&mut a);
    let r: Vec<f64> = a[..=max_lag].iter().map(|c| c.re / size as f64).collect();
    let mut sq = vec![0.0; n + 1];
    for i in 0..n {
        sq[i + 1] = sq[i] + y[i] * y[i];
    }
    let e0 = sq[w];
    let mut out = vec![1.0; max_lag + 1];
    let mut sum = 0.0;
    for tau in 1..=max_lag {
        let d = (e0 + sq[tau + w] - sq[tau] - 2.0 * r[tau]).max(0.0);
        sum += d;
        out[tau] = if sum > 0.0 { d * tau as f64 / sum } else { 1.0 };
    }
    out
}

/// The repetition period of `x` (sampled at `rate`, Hz) in the search band, or `None`
/// when the signal does not repeat itself there (aperiodic, silent, or repeating faster
/// than the band's highest fundamental).
pub fn repetition(x: &[f64], rate: f64, search: &PeriodSearch) -> Result<Option<Repetition>, SignalError> {
    check("the sample rate", rate, rate > 0.0, "positive")?;
    check("the lowest fundamental", search.min_hz, search.min_hz > 0.0, "positive")?;
    check("the highest fundamental", search.max_hz, search.max_hz > search.min_hz, "above the lowest")?;
    check("the repetition threshold", search.threshold, search.threshold > 0.0 && search.threshold < 1.0, "in (0, 1)")?;
    let max_lag = (rate / search.min_hz).ceil() as usize + 1;
    let min_lag = ((rate / search.max_hz).floor() as usize).max(2);
    if x.len() < 2 * max_lag {
        return Err(SignalError::TooShort {
            what: "a period estimate",
            needed: 2 * max_lag,
            got: x.len(),
            hint: format!(" (two of the longest periods, 1/{} Hz; lengthen the window)", search.min_hz),
        });
    }
    if super::rms(x) == 0.0 {
        return Ok(None);
    }
    let d = normalised_difference(x, max_lag);
    // a signal that repeats itself faster than the band allows (a tone above it) has no
    // fundamental in the band: its multiples of the period there are not one
    if (2..min_lag).any(|t| d[t] < search.threshold) {
        return Ok(None);
    }
    // the first lag below the threshold, then down to the bottom of that dip
    let Some(mut tau) = (min_lag..max_lag).find(|&t| d[t] < search.threshold) else {
        return Ok(None);
    };
    while tau + 1 < max_lag && d[tau + 1] < d[tau] {
        tau += 1;
    }
    // parabolic interpolation of the dip for a lag between samples
    let (a, b, c) = (d[tau - 1], d[tau], d[tau + 1]);
    let den = a - 2.0 * b + c;
    let shift = if den > 0.0 { (0.5 * (a - c) / den).clamp(-0.5, 0.5) } else { 0.0 };
    Ok(Some(Repetition { fundamental_hz: rate / (tau as f64 + shift), difference: b }))
}

/// The peak amplitudes of the first `orders` harmonics of `f0` (Hz) in `x`.
pub fn harmonics(x: &[f64], rate: f64, f0: f64, orders: usize) -> Vec<f64> {
    (1..=orders)
        .map(|k| k as f64 * f0)
        .filter(|&f| f < 0.5 * rate)
        .map(|f| super::spectrum::amplitude_at(x, rate, f))
        .collect()
}

/// How many distinct events one repetition period of `f0` (Hz) holds, on average over `x`
/// (sampled at `rate`, Hz): the maxima of `x` smoothed by a Gaussian whose standard
/// deviation is `smoothing` periods (0: not smoothed) that stand out by at least
/// `prominence` of the smoothed signal's range.
pub fn events_per_period(x: &[f64], rate: f64, f0: f64, prominence: f64, smoothing: f64) -> f64 {
    let periods = x.len() as f64 / rate * f0;
    if !(periods > 0.0) {
        return 0.0;
    }
    let y = super::filter::gaussian_smooth(x, smoothing * rate / f0);
    let (lo, hi) = y.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let need = prominence * (hi - lo);
    if !(need > 0.0) {
        return 0.0;
    }
    prominent_maxima(&y, need) as f64 / periods
}

/// The count of local maxima whose prominence (height above the higher of the two lowest
/// points between them and the nearest higher sample on either side, or the record's end)
/// is at least `need`.
fn prominent_maxima(x: &[f64], need: f64) -> usize {
    let n = x.len();
    let mut count = 0;
    let mut i = 1;
    while i + 1 < n {
        // a plateau counts once, at its first sample
        if x[i] > x[i - 1] {
            let mut j = i;
            while j + 1 < n && x[j + 1] == x[i] {
                j += 1;
            }
            if j + 1 < n && x[j + 1] < x[i] {
                let h = x[i];
                let mut left = h;
                for k in (0..i).rev() {
                    if x[k] > h {
                        break;
                    }
                    left = left.min(x[k]);
                }
                let mut right = h;
                for &v in &x[j + 1..] {
                    if v > h {
                        break;
                    }
                    right = right.min(v);
                }
                if h - left.max(right) >= need {
                    count += 1;
                }
            }
            i = j + 1;
        } else {
            i += 1;
        }
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sine_repeats_at_its_period_and_noise_does_not() {
        let rate = 5000.0;
        let x: Vec<f64> = (0..2000).map(|i| (2.0 * std::f64::consts::PI * 86.0 * i as f64 / rate).sin()).collect();
        let r = repetition(&x, rate, &PeriodSearch::default()).unwrap().unwrap();
        assert!((r.fundamental_hz - 86.0).abs() < 0.05, "{r:?}");
        assert!(r.difference < 1e-3);
        // a deterministic pseudo-random sequence
        let mut s = 1u64;
        let noise: Vec<f64> = (0..2000)
            .map(|_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect();
        assert_eq!(repetition(&noise, rate, &PeriodSearch::default()).unwrap(), None);
        assert_eq!(repetition(&vec![1.0; 2000], rate, &PeriodSearch::default()).unwrap(), None);
        // a 1 kHz tone repeats every 2 ms too, but its fundamental is above the band
        let tone: Vec<f64> = (0..2000).map(|i| (2.0 * std::f64::consts::PI * 1000.0 * i as f64 / rate).sin()).collect();
        assert_eq!(repetition(&tone, rate, &PeriodSearch::default()).unwrap(), None);
        assert!(repetition(&x[..100], rate, &PeriodSearch::default()).is_err());
    }

    #[test]
    fn prominence_counts_the_big_maxima_only() {
        // two big humps with ripples on them
        let x: Vec<f64> = (0..400)
            .map(|i| {
                let t = i as f64 / 400.0;
                (2.0 * std::f64::consts::PI * 2.0 * t).sin() + 0.05 * (2.0 * std::f64::consts::PI * 40.0 * t).sin()
            })
            .collect();
        assert_eq!(prominent_maxima(&x, 0.5), 2);
        assert!(prominent_maxima(&x, 0.01) > 10);
    }

    #[test]
    fn the_ringing_after_each_slip_is_not_an_event_once_smoothed() {
        // 0.2 s of an 80 Hz sawtooth (16 periods) whose drops set a 320 Hz mode (damping
        // ratio 1%) ringing at 0.4 of the drop; and a double period at 40 Hz (sub-cycles of
        // a third and two thirds of the period), 8 periods
        let (rate, pi) = (5000.0, std::f64::consts::PI);
        let ringing = |tau: f64| 0.8 * (-0.01 * 2.0 * pi * 320.0 * tau).exp() * (2.0 * pi * 320.0 * tau).sin();
        let single: Vec<f64> = (0..1000)
            .map(|i| {
                let tau = (i as f64 / rate) % (1.0 / 80.0);
                2.0 * 80.0 * tau - 1.0 + ringing(tau)
            })
            .collect();
        let double: Vec<f64> = (0..1000)
            .map(|i| {
                let (p, tau) = (1.0 / 40.0, (i as f64 / rate) % (1.0 / 40.0));
                if tau < p / 3.0 {
                    6.0 * tau / p - 1.0
                } else {
                    1.5 * (tau - p / 3.0) / p - 0.5
                }
            })
            .collect();
        // the raw maxima count the ringing; smoothed, one event a period (15 or 16 of the
        // 16 in the window, as the ends fall)
        assert!(events_per_period(&single, rate, 80.0, 0.3, 0.0) > 2.0);
        let e = events_per_period(&single, rate, 80.0, 0.3, 0.07);
        assert!((15.0 / 16.0 - 1e-9..=1.0 + 1e-9).contains(&e), "{e}");
        // the double period keeps both of its events (7 or 8 of each in the window)
        let e = events_per_period(&double, rate, 40.0, 0.3, 0.07);
        assert!((14.0 / 8.0 - 1e-9..=2.0 + 1e-9).contains(&e), "{e}");
    }
}
