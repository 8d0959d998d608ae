//! Segmentation of a stick-slip signal into stages (the paper's stages A-G of the road
//! test, A and B of the simulation): short windows are classified one by one, runs of the
//! same kind and fundamental become stages, and runs shorter than the shortest stage are
//! split between their neighbours.
//!
//! A window is "quiet" when its rms is below a fraction of the loudest window's,
//! "aperiodic" when it does not repeat itself within the search band (the road test's
//! intermittent shocks), and otherwise single-, double- or multi-period by how many
//! distinct events one repetition period holds: one for the 86 Hz limit cycle of stages B
//! and F, two for stage D's 40 Hz two-periodic motion. An event is a prominent maximum of
//! the window smoothed by a Gaussian a fraction of the period wide (see [`super::period`]
//! for why): the slips make the events, not the caliper mode that rings at four times the
//! fundamental or more after each of them.

use super::period::{events_per_period, repetition, PeriodSearch};
use super::SignalError;

/// What a stage's motion is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StageKind {
    SinglePeriod,
    DoublePeriod,
    MultiPeriod,
    Aperiodic,
    Quiet,
}

impl StageKind {
    /// The name used in files and reports ("single-period", ...).
    pub fn name(self) -> &'static str {
        match self {
            StageKind::SinglePeriod => "single-period",
            StageKind::DoublePeriod => "double-period",
            StageKind::MultiPeriod => "multi-period",
            StageKind::Aperiodic => "aperiodic",
            StageKind::Quiet => "quiet",
        }
    }

    fn periodic(self) -> bool {
        matches!(self, StageKind::SinglePeriod | StageKind::DoublePeriod | StageKind::MultiPeriod)
    }
}

/// A stage of a signal.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stage {
    /// s, on the signal's time axis.
    pub start_s: f64,
    pub end_s: f64,
    pub kind: StageKind,
    /// One over the repetition period (the median of the stage's windows), Hz; none for
    /// aperiodic and quiet stages.
    pub fundamental_hz: Option<f64>,
}

/// The segmentation's settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Segmentation {
    /// Length of a classified window, s (at least two of the longest periods looked for).
    pub window_s: f64,
    /// Time between neighbouring windows, s.
    pub hop_s: f64,
    pub search: PeriodSearch,
    /// A window quieter (rms) than this fraction of the loudest window is quiet.
    pub quiet_fraction: f64,
    /// The prominence, as a fraction of the smoothed window's range, of a maximum that
    /// counts as an event (default: 0.3).
    pub prominence: f64,
    /// The standard deviation of the Gaussian a window is smoothed with before its events
    /// are counted, as a fraction of its repetition period (default: 0.07): orders 1, 2, 3
    /// of the fundamental keep 91, 68 and 42% of their amplitude, a mode ringing at 4 times
    /// the fundamental 21%, at 8 times 0.2%. 0 counts the raw maxima.
    pub event_smoothing: f64,
    /// Neighbouring windows whose fundamentals differ by more than this fraction start a
    /// new stage.
    pub fundamental_change: f64,
    /// The shortest stage, s.
    pub min_stage_s: f64,
}

impl Default for Segmentation {
    /// Windows of 0.2 s every 10 ms, 20-500 Hz, quiet below 0.1 of the loudest window,
    /// events 0.3 of the range once smoothed over 0.07 of the period, a new stage at a 10%
    /// change of fundamental, stages of 0.15 s at least.
    fn default() -> Self {
        Segmentation {
            window_s: 0.2,
            hop_s: 0.01,
            search: PeriodSearch::default(),
            quiet_fraction: 0.1,
            prominence: 0.3,
            event_smoothing: 0.07,
            fundamental_change: 0.1,
            min_stage_s: 0.15,
        }
    }
}

/// One classified window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowClass {
    /// The window's centre, s.
    pub centre_s: f64,
    pub kind: StageKind,
    pub fundamental_hz: Option<f64>,
}

/// Classifies the windows of `x` (sampled at `rate`, Hz, first sample at `start`, s).
pub fn classify(x: &[f64], rate: f64, start: f64, s: &Segmentation) -> Result<Vec<WindowClass>, SignalError> {
    Ok(classify_with_level(x, rate, start, s)?.0)
}

/// The classified windows and the quiet level (rms) they were judged against.
fn classify_with_level(
    x: &[f64],
    rate: f64,
    start: f64,
    s: &Segmentation,
) -> Result<(Vec<WindowClass>, f64), SignalError> {
    super::check("the stage window", s.window_s, s.window_s > 0.0, "positive")?;
    super::check("the stage hop", s.hop_s, s.hop_s > 0.0, "positive")?;
    super::check("the quiet fraction", s.quiet_fraction, (0.0..1.0).contains(&s.quiet_fraction), "in [0, 1)")?;
    super::check("the event prominence", s.prominence, s.prominence > 0.0 && s.prominence < 1.0, "in (0, 1)")?;
    super::check(
        "the event smoothing",
        s.event_smoothing,
        (0.0..0.25).contains(&s.event_smoothing),
        "in [0, 0.25) periods",
    )?;
    let len = (s.window_s * rate).round() as usize;
    let hop = ((s.hop_s * rate).round() as usize).max(1);
    if x.len() < len {
        return Err(SignalError::TooShort {
            what: "stage detection",
            needed: len,
            got: x.len(),
            hint: format!(" (one window of {} s)", s.window_s),
        });
    }
    let starts: Vec<usize> = (0..).map(|k| k * hop).take_while(|&i| i + len <= x.len()).collect();
    let rms = central_rms(x, &starts, len);
    let quiet_level = s.quiet_fraction * rms.iter().cloned().fold(0.0, f64::max);
    let mut out = Vec::with_capacity(starts.len());
    for (&i, &r) in starts.iter().zip(&rms) {
        let w = &x[i..i + len];
        let centre_s = start + (i as f64 + 0.5 * len as f64) / rate;
        let class = if !(r > quiet_level) {
            WindowClass { centre_s, kind: StageKind::Quiet, fundamental_hz: None }
        } else {
            match repetition(w, rate, &s.search)? {
                None => WindowClass { centre_s, kind: StageKind::Aperiodic, fundamental_hz: None },
                Some(rep) => {
                    let events = events_per_period(w, rate, rep.fundamental_hz, s.prominence, s.event_smoothing);
                    let kind = match events.round() as usize {
                        0 | 1 => StageKind::SinglePeriod,
                        2 => StageKind::DoublePeriod,
                        _ => StageKind::MultiPeriod,
                    };
                    WindowClass { centre_s, kind, fundamental_hz: Some(rep.fundamental_hz) }
                }
            }
        };
        out.push(class);
    }
    Ok((out, quiet_level))
}

/// The rms of each window's central half: a loud neighbour reaching into a window's edge
/// does not make it loud.
fn central_rms(x: &[f64], starts: &[usize], len: usize) -> Vec<f64> {
    starts.iter().map(|&i| super::rms(&x[i + len / 4..i + len - len / 4])).collect()
}

/// A run of windows: indices first..=last into the classes.
#[derive(Debug, Clone)]
struct Run {
    first: usize,
    last: usize,
    kind: StageKind,
    fundamentals: Vec<f64>,
}

impl Run {
    fn fundamental(&self) -> Option<f64> {
        if self.fundamentals.is_empty() {
            return None;
        }
        let mut f = self.fundamentals.clone();
        f.sort_by(f64::total_cmp);
        let n = f.len();
        Some(if n % 2 == 1 { f[n / 2] } else { 0.5 * (f[n / 2 - 1] + f[n / 2]) })
    }

    fn takes(&self, c: &WindowClass, change: f64) -> bool {
        if c.kind != self.kind {
            return false;
        }
        match (self.fundamental(), c.fundamental_hz) {
            (Some(a), Some(b)) => (b - a).abs() <= change * a,
            _ => true,
        }
    }
}

/// The stages of `x` (sampled at `rate`, Hz, first sample at `start`, s).
pub fn segment(x: &[f64], rate: f64, start: f64, s: &Segmentation) -> Result<Vec<Stage>, SignalError> {
    let (classes, quiet_level) = classify_with_level(x, rate, start, s)?;
    let end = start + x.len() as f64 / rate;
    let mut stages = stages_of(&classes, start, end, s);
    refine_boundaries(&mut stages, x, rate, start, s.event_smoothing);
    refine_quiet_boundaries(&mut stages, x, rate, start, quiet_level);
    Ok(stages)
}

/// Moves each boundary of a quiet stage to where the loud neighbour's last (or first)
/// 20 ms above the quiet level ends (or starts), searched within 0.1 s of the windows'
/// boundary.
fn refine_quiet_boundaries(stages: &mut [Stage], x: &[f64], rate: f64, start: f64, level: f64) {
    let idx = |t: f64| ((t - start) * rate).round().clamp(0.0, x.len() as f64) as usize;
    let (reach, h) = ((0.1 * rate) as usize, ((0.01 * rate) as usize).max(1));
    let loud = |j: usize| super::rms(&x[j - h..j + h]) > level;
    for k in 1..stages.len() {
        let (a, b) = (stages[k - 1].kind == StageKind::Quiet, stages[k].kind == StageKind::Quiet);
        if a == b {
            continue;
        }
        let at = idx(stages[k].start_s);
        let (lo, hi) = (idx(stages[k - 1].start_s).max(h), idx(stages[k].end_s).min(x.len() - h));
        let (from, to) = (at.saturating_sub(reach).max(lo), (at + reach).min(hi));
        let j = if b {
            // quiet after: the last loud moment, scanning back from the quiet side
            (from..to).rev().find(|&j| loud(j)).map(|j| j + h)
        } else {
            (from..to).find(|&j| loud(j)).map(|j| j - h)
        };
        if let Some(j) = j {
            let t = start + j as f64 / rate;
            if t > stages[k - 1].start_s && t < stages[k].end_s {
                stages[k - 1].end_s = t;
                stages[k].start_s = t;
            }
        }
    }
}

/// The mismatch of `x` with itself one period `t` (samples) away, around sample `j`
/// (over one period, the mean `m` taken out): 0 where the signal repeats, about 1 where
/// it is unrelated to itself a period on (or falls silent). `ahead` compares with the
/// period after, otherwise with the one before.
fn mismatch(x: &[f64], m: f64, j: usize, t: usize, ahead: bool) -> f64 {
    let h = t / 2;
    let (mut num, mut den) = (0.0, 0.0);
    for k in j - h..j + h {
        let (a, b) = (x[k] - m, if ahead { x[k + t] } else { x[k - t] } - m);
        num += (a - b) * (a - b);
        den += a * a + b * b;
    }
    if den > 0.0 {
        num / den
    } else {
        1.0
    }
}

/// Moves each boundary next to a periodic stage to where the signal stops repeating itself
/// with that stage's period (the mismatch crossing one half), searched within 0.1 s of
/// the windows' boundary: a periodic window stops repeating as soon as part of it leaves
/// the stage, which puts the windows' boundary up to a quarter window inside the stage.
/// The mismatch is taken on the signal smoothed as a window is before its events are
/// counted (`smoothing` periods of the stage), since a lightly damped mode that rings after
/// each slip goes on repeating for tens of milliseconds after the slips have stopped; and
/// less its part slower than the period (smoothed over half a period), which, like the
/// drift an integrated acceleration keeps near a stage's end, would weigh more once the
/// ringing is gone.
fn refine_boundaries(stages: &mut [Stage], x: &[f64], rate: f64, start: f64, smoothing: f64) {
    let idx = |t: f64| ((t - start) * rate).round().clamp(0.0, x.len() as f64) as usize;
    let reach = (0.1 * rate) as usize;
    for k in 1..stages.len() {
        let b = idx(stages[k].start_s);
        let (lo, hi) = (idx(stages[k - 1].start_s), idx(stages[k].end_s));
        let mut found = Vec::new();
        for (f, before) in [(stages[k - 1].fundamental_hz, true), (stages[k].fundamental_hz, false)] {
            let Some(f) = f else { continue };
            let t = ((rate / f).round() as usize).max(2);
            // the stretch the scan reads, band-limited, with room for the kernels at its ends
            let sigma = smoothing * rate / f;
            let margin = reach + 2 * t + (4.0 * sigma.max(0.5 * t as f64)).ceil() as usize;
            let a = b.saturating_sub(margin);
            let part = &x[a..(b + margin).min(x.len())];
            let slow = super::filter::gaussian_smooth(part, 0.5 * rate / f);
            let y: Vec<f64> =
                super::filter::gaussian_smooth(part, sigma).iter().zip(&slow).map(|(p, q)| p - q).collect();
            let m = super::mean(&y[b.saturating_sub(reach).max(lo) - a..(b + reach).min(hi) - a]);
            let mis = |j: usize, ahead: bool| mismatch(&y, m, j - a, t, ahead);
            if before {
                // the stage before repeats up to the boundary: scan forward, comparing with
                // the period before
                let from = b.saturating_sub(reach).max(lo + t + t / 2);
                let to = (b + reach).min(hi.saturating_sub(t / 2 + 1));
                if from < to && mis(from, false) < 0.5 {
                    found.extend((from..to).find(|&j| mis(j, false) > 0.5));
                }
            } else {
                // the stage after repeats from the boundary on: scan backward, comparing with
                // the period after
                let from = (b + reach).min(hi.saturating_sub(t + t / 2 + 1));
                let to = b.saturating_sub(reach).max(lo + t / 2 + 1);
                if to < from && mis(from, true) < 0.5 {
                    found.extend((to..from).rev().find(|&j| mis(j, true) > 0.5));
                }
            }
        }
        if !found.is_empty() {
            let j = found.iter().sum::<usize>() as f64 / found.len() as f64;
            let t = start + j / rate;
            if t > stages[k - 1].start_s && t < stages[k].end_s {
                stages[k - 1].end_s = t;
                stages[k].start_s = t;
            }
        }
    }
}

/// Joins classified windows into stages covering [start, end].
pub fn stages_of(classes: &[WindowClass], start: f64, end: f64, s: &Segmentation) -> Vec<Stage> {
    let mut runs: Vec<Run> = Vec::new();
    for (i, c) in classes.iter().enumerate() {
        match runs.last_mut() {
            Some(r) if r.takes(c, s.fundamental_change) => {
                r.last = i;
                r.fundamentals.extend(c.fundamental_hz);
            }
            _ => {
                runs.push(Run { first: i, last: i, kind: c.kind, fundamentals: c.fundamental_hz.into_iter().collect() })
            }
        }
    }
    // boundaries half-way between the centres of neighbouring runs' windows
    let boundary = |runs: &[Run], k: usize| -> f64 {
        if k == 0 {
            start
        } else if k == runs.len() {
            end
        } else {
            0.5 * (classes[runs[k - 1].last].centre_s + classes[runs[k].first].centre_s)
        }
    };
    // the shortest run below the shortest stage is split between its neighbours, which
    // join when they match; again until every run is long enough
    loop {
        let short = (0..runs.len())
            .filter(|&k| runs.len() > 1 && boundary(&runs, k + 1) - boundary(&runs, k) < s.min_stage_s)
            .min_by(|&a, &b| {
                let la = boundary(&runs, a + 1) - boundary(&runs, a);
                let lb = boundary(&runs, b + 1) - boundary(&runs, b);
                la.total_cmp(&lb)
            });
        let Some(k) = short else { break };
        let r = runs.remove(k);
        if k > 0 && k < runs.len() {
            let mid = (r.first + r.last).div_ceil(2);
            runs[k - 1].last = mid - 1;
            runs[k].first = mid;
        } else if k > 0 {
            runs[k - 1].last = r.last;
        } else {
            runs[0].first = r.first;
        }
        // the neighbours' fundamentals from the windows they now hold
        for j in k.saturating_sub(1)..(k + 1).min(runs.len()) {
            let run = &mut runs[j];
            run.fundamentals = if run.kind.periodic() {
                classes[run.first..=run.last]
                    .iter()
                    .filter(|c| c.kind == run.kind)
                    .filter_map(|c| c.fundamental_hz)
                    .collect()
            } else {
                Vec::new()
            };
        }
        if k > 0 && k < runs.len() {
            let (a, b) = (&runs[k - 1], &runs[k]);
            let same = a.kind == b.kind
                && match (a.fundamental(), b.fundamental()) {
                    (Some(fa), Some(fb)) => (fb - fa).abs() <= s.fundamental_change * fa,
                    _ => true,
                };
            if same {
                let b = runs.remove(k);
                runs[k - 1].last = b.last;
                runs[k - 1].fundamentals.extend(b.fundamentals);
            }
        }
    }
    (0..runs.len())
        .map(|k| Stage {
            start_s: boundary(&runs, k),
            end_s: boundary(&runs, k + 1),
            kind: runs[k].kind,
            fundamental_hz: if runs[k].kind.periodic() { runs[k].fundamental() } else { None },
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn class(t: f64, kind: StageKind, f: Option<f64>) -> WindowClass {
        WindowClass { centre_s: t, kind, fundamental_hz: f }
    }

    #[test]
    fn a_short_run_is_split_between_its_neighbours() {
        let s = Segmentation::default();
        let mut c = Vec::new();
        for i in 0..100 {
            let t = 0.1 + 0.01 * i as f64;
            c.push(if i < 45 {
                class(t, StageKind::SinglePeriod, Some(86.0))
            } else if i < 50 {
                class(t, StageKind::Aperiodic, None)
            } else {
                class(t, StageKind::DoublePeriod, Some(40.0))
            });
        }
        let st = stages_of(&c, 0.0, 1.2, &s);
        assert_eq!(st.len(), 2, "{st:?}");
        assert_eq!((st[0].kind, st[1].kind), (StageKind::SinglePeriod, StageKind::DoublePeriod));
        assert!((st[0].end_s - 0.57).abs() < 0.011, "{st:?}");
        assert_eq!((st[0].start_s, st[1].end_s), (0.0, 1.2));
        assert_eq!(st[1].fundamental_hz, Some(40.0));
    }

    #[test]
    fn a_change_of_fundamental_starts_a_stage_and_a_drift_does_not() {
        let s = Segmentation::default();
        let c: Vec<WindowClass> = (0..100)
            .map(|i| {
                let f = if i < 50 { 80.0 + 0.1 * i as f64 } else { 120.0 };
                class(0.1 + 0.01 * i as f64, StageKind::SinglePeriod, Some(f))
            })
            .collect();
        let st = stages_of(&c, 0.0, 1.2, &s);
        assert_eq!(st.len(), 2, "{st:?}");
        assert_eq!(st[1].fundamental_hz, Some(120.0));
    }
}
