//! `groan report`: the paper's table (section 4) from saved runs: each run's first slip,
//! stages A and B of the caliper acceleration in X, the benchmark's fundamental, the
//! caliper's axis ordering and the friction maxima, beside the paper's values (from the
//! embedded `assets/paper_values.toml`).

use anyhow::{Context, Result};
use groan::records::read_csv;
use groan::results::paper::PaperValues;
use groan::results::run_analysis::{analyze_run, RunAnalysis};
use groan::signal::stages::Stage;
use std::path::{Path, PathBuf};

struct Run {
    name: String,
    benchmark: bool,
    summary: serde_json::Value,
    analysis: RunAnalysis,
}

fn load(dir: &Path) -> Result<Run> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("reading {} (is {} a run's output folder?)", path.display(), dir.display()))?;
    let summary: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("reading {}", path.display()))?;
    let series = read_csv(&dir.join("series.csv"))?;
    let analysis = analyze_run(&series)?;
    let name = summary["case"].as_str().unwrap_or("run").to_string();
    // a run without the subsystems' spring-dampers is the paper's benchmark (section 4.6)
    let benchmark = summary["subsystems"].as_bool().map_or(name.contains("benchmark"), |s| !s);
    Ok(Run { name, benchmark, summary, analysis })
}

fn stage(s: &Option<Stage>) -> String {
    match s {
        Some(s) => format!(
            "{:.2}-{:.2} s {} {}",
            s.start_s,
            s.end_s,
            s.kind.name(),
            s.fundamental_hz.map_or(String::new(), |f| format!("{f:.1} Hz"))
        ),
        None => "none".into(),
    }
}

/// A step in four significant figures without trailing zeros: 5e-5, 2.278e-7.
fn short(h: f64) -> String {
    let text = format!("{h:.3e}");
    match text.split_once('e') {
        Some((mantissa, exponent)) if mantissa.contains('.') => {
            format!("{}e{exponent}", mantissa.trim_end_matches('0').trim_end_matches('.'))
        }
        _ => text,
    }
}

fn number(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.digits$}"))
}

/// The largest friction ratio of the single nodes and of the linings in a summary.
fn friction_maxima(summary: &serde_json::Value) -> (Option<f64>, Option<f64>) {
    let Some(m) = summary["friction_ratio_max"].as_object() else { return (None, None) };
    let pick = |lining: bool| {
        m.iter().filter(|(k, _)| k.ends_with("_lining") == lining).filter_map(|(_, v)| v.as_f64()).reduce(f64::max)
    };
    (pick(false), pick(true))
}

pub fn report(dirs: &[PathBuf]) -> Result<()> {
    let paper = PaperValues::published().context("reading the embedded assets/paper_values.toml")?;
    let runs: Vec<Run> = dirs.iter().map(|d| load(d)).collect::<Result<_>>()?;
    let mut rows: Vec<(String, String, Vec<String>)> = Vec::new();
    let mut row = |what: &str, paper: &str, f: &dyn Fn(&Run) -> String| {
        rows.push((what.into(), paper.into(), runs.iter().map(f).collect()));
    };
    row("run", "paper", &|r| format!("{}{}", r.name, if r.benchmark { " (benchmark)" } else { "" }));
    row("mesh, path, step", "", &|r| {
        let mesh = r.summary["refinement"].as_str().unwrap_or("-");
        // the integrator's description starts with its path's name ("reduced: ...")
        let method = r.summary["integrator"]["method"].as_str().and_then(|m| m.split([':', ' ']).next());
        let step = r.summary["time_step_s"].as_f64().map_or("-".into(), |h| format!("{} s", short(h)));
        format!("{mesh} mesh, {} at {step}", method.unwrap_or("-"))
    });
    row("simulated", &format!("{} s", paper.simulated_s), &|r| {
        format!("{} s", number(r.summary["end_time_s"].as_f64(), 3))
    });
    row("first slip (lining mean slip)", &format!("{} s", paper.first_slip_s), &|r| {
        format!("{} s", number(r.analysis.first_slip_s, 3))
    });
    row("stage A (first double-period)", &paper.stage_a.text(), &|r| {
        if r.benchmark {
            "-".into()
        } else {
            stage(&r.analysis.stage_a)
        }
    });
    row("stage B (last single-period)", &paper.stage_b.text(), &|r| {
        if r.benchmark {
            "-".into()
        } else {
            stage(&r.analysis.stage_b)
        }
    });
    let benchmark = format!("{} Hz ({})", paper.benchmark.fundamental_hz, paper.benchmark.kind.name());
    row("benchmark fundamental", &benchmark, &|r| {
        if r.benchmark {
            format!("{} Hz", number(r.analysis.caliper_x.fundamental_hz, 1))
        } else {
            "-".into()
        }
    });
    row("caliper acceleration axes", &paper.caliper_acceleration.text(), &|r| r.analysis.axis_order());
    row("caliper acceleration rms X/Y/Z", "", &|r| {
        let c = r.analysis.caliper_rms;
        format!("{:.2}/{:.2}/{:.2} m/s^2", c[0], c[1], c[2])
    });
    row("friction maximum, single node", &paper.friction_maximum.single_node.to_string(), &|r| {
        number(friction_maxima(&r.summary).0, 4)
    });
    row("friction maximum, lining", &paper.friction_maximum.lining.to_string(), &|r| {
        number(friction_maxima(&r.summary).1, 4)
    });
    let widths: Vec<usize> = (0..runs.len()).map(|k| rows.iter().map(|r| r.2[k].len()).max().unwrap_or(0)).collect();
    let w0 = rows.iter().map(|r| r.0.len()).max().unwrap_or(0);
    let w1 = rows.iter().map(|r| r.1.len()).max().unwrap_or(0);
    for (what, paper, vals) in &rows {
        let cells: Vec<String> = vals.iter().zip(&widths).map(|(v, w)| format!("{v:w$}")).collect();
        let line = format!("{what:w0$}  {paper:w1$}  {}", cells.join("  "));
        println!("{}", line.trim_end());
    }
    for r in &runs {
        println!("\n{}: stages of the caliper acceleration in X", r.name);
        if let Some(e) = &r.analysis.caliper_x.stages_error {
            println!("  none: {e}");
        }
        for s in &r.analysis.caliper_x.stages {
            println!("  {}", stage(&Some(s.clone())));
        }
    }
    Ok(())
}
