//! Issue 17 (point 9d): each slip of a stick-slip sets a lightly damped caliper mode ringing
//! at four to fifteen times the fundamental, and the stage detector counted the ringing's
//! peaks as events of their own: a single-period stick-slip read as multi-period, and the
//! same signal heard by a microphone as double-period. Synthetic stick-slip with such
//! ringing (modes at 4, 8 and 15 times the fundamental, damping ratios 1, 3 and 5%), as an
//! accelerometer and as a microphone give it, must keep its kind and fundamental; next to
//! an aperiodic stretch, its boundaries must stay within 50 ms.

mod common;

use common::{Lcg, RATE};
use groan::signal::analysis::{analyze_channel, Settings};
use groan::signal::stages::{Stage, StageKind};
use std::f64::consts::PI;

/// How long a slip takes, s: the sawtooth's drop, a raised cosine.
const SLIP_S: f64 = 0.0015;

/// One sub-cycle of the caliper's velocity-like stick-slip signal: a stick ramp from `from`
/// to `to` over `stick_s` (s), then the slip, down to the next sub-cycle's `from` (the
/// first's after the last).
#[derive(Debug, Clone, Copy)]
struct SubCycle {
    stick_s: f64,
    from: f64,
    to: f64,
}

/// A single-period stick-slip: a ramp from -1 to 1 and a slip of 2 each period.
const SINGLE: [(f64, f64, f64); 1] = [(1.0, -1.0, 1.0)];
/// A double-period one, as the paper's stage A: a large sub-cycle of a third of the period
/// (-1 to 1) and a small one of two thirds (-0.7 to 0.3); its slips are unequal (1.7, 1.3).
const DOUBLE: [(f64, f64, f64); 2] = [(1.0 / 3.0, -1.0, 1.0), (2.0 / 3.0, -0.7, 0.3)];

/// `secs` (s) of the periodic stick-slip `shape` (sub-cycles as (fraction of the period,
/// from, to)) at `f0` (Hz), in whole periods.
fn periodic(f0: f64, shape: &[(f64, f64, f64)], secs: f64) -> Vec<SubCycle> {
    let periods = (secs * f0).round() as usize;
    (0..periods)
        .flat_map(|_| shape.iter().map(|&(part, from, to)| SubCycle { stick_s: part / f0 - SLIP_S, from, to }))
        .collect()
}

/// About `secs` (s) of irregular stick-slip (the road test's impulse sequences "with
/// different intervals and intensities"): sub-cycles of 8 to 40 ms, slips of 0.6 to 2.
fn irregular(secs: f64, rng: &mut Lcg) -> Vec<SubCycle> {
    let mut out = Vec::new();
    let mut t = 0.0;
    while t < secs - 0.024 {
        let d = 0.008 + 0.032 * rng.next();
        out.push(SubCycle { stick_s: d - SLIP_S, from: -1.0, to: -0.4 + 1.4 * rng.next() });
        t += d;
    }
    out
}

/// The duration of sub-cycles, s.
fn duration(cycles: &[SubCycle]) -> f64 {
    cycles.iter().map(|c| c.stick_s + SLIP_S).sum()
}

/// The caliper mode that rings after each slip: frequency (Hz), damping ratio, and its
/// amplitude per unit drop of the slip that starts it.
#[derive(Debug, Clone, Copy)]
struct Mode {
    hz: f64,
    zeta: f64,
    per_drop: f64,
}

impl Mode {
    /// A mode at `hz` whose ringing, with what is left of the earlier slips' (the fraction
    /// q = exp(-2 pi zeta hz / f0) a period of `f0` on), starts at about `r` of each drop of
    /// a steady single-period stick-slip at `f0` (Hz).
    fn ringing(hz: f64, zeta: f64, f0: f64, r: f64) -> Mode {
        let q = (-2.0 * PI * zeta * hz / f0).exp();
        Mode { hz, zeta, per_drop: r * (1.0 - q) }
    }
}

/// The caliper's velocity-like signal and its derivative at [`RATE`]: the sub-cycles end to
/// end, and after each slip the mode's ringing, a decaying sine from the slip's start.
fn stick_slip(cycles: &[SubCycle], mode: Mode) -> (Vec<f64>, Vec<f64>) {
    let n = (duration(cycles) * RATE) as usize;
    let w = 2.0 * PI * mode.hz;
    let wd = w * (1.0 - mode.zeta * mode.zeta).sqrt();
    // the slips' starts and drops; a ring is followed until it has decayed to 1e-6
    let mut slips = Vec::new();
    let mut t0 = 0.0;
    for (k, c) in cycles.iter().enumerate() {
        let next = cycles.get(k + 1).unwrap_or(&cycles[0]).from;
        slips.push((t0 + c.stick_s, c.to - next));
        t0 += c.stick_s + SLIP_S;
    }
    let reach = 1e6f64.ln() / (mode.zeta * w);
    let (mut v, mut a) = (vec![0.0; n], vec![0.0; n]);
    let (mut k, mut start) = (0, 0.0);
    for i in 0..n {
        let t = i as f64 / RATE;
        while k + 1 < cycles.len() && t >= start + cycles[k].stick_s + SLIP_S {
            start += cycles[k].stick_s + SLIP_S;
            k += 1;
        }
        let c = cycles[k];
        let next = cycles.get(k + 1).unwrap_or(&cycles[0]).from;
        let u = t - start;
        if u < c.stick_s {
            v[i] = c.from + (c.to - c.from) * u / c.stick_s;
            a[i] = (c.to - c.from) / c.stick_s;
        } else {
            let z = ((u - c.stick_s) / SLIP_S).min(1.0);
            v[i] = c.to + (next - c.to) * 0.5 * (1.0 - (PI * z).cos());
            a[i] = (next - c.to) * 0.5 * PI / SLIP_S * (PI * z).sin();
        }
        for &(ts, drop) in slips.iter().filter(|s| t >= s.0 && t - s.0 < reach) {
            let s = t - ts;
            let amp = mode.per_drop * drop.abs() * (-mode.zeta * w * s).exp();
            v[i] += amp * (wd * s).sin();
            a[i] += amp * (wd * (wd * s).cos() - mode.zeta * w * (wd * s).sin());
        }
    }
    (v, a)
}

/// `x` with Gaussian noise of 3% of its rms.
fn noisy(x: &[f64], seed: u64) -> Vec<f64> {
    let s = groan::signal::rms(x);
    let mut rng = Lcg(seed);
    x.iter().map(|v| v + 0.03 * s * rng.gauss()).collect()
}

/// The two channels that hear the caliper, as (unit, values): an accelerometer (the
/// velocity's derivative, which the analysis integrates back), and a microphone, whose
/// pressure follows the velocity through a first-order high-pass at 100 Hz (below it a
/// small radiator's sound goes with its acceleration, above with its velocity) and is
/// analysed as it is; each with noise.
fn heard(v: &[f64], a: &[f64], seed: u64) -> [(&'static str, Vec<f64>); 2] {
    let rc = 1.0 / (2.0 * PI * 100.0);
    let g = rc / (rc + 1.0 / RATE);
    let mut p = vec![0.0; v.len()];
    for i in 1..v.len() {
        p[i] = g * (p[i - 1] + v[i] - v[i - 1]);
    }
    [("m/s^2", noisy(a, seed)), ("Pa", noisy(&p, seed + 1))]
}

fn stages(unit: &str, x: &[f64]) -> Vec<Stage> {
    analyze_channel("caliper", unit, x, RATE, 0.0, &Settings::for_rate(RATE)).stages
}

/// The ringing after each slip, as a fraction of the drop: its first swing is 0.8 of the
/// slip, well above the 0.3 of the range that made an event before.
const RINGING: f64 = 0.4;

/// The cases of 1 s of steady stick-slip at `f0` (Hz) that do not read as one stage of
/// `kind` at `f0` (within 1%), for modes at 4, 8 and 15 times `f0` with damping ratios of
/// 1, 3 and 5%, heard by both channels.
fn misread(f0: f64, shape: &[(f64, f64, f64)], kind: StageKind) -> Vec<String> {
    let mut bad = Vec::new();
    for ratio in [4.0, 8.0, 15.0] {
        for zeta in [0.01, 0.03, 0.05] {
            let (v, a) = stick_slip(&periodic(f0, shape, 1.0), Mode::ringing(ratio * f0, zeta, f0, RINGING));
            for (unit, x) in heard(&v, &a, 11) {
                let st = stages(unit, &x);
                let ok = st.len() == 1
                    && st[0].kind == kind
                    && st[0].fundamental_hz.is_some_and(|f| (f - f0).abs() < 0.01 * f0);
                if !ok {
                    let found: Vec<String> = st
                        .iter()
                        .map(|s| {
                            format!(
                                "{} {:.1} Hz {:.3}-{:.3} s",
                                s.kind.name(),
                                s.fundamental_hz.unwrap_or(0.0),
                                s.start_s,
                                s.end_s
                            )
                        })
                        .collect();
                    bad.push(format!("{f0} Hz, mode {ratio}x, zeta {zeta}, {unit}: {}", found.join(", ")));
                }
            }
        }
    }
    bad
}

#[test]
fn single_period_stick_slip_stays_single_period_when_a_caliper_mode_rings_after_each_slip() {
    let bad: Vec<String> =
        [80.0, 40.0].into_iter().flat_map(|f0| misread(f0, &SINGLE, StageKind::SinglePeriod)).collect();
    assert!(bad.is_empty(), "{} of 36 cases misread:\n{}", bad.len(), bad.join("\n"));
}

#[test]
fn double_period_stick_slip_stays_double_period_when_a_caliper_mode_rings_after_each_slip() {
    let bad: Vec<String> =
        [40.0, 60.0].into_iter().flat_map(|f0| misread(f0, &DOUBLE, StageKind::DoublePeriod)).collect();
    assert!(bad.is_empty(), "{} of 36 cases misread:\n{}", bad.len(), bad.join("\n"));
}

#[test]
fn boundaries_next_to_an_aperiodic_stretch_stay_within_50_ms_when_a_caliper_mode_rings() {
    // 0.6 s single-period at 80 Hz, about 0.6 s irregular, 0.6 s double-period at 40 Hz;
    // one mode (at 4 and 8, or 8 and 16 times the two fundamentals) rings after every slip
    let mut bad = Vec::new();
    for hz in [320.0, 640.0] {
        for zeta in [0.01, 0.03, 0.05] {
            for seed in 1..=3 {
                let mut cycles = periodic(80.0, &SINGLE, 0.6);
                let t1 = duration(&cycles);
                cycles.extend(irregular(0.6, &mut Lcg(seed)));
                let t2 = duration(&cycles);
                cycles.extend(periodic(40.0, &DOUBLE, 0.6));
                let (v, a) = stick_slip(&cycles, Mode::ringing(hz, zeta, 80.0, RINGING));
                for (unit, x) in heard(&v, &a, 10 * seed) {
                    let st = stages(unit, &x);
                    let kinds: Vec<StageKind> = st.iter().map(|s| s.kind).collect();
                    let ok = kinds == [StageKind::SinglePeriod, StageKind::Aperiodic, StageKind::DoublePeriod]
                        && (st[0].end_s - t1).abs() < 0.05
                        && (st[1].end_s - t2).abs() < 0.05
                        && st[0].fundamental_hz.is_some_and(|f| (f - 80.0).abs() < 0.8)
                        && st[2].fundamental_hz.is_some_and(|f| (f - 40.0).abs() < 0.4);
                    if !ok {
                        bad.push(format!(
                            "mode {hz} Hz, zeta {zeta}, seed {seed}, {unit}, boundaries {t1:.3} and {t2:.3} s: {st:?}"
                        ));
                    }
                }
            }
        }
    }
    assert!(bad.is_empty(), "{} of 36 cases misread:\n{}", bad.len(), bad.join("\n"));
}
