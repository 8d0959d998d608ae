//! `groan run`: a transient run of a case with the explicit integrator, its pre-run
//! report, a progress display, the time series written as it goes (DIR/series.csv, the
//! columns of [`groan::results::series`]) and DIR/summary.json at the end. Ctrl-C stops at
//! the next step and keeps what was written.

use anyhow::{Context, Result};
use groan::dynamics::explicit::Explicit;
use groan::dynamics::run::{run_explicit, SpanEnd};
use groan::model::Model;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Runs `case_path` to `end_time` (default the case's) into `out` (default out/<case>/).
pub fn run(case_path: &Path, end_time: Option<f64>, out: Option<PathBuf>) -> Result<()> {
    let c = groan::case::load(case_path)?;
    let m = Model::build(&c)?;
    if m.solver.method != groan::case::Method::Explicit {
        anyhow::bail!(
            "{}: solver.method is implicit, but the implicit integrator has no contact yet; run it with method = \"explicit\"",
            case_path.display()
        );
    }
    let end = end_time.unwrap_or(m.solver.end_time);
    if end.is_nan() || end <= 0.0 {
        anyhow::bail!("--end-time must be positive (got {end})");
    }
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(&m.name));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let scaling = m.solver.mass_scaling_time_step.map(|dt| groan::dynamics::mass_scaling::plan(&m, dt));
    let t0 = std::time::Instant::now();
    let mut ex = Explicit::new_scaled(&m, m.solver.time_step, scaling.as_ref())?;
    println!("case {} ({})", m.name, case_path.display());
    println!(
        "  {} nodes, {} reduced dofs; set-up {:.1} s",
        m.assembly.node_count(),
        ex.dofs(),
        t0.elapsed().as_secs_f64()
    );
    println!("  stable step {:.3e} s, step used {:.3e} s: {:.0} steps to {end} s", ex.stable_dt, ex.dt, end / ex.dt);
    if let Some(cap) = m.solver.time_step {
        if cap > 0.9 * ex.stable_dt {
            println!(
                "  note: solver.time_step = {cap:.3e} s exceeds 0.9 of the stable step; the run uses {:.3e} s (set solver.mass_scaling_time_step to reach a longer step)",
                ex.dt
            );
        }
    }
    if let Some(s) = &scaling {
        println!(
            "  mass scaling to {:.2e} s: {} elements, +{:.3}% of the mass ({:.4e} kg on {:.4e} kg)",
            s.target_dt,
            s.scaled_elements,
            100.0 * s.added_fraction(),
            s.added_mass.iter().sum::<f64>(),
            s.total_mass
        );
        for (name, added) in m.assembly.names.iter().zip(&s.added_mass) {
            if *added > 0.0 {
                println!("    {name}: +{added:.4e} kg");
            }
        }
        // what it does to the system's modes below 500 Hz (contact stuck)
        match groan::dynamics::mass_scaling::modal_shift(&m, s, 12, 500.0) {
            Ok(shift) => {
                for (a, b) in shift.iter().filter(|(a, _)| *a > 1.0) {
                    println!("    mode {a:.2} Hz -> {b:.2} Hz ({:+.3}%)", 100.0 * (b / a - 1.0));
                }
            }
            Err(e) => println!("    the modes below 500 Hz could not be compared: {e}"),
        }
    }
    for (k, c) in m.contacts.iter().enumerate() {
        println!("  contact {}: {} slave nodes", c.name, ex.contact_nodes(k).len());
    }
    let path = dir.join("series.csv");
    let mut file =
        std::io::BufWriter::new(std::fs::File::create(&path).with_context(|| format!("creating {}", path.display()))?);
    let mut recorder = groan::results::series::SeriesRecorder::new(&m, &ex);
    let header: Vec<String> = recorder.columns().iter().map(|c| csv_cell(&c.header())).collect();
    writeln!(file, "{}", header.join(","))?;
    let lining_columns = recorder.lining_columns();
    let mut trackers = vec![groan::results::stages::SlipTracker::default(); lining_columns.len()];
    // per-node contact states: the nodes once, then a compact binary record per sample
    let nodes_path = dir.join("contact_nodes.csv");
    let mut nodes_file = String::from("pair,node,x [m],y [m],z [m],area [m^2]\n");
    let areas: Vec<Vec<f64>> = (0..m.contacts.len()).map(|k| ex.contact_areas(k)).collect();
    for (k, c) in m.contacts.iter().enumerate() {
        for (n, a) in ex.contact_nodes(k).into_iter().zip(&areas[k]) {
            let x = groan::model::node_position(&m.assembly, n);
            nodes_file.push_str(&format!(
                "{},{},{:.9e},{:.9e},{:.9e},{a:.6e}\n",
                csv_cell(&c.name),
                n + 1,
                x.x,
                x.y,
                x.z
            ));
        }
    }
    std::fs::write(&nodes_path, nodes_file).with_context(|| format!("writing {}", nodes_path.display()))?;
    let states_path = dir.join("contact_states.bin");
    let mut states_file = std::io::BufWriter::new(
        std::fs::File::create(&states_path).with_context(|| format!("creating {}", states_path.display()))?,
    );
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // a second Ctrl-C while stopping is left to the default handler's successor: ignore
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed));
    }
    let bar = indicatif::ProgressBar::new((end * 1e6) as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {msg} (left {eta})")
            .unwrap_or(indicatif::ProgressStyle::default_bar()),
    );
    let started = std::time::Instant::now();
    let mut worst: f64 = 0.0;
    let mut write_error = None;
    let result = run_explicit(&mut ex, end, &stop, |ex| {
        let Some(row) = recorder.record(ex) else { return };
        let e = ex.energies;
        if e.external_work.abs() > 0.0 && ex.time > 0.05 * end {
            worst = worst.max((e.balance_error() / e.external_work).abs());
        }
        let line: Vec<String> = row.iter().map(|v| format!("{v:.9e}")).collect();
        if let Err(e) = writeln!(file, "{}", line.join(",")) {
            write_error.get_or_insert(e);
        }
        for (t, &(_, d, l)) in trackers.iter_mut().zip(&lining_columns) {
            t.push(row[0], row[d], row[l]);
        }
        let mut rec = Vec::with_capacity(8 + 5 * areas.iter().map(Vec::len).sum::<usize>());
        rec.extend_from_slice(&ex.time.to_le_bytes());
        for (states, a) in ex.contact_states.iter().zip(&areas) {
            for (s, &a) in states.iter().zip(a) {
                rec.push(match s.state {
                    groan::contact::State::Separated => 0,
                    groan::contact::State::Stick => 1,
                    groan::contact::State::Slip => 2,
                });
                rec.extend_from_slice(&(s.pressure(a) as f32).to_le_bytes());
            }
        }
        if let Err(e) = states_file.write_all(&rec) {
            write_error.get_or_insert(e);
        }
        bar.set_position((ex.time * 1e6) as u64);
        let rate = ex.steps as f64 / started.elapsed().as_secs_f64().max(1e-9);
        bar.set_message(format!("t = {:.5} s, {rate:.0} steps/s", ex.time));
    });
    bar.finish_and_clear();
    file.flush()?;
    states_file.flush()?;
    if let Some(e) = write_error {
        return Err(e).with_context(|| format!("writing {}", path.display()));
    }
    let wall = started.elapsed().as_secs_f64();
    let ended = match &result {
        Ok(SpanEnd::Finished) => "finished",
        Ok(SpanEnd::Stopped) => "stopped",
        Err(_) => "diverged",
    };
    let mut linings = serde_json::Map::new();
    for (t, &(k, _, _)) in trackers.iter().zip(&lining_columns) {
        linings.insert(
            m.contacts[k].name.clone(),
            serde_json::json!({ "first_slip_time_s": t.first_slip, "stick_slip_cycles": t.cycles }),
        );
    }
    let first_slip = trackers.iter().filter_map(|t| t.first_slip).reduce(f64::min);
    let cycles = trackers.iter().map(|t| t.cycles).max().unwrap_or(0);
    let summary = serde_json::json!({
        "first_slip_time_s": first_slip,
        "stick_slip_cycles": cycles,
        "linings": linings,
        "slip_threshold": format!(
            "lining speed relative to the disc above {} of the disc's speed (at least {} m/s); sticking again below half of that",
            groan::results::stages::SLIP_THRESHOLD,
            groan::results::stages::SLIP_FLOOR
        ),
        "case": m.name,
        "ended": ended,
        "end_time_s": ex.time,
        "steps": ex.steps,
        "time_step_s": ex.dt,
        "stable_time_step_s": ex.stable_dt,
        "added_mass_fraction": scaling.as_ref().map_or(0.0, |s| s.added_fraction()),
        "energy_balance_error": worst,
        "wall_time_s": wall,
        "steps_per_second": ex.steps as f64 / wall.max(1e-9),
    });
    let summary_path = dir.join("summary.json");
    std::fs::write(&summary_path, serde_json::to_string_pretty(&summary)? + "\n")
        .with_context(|| format!("writing {}", summary_path.display()))?;
    let report = |how: &str| {
        println!(
            "{how} at t = {:.6} s after {} steps in {wall:.1} s ({:.0} steps/s); largest energy balance error {:.3}% of the external work",
            ex.time,
            ex.steps,
            ex.steps as f64 / wall.max(1e-9),
            100.0 * worst
        );
        println!("series: {}; summary: {}", path.display(), summary_path.display());
    };
    match result {
        Ok(SpanEnd::Finished) => report("finished"),
        Ok(SpanEnd::Stopped) => report("stopped by Ctrl-C"),
        Err(e) => {
            report("diverged");
            return Err(e.into());
        }
    }
    Ok(())
}

/// A CSV cell: quoted when it holds a comma or a quote.
fn csv_cell(s: &str) -> String {
    if s.contains(',') || s.contains('"') {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
