//! `groan compare`: a run's series against a reference run's (a faster path against the
//! reference path, a mesh against another), printed as a table or JSON; with a tolerance
//! it fails when a quantity departs by more than that before breakaway. Given several
//! runs, each is compared with the reference and the stick-slip's figures of all are
//! printed side by side with their spread: how far a perturbation (or a step) moves them.

use anyhow::{bail, Context, Result};
use groan::records::read_csv;
use groan::results::comparison::{compare, Comparison, StickSlip};
use std::path::{Path, PathBuf};

/// What `groan compare` was asked.
pub struct CompareOptions {
    pub reference: PathBuf,
    /// One run, or several: an ensemble.
    pub runs: Vec<PathBuf>,
    pub from: Option<f64>,
    pub until: Option<f64>,
    pub at: Vec<f64>,
    pub quantities: Vec<String>,
    pub tolerance: Option<f64>,
    pub json: bool,
}

fn series(dir: &Path) -> Result<groan::records::Record> {
    let path = if dir.is_dir() { dir.join("series.csv") } else { dir.to_path_buf() };
    if !path.exists() {
        bail!(
            "{} has no series.csv: give a run's output folder (groan run --out DIR) or its series.csv",
            dir.display()
        );
    }
    read_csv(&path).with_context(|| format!("reading {}", path.display()))
}

fn number(v: Option<f64>, digits: usize, unit: &str) -> String {
    v.map_or("-".into(), |v| format!("{v:.digits$} {unit}"))
}

fn events(name: &str, e: &StickSlip) -> String {
    format!(
        "{name}: first slip {} (in the 600 Hz band; first excursion unfiltered {}); after it the slip speed's strongest line {} ({} from 20 to 200 ms after it), the caliper in X repeating at {}, {} returns to sticking ({}); rms in the band of the slip speed {}, of the caliper acceleration in X {}",
        number(e.first_slip_s, 4, "s"),
        number(e.first_excursion_s, 4, "s"),
        number(e.slip_speed_line_hz, 1, "Hz"),
        number(e.first_stick_slip_line_hz, 1, "Hz"),
        number(e.caliper_fundamental_hz, 1, "Hz"),
        e.cycles,
        number(e.cycle_rate_hz, 1, "Hz"),
        number(e.slip_speed_rms.map(|v| 1e3 * v), 2, "mm/s"),
        number(e.caliper_acceleration_rms, 2, "m/s^2")
    )
}

fn print(c: &Comparison, o: &CompareOptions) {
    println!(
        "{} against the reference {}, {:.4}-{:.4} s; differences as a fraction of the reference's largest magnitude",
        o.runs[0].display(),
        o.reference.display(),
        c.start_s,
        c.end_s
    );
    let w = c.quantities.iter().map(|q| q.name.len() + q.unit.len() + 3).max().unwrap_or(0);
    let mut head = format!("{:w$}  {:>11}  {:>12}  {:>22}", "quantity", "peak", "to breakaway", "whole span (at)");
    for (t, _, _) in c.quantities.first().map_or(&[][..], |q| &q.values[..]) {
        head += &format!("  {:>23}", format!("t = {t} s ref / run"));
    }
    println!("{head}");
    for q in &c.quantities {
        let mut line = format!(
            "{:w$}  {:>11.4e}  {:>12.2e}  {:>22}",
            format!("{} [{}]", q.name, q.unit),
            q.reference_peak,
            q.before_slip,
            format!("{:.2e} ({:.4} s)", q.whole_span, q.whole_span_at_s)
        );
        for (_, a, b) in &q.values {
            line += &format!("  {:>23}", format!("{a:.5e} / {b:.5e}"));
        }
        println!("{line}");
    }
    println!("{}", events("reference", &c.reference));
    println!("{}", events("run      ", &c.run));
    match (c.parting_s, c.reference.first_slip_s) {
        (Some(p), first) => println!(
            "the slip speeds part at {p:.4} s{}: from there the runs differ by half the reference's stick-slip or more, so compare lines, cycle rates and rms there, not values",
            first.map_or(String::new(), |f| format!(" ({:+.1} ms from the reference's first slip)", 1e3 * (p - f)))
        ),
        (None, Some(_)) => println!("the slip speeds do not part within the span"),
        (None, None) => {}
    }
}

/// One member of an ensemble: its path, its stick-slip and where it parts from the
/// reference (none for the reference itself).
#[derive(serde::Serialize)]
struct Member<'a> {
    path: String,
    stick_slip: &'a StickSlip,
    parting_s: Option<f64>,
}

/// The stick-slip figures an ensemble is summed up by: name, SI unit (the JSON's), the
/// table's unit and its scale from SI, digits, and the figure of a run.
type Figure = (&'static str, &'static str, &'static str, f64, usize, fn(&StickSlip) -> Option<f64>);

const FIGURES: [Figure; 6] = [
    ("first slip", "s", "s", 1.0, 4, |e| e.first_slip_s),
    ("line 20-200 ms after it", "Hz", "Hz", 1.0, 1, |e| e.first_stick_slip_line_hz),
    ("line to the end", "Hz", "Hz", 1.0, 1, |e| e.slip_speed_line_hz),
    ("returns to sticking", "1", "", 1.0, 0, |e| Some(e.cycles as f64)),
    ("slip speed rms", "m/s", "mm/s", 1e3, 2, |e| e.slip_speed_rms),
    ("caliper acceleration rms", "m/s^2", "m/s^2", 1.0, 2, |e| e.caliper_acceleration_rms),
];

/// The smallest and largest of the values present.
fn range(values: impl Iterator<Item = Option<f64>>) -> Option<(f64, f64)> {
    values.flatten().fold(None, |r, v| Some(r.map_or((v, v), |(a, b): (f64, f64)| (a.min(v), b.max(v)))))
}

/// The ensemble's table: the reference and each run, then the spread over all.
fn print_ensemble(reference: &StickSlip, comparisons: &[Comparison], o: &CompareOptions) {
    let names: Vec<String> = std::iter::once(format!("{} (reference)", o.reference.display()))
        .chain(o.runs.iter().map(|p| p.display().to_string()))
        .collect();
    let w = names.iter().map(String::len).max().unwrap_or(0).max(16);
    let members: Vec<&StickSlip> = std::iter::once(reference).chain(comparisons.iter().map(|c| &c.run)).collect();
    println!(
        "{} runs against the reference {}, each over its common span with it (the stick-slip after first slip in the 600 Hz band)",
        o.runs.len(),
        o.reference.display()
    );
    let heads: Vec<String> = FIGURES
        .iter()
        .map(|(name, _, unit, ..)| if unit.is_empty() { name.to_string() } else { format!("{name}, {unit}") })
        .collect();
    let widths: Vec<usize> = heads.iter().map(|h| h.len().max(17)).collect();
    let row = |first: &str, cells: &[String], last: &str| {
        let mut line = format!("{first:w$}");
        for (c, cw) in cells.iter().zip(&widths) {
            line += &format!("  {c:>cw$}");
        }
        println!("{}", format!("{line}  {last:>24}").trim_end());
    };
    row("run", &heads, "parts from the reference");
    for (k, (name, m)) in names.iter().zip(&members).enumerate() {
        let cells: Vec<String> = FIGURES
            .iter()
            .map(|(_, _, _, scale, digits, get)| get(m).map_or("-".into(), |v| format!("{:.digits$}", v * scale)))
            .collect();
        let parting = if k == 0 { String::new() } else { number(comparisons[k - 1].parting_s, 4, "s") };
        row(name, &cells, &parting);
    }
    let spread: Vec<String> = FIGURES
        .iter()
        .map(|(_, _, _, scale, digits, get)| {
            range(members.iter().map(|m| get(m)))
                .map_or("-".into(), |(a, b)| format!("{:.digits$} - {:.digits$}", a * scale, b * scale))
        })
        .collect();
    row(&format!("spread of all {}", members.len()), &spread, "");
}

pub fn compare_runs(o: &CompareOptions) -> Result<()> {
    if let Some(t) = o.tolerance {
        if !(t > 0.0 && t.is_finite()) {
            bail!("--tolerance must be a positive fraction (got {t}); 0.01 is 1% of each quantity's peak");
        }
    }
    let reference = series(&o.reference)?;
    let mut comparisons = Vec::with_capacity(o.runs.len());
    for path in &o.runs {
        let run = series(path)?;
        comparisons.push(
            compare(&reference, &run, (o.from, o.until), &o.at, &o.quantities)
                .with_context(|| format!("comparing {} with {}", path.display(), o.reference.display()))?,
        );
    }
    match (comparisons.as_slice(), o.json) {
        ([c], true) => println!("{}", serde_json::to_string_pretty(c)?),
        ([c], false) => print(c, o),
        (all, json) => {
            let reference_events = &all[0].reference;
            if json {
                let members: Vec<Member> = std::iter::once(Member {
                    path: o.reference.display().to_string(),
                    stick_slip: reference_events,
                    parting_s: None,
                })
                .chain(o.runs.iter().zip(all).map(|(p, c)| Member {
                    path: p.display().to_string(),
                    stick_slip: &c.run,
                    parting_s: c.parting_s,
                }))
                .collect();
                let spread: serde_json::Map<String, serde_json::Value> = FIGURES
                    .iter()
                    .map(|(name, unit, _, _, _, get)| {
                        let r = range(members.iter().map(|m| get(m.stick_slip)));
                        let key = format!("{name} [{unit}]");
                        (key, serde_json::json!(r.map(|(a, b)| [a, b])))
                    })
                    .collect();
                println!(
                    "{}",
                    serde_json::to_string_pretty(&serde_json::json!({ "members": members, "spread": spread }))?
                );
            } else {
                print_ensemble(reference_events, all, o);
            }
        }
    }
    if let Some(t) = o.tolerance {
        let mut over = Vec::new();
        for (path, c) in o.runs.iter().zip(&comparisons) {
            for q in c.exceeding(t) {
                over.push(format!(
                    "{} ({:.2e}{})",
                    q.name,
                    q.before_slip,
                    if o.runs.len() > 1 { format!(", {}", path.display()) } else { String::new() }
                ));
            }
        }
        if !over.is_empty() {
            bail!(
                "{} quantities depart by more than {t:e} of their peak before breakaway: {}",
                over.len(),
                over.join(", ")
            );
        }
    }
    Ok(())
}
