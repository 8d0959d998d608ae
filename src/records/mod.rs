//! Signal records read from files: measured road-test channels and a run's own
//! `series.csv` (CSV, one header row of `name [unit]` cells, the first column `time`
//! in seconds, uniformly sampled), or a WAV recording with one channel per signal, named
//! and calibrated to physical units by the user, or a universal file of datasets 58
//! ([`uff58`]). Every defect is an error that says where (file, line, column) and what
//! to do.

pub mod uff58;

use std::path::{Path, PathBuf};

/// The largest departure of a time step from the record's typical (median) step, as a fraction of
/// it: 1% (a run sampled on the explicit solver's steps jitters by up to 0.11%).
pub const TIME_STEP_TOLERANCE: f64 = 0.01;

/// One channel: its name, unit (empty when the header gives none) and samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    pub name: String,
    pub unit: String,
    pub values: Vec<f64>,
}

/// Uniformly sampled channels on one time axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    pub source: PathBuf,
    /// Time of the first sample, s.
    pub start: f64,
    /// Samples a second, Hz.
    pub rate: f64,
    pub channels: Vec<Channel>,
}

/// A record that cannot be read, and where.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    // the cause is in the message (a field not named `source`, so that a printer of the
    // error's chain does not give it twice)
    #[error("{path}: {error}")]
    Io { path: PathBuf, error: std::io::Error },
    #[error("{path}: the file is empty (a header row `time [s],name [unit],...` and rows of values are expected)")]
    Empty { path: PathBuf },
    #[error("{path}:1: the first column is `{got}`; it must be the time in seconds, named `time` or `time [s]`")]
    TimeColumn { path: PathBuf, got: String },
    #[error("{path}:1: no channel besides the time column")]
    NoChannels { path: PathBuf },
    #[error("{path}: {rows} row(s) of values; at least two are needed for a sample rate")]
    TooFewRows { path: PathBuf, rows: usize },
    #[error("{path}:{line}: {got} value(s) where the header has {expected} columns")]
    Columns { path: PathBuf, line: usize, expected: usize, got: usize },
    #[error("{path}:{line}: column `{column}` has no value (fill the gap or drop the row)")]
    Missing { path: PathBuf, line: usize, column: String },
    #[error("{path}:{line}: column `{column}`: `{text}` is not a finite number")]
    NotNumeric { path: PathBuf, line: usize, column: String, text: String },
    #[error(
        "{path}:{line}: the time step is {step:.6e} s where the record's typical step is {mean:.6e} s: the samples must be evenly spaced (resample the record, or split it at the gap)"
    )]
    UnevenTime { path: PathBuf, line: usize, step: f64, mean: f64 },
    #[error("{path}: {error}")]
    Wav { path: PathBuf, error: hound::Error },
    #[error("{path}: the WAV file has no samples")]
    NoSamples { path: PathBuf },
    #[error("{path}: {what} gives {given} entries for {channels} channel(s)")]
    Count { path: PathBuf, what: &'static str, given: usize, channels: usize },
    #[error("{path}: the calibration of channel {channel} must be a finite non-zero number (got {got})")]
    Calibration { path: PathBuf, channel: usize, got: f64 },
    #[error("{path}:{line}: dataset {dataset} of the file (a universal file dataset 58): {why}")]
    Uff { path: PathBuf, dataset: usize, line: usize, why: String },
    #[error("{path}: no universal file dataset 58 (a function at a nodal DOF: a time record) in the file")]
    NoUff58 { path: PathBuf },
    #[error("no channel `{name}` in {path}; it has: {available}")]
    UnknownChannel { path: PathBuf, name: String, available: String },
}

impl Record {
    /// The channel named `name` (the name without its unit).
    pub fn channel(&self, name: &str) -> Result<&Channel, RecordError> {
        self.channels.iter().find(|c| c.name == name || header(c) == name).ok_or_else(|| RecordError::UnknownChannel {
            path: self.source.clone(),
            name: name.to_string(),
            available: self.channels.iter().map(|c| format!("`{}`", c.name)).collect::<Vec<_>>().join(", "),
        })
    }

    /// Samples a channel holds.
    pub fn len(&self) -> usize {
        self.channels.first().map_or(0, |c| c.values.len())
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The record's end (one sample after the last), s.
    pub fn end(&self) -> f64 {
        self.start + self.len() as f64 / self.rate
    }

    /// The time of sample `i`, s.
    pub fn time(&self, i: usize) -> f64 {
        self.start + i as f64 / self.rate
    }

    /// The samples from `from` to `to` (s, both included, to rounding): their indices and
    /// times.
    pub fn samples_within(&self, from: f64, to: f64) -> impl Iterator<Item = (usize, f64)> + '_ {
        // the index range from the rate, one sample wider each side, then the same test
        // as `within` on the times, so rounding at the ends decides as it does elsewhere
        let index = |t: f64| ((t - self.start) * self.rate).max(0.0) as usize;
        let first = index(from).saturating_sub(1);
        let last = index(to).saturating_add(2).min(self.len());
        (first..last).map(|i| (i, self.time(i))).filter(move |&(_, t)| within(t, from, to))
    }
}

/// Whether the time `t` lies from `from` to `to` (s, both included, to rounding).
pub fn within(t: f64, from: f64, to: f64) -> bool {
    t >= from - 1e-12 && t <= to + 1e-12
}

/// `name [unit]` of a channel, or its bare name without a unit.
pub fn header(c: &Channel) -> String {
    if c.unit.is_empty() {
        c.name.clone()
    } else {
        format!("{} [{}]", c.name, c.unit)
    }
}

/// Splits `name [unit]` into its name and unit.
pub fn split_header(cell: &str) -> (String, String) {
    let cell = cell.trim();
    if let (Some(open), true) = (cell.rfind('['), cell.ends_with(']')) {
        (cell[..open].trim().to_string(), cell[open + 1..cell.len() - 1].trim().to_string())
    } else {
        (cell.to_string(), String::new())
    }
}

/// The cells of one CSV line: comma-separated, a cell in double quotes may hold commas
/// (and `""` for a quote).
fn cells(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut cur)),
            c => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// Reads a CSV record.
pub fn read_csv(path: &Path) -> Result<Record, RecordError> {
    let text = std::fs::read_to_string(path).map_err(|error| RecordError::Io { path: path.into(), error })?;
    parse_csv(&text, path)
}

/// Parses CSV text (`path` names it in errors).
pub fn parse_csv(text: &str, path: &Path) -> Result<Record, RecordError> {
    let path = path.to_path_buf();
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let Some((_, head)) = lines.next() else { return Err(RecordError::Empty { path }) };
    let names: Vec<(String, String)> =
        cells(head.trim_start_matches('\u{feff}')).iter().map(|c| split_header(c)).collect();
    let (tname, tunit) = &names[0];
    if !tname.eq_ignore_ascii_case("time") || !(tunit.is_empty() || tunit == "s") {
        return Err(RecordError::TimeColumn { path, got: head.split(',').next().unwrap_or("").to_string() });
    }
    if names.len() < 2 {
        return Err(RecordError::NoChannels { path });
    }
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    for (i, line) in lines {
        let row = cells(line);
        if row.len() != names.len() {
            return Err(RecordError::Columns { path, line: i + 1, expected: names.len(), got: row.len() });
        }
        for (k, cell) in row.iter().enumerate() {
            let cell = cell.trim();
            if cell.is_empty() {
                return Err(RecordError::Missing { path, line: i + 1, column: names[k].0.clone() });
            }
            match cell.parse::<f64>() {
                Ok(v) if v.is_finite() => columns[k].push(v),
                _ => {
                    return Err(RecordError::NotNumeric {
                        path,
                        line: i + 1,
                        column: names[k].0.clone(),
                        text: cell.to_string(),
                    })
                }
            }
        }
    }
    let t = &columns[0];
    if t.len() < 2 {
        return Err(RecordError::TooFewRows { path, rows: t.len() });
    }
    // the typical step (the median), against which each step is checked, and the mean
    // step, which gives the rate
    let mut steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_by(f64::total_cmp);
    let typical = steps[steps.len() / 2];
    let mean = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    // the data rows' line numbers, to name the row where the spacing breaks
    let row_lines: Vec<usize> =
        text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()).skip(1).map(|(i, _)| i + 1).collect();
    for k in 1..t.len() {
        let step = t[k] - t[k - 1];
        if !(typical > 0.0) || (step - typical).abs() > TIME_STEP_TOLERANCE * typical {
            return Err(RecordError::UnevenTime { path, line: row_lines[k], step, mean: typical });
        }
    }
    let start = t[0];
    let channels =
        names.into_iter().zip(columns).skip(1).map(|((name, unit), values)| Channel { name, unit, values }).collect();
    Ok(Record { source: path, start, rate: 1.0 / mean, channels })
}

/// Reads a WAV record: one channel per signal, named by `names` (`name [unit]` each;
/// `channel 1`, ... when none are given) and scaled by `calibration` (the physical value
/// of a full-scale sample, one a channel; 1 when none are given). Integer samples are
/// taken as fractions of full scale, float samples as they are. The record starts at 0 s.
pub fn read_wav(path: &Path, names: &[String], calibration: &[f64]) -> Result<Record, RecordError> {
    let wav = |error| RecordError::Wav { path: path.into(), error };
    let mut reader = hound::WavReader::open(path).map_err(wav)?;
    let spec = reader.spec();
    let n = spec.channels as usize;
    for (what, given) in [("--names", names.len()), ("--calibration", calibration.len())] {
        if given != 0 && given != n {
            return Err(RecordError::Count { path: path.into(), what, given, channels: n });
        }
    }
    for (i, &c) in calibration.iter().enumerate() {
        if !(c.is_finite() && c != 0.0) {
            return Err(RecordError::Calibration { path: path.into(), channel: i + 1, got: c });
        }
    }
    let samples: Vec<f64> = match spec.sample_format {
        hound::SampleFormat::Float => {
            reader.samples::<f32>().map(|s| s.map(f64::from)).collect::<Result<_, _>>().map_err(wav)?
        }
        hound::SampleFormat::Int => {
            let full = (1u64 << (spec.bits_per_sample - 1)) as f64;
            reader.samples::<i32>().map(|s| s.map(|v| v as f64 / full)).collect::<Result<_, _>>().map_err(wav)?
        }
    };
    if samples.len() < n || n == 0 {
        return Err(RecordError::NoSamples { path: path.into() });
    }
    let channels = (0..n)
        .map(|k| {
            let (name, unit) = names.get(k).map_or((format!("channel {}", k + 1), String::new()), |s| split_header(s));
            let c = calibration.get(k).copied().unwrap_or(1.0);
            Channel { name, unit, values: samples.iter().skip(k).step_by(n).map(|v| v * c).collect() }
        })
        .collect();
    Ok(Record { source: path.into(), start: 0.0, rate: spec.sample_rate as f64, channels })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_names_units_quotes_and_the_rate() {
        let r = parse_csv(
            "time [s],\"caliper, x [m/s^2]\",mic [Pa],pressure\n0.0,1,2,3\n0.001,4,5,6\n0.002,7,8,9\n",
            Path::new("t.csv"),
        )
        .unwrap();
        assert_eq!(r.channels.len(), 3);
        assert_eq!((r.channels[0].name.as_str(), r.channels[0].unit.as_str()), ("caliper, x", "m/s^2"));
        assert_eq!(r.channel("pressure").unwrap().values, vec![3.0, 6.0, 9.0]);
        assert!((r.rate - 1000.0).abs() < 1e-9);
        assert!(matches!(r.channel("speed"), Err(RecordError::UnknownChannel { .. })));
    }

    #[test]
    fn a_span_holds_the_samples_whose_times_lie_in_it() {
        let values = vec![0.0; 2000];
        let r = Record {
            source: PathBuf::from("t.csv"),
            start: 0.01,
            rate: 5000.0,
            channels: vec![Channel { name: "a".into(), unit: String::new(), values }],
        };
        let every =
            |from: f64, to: f64| -> Vec<usize> { (0..r.len()).filter(|&i| within(r.time(i), from, to)).collect() };
        // ends on samples, between them, before the start, past the end, reversed, empty
        for (from, to) in [
            (0.01, 0.4),
            (0.0102, 0.0102),
            (0.10003, 0.2),
            (-1.0, 0.05),
            (0.3, 9.0),
            (0.2, 0.1),
            (f64::NEG_INFINITY, f64::INFINITY),
            (0.6, 0.7),
        ] {
            let got: Vec<usize> = r.samples_within(from, to).map(|(i, _)| i).collect();
            assert_eq!(got, every(from, to), "{from}..{to}");
        }
        assert_eq!(r.samples_within(0.0102, 0.0102).count(), 1);
        assert_eq!(r.samples_within(f64::NEG_INFINITY, f64::INFINITY).count(), 2000);
    }

    #[test]
    fn every_defect_names_its_line() {
        let p = Path::new("t.csv");
        let err = |s: &str| parse_csv(s, p).unwrap_err().to_string();
        assert!(err("time [s],a\n0,1\n0.001,\n").contains("t.csv:3: column `a` has no value"));
        assert!(err("time [s],a\n0,1\n0.001,x1\n").contains("t.csv:3: column `a`: `x1` is not"));
        assert!(err("time [s],a\n0,1\n0.001,nan\n").contains("not a finite number"));
        assert!(err("time [s],a\n0,1\n0.001,1\n0.003,1\n0.004,1\n").contains("t.csv:4: the time step"));
        assert!(err("t,a\n0,1\n").contains("first column"));
        assert!(err("").contains("empty"));
        assert!(err("time,a\n0,1,2\n").contains("t.csv:2: 3 value(s)"));
    }
}
