//! What a run says of itself while it goes: a bar when stderr is a terminal, else (a batch
//! queue's log) a plain line every [`LINE_INTERVAL_S`] of wall time, and DIR/status.json
//! rewritten (atomically) at the start, at every line's moment whatever stderr is, and at
//! the end, for a queue or a workflow to poll. Both give the simulated time, the steps a
//! second, the expected end and the first slip so far.
//!
//! The first slip so far is the summary's rule ([`lining_slips`]: the linings' speeds
//! band-limited, then thresholded) on the rows written so far, leaving out the last
//! [`SLIP_MARGIN_ROWS`] rows, which the band limit of the rows still to come can change;
//! summary.json's value, from the whole series, is the one to quote.

use super::prepare::Prepared;
use groan::records::{Channel, Record};
use groan::results::run_analysis::lining_slips;
use groan::results::series::Column;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime};

/// Wall time between two progress lines (and status.json's rewrites), s.
pub const LINE_INTERVAL_S: f64 = 10.0;

/// Rows at the end of the series the first slip so far is not read from: the Gaussian
/// of the slip rule's band reaches 4 standard deviations, 7 rows at 5 kHz.
pub const SLIP_MARGIN_ROWS: usize = 32;

/// How far a run is, as status.json and the progress line give it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Status {
    /// "setting up", "running", or how it ended: "finished", "stopped" (Ctrl-C or
    /// SIGTERM; the checkpoint continues it), "diverged", "failed".
    pub state: &'static str,
    pub case: String,
    pub case_file: String,
    pub out: String,
    pub pid: u32,
    /// Simulated time reached, s.
    pub time_s: f64,
    pub end_time_s: f64,
    /// Of the span from 0 to the end.
    pub fraction_done: f64,
    pub steps: u64,
    /// Over this process's span so far.
    pub steps_per_second: f64,
    pub simulated_s_per_wall_minute: f64,
    /// Wall time of the stepping so far, s.
    pub wall_s: f64,
    /// At the rate since the last update, s (none at the first).
    pub expected_remaining_s: Option<f64>,
    /// ISO 8601, UTC.
    pub expected_end_utc: Option<String>,
    /// The first macroscopic slip of a lining so far, s (see the module's note).
    pub first_slip_time_s: Option<f64>,
    /// ISO 8601, UTC.
    pub updated_utc: String,
    /// What ended a diverged or failed run.
    pub message: Option<String>,
}

/// The first slip of the linings in the rows so far.
struct SlipWatch {
    /// Each lining's disc and lining speed columns (indices into a row, which are the
    /// recorder's columns, time the first) and names.
    columns: Vec<(usize, String)>,
    /// Their values, row by row, until the slip is found.
    values: Vec<Vec<f64>>,
    start: Option<f64>,
    rate: f64,
    found: Option<f64>,
}

impl SlipWatch {
    /// Watches the lining speed columns of `columns` (rows at `rate` Hz), seeded with a
    /// resumed run's series so far.
    fn new(columns: &[Column], rate: f64, series: Option<&Path>) -> SlipWatch {
        let speed = |n: &str| n.ends_with(" disc tangential velocity") || n.ends_with(" lining tangential velocity");
        // a row's values are the columns' in their order (time the first)
        let columns: Vec<(usize, String)> =
            columns.iter().enumerate().filter(|(_, c)| speed(&c.name)).map(|(i, c)| (i, c.name.clone())).collect();
        let mut watch = SlipWatch { values: vec![Vec::new(); columns.len()], columns, start: None, rate, found: None };
        if let Some(record) = series.and_then(|p| groan::records::read_csv(p).ok()).filter(|r| !r.is_empty()) {
            watch.start = Some(record.start);
            for ((_, name), v) in watch.columns.iter().zip(&mut watch.values) {
                if let Ok(c) = record.channel(name) {
                    v.clone_from(&c.values);
                }
            }
            watch.look(true);
        }
        watch
    }

    fn push(&mut self, row: &[f64]) {
        if self.found.is_some() || self.columns.is_empty() {
            return;
        }
        self.start.get_or_insert(row[0]);
        for ((i, _), v) in self.columns.iter().zip(&mut self.values) {
            v.push(row.get(*i).copied().unwrap_or(f64::NAN));
        }
    }

    /// Looks for the first slip in the rows kept (all of them at the end of the run).
    fn look(&mut self, all: bool) -> Option<f64> {
        let (Some(start), None) = (self.start, self.found) else { return self.found };
        let n = self.values.iter().map(Vec::len).min().unwrap_or(0);
        let upto = if all { n } else { n.saturating_sub(SLIP_MARGIN_ROWS) };
        if upto < 2 {
            return None;
        }
        let channels = self
            .columns
            .iter()
            .zip(&self.values)
            .map(|((_, name), v)| Channel { name: name.clone(), unit: "m/s".into(), values: v[..n].to_vec() })
            .collect();
        let record = Record { source: "the series so far".into(), start, rate: self.rate, channels };
        let last = start + (upto - 1) as f64 / self.rate;
        self.found = lining_slips(&record, f64::NEG_INFINITY, last + 0.5 / self.rate)
            .iter()
            .filter_map(|l| l.slip.first_slip)
            .reduce(f64::min);
        if self.found.is_some() {
            self.values = Vec::new();
        }
        self.found
    }
}

/// The run's progress: its display and its status file.
pub struct Progress {
    bar: Option<indicatif::ProgressBar>,
    status: Status,
    path: PathBuf,
    started: Instant,
    last: Option<Instant>,
    /// Simulated and wall time (s) of the last update.
    previous: Option<(f64, f64)>,
    /// Simulated time and steps at the start of this process's span.
    t0: f64,
    steps0: u64,
    slips: SlipWatch,
}

impl Progress {
    /// The progress of `run` from simulated time `t0` after `steps0` steps, its rows those
    /// of `columns`; `resumed`: the series in the run's folder is the run's so far. Writes
    /// status.json ("running").
    pub fn start(run: &Prepared, t0: f64, steps0: u64, columns: &[Column], resumed: bool) -> Progress {
        let (end, dir, rate) = (run.end, &run.dir, run.model.output.history_rate);
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = indicatif::ProgressBar::new((end * 1e6) as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template("{bar:40} {msg} (left {eta})")
                    .unwrap_or(indicatif::ProgressStyle::default_bar()),
            );
            bar
        });
        let slips = SlipWatch::new(columns, rate, resumed.then(|| dir.join("series.csv")).as_deref());
        let mut status = starting(run);
        status.state = "running";
        status.end_time_s = end;
        status.time_s = t0;
        status.steps = steps0;
        let mut p = Progress {
            bar,
            status,
            path: dir.join("status.json"),
            started: Instant::now(),
            last: None,
            previous: None,
            t0,
            steps0,
            slips,
        };
        p.update(t0, steps0);
        // the rate is first taken from the first line on
        p.previous = None;
        p.write();
        p
    }

    /// After a step that wrote `rows` (each with its time first), at simulated time `t`
    /// after `steps` steps: the bar moves; a line and status.json fall due every
    /// [`LINE_INTERVAL_S`].
    pub fn step(&mut self, t: f64, steps: u64, rows: &[Vec<f64>]) {
        for r in rows {
            self.slips.push(r);
        }
        if rows.is_empty() {
            return;
        }
        let now = Instant::now();
        if let Some(bar) = &self.bar {
            bar.set_position((t * 1e6) as u64);
            let rate = (steps - self.steps0) as f64 / self.started.elapsed().as_secs_f64().max(1e-9);
            bar.set_message(format!("t = {t:.5} s, {rate:.1} steps/s"));
        }
        let due = self.last.is_none_or(|l| now.duration_since(l).as_secs_f64() >= LINE_INTERVAL_S);
        if due {
            self.last = Some(now);
            self.slips.look(false);
            self.update(t, steps);
            if self.bar.is_none() {
                eprintln!("{}", line(&self.status));
            }
            self.write();
        }
    }

    /// The end of the span: the last line and status.json with how it ended (`message`:
    /// what stopped a diverged run).
    pub fn end(mut self, t: f64, steps: u64, state: &'static str, message: Option<String>) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
        self.slips.look(true);
        self.update(t, steps);
        self.status.state = state;
        self.status.message = message;
        if self.status.state != "finished" {
            self.status.expected_remaining_s = None;
            self.status.expected_end_utc = None;
        }
        if self.bar.is_none() {
            eprintln!("{}", line(&self.status));
        }
        self.write();
    }

    fn update(&mut self, t: f64, steps: u64) {
        let wall = self.started.elapsed().as_secs_f64();
        let s = &mut self.status;
        s.time_s = t;
        s.steps = steps;
        s.wall_s = wall;
        s.fraction_done = if s.end_time_s > 0.0 { (t / s.end_time_s).clamp(0.0, 1.0) } else { 1.0 };
        s.steps_per_second = if wall > 0.0 { (steps - self.steps0) as f64 / wall } else { 0.0 };
        let sim_rate = if wall > 0.0 { (t - self.t0) / wall } else { 0.0 };
        s.simulated_s_per_wall_minute = 60.0 * sim_rate;
        // the end expected at the rate since the last update (the first step's set-up of
        // the contact and the stick-slip's slower steps are not the rate of what is left;
        // none at the first line)
        let recent = self.previous.filter(|&(t1, w1)| t > t1 && wall > w1).map(|(t1, w1)| (t - t1) / (wall - w1));
        self.previous = Some((t, wall));
        let left = if t >= s.end_time_s { Some(0.0) } else { recent.map(|r| ((s.end_time_s - t) / r).max(0.0)) };
        s.expected_remaining_s = left;
        s.expected_end_utc =
            left.map(|l| crate::cli::utc(SystemTime::now() + std::time::Duration::from_secs_f64(l.min(1e10))));
        s.first_slip_time_s = self.slips.found;
        s.updated_utc = crate::cli::utc(SystemTime::now());
    }

    fn write(&self) {
        // a status that cannot be written (a full disk) must not stop the run; the
        // results' own writes report such a disk
        if let Ok(text) = serde_json::to_string_pretty(&self.status) {
            let _ = crate::cli::write_atomically(&self.path, (text + "\n").as_bytes());
        }
    }
}

/// The status of a run being set up (nothing stepped yet).
fn starting(run: &Prepared) -> Status {
    Status {
        state: "setting up",
        case: run.model.name.clone(),
        case_file: run.case_path.display().to_string(),
        out: run.dir.display().to_string(),
        pid: std::process::id(),
        time_s: 0.0,
        end_time_s: 0.0,
        fraction_done: 0.0,
        steps: 0,
        steps_per_second: 0.0,
        simulated_s_per_wall_minute: 0.0,
        wall_s: 0.0,
        expected_remaining_s: None,
        expected_end_utc: None,
        first_slip_time_s: None,
        updated_utc: crate::cli::utc(SystemTime::now()),
        message: None,
    }
}

/// Writes DIR/status.json of a run being set up, or of one that failed (`message`) before
/// or after its stepping.
pub fn write_status(run: &Prepared, message: Option<String>) {
    let (dir, mut s) = (&run.dir, starting(run));
    if let Some(m) = message {
        s.state = "failed";
        // the last status's progress stays: a queue sees how far it got
        if let Some(old) = std::fs::read_to_string(dir.join("status.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        {
            let f = |k: &str| old.get(k).and_then(serde_json::Value::as_f64);
            s.time_s = f("time_s").unwrap_or(0.0);
            s.end_time_s = f("end_time_s").unwrap_or(0.0);
            s.fraction_done = f("fraction_done").unwrap_or(0.0);
            s.steps = old.get("steps").and_then(serde_json::Value::as_u64).unwrap_or(0);
            s.first_slip_time_s = f("first_slip_time_s");
        }
        s.message = Some(m);
    }
    if let Ok(text) = serde_json::to_string_pretty(&s) {
        let _ = crate::cli::write_atomically(&dir.join("status.json"), (text + "\n").as_bytes());
    }
}

/// The progress line of a batch log.
pub fn line(s: &Status) -> String {
    let left = match (s.state, s.expected_remaining_s, &s.expected_end_utc) {
        ("running", Some(l), Some(at)) => format!(", {} left (end expected {at})", duration(l)),
        ("running", _, _) => String::new(),
        (state, _, _) => format!(", {state}"),
    };
    let slip = s.first_slip_time_s.map_or("no slip yet".to_string(), |t| format!("first slip {t:.4} s"));
    format!(
        "progress: t = {:.5} s of {} s ({:.1}%), {:.1} steps/s, {:.3} simulated s a wall minute{left}, {slip}",
        s.time_s,
        s.end_time_s,
        100.0 * s.fraction_done,
        s.steps_per_second,
        s.simulated_s_per_wall_minute
    )
}

/// `1 h 02 min`, `3 min 05 s`, `42 s`.
fn duration(s: f64) -> String {
    let s = s.round() as u64;
    match (s / 3600, s / 60 % 60, s % 60) {
        (0, 0, sec) => format!("{sec} s"),
        (0, min, sec) => format!("{min} min {sec:02} s"),
        (h, min, _) => format!("{h} h {min:02} min"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_read_as_a_log_reader_expects() {
        assert_eq!(duration(42.4), "42 s");
        assert_eq!(duration(185.0), "3 min 05 s");
        assert_eq!(duration(3720.0), "1 h 02 min");
    }

    #[test]
    fn the_first_slip_so_far_is_the_whole_series_rule_away_from_its_end() {
        // a lining held at the disc's 1 mm/s, sliding back from 0.3 s
        let rate = 5000.0;
        let columns = vec![
            Column { name: "time".into(), unit: "s" },
            Column { name: "pad disc tangential velocity".into(), unit: "m/s" },
            Column { name: "pad lining tangential velocity".into(), unit: "m/s" },
        ];
        let mut watch = SlipWatch::new(&columns, rate, None);
        let mut rows = Vec::new();
        for i in 0..2500 {
            let t = i as f64 / rate;
            let row = vec![t, 1e-3, if t >= 0.3 { -4e-3 } else { 1e-3 }];
            watch.push(&row);
            rows.push(row);
            if i == 1500 + SLIP_MARGIN_ROWS / 2 {
                // the slip is within the rows left out: not yet
                assert_eq!(watch.look(false), None);
            }
        }
        let found = watch.look(false).expect("slipped");
        let record = Record {
            source: "whole".into(),
            start: 0.0,
            rate,
            channels: (1..3)
                .map(|k| Channel {
                    name: columns[k].name.clone(),
                    unit: "m/s".into(),
                    values: rows.iter().map(|r| r[k]).collect(),
                })
                .collect(),
        };
        assert_eq!(Some(found), groan::results::run_analysis::first_slip(&record));
        assert!((found - 0.3).abs() < 1e-3, "{found}");
    }
}
