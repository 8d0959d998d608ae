//! `groan report`: the paper's table (section 4) from saved runs: each run's first slip,
//! stages A and B of the caliper acceleration in X, the benchmark's fundamental, the
//! caliper's axis ordering and the friction maxima, beside the paper's values (from the
//! embedded `assets/paper_values.toml`), printed as text or JSON; and report.html with the
//! table, the stages and the runs' figures side by side (drawn from each run's series, so
//! nothing is written into the runs' folders unless report.html goes there).

use anyhow::{Context, Result};
use groan::output::figures::run::run_figures;
use groan::output::report_html::{page, Row, RunPage};
use groan::records::read_csv;
use groan::results::paper::PaperValues;
use groan::results::run_analysis::{analyze_run, first_slip, RunAnalysis};
use groan::signal::stages::Stage as SignalStage;
use groan::signal::stages::Stage;
use std::path::{Path, PathBuf};

struct Run {
    dir: PathBuf,
    series: groan::records::Record,
    name: String,
    benchmark: bool,
    summary: serde_json::Value,
    /// None for a run without the caliper's accelerometer (a verification rig), `note` says so.
    analysis: Option<RunAnalysis>,
    note: Option<String>,
    first_slip: Option<f64>,
}

impl Run {
    fn stages(&self) -> &[SignalStage] {
        self.analysis.as_ref().map_or(&[], |a| &a.caliper_x.stages)
    }

    /// Why there are no stages, if so.
    fn stages_error(&self) -> Option<String> {
        self.analysis.as_ref().map_or(self.note.clone(), |a| a.caliper_x.stages_error.clone())
    }
}

fn load(dir: &Path) -> Result<Run> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("reading {} (is {} a run's output folder?)", path.display(), dir.display()))?;
    let summary: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("reading {}", path.display()))?;
    let series = read_csv(&dir.join("series.csv"))?;
    let (analysis, note) = match analyze_run(&series) {
        Ok(a) => (Some(a), None),
        Err(e) => (None, Some(e.to_string())),
    };
    let first_slip = first_slip(&series);
    let name = summary["case"].as_str().unwrap_or("run").to_string();
    // a run without the subsystems' spring-dampers is the paper's benchmark (section 4.6)
    let benchmark = summary["subsystems"].as_bool().map_or(name.contains("benchmark"), |s| !s);
    Ok(Run { dir: dir.to_path_buf(), series, name, benchmark, summary, analysis, note, first_slip })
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

/// Prints the table of the runs in `dirs` (as JSON with `json`) and writes report.html
/// into `out` (default: the first run's folder).
pub fn report(dirs: &[PathBuf], json: bool, out: Option<&Path>) -> Result<()> {
    let paper = PaperValues::published().context("reading the embedded assets/paper_values.toml")?;
    let runs: Vec<Run> = dirs.iter().map(|d| load(d)).collect::<Result<_>>()?;
    let mut rows: Vec<Row> = Vec::new();
    let mut row = |what: &str, paper: &str, f: &dyn Fn(&Run) -> String| {
        rows.push(Row { quantity: what.into(), paper: paper.into(), runs: runs.iter().map(f).collect() });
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
        format!("{} s", number(r.first_slip, 3))
    });
    row("stage A (first double-period)", &paper.stage_a.text(), &|r| {
        if r.benchmark {
            "-".into()
        } else {
            r.analysis.as_ref().map_or("-".into(), |a| stage(&a.stage_a))
        }
    });
    row("stage B (last single-period)", &paper.stage_b.text(), &|r| {
        if r.benchmark {
            "-".into()
        } else {
            r.analysis.as_ref().map_or("-".into(), |a| stage(&a.stage_b))
        }
    });
    let benchmark = format!("{} Hz ({})", paper.benchmark.fundamental_hz, paper.benchmark.kind.name());
    row("benchmark fundamental", &benchmark, &|r| {
        if r.benchmark {
            format!("{} Hz", number(r.analysis.as_ref().and_then(|a| a.caliper_x.fundamental_hz), 1))
        } else {
            "-".into()
        }
    });
    row("caliper acceleration axes", &paper.caliper_acceleration.text(), &|r| {
        r.analysis.as_ref().map_or("-".into(), |a| a.axis_order())
    });
    row("caliper acceleration rms X/Y/Z", "", &|r| {
        r.analysis.as_ref().map_or("-".into(), |a| {
            let c = a.caliper_rms;
            format!("{:.2}/{:.2}/{:.2} m/s^2", c[0], c[1], c[2])
        })
    });
    row("friction maximum, single node", &paper.friction_maximum.single_node.to_string(), &|r| {
        number(friction_maxima(&r.summary).0, 4)
    });
    row("friction maximum, lining", &paper.friction_maximum.lining.to_string(), &|r| {
        number(friction_maxima(&r.summary).1, 4)
    });
    if json {
        let stages: Vec<serde_json::Value> = runs
            .iter()
            .map(|r| serde_json::json!({ "run": r.name, "folder": r.dir, "stages": r.stages(), "note": r.stages_error() }))
            .collect();
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({ "rows": rows, "stages": stages }))?);
    } else {
        print_table(&rows, &runs);
    }
    write_html(&rows, &runs, out.unwrap_or(runs[0].dir.as_path()))
}

fn print_table(rows: &[Row], runs: &[Run]) {
    let widths: Vec<usize> = (0..runs.len()).map(|k| rows.iter().map(|r| r.runs[k].len()).max().unwrap_or(0)).collect();
    let w0 = rows.iter().map(|r| r.quantity.len()).max().unwrap_or(0);
    let w1 = rows.iter().map(|r| r.paper.len()).max().unwrap_or(0);
    for Row { quantity: what, paper, runs: vals } in rows {
        let cells: Vec<String> = vals.iter().zip(&widths).map(|(v, w)| format!("{v:w$}")).collect();
        let line = format!("{what:w0$}  {paper:w1$}  {}", cells.join("  "));
        println!("{}", line.trim_end());
    }
    for r in runs {
        println!("\n{}: stages of the caliper acceleration in X", r.name);
        if let Some(e) = r.stages_error() {
            println!("  none: {e}");
        }
        for s in r.stages() {
            println!("  {}", stage(&Some(s.clone())));
        }
    }
}

/// report.html into `out`: the table, the stages and every run's figures (drawn anew from
/// its series).
fn write_html(rows: &[Row], runs: &[Run], out: &Path) -> Result<()> {
    let mut pages = Vec::new();
    for r in runs {
        let figures = run_figures(&r.series, r.analysis.as_ref())
            .iter()
            .map(|f| Ok((f.name.clone(), f.title.clone(), groan::output::figures::svg(f)?)))
            .collect::<Result<Vec<_>>>()
            .with_context(|| format!("drawing the figures of {}", r.dir.display()))?;
        let mut stages: Vec<String> = r.stages().iter().map(|s| stage(&Some(s.clone()))).collect();
        if let Some(e) = r.stages_error() {
            stages.push(format!("none: {e}"));
        }
        pages.push(RunPage { name: r.name.clone(), folder: r.dir.display().to_string(), stages, figures });
    }
    std::fs::create_dir_all(out).with_context(|| format!("making {}", out.display()))?;
    let path = out.join("report.html");
    let names: Vec<&str> = runs.iter().map(|r| r.name.as_str()).collect();
    std::fs::write(&path, page(&format!("groan report: {}", names.join(", ")), rows, &pages))
        .with_context(|| format!("writing {}", path.display()))?;
    eprintln!("report: {}", path.display());
    Ok(())
}
