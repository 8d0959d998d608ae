//! Universal file dataset 58, "function at nodal DOF": the format modal and road-test
//! tools exchange time records in (the University of Cincinnati SDRL's definition, as
//! pyuff and the test systems write it), ASCII (58) or with the values in binary (58b).
//! A time record is one dataset per channel: five ID lines, the DOF (record 6), the data
//! form (record 7: ordinate type, points, even spacing, start, increment), the abscissa,
//! ordinate, denominator and z-axis characteristics (records 8-11: specific data type,
//! unit exponents of length, force and temperature, label, unit) and the values.
//!
//! Written here: real double precision (ordinate type 4), evenly spaced, the abscissa the
//! time in seconds (specific type 17), the ordinate's type and length/force exponents
//! from its SI unit, the unit's text in its label. Read: every dataset 58 of a file that
//! is a real, evenly spaced function (single or double, ASCII or binary); other datasets
//! (151 header, 164 units, ...) are passed over; a dataset 58 that cannot be read is an
//! error naming its place in the file and its line.

use super::{Channel, RecordError};
use std::path::Path;

/// One channel of a UFF58 file: its name (ID line 1), unit (the ordinate's label), first
/// sample's time (s), rate (Hz) and values.
#[derive(Debug, Clone, PartialEq)]
pub struct UffChannel {
    pub channel: Channel,
    pub start: f64,
    pub rate: f64,
}

/// The specific data type and the exponents of length and force of an SI unit (time's is
/// implied by the data type).
fn unit_codes(unit: &str) -> (i32, i32, i32) {
    match unit {
        "m/s^2" => (12, 1, 0),
        "m/s" => (11, 1, 0),
        "m" => (8, 1, 0),
        "N" => (9, 0, 1),
        "Pa" => (15, -2, 1),
        "N m" | "N*m" => (1, 1, 1),
        _ => (1, 0, 0),
    }
}

/// The response direction of a channel named `... x`, `... y` or `... z` (1, 2, 3; else 0).
fn direction(name: &str) -> i32 {
    match name.rsplit(' ').next() {
        Some("x") => 1,
        Some("y") => 2,
        Some("z") => 3,
        _ => 0,
    }
}

/// ASCII text fitted to a fixed field (cut, padded with spaces).
fn field(text: &str, width: usize) -> String {
    let ascii: String = text.chars().filter(|c| c.is_ascii() && !c.is_ascii_control()).take(width).collect();
    format!("{ascii:<width$}")
}

/// The file of `channels` as datasets 58 (`binary`: 58b, little-endian doubles); `source`
/// and `date` go into ID lines 2 and 3.
pub fn write(channels: &[UffChannel], source: &str, date: &str, binary: bool) -> Vec<u8> {
    let mut out: Vec<u8> = Vec::new();
    for (k, c) in channels.iter().enumerate() {
        let n = c.channel.values.len();
        let mut head = String::new();
        head.push_str(&format!("{:6}\n", -1));
        if binary {
            // byte order 1 (little), IEEE format 2, 11 ASCII lines, the bytes
            head.push_str(&format!("{:6}b{:6}{:6}{:12}{:12}{:6}{:6}{:12}{:12}\n", 58, 1, 2, 11, 8 * n, 0, 0, 0, 0));
        } else {
            head.push_str(&format!("{:6}{:74}\n", 58, ""));
        }
        for id in [c.channel.name.as_str(), source, date, "groan", "NONE"] {
            head.push_str(&field(id, 80));
            head.push('\n');
        }
        let name = field("groan", 10);
        head.push_str(&format!(
            "{:5}{:10}{:5}{:10} {name}{:10}{:4} {name}{:10}{:4}\n",
            1,
            k + 1,
            0,
            0,
            k + 1,
            direction(&c.channel.name),
            0,
            0
        ));
        head.push_str(&format!(
            "{:10}{:10}{:10}{}{}{}\n",
            4,
            n,
            1,
            sci(c.start, 13, 5),
            sci(1.0 / c.rate, 13, 5),
            sci(0.0, 13, 5)
        ));
        let (kind, length, force) = unit_codes(&c.channel.unit);
        let axis = |kind: i32, length: i32, force: i32, label: &str, unit: &str| {
            format!("{kind:10}{length:5}{force:5}{:5} {} {}\n", 0, field(label, 20), field(unit, 20))
        };
        head.push_str(&axis(17, 0, 0, "Time", "s"));
        head.push_str(&axis(kind, length, force, &c.channel.unit, &c.channel.unit));
        head.push_str(&axis(0, 0, 0, "NONE", "NONE"));
        head.push_str(&axis(0, 0, 0, "NONE", "NONE"));
        out.extend_from_slice(head.as_bytes());
        if binary {
            for v in &c.channel.values {
                out.extend_from_slice(&v.to_le_bytes());
            }
            out.push(b'\n');
        } else {
            let mut text = String::new();
            for row in c.channel.values.chunks(4) {
                for v in row {
                    text.push_str(&sci(*v, 20, 11));
                }
                text.push('\n');
            }
            out.extend_from_slice(text.as_bytes());
        }
        out.extend_from_slice(format!("{:6}\n", -1).as_bytes());
    }
    out
}

/// `v` in a field of `width` columns with `decimals` digits after the point, as Fortran's
/// E format writes it (`1.50000e-04`: a sign and two digits at least in the exponent).
fn sci(v: f64, width: usize, decimals: usize) -> String {
    let text = format!("{v:.decimals$e}");
    let (mantissa, exp) = text.split_once('e').unwrap_or((&text, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    let sign = if exp < 0 { '-' } else { '+' };
    format!("{:>width$}", format!("{mantissa}e{sign}{:02}", exp.abs()))
}

/// A reader's view of the bytes: lines (numbered from 1) and blocks of bytes.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
    line: usize,
}

impl<'a> Cursor<'a> {
    fn next_line(&mut self) -> Option<&'a str> {
        if self.at >= self.bytes.len() {
            return None;
        }
        let end = self.bytes[self.at..].iter().position(|&b| b == b'\n').map_or(self.bytes.len(), |p| self.at + p);
        let text = std::str::from_utf8(&self.bytes[self.at..end]).unwrap_or("");
        self.at = (end + 1).min(self.bytes.len());
        self.line += 1;
        Some(text.trim_end_matches('\r'))
    }
}

/// Every real, evenly spaced dataset 58 of a UFF file, in the file's order.
pub fn read(path: &Path) -> Result<Vec<UffChannel>, RecordError> {
    let bytes = std::fs::read(path).map_err(|error| RecordError::Io { path: path.into(), error })?;
    parse(&bytes, path)
}

/// [`read`] of a file's bytes; `path` labels errors.
pub fn parse(bytes: &[u8], path: &Path) -> Result<Vec<UffChannel>, RecordError> {
    let mut cur = Cursor { bytes, at: 0, line: 0 };
    let mut out = Vec::new();
    let mut index = 0usize;
    let bad =
        |index: usize, line: usize, why: String| RecordError::Uff { path: path.into(), dataset: index, line, why };
    while let Some(l) = cur.next_line() {
        if l.trim() != "-1" {
            continue;
        }
        let Some(kind_line) = cur.next_line() else { break };
        let kind_at = cur.line;
        index += 1;
        let kind = kind_line.get(..6).unwrap_or(kind_line).trim();
        let binary = kind_line.len() > 6 && kind_line.as_bytes()[6].eq_ignore_ascii_case(&b'b');
        if kind != "58" {
            // another dataset: passed over to its end (a binary one by its bytes)
            if binary {
                let n: usize = kind_line.get(31..43).and_then(|s| s.trim().parse().ok()).unwrap_or(0);
                let lines: usize = kind_line.get(19..31).and_then(|s| s.trim().parse().ok()).unwrap_or(0);
                for _ in 0..lines {
                    cur.next_line();
                }
                cur.at = (cur.at + n).min(bytes.len());
            }
            while let Some(l) = cur.next_line() {
                if l.trim() == "-1" {
                    break;
                }
            }
            continue;
        }
        let (order, bytes_n) = if binary {
            let f = |a: usize, b: usize| kind_line.get(a..b).and_then(|s| s.trim().parse::<i64>().ok());
            match (f(7, 13), f(31, 43)) {
                (Some(o), Some(n)) if n >= 0 => (o, n as usize),
                _ => {
                    return Err(bad(
                        index,
                        kind_at,
                        "the 58b descriptor's byte order and byte count do not read".into(),
                    ))
                }
            }
        } else {
            (1, 0)
        };
        let mut header = Vec::new();
        for _ in 0..11 {
            let Some(l) = cur.next_line() else {
                return Err(bad(index, cur.line, "the file ends inside the dataset's header".into()));
            };
            header.push((cur.line, l));
        }
        let num = |(line, text): (usize, &str), a: usize, b: usize, what: &str| -> Result<f64, RecordError> {
            text.get(a..b.min(text.len()))
                .and_then(|s| s.trim().replace(['D', 'd'], "e").parse::<f64>().ok())
                .ok_or_else(|| bad(index, line, format!("{what} (columns {}-{b}) does not read as a number", a + 1)))
        };
        let name = header[0].1.trim().to_string();
        let r7 = header[6];
        let ord_type = num(r7, 0, 10, "the ordinate data type")? as i64;
        let points = num(r7, 10, 20, "the number of points")? as usize;
        let even = num(r7, 20, 30, "the abscissa spacing")? as i64;
        let start = num(r7, 30, 43, "the abscissa minimum")?;
        let step = num(r7, 43, 56, "the abscissa increment")?;
        if even != 1 {
            return Err(bad(index, r7.0, "the abscissa is unevenly spaced: resample it to an even step".into()));
        }
        if !matches!(ord_type, 2 | 4) {
            return Err(bad(
                index,
                r7.0,
                format!("ordinate data type {ord_type} (complex: a spectrum, not a time record); 2 or 4 are read"),
            ));
        }
        if !(step.is_finite() && step > 0.0) {
            return Err(bad(index, r7.0, format!("the abscissa increment {step} is not a positive time step")));
        }
        let unit = header[8].1.get(46..67.min(header[8].1.len())).unwrap_or("").trim().to_string();
        let unit = if unit == "NONE" { String::new() } else { unit };
        let values: Vec<f64> = if binary {
            let width = if ord_type == 2 { 4 } else { 8 };
            let n = bytes_n.min(points * width);
            if cur.at + n > bytes.len() {
                return Err(bad(index, cur.line, format!("the file ends inside the dataset's {n} bytes")));
            }
            let block = &bytes[cur.at..cur.at + n];
            cur.at += bytes_n;
            block
                .chunks_exact(width)
                .map(|c| match (width, order) {
                    (4, 2) => f32::from_be_bytes([c[0], c[1], c[2], c[3]]) as f64,
                    (4, _) => f32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64,
                    (_, 2) => f64::from_be_bytes(c.try_into().unwrap_or([0; 8])),
                    _ => f64::from_le_bytes(c.try_into().unwrap_or([0; 8])),
                })
                .collect()
        } else {
            let width = if ord_type == 2 { 13 } else { 20 };
            let mut v = Vec::with_capacity(points);
            while v.len() < points {
                let Some(l) = cur.next_line() else {
                    return Err(bad(index, cur.line, format!("the file ends after {} of {points} values", v.len())));
                };
                if l.trim() == "-1" {
                    return Err(bad(index, cur.line, format!("the dataset ends after {} of {points} values", v.len())));
                }
                for k in 0..l.len().div_ceil(width) {
                    let cell = l.get(k * width..((k + 1) * width).min(l.len())).unwrap_or("").trim();
                    if cell.is_empty() {
                        continue;
                    }
                    let x = cell.replace(['D', 'd'], "e").parse::<f64>().map_err(|_| {
                        bad(
                            index,
                            cur.line,
                            format!("`{cell}` (columns {}-{}) is not a number", k * width + 1, (k + 1) * width),
                        )
                    })?;
                    v.push(x);
                }
            }
            v
        };
        if values.len() < points {
            return Err(bad(index, cur.line, format!("{} of {points} values", values.len())));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(bad(index, cur.line, format!("value {} is not finite", i + 1)));
        }
        out.push(UffChannel { channel: Channel { name, unit, values }, start, rate: 1.0 / step });
        while let Some(l) = cur.next_line() {
            if l.trim() == "-1" {
                break;
            }
        }
    }
    if out.is_empty() {
        return Err(RecordError::NoUff58 { path: path.into() });
    }
    Ok(out)
}

/// A rate read from an increment of six significant digits (E13.5), snapped to the whole
/// hertz it stands for (44,100 Hz is written 2.26757e-05 s, which reads as 44,100.04).
fn snapped(rate: f64) -> f64 {
    let whole = rate.round();
    if whole > 0.0 && (rate - whole).abs() <= 1e-5 * rate {
        whole
    } else {
        rate
    }
}

/// The channels of a file as one record: at the highest rate among them (the others
/// resampled, band-limited) over the span they share; with a note of what was changed.
pub fn to_record(channels: Vec<UffChannel>, path: &Path) -> (super::Record, Option<String>) {
    let rate = channels.iter().map(|c| snapped(c.rate)).fold(0.0, f64::max);
    let mut notes = Vec::new();
    let moved: Vec<(f64, Channel)> = channels
        .into_iter()
        .map(|c| {
            let own = snapped(c.rate);
            if (own - rate).abs() > 1e-9 * rate {
                notes.push(format!("{} ({own} Hz)", c.channel.name));
                let values = crate::signal::resample::resample(&c.channel.values, own, rate);
                (c.start, Channel { values, ..c.channel })
            } else {
                (c.start, c.channel)
            }
        })
        .collect();
    let start = moved.iter().map(|(s, _)| *s).fold(f64::NEG_INFINITY, f64::max);
    let end = moved.iter().map(|(s, c)| s + (c.values.len().max(1) - 1) as f64 / rate).fold(f64::INFINITY, f64::min);
    let count = (((end - start) * rate + 1e-6).floor().max(0.0) as usize) + 1;
    let mut cut = false;
    let channels = moved
        .into_iter()
        .map(|(s, mut c)| {
            let from = (((start - s) * rate).round().max(0.0) as usize).min(c.values.len());
            let to = (from + count).min(c.values.len());
            cut |= from > 0 || to < c.values.len();
            c.values = c.values[from..to].to_vec();
            c
        })
        .collect();
    let mut note = String::new();
    if !notes.is_empty() {
        note.push_str(&format!("resampled to the highest rate, {rate} Hz: {}", notes.join(", ")));
    }
    if cut {
        if !note.is_empty() {
            note.push_str("; ");
        }
        note.push_str(&format!("cut to the span all channels share, {start} s to {end} s"));
    }
    let record = super::Record { source: path.into(), start, rate, channels };
    (record, (!note.is_empty()).then(|| format!("{}: {note}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn channels() -> Vec<UffChannel> {
        let tone = |f: f64, a: f64| (0..1003).map(|i| a * (f * i as f64 / 5000.0).sin() - 1.25e-4).collect();
        vec![
            UffChannel {
                channel: Channel {
                    name: "accelerometer acceleration x".into(),
                    unit: "m/s^2".into(),
                    values: tone(900.0, 35.0),
                },
                start: 0.0,
                rate: 5000.0,
            },
            UffChannel {
                channel: Channel { name: "pad slip speed".into(), unit: "m/s".into(), values: tone(300.0, 3e-3) },
                start: 0.25,
                rate: 5000.0,
            },
        ]
    }

    #[test]
    fn ascii_and_binary_files_read_back_as_written() {
        let c = channels();
        for binary in [false, true] {
            let bytes = write(&c, "groan run out/x", "25-DEC-26 01:02:03", binary);
            let back = parse(&bytes, Path::new("x.uff")).unwrap();
            assert_eq!(back.len(), 2);
            for (a, b) in c.iter().zip(&back) {
                assert_eq!(a.channel.name, b.channel.name);
                assert_eq!(a.channel.unit, b.channel.unit);
                assert_eq!(a.start, b.start);
                assert!((b.rate - 5000.0).abs() < 1e-6, "{}", b.rate);
                let tol = if binary { 0.0 } else { 1e-11 };
                let peak = a.channel.values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for (x, y) in a.channel.values.iter().zip(&b.channel.values) {
                    assert!((x - y).abs() <= tol * peak, "{x} vs {y}");
                }
            }
        }
    }

    #[test]
    fn channels_of_other_rates_and_starts_meet_on_the_highest_rate_over_their_common_span() {
        let mut c = channels();
        // the second channel at half the rate, every other sample
        c[1].channel.values = c[1].channel.values.iter().step_by(2).copied().collect();
        c[1].rate = 2500.0;
        c[1].start = 0.05;
        let (r, note) = to_record(c.clone(), Path::new("m.uff"));
        let note = note.unwrap();
        assert!(note.contains("resampled to the highest rate, 5000 Hz: pad slip speed (2500 Hz)"), "{note}");
        assert!(note.contains("cut to the span all channels share, 0.05 s"), "{note}");
        assert_eq!(r.rate, 5000.0);
        assert_eq!(r.start, 0.05);
        assert_eq!(r.channels[0].values.len(), r.channels[1].values.len());
        // the first channel from 0.05 s on: its sample 250; the second's samples where
        // they were, the new ones between
        assert_eq!(r.channels[0].values[0], c[0].channel.values[250]);
        assert!((r.channels[1].values[2] - c[1].channel.values[1]).abs() < 1e-12);
        // one rate, one start: as it was, no note
        let (same, note) = to_record(channels()[..1].to_vec(), Path::new("s.uff"));
        assert!(note.is_none());
        assert_eq!(same.channels[0].values, channels()[0].channel.values);
        assert_eq!(snapped(1.0 / 2.26757e-05), 44_100.0);
    }

    #[test]
    fn the_ascii_fields_are_the_formats() {
        let text = String::from_utf8(write(&channels()[..1], "src", "date", false)).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "    -1");
        assert_eq!(lines[1].len(), 80);
        assert!(lines[1].starts_with("    58"));
        assert_eq!(lines[2].trim_end(), "accelerometer acceleration x");
        // record 6: a time response (1) at direction x (1)
        assert!(lines[7].starts_with("    1         1"), "{}", lines[7]);
        // record 7: double real, 1003 points, even, start 0, increment 2e-4 (E13.5)
        assert_eq!(lines[8], "         4      1003         1  0.00000e+00  2.00000e-04  0.00000e+00");
        assert!(lines[9].starts_with("        17"), "time abscissa: {}", lines[9]);
        assert!(lines[10].starts_with("        12    1    0    0 m/s^2"), "{}", lines[10]);
        // four values of 20 columns a line
        assert_eq!(lines[13].len(), 80);
        assert!(lines[13].contains("e-04") && !lines[13].contains("e-4 "), "{}", lines[13]);
        assert_eq!(lines.last().copied(), Some("    -1"));
    }

    #[test]
    fn what_cannot_be_read_says_which_dataset_and_line() {
        let text = String::from_utf8(write(&channels(), "src", "date", false)).unwrap();
        // a header dataset first, passed over
        let with_header = format!("    -1\n   151\nmodel\n\n\n\n\n\n    -1\n{text}");
        assert_eq!(parse(with_header.as_bytes(), Path::new("h.uff")).unwrap().len(), 2);
        // the second dataset 58 made uneven
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        let second = lines.iter().enumerate().filter(|(_, l)| l.starts_with("         4      1003")).nth(1).unwrap().0;
        lines[second] = lines[second].replacen("         1  ", "         0  ", 1);
        let e = parse(lines.join("\n").as_bytes(), Path::new("u.uff")).unwrap_err().to_string();
        assert!(e.contains(&format!("u.uff:{}: dataset 2", second + 1)) && e.contains("unevenly spaced"), "{e}");
        let e = parse(b"    -1\n   151\nx\n    -1\n", Path::new("n.uff")).unwrap_err().to_string();
        assert!(e.contains("no universal file dataset 58"), "{e}");
        let cut = &text.as_bytes()[..=text[..text.len() / 3].rfind('\n').unwrap()];
        let e = parse(cut, Path::new("c.uff")).unwrap_err().to_string();
        assert!(e.contains("dataset 1") && e.contains("values"), "{e}");
    }
}
