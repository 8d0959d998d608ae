//! `groan compare`: a run's series against a reference run's (a faster path against the
//! reference path, a mesh against another), printed as a table or JSON; with a tolerance
//! it fails when a quantity departs by more than that before breakaway.

use anyhow::{bail, Context, Result};
use groan::records::read_csv;
use groan::results::comparison::{compare, Comparison, StickSlip};
use std::path::{Path, PathBuf};

/// What `groan compare` was asked.
pub struct CompareOptions {
    pub reference: PathBuf,
    pub run: PathBuf,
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
        o.run.display(),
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

pub fn compare_runs(o: &CompareOptions) -> Result<()> {
    if let Some(t) = o.tolerance {
        if !(t > 0.0 && t.is_finite()) {
            bail!("--tolerance must be a positive fraction (got {t}); 0.01 is 1% of each quantity's peak");
        }
    }
    let reference = series(&o.reference)?;
    let run = series(&o.run)?;
    let c = compare(&reference, &run, (o.from, o.until), &o.at, &o.quantities)?;
    if o.json {
        println!("{}", serde_json::to_string_pretty(&c)?);
    } else {
        print(&c, o);
    }
    if let Some(t) = o.tolerance {
        let over = c.exceeding(t);
        if !over.is_empty() {
            let names: Vec<String> = over.iter().map(|q| format!("{} ({:.2e})", q.name, q.before_slip)).collect();
            bail!(
                "{} quantities depart by more than {t:e} of their peak before breakaway: {}",
                over.len(),
                names.join(", ")
            );
        }
    }
    Ok(())
}
