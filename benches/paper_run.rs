//! Benchmark (not a test): the paper's run on the implicit path (HHT-alpha -1/3 with
//! exact contact), writing the same series as `groan run` and a summary, with its wall
//! time and steps per second. The explicit reference path is `groan run` itself.
//!
//! Run with `cargo bench --bench paper_run`; GROAN_CASE (default
//! cases/creep_groan_downhill.toml), GROAN_REFINEMENT (coarse, default or fine: the
//! brake corner's mesh instead of the case's), GROAN_SPAN (s, default the case's end
//! time), GROAN_STEP (s, default the case's solver.time_step) and GROAN_OUT (default out/<case>[_<refinement>]_implicit)
//! set it up.

use groan::dynamics::implicit::Implicit;
use groan::results::series::SeriesRecorder;
use std::io::Write;
use std::time::Instant;

fn main() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let case = std::env::var("GROAN_CASE").map_or(root.join("cases/creep_groan_downhill.toml"), Into::into);
    let mut c = groan::case::load(&case).expect("case");
    let refinement = std::env::var("GROAN_REFINEMENT").ok();
    if let (Some(r), Some(g)) = (&refinement, c.brake_corner.as_mut()) {
        g.refinement = serde_json::from_value(serde_json::Value::String(r.clone())).expect("coarse, default or fine");
    }
    let m = groan::model::Model::build(&c).expect("model");
    let tag = refinement.map_or(String::new(), |r| format!("_{r}"));
    let span: f64 = std::env::var("GROAN_SPAN").ok().and_then(|v| v.parse().ok()).unwrap_or(m.solver.end_time);
    let dt: f64 = std::env::var("GROAN_STEP").ok().and_then(|v| v.parse().ok()).or(m.solver.time_step).unwrap_or(5e-5);
    let alpha = m.solver.hht_alpha();
    let out = std::env::var("GROAN_OUT").map_or(root.join("out").join(format!("{}{tag}_implicit", m.name)), Into::into);
    std::fs::create_dir_all(&out).expect("output directory");
    let t = Instant::now();
    let mut im = Implicit::new(&m, dt, alpha).expect("implicit");
    println!(
        "{}{tag}: {} nodes; implicit HHT-alpha {alpha:.4} at {dt:e} s to {span} s; set-up {:.1} s",
        m.name,
        m.assembly.node_count(),
        t.elapsed().as_secs_f64()
    );
    let mut recorder = SeriesRecorder::new(&m, &im.disc, im.state.dt);
    let mut file = std::io::BufWriter::new(std::fs::File::create(out.join("series.csv")).expect("series.csv"));
    let header: Vec<String> = recorder.columns().iter().map(|c| c.header()).collect();
    writeln!(file, "{}", header.join(",")).expect("write");
    let started = Instant::now();
    let mut next_report = 0.0;
    let (mut worst, mut max_sweeps, mut sweeps) = (0.0f64, 0usize, 0usize);
    let (mut build_s, mut sweep_s) = (0.0, 0.0);
    while im.state.time < span - 1e-12 {
        im.step().unwrap();
        max_sweeps = max_sweeps.max(im.contact.sweeps.0);
        sweeps += im.contact.sweeps.0;
        build_s += im.contact.timing.1;
        sweep_s += im.contact.timing.2;
        for row in recorder.record(&im.disc, &im.state) {
            let line: Vec<String> = row.iter().map(|v| format!("{v:.9e}")).collect();
            writeln!(file, "{}", line.join(",")).expect("write");
            let e = im.state.energies;
            if e.external_work.abs() > 0.0 && im.state.time > 0.05 * span {
                worst = worst.max((e.balance_error() / e.external_work).abs());
            }
        }
        if im.state.time >= next_report {
            next_report += 0.01;
            let wall = started.elapsed().as_secs_f64();
            let rate = im.state.steps as f64 / wall.max(1e-9);
            let stick: Vec<String> = im
                .state
                .contact
                .iter()
                .take(2)
                .map(|s| {
                    let n = s.iter().filter(|c| c.state == groan::contact::State::Stick).count();
                    let fn_: f64 = s.iter().map(|c| c.normal_force).sum();
                    format!("{fn_:.0} N, {n}/{} stuck", s.len())
                })
                .collect();
            println!(
                "t = {:.3} s, {} steps, {wall:.0} s wall, {rate:.1} steps/s, {:.0} min left; linings {}; {} matrix builds; balance {:.3}%",
                im.state.time,
                im.state.steps,
                (span - im.state.time) / dt / rate / 60.0,
                stick.join(" / "),
                im.contact.h_builds,
                100.0 * worst
            );
            file.flush().expect("flush");
        }
    }
    file.flush().expect("flush");
    drop(file);
    let wall = started.elapsed().as_secs_f64();
    // the linings' slip by the rule of `groan run`, from the series as written
    let series = groan::records::read_csv(&out.join("series.csv")).expect("series.csv");
    let slips = groan::results::run_analysis::lining_slips(&series, f64::NEG_INFINITY, f64::INFINITY);
    let summary = serde_json::json!({
        "case": m.name,
        "integrator": format!("HHT-alpha {alpha}, exact contact"),
        "end_time_s": im.state.time,
        "steps": im.state.steps,
        "time_step_s": dt,
        "first_slip_time_s": slips.iter().filter_map(|l| l.slip.first_slip).reduce(f64::min),
        "first_excursion_time_s": slips.iter().filter_map(|l| l.first_excursion).reduce(f64::min),
        "stick_slip_cycles": slips.iter().map(|l| l.slip.cycles).max().unwrap_or(0),
        "energy_balance_error": worst,
        "wall_time_s": wall,
        "steps_per_second": im.state.steps as f64 / wall,
        "max_sweeps": max_sweeps,
        "mean_sweeps": sweeps as f64 / im.state.steps.max(1) as f64,
        "contact_matrix_build_s": build_s,
        "contact_sweep_s": sweep_s,
        "compliance_builds": im.contact.h_builds,
    });
    std::fs::write(out.join("summary.json"), serde_json::to_string_pretty(&summary).expect("json") + "\n")
        .expect("summary.json");
    println!("{summary}");
}
