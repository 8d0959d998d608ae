//! `groan run`: a transient run of a case with the integrator its solver.method names
//! (explicit central differences, or implicit HHT-alpha with exact contact; `--method`
//! overrides), its pre-run report, a progress display, the time series written as it goes (DIR/series.csv, the
//! columns of [`groan::results::series`]), the per-node contact states, DIR/summary.json
//! at the end, and DIR/checkpoint.json at a set simulated-time interval and at the end.
//! `--resume DIR` continues a run from its checkpoint to the same bits as a run that was
//! never interrupted. Ctrl-C (or SIGTERM) stops at the next step, keeps what was written
//! and writes a checkpoint.

use anyhow::{Context, Result};
use groan::case::Method;
use groan::discrete::Discretised;
use groan::dynamics::explicit::Explicit;
use groan::dynamics::implicit::Implicit;
use groan::dynamics::run::{run_span, SpanEnd, Stepper};
use groan::dynamics::state::IntegratorCheckpoint;
use groan::mesh::brake::{Refinement, RefinementLevel};
use groan::model::Model;
use groan::output::rerun_run::{self, ContactMap, RunLayout, Target};
use groan::results::frames::{contact_frame, contact_record, mesh_frame, Frame};
use groan::results::series::{RecorderState, SeriesRecorder};
use groan::results::slip::SlipTracker;
use std::io::{Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Simulated time between checkpoints when a run is not given one, s.
pub const DEFAULT_CHECKPOINT_INTERVAL: f64 = 0.05;

/// What `groan run` was asked.
#[derive(Clone)]
pub struct RunOptions {
    pub case: PathBuf,
    pub end_time: Option<f64>,
    pub out: Option<PathBuf>,
    /// Simulated time between checkpoints, s (None: a resumed run's own, else
    /// [`DEFAULT_CHECKPOINT_INTERVAL`]).
    pub checkpoint_interval: Option<f64>,
    /// Continue the run in this folder from its checkpoint.
    pub resume: Option<PathBuf>,
    /// The integrator, if not the case's.
    pub method: Option<Method>,
    /// The time step, if not the case's, s.
    pub time_step: Option<f64>,
    /// The brake corner's mesh density, if not the case's.
    pub refinement: Option<RefinementLevel>,
    /// Where the recording goes.
    pub recording: Recording,
    /// A second case run after this one, both logged in one recording side by side.
    pub compare: Option<PathBuf>,
    /// Mesh frames a second in the recording instead of the case's output.mesh_rate, Hz.
    pub mesh_rate: Option<f64>,
}

/// Where a run's Rerun recording goes.
#[derive(Debug, Clone, PartialEq)]
pub enum Recording {
    /// DIR/<case>.rrd (DIR/<case>_from_<t>s.rrd for a resumed run).
    Default,
    Save(PathBuf),
    /// The `rerun` viewer on PATH, else saved as by default.
    Spawn,
    Connect(String),
    None,
}

/// Whether a viewer can be started here: `rerun` on PATH and, on Linux, a display.
fn viewer_available() -> Result<(), String> {
    let on_path = std::env::var_os("PATH")
        .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join("rerun").is_file() || d.join("rerun.exe").is_file()));
    if !on_path {
        return Err(
            "no `rerun` viewer on PATH (install it with `pip install rerun-sdk==0.36.3`, then open the saved file with `rerun FILE.rrd`, or `rerun --web-viewer FILE.rrd` and a browser)"
                .into(),
        );
    }
    if cfg!(target_os = "linux")
        && std::env::var_os("DISPLAY").is_none()
        && std::env::var_os("WAYLAND_DISPLAY").is_none()
    {
        return Err(
            "no display for the viewer's window (open the saved file with `rerun --web-viewer FILE.rrd` and a browser; the viewer is `pip install rerun-sdk==0.36.3`)"
                .into(),
        );
    }
    Ok(())
}

/// Where `recording` goes, `default_path` giving the file for the default and for a
/// `--spawn` that finds no viewer (it says why); none for `--no-recording`.
fn target_of(recording: &Recording, default_path: impl FnOnce() -> PathBuf) -> Option<Target> {
    match recording {
        Recording::None => None,
        Recording::Default => Some(Target::Save(default_path())),
        Recording::Save(p) => Some(Target::Save(p.clone())),
        Recording::Connect(url) => Some(Target::Connect(url.clone())),
        Recording::Spawn => Some(match viewer_available() {
            Ok(()) => Target::Spawn,
            Err(why) => {
                let p = default_path();
                println!("  --spawn: {why}; saving the recording to {} instead", p.display());
                Target::Save(p)
            }
        }),
    }
}

/// A checkpoint: the case, the integrator's, recorder's and trackers' states, and how
/// long the output files were when it was written.
#[derive(serde::Serialize, serde::Deserialize)]
struct Checkpoint {
    #[serde(flatten)]
    setup: Setup,
    integrator: IntegratorCheckpoint,
    recorder: RecorderState,
    trackers: Vec<SlipTracker>,
    worst_balance_error: f64,
    series_bytes: u64,
    states_bytes: u64,
}

/// A recording a run logs to under its prefix ("" when it is the run's own; several runs
/// share one under theirs).
struct SharedRecording {
    rec: rerun::RecordingStream,
    target: Target,
    prefix: String,
}

/// Runs a case (or resumes one) as the options say; with `compare`, both cases one after
/// the other into one recording, each under `/<case>` (its results in DIR/<case>/, DIR
/// being --out or `out`).
pub fn run(opts: RunOptions) -> Result<()> {
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed));
    }
    let Some(other) = opts.compare.clone() else { return run_one(&opts, None, &stop) };
    let cases = [opts.case.clone(), other];
    let mut labels = Vec::new();
    for path in &cases {
        let name = groan::case::load(path)?.case.name;
        let label = if labels.contains(&name) { format!("{name}_2") } else { name };
        labels.push(label);
    }
    let root = opts.out.clone().unwrap_or_else(|| PathBuf::from("out"));
    std::fs::create_dir_all(&root).with_context(|| format!("creating {}", root.display()))?;
    let default_path = root.join(format!("{}_vs_{}.rrd", labels[0], labels[1]));
    let Some(target) = target_of(&opts.recording, || default_path) else {
        anyhow::bail!("--compare needs a recording (it is where the two runs meet)")
    };
    let runs: Vec<(String, String)> =
        labels.iter().map(|l| (format!("/{}", groan::output::entity_name(l)), l.clone())).collect();
    let rec = rerun_run::open(&target, &format!("{} vs {}", labels[0], labels[1]), &runs)?;
    for ((case, (prefix, label)), k) in cases.iter().zip(&runs).zip(0..) {
        if stop.load(Ordering::Relaxed) {
            println!("stopped: {label} not run");
            break;
        }
        println!("run {} of 2: {label}, logged under {prefix}", k + 1);
        let one = RunOptions {
            case: case.clone(),
            out: Some(root.join(label)),
            resume: None,
            compare: None,
            // the shared recording below, not one of its own
            recording: Recording::None,
            ..opts.clone()
        };
        let shared = SharedRecording { rec: rec.clone(), target: target.clone(), prefix: prefix.clone() };
        run_one(&one, Some(shared), &stop)?;
    }
    rec.flush_blocking().map_err(|e| anyhow::anyhow!("flushing the recording: {e}"))?;
    drop(rec);
    if let Target::Save(p) = &target {
        println!(
            "recording of both runs: {}; open it with `rerun {}` (viewer: pip install rerun-sdk==0.36.3)",
            p.display(),
            p.display()
        );
    }
    Ok(())
}

/// Runs one case (or resumes one), into its own recording or a shared one.
fn run_one(opts: &RunOptions, shared: Option<SharedRecording>, stop: &Arc<AtomicBool>) -> Result<()> {
    let resumed: Option<Checkpoint> = match &opts.resume {
        Some(dir) => {
            let path = dir.join("checkpoint.json");
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("reading {} (is {} a run's output folder?)", path.display(), dir.display()))?;
            Some(read_checkpoint(&text).with_context(|| format!("reading {}", path.display()))?)
        }
        None => None,
    };
    let case_path = resumed.as_ref().map_or(opts.case.clone(), |c| c.setup.case.clone());
    let mut c = groan::case::load(&case_path)?;
    let resumed_method = resumed.as_ref().map(|r| match r.integrator {
        IntegratorCheckpoint::Explicit(_) => Method::Explicit,
        IntegratorCheckpoint::Implicit(_) => Method::Implicit,
    });
    if let Some(method) = resumed_method.or(opts.method) {
        c.solver.method = method;
    }
    if let Some(dt) = resumed.as_ref().map_or(opts.time_step, |r| r.setup.time_step) {
        if !(dt > 0.0 && dt.is_finite()) {
            anyhow::bail!("--time-step must be positive (got {dt})");
        }
        c.solver.time_step = Some(dt);
    }
    let refinement = resumed.as_ref().map_or(opts.refinement, |r| r.setup.refinement);
    if let Some(r) = refinement {
        let Some(g) = c.brake_corner.as_mut() else {
            anyhow::bail!("{}: --refinement needs a [brake_corner] in the case", case_path.display());
        };
        g.refinement = Refinement::Level(r);
    }
    if c.solver.method == Method::Implicit && c.solver.time_step.is_none() {
        anyhow::bail!("{}: the implicit method needs solver.time_step (or --time-step)", case_path.display());
    }
    if let Some(r) = opts.mesh_rate {
        if !(r > 0.0 && r.is_finite()) {
            anyhow::bail!("--mesh-rate must be positive (got {r})");
        }
        c.output.mesh_rate = r;
    }
    let m = Model::build(&c)?;
    let end = opts.end_time.unwrap_or(m.solver.end_time);
    if end.is_nan() || end <= 0.0 {
        anyhow::bail!("--end-time must be positive (got {end})");
    }
    // a resumed run keeps the interval it was started with unless given another
    let checkpoint_interval = opts
        .checkpoint_interval
        .or(resumed.as_ref().map(|r| r.setup.checkpoint_interval))
        .unwrap_or(DEFAULT_CHECKPOINT_INTERVAL);
    if checkpoint_interval.is_nan() || checkpoint_interval <= 0.0 {
        anyhow::bail!("--checkpoint-interval must be positive (got {checkpoint_interval})");
    }
    let dir = match (&opts.resume, &opts.out) {
        (Some(d), _) => d.clone(),
        (None, Some(d)) => d.clone(),
        (None, None) => PathBuf::from("out").join(match refinement {
            Some(r) => format!("{}_{}", m.name, serde_json::to_value(r)?.as_str().unwrap_or("refined")),
            None => m.name.clone(),
        }),
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let scaling = match m.solver.method {
        Method::Explicit => m.solver.mass_scaling_time_step.map(|dt| groan::dynamics::mass_scaling::plan(&m, dt)),
        Method::Implicit => None,
    };
    let t0 = std::time::Instant::now();
    let mut ex: Box<dyn Stepper> = match m.solver.method {
        Method::Explicit => {
            let ex = Explicit::new_scaled(&m, m.solver.time_step, scaling.as_ref())?;
            report_explicit(&m, &case_path, &ex, end, t0.elapsed().as_secs_f64(), scaling.as_ref());
            Box::new(ex)
        }
        Method::Implicit => {
            let dt = m.solver.time_step.context("the implicit method needs solver.time_step")?;
            let im = Implicit::new(&m, dt, m.solver.hht_alpha())?;
            report_implicit(&m, &case_path, &im, end, t0.elapsed().as_secs_f64());
            Box::new(im)
        }
    };
    for (k, c) in m.contacts.iter().enumerate() {
        println!("  contact {}: {} slave nodes", c.name, ex.discretised().contact_nodes(k).len());
    }
    let mut recorder = SeriesRecorder::new(&m, ex.discretised(), ex.state().dt);
    let lining_columns = recorder.lining_columns();
    let mut trackers = vec![SlipTracker::default(); lining_columns.len()];
    let mut worst: f64 = 0.0;
    // the friction ratio columns (lining and single node), for their (unfiltered) maxima
    let ratio_columns: Vec<(usize, String)> = recorder
        .columns()
        .iter()
        .enumerate()
        .filter(|(_, c)| c.name.ends_with(" friction ratio"))
        .map(|(i, c)| (i, c.name.trim_end_matches(" friction ratio").to_string()))
        .collect();
    let series_path = dir.join("series.csv");
    let states_path = dir.join("contact_states.bin");
    let areas: Vec<Vec<f64>> = (0..m.contacts.len()).map(|k| ex.discretised().contact_areas(k)).collect();
    let (mut file, mut states_file) = match &resumed {
        Some(cp) => {
            ex.resume(&cp.integrator)?;
            recorder.restore(&cp.recorder)?;
            trackers.clone_from(&cp.trackers);
            worst = cp.worst_balance_error;
            println!(
                "  resuming at t = {:.6} s (step {}), a checkpoint every {checkpoint_interval} s",
                ex.state().time,
                ex.state().steps
            );
            (reopen(&series_path, cp.series_bytes)?, reopen(&states_path, cp.states_bytes)?)
        }
        None => {
            let mut file = std::io::BufWriter::new(
                std::fs::File::create(&series_path).with_context(|| format!("creating {}", series_path.display()))?,
            );
            let header: Vec<String> = recorder.columns().iter().map(|c| csv_cell(&c.header())).collect();
            writeln!(file, "{}", header.join(","))?;
            write_contact_nodes(&m, ex.discretised(), &areas, &dir.join("contact_nodes.csv"))?;
            let states = std::io::BufWriter::new(
                std::fs::File::create(&states_path).with_context(|| format!("creating {}", states_path.display()))?,
            );
            (file, states)
        }
    };
    // the recording: a logger thread fed over a bounded channel
    let default_path = || {
        dir.join(match &resumed {
            Some(_) => format!("{}_from_{:.4}s.rrd", m.name, ex.state().time),
            None => format!("{}.rrd", m.name),
        })
    };
    // a recording of its own, or a share of one that another run also logs to
    let shared = match shared {
        Some(sh) => Some(sh),
        None => match target_of(&opts.recording, default_path) {
            Some(target) => {
                let rec = rerun_run::open(&target, &format!("{} run", m.name), &[(String::new(), m.name.clone())])?;
                Some(SharedRecording { rec, target, prefix: String::new() })
            }
            None => None,
        },
    };
    let mut logger = match shared {
        Some(sh) => {
            let layout = run_layout(&m, &case_path, &recorder, ex.state().dt, end, &sh)?;
            Some(Logger::start(sh.target, sh.rec, layout))
        }
        None => None,
    };
    let scale = m.output.deformation_scale;
    let mesh_interval = 1.0 / m.output.mesh_rate;
    let mut next_mesh = ex.state().time;
    let mut mesh_dropped = 0usize;
    let bar = indicatif::ProgressBar::new((end * 1e6) as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {msg} (left {eta})")
            .unwrap_or(indicatif::ProgressStyle::default_bar()),
    );
    let checkpoint_path = dir.join("checkpoint.json");
    let setup = Setup {
        case: std::fs::canonicalize(&case_path).unwrap_or(case_path.clone()),
        time_step: m.solver.time_step,
        refinement,
        checkpoint_interval,
    };
    let mut next_checkpoint = ex.state().time + checkpoint_interval;
    let started = std::time::Instant::now();
    let steps_before = ex.state().steps;
    let mut write_error: Option<anyhow::Error> = None;
    let result = run_span(ex.as_mut(), end, stop, |ex| {
        for row in recorder.record(ex.discretised(), ex.state()) {
            let e = ex.state().energies;
            if e.external_work.abs() > 0.0 && ex.state().time > 0.05 * end {
                worst = worst.max((e.balance_error() / e.external_work).abs());
            }
            let line: Vec<String> = row.iter().map(|v| format!("{v:.9e}")).collect();
            if let Err(e) = writeln!(file, "{}", line.join(",")) {
                write_error.get_or_insert(e.into());
            }
            for (t, &(_, d, l)) in trackers.iter_mut().zip(&lining_columns) {
                t.push(row[0], row[d], row[l]);
            }
            // the contact states of the step the row was taken at or before, on the row's time
            let mut contact = contact_frame(ex.state(), &areas);
            if let Frame::Contact { time, .. } = &mut contact {
                *time = row[0];
            }
            if let Err(e) = states_file.write_all(&contact_record(&contact)) {
                write_error.get_or_insert(e.into());
            }
            if let Some(l) = &logger {
                // never dropped: the solver waits for a slow logger here
                l.send(Frame::Series(row.clone()));
                l.send(contact);
            }
            bar.set_position((ex.state().time * 1e6) as u64);
            let rate = (ex.state().steps - steps_before) as f64 / started.elapsed().as_secs_f64().max(1e-9);
            bar.set_message(format!("t = {:.5} s, {rate:.1} steps/s", ex.state().time));
        }
        if let Some(l) = &logger {
            if ex.state().time >= next_mesh {
                next_mesh += mesh_interval;
                // a mesh frame is dropped when the logger is behind
                if !l.offer(mesh_frame(ex.discretised(), ex.state(), scale)) {
                    mesh_dropped += 1;
                }
            }
        }
        if ex.state().time >= next_checkpoint {
            next_checkpoint += checkpoint_interval;
            let cp = RunParts { setup: &setup, recorder: &recorder, trackers: &trackers, worst };
            if let Err(e) = write_checkpoint(&checkpoint_path, ex, cp, &mut file, &mut states_file) {
                write_error.get_or_insert(e);
            }
        }
    });
    bar.finish_and_clear();
    if result.is_ok() {
        // the end (or a stop) is a checkpoint too, so that a run can be continued
        let cp = RunParts { setup: &setup, recorder: &recorder, trackers: &trackers, worst };
        write_checkpoint(&checkpoint_path, ex.as_ref(), cp, &mut file, &mut states_file)?;
    }
    file.flush()?;
    states_file.flush()?;
    if let Some(e) = write_error {
        return Err(e.context(format!("writing the results in {}", dir.display())));
    }
    let wall = started.elapsed().as_secs_f64();
    let steps = ex.state().steps - steps_before;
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
    let integrator = match m.solver.method {
        Method::Explicit => serde_json::json!({ "method": "explicit central differences" }),
        Method::Implicit => {
            let (a, dt) = (m.solver.hht_alpha(), ex.state().dt);
            serde_json::json!({
                "method": "implicit HHT-alpha, exact contact",
                "alpha": a,
                "period_error_at_500_hz": groan::dynamics::implicit::period_error(a, dt, 500.0),
            })
        }
    };
    let raw = recorder.raw_maxima();
    let friction_max: serde_json::Map<String, serde_json::Value> =
        ratio_columns.iter().map(|(i, name)| (name.clone(), serde_json::json!(raw[*i]))).collect();
    // the stages of the caliper acceleration, from the series as written above (a resumed
    // run's whole series)
    let analysis = groan::records::read_csv(&series_path)
        .map_err(anyhow::Error::from)
        .and_then(|r| Ok(groan::results::run_analysis::analyze_run(&r)?));
    let (stages, stages_note) = match &analysis {
        Ok(a) => (serde_json::to_value(&a.caliper_x.stages)?, a.caliper_x.stages_error.clone()),
        Err(e) => (serde_json::json!([]), Some(format!("{e:#}"))),
    };
    let summary = serde_json::json!({
        "first_slip_time_s": first_slip,
        "stages": stages,
        "stages_channel": groan::results::run_analysis::CALIPER_ACCELERATION[0],
        "stages_note": stages_note,
        "caliper_acceleration_rms_m_s2": analysis.as_ref().ok().map(|a| a.caliper_rms),
        "subsystems": !m.spring_dampers.is_empty(),
        "stick_slip_cycles": cycles,
        "linings": linings,
        "slip_threshold": format!(
            "lining speed relative to the disc above {} of the disc's speed (at least {} m/s); sticking again below half of that",
            groan::results::slip::SLIP_THRESHOLD,
            groan::results::slip::SLIP_FLOOR
        ),
        "case": m.name,
        "nodes": m.assembly.node_count(),
        "refinement": c.brake_corner.as_ref().map(|g| serde_json::to_value(g.refinement).unwrap_or_default()),
        "ended": ended,
        "end_time_s": ex.state().time,
        "steps": ex.state().steps,
        "time_step_s": ex.state().dt,
        "integrator": integrator,
        "added_mass_fraction": scaling.as_ref().map_or(0.0, |s| s.added_fraction()),
        "energy_balance_error": worst,
        "friction_ratio_max": friction_max,
        "wall_time_s": wall,
        "steps_per_second": steps as f64 / wall.max(1e-9),
        "resumed": opts.resume.is_some(),
    });
    if let Some(l) = logger.take() {
        if let Err(e) = &result {
            l.send(Frame::Event { time: ex.state().time, text: format!("the solver stopped: {e}") });
        }
        if let Ok(a) = &analysis {
            if let Some(t) = a.first_slip_s {
                l.send(Frame::Event { time: t, text: format!("first slip of a lining at {t:.4} s") });
            }
            for st in &a.caliper_x.stages {
                let f = st.fundamental_hz.map_or(String::new(), |f| format!(", fundamental {f:.1} Hz"));
                let text =
                    format!("{} stage {:.3}-{:.3} s (caliper acceleration x){f}", st.kind.name(), st.start_s, st.end_s);
                l.send(Frame::Event { time: st.start_s, text });
            }
            l.send(Frame::Stages { a: a.stage_a.clone(), b: a.stage_b.clone() });
        }
        let (target, logged) = l.finish()?;
        let mesh_expected = logged.mesh_frames + mesh_dropped;
        match &target {
            Target::Save(p) => println!(
                "recording: {} ({} series rows, {} contact frames, {} of {} mesh frames; {} dropped while the logger was behind); open it with `rerun {}` (viewer: pip install rerun-sdk==0.36.3)",
                p.display(), logged.series_rows, logged.contact_frames, logged.mesh_frames, mesh_expected, mesh_dropped, p.display()
            ),
            _ => println!("recording streamed: {} mesh frames ({} dropped)", logged.mesh_frames, mesh_dropped),
        }
    }
    let summary_path = dir.join("summary.json");
    std::fs::write(&summary_path, serde_json::to_string_pretty(&summary)? + "\n")
        .with_context(|| format!("writing {}", summary_path.display()))?;
    let report = |how: &str| {
        println!(
            "{how} at t = {:.6} s after {} steps in {wall:.1} s ({:.0} steps/s); largest energy balance error {:.3}% of the external work",
            ex.state().time,
            ex.state().steps,
            steps as f64 / wall.max(1e-9),
            100.0 * worst
        );
        println!("series: {}; summary: {}", series_path.display(), summary_path.display());
    };
    match result {
        Ok(SpanEnd::Finished) => report("finished"),
        Ok(SpanEnd::Stopped) => report("stopped (Ctrl-C or SIGTERM)"),
        Err(e) => {
            report("diverged");
            return Err(e.into());
        }
    }
    Ok(())
}

/// The pre-run report of an explicit run.
fn report_explicit(
    m: &Model,
    case_path: &Path,
    ex: &Explicit,
    end: f64,
    setup: f64,
    scaling: Option<&groan::dynamics::mass_scaling::MassScaling>,
) {
    println!("case {} ({})", m.name, case_path.display());
    println!("  {} nodes, {} reduced dofs; set-up {setup:.1} s", m.assembly.node_count(), ex.disc.dofs());
    println!(
        "  stable step {:.3e} s, step used {:.3e} s: {:.0} steps to {end} s",
        ex.stable_dt,
        ex.state.dt,
        end / ex.state.dt
    );
    if let Some(cap) = m.solver.time_step {
        if cap > 0.9 * ex.stable_dt {
            println!(
                "  note: solver.time_step = {cap:.3e} s exceeds 0.9 of the stable step; the run uses {:.3e} s (set solver.mass_scaling_time_step to reach a longer step)",
                ex.state.dt
            );
        }
    }
    if let Some(s) = scaling {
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
        match groan::dynamics::mass_scaling::modal_shift(m, s, 12, 500.0) {
            Ok(shift) => {
                for (a, b) in shift.iter().filter(|(a, _)| *a > 1.0) {
                    println!("    mode {a:.2} Hz -> {b:.2} Hz ({:+.3}%)", 100.0 * (b / a - 1.0));
                }
            }
            Err(e) => println!("    the modes below 500 Hz could not be compared: {e}"),
        }
    }
}

/// The pre-run report of an implicit run.
fn report_implicit(m: &Model, case_path: &Path, im: &Implicit, end: f64, setup: f64) {
    println!("case {} ({})", m.name, case_path.display());
    println!("  {} nodes, {} reduced dofs; set-up {setup:.1} s", m.assembly.node_count(), im.state.q.len());
    println!(
        "  implicit HHT-alpha {:.4}, step {:.3e} s: {:.0} steps to {end} s; period error {:.2}% at 500 Hz",
        im.alpha,
        im.state.dt,
        end / im.state.dt,
        100.0 * groan::dynamics::implicit::period_error(im.alpha, im.state.dt, 500.0)
    );
    if m.solver.damping.bulk_viscosity > 0.0 {
        println!("  note: bulk viscosity is the explicit method's; the implicit run damps by HHT-alpha instead");
    }
}

/// The contact pairs' slave nodes, once: pair, node, position, tributary area.
fn write_contact_nodes(m: &Model, disc: &Discretised, areas: &[Vec<f64>], path: &Path) -> Result<()> {
    let mut text = String::from("pair,node,x [m],y [m],z [m],area [m^2]\n");
    for (k, c) in m.contacts.iter().enumerate() {
        for (n, a) in disc.contact_nodes(k).into_iter().zip(&areas[k]) {
            let x = groan::model::node_position(&m.assembly, n);
            text.push_str(&format!("{},{},{:.9e},{:.9e},{:.9e},{a:.6e}\n", csv_cell(&c.name), n + 1, x.x, x.y, x.z));
        }
    }
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// The recording's logger thread and the sending end of its channel. Dropping it (an
/// early return on an error) closes the channel and waits for the logger, so that the
/// recording is complete however the run ends.
struct Logger {
    target: Target,
    tx: Option<crossbeam_channel::Sender<Frame>>,
    handle: Option<std::thread::JoinHandle<Result<rerun_run::Logged, groan::output::OutputError>>>,
}

impl Logger {
    fn start(target: Target, rec: rerun::RecordingStream, layout: RunLayout) -> Logger {
        let (tx, rx) = crossbeam_channel::bounded::<Frame>(256);
        Logger { target, tx: Some(tx), handle: Some(rerun_run::spawn_logger(rec, layout, rx)) }
    }

    /// Sends a frame, waiting while the channel is full.
    fn send(&self, f: Frame) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(f);
        }
    }

    /// Sends a frame if there is room; false if it was dropped.
    fn offer(&self, f: Frame) -> bool {
        self.tx.as_ref().is_some_and(|tx| !matches!(tx.try_send(f), Err(crossbeam_channel::TrySendError::Full(_))))
    }

    /// Closes the channel and waits for the logger.
    fn finish(mut self) -> Result<(Target, rerun_run::Logged)> {
        self.tx.take();
        let handle = self.handle.take().context("the logger was already finished")?;
        let logged = handle.join().map_err(|_| anyhow::anyhow!("the recording's logger thread panicked"))??;
        Ok((self.target.clone(), logged))
    }
}

impl Drop for Logger {
    fn drop(&mut self) {
        self.tx.take();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// What the recording draws of a run: its series' columns, the parts' skins, the linings'
/// contact maps, and the properties that explain the recording.
fn run_layout(
    m: &Model,
    case_path: &Path,
    recorder: &SeriesRecorder,
    dt: f64,
    end: f64,
    to: &SharedRecording,
) -> Result<RunLayout> {
    let asm = &m.assembly;
    let parts = asm
        .names
        .iter()
        .zip(&asm.parts)
        .zip(&asm.node_offsets)
        .map(|((name, part), &first)| (name.clone(), groan::output::rerun_mesh::Skin::of(part), first))
        .collect();
    let contacts = recorder
        .lining_maps(m)
        .into_iter()
        .map(|(pair, points)| ContactMap {
            entity: m.contacts[pair].name.strip_prefix("disc_").unwrap_or(&m.contacts[pair].name).to_string(),
            pair,
            points,
        })
        .collect();
    let case_text = std::fs::read_to_string(case_path).with_context(|| format!("reading {}", case_path.display()))?;
    let solver = format!(
        "method {:?}, time step {dt:e} s, HHT alpha {}, end {end} s, {} nodes, output {} Hz, mesh frames {} Hz, deformation scale {}",
        m.solver.method,
        m.solver.hht_alpha(),
        asm.node_count(),
        m.output.history_rate,
        m.output.mesh_rate,
        m.output.deformation_scale
    );
    Ok(RunLayout {
        title: format!("{} run", m.name),
        prefix: to.prefix.clone(),
        live: !matches!(to.target, Target::Save(_)),
        rate: m.output.history_rate,
        end_time: end,
        columns: recorder.columns().iter().map(|c| (c.name.clone(), c.unit.to_string())).collect(),
        parts,
        contacts,
        properties: vec![
            ("case".into(), case_text),
            ("case_file".into(), case_path.display().to_string()),
            ("version".into(), groan::output::version()),
            ("solver".into(), solver),
        ],
    })
}

/// What a checkpoint keeps of how the run was set up (a resumed run is set up the same).
#[derive(Clone, serde::Serialize, serde::Deserialize)]
struct Setup {
    case: PathBuf,
    /// The case's step, or the one the run was given, s.
    time_step: Option<f64>,
    /// The mesh density the run was given instead of the case's.
    refinement: Option<RefinementLevel>,
    /// Simulated time between checkpoints, s (checkpoints written before it was kept
    /// load with the default).
    #[serde(default = "default_checkpoint_interval")]
    checkpoint_interval: f64,
}

fn default_checkpoint_interval() -> f64 {
    DEFAULT_CHECKPOINT_INTERVAL
}

/// What a checkpoint takes from the run besides the integrator.
struct RunParts<'a> {
    setup: &'a Setup,
    recorder: &'a SeriesRecorder,
    trackers: &'a [SlipTracker],
    worst: f64,
}

/// Flushes the output files and writes the checkpoint next to them (through a temporary
/// file, so that a stop while writing leaves the previous one).
fn write_checkpoint(
    path: &Path,
    ex: &dyn Stepper,
    run: RunParts,
    series: &mut std::io::BufWriter<std::fs::File>,
    states: &mut std::io::BufWriter<std::fs::File>,
) -> Result<()> {
    series.flush()?;
    states.flush()?;
    let RunParts { setup, recorder, trackers, worst } = run;
    let integrator = ex.checkpoint();
    let cp = Checkpoint {
        setup: setup.clone(),
        integrator,
        recorder: recorder.state(),
        trackers: trackers.to_vec(),
        worst_balance_error: worst,
        series_bytes: series.get_mut().stream_position()?,
        states_bytes: states.get_mut().stream_position()?,
    };
    let tmp = path.with_extension("json.partial");
    std::fs::write(&tmp, serde_json::to_vec(&cp)?).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Opens an output file to continue it, cut back to `len` bytes (what a checkpoint saw).
fn reopen(path: &Path, len: u64) -> Result<std::io::BufWriter<std::fs::File>> {
    let f =
        std::fs::OpenOptions::new().write(true).open(path).with_context(|| format!("opening {}", path.display()))?;
    f.set_len(len).with_context(|| format!("cutting {} back to the checkpoint", path.display()))?;
    let mut f = f;
    f.seek(std::io::SeekFrom::End(0))?;
    Ok(std::io::BufWriter::new(f))
}

/// A CSV cell: quoted when it holds a comma or a quote.
fn csv_cell(s: &str) -> String {
    if s.contains(',') || s.contains('"') {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Reads a checkpoint, refusing one of another format with what to do.
fn read_checkpoint(text: &str) -> Result<Checkpoint> {
    let value: serde_json::Value = serde_json::from_str(text)?;
    let format = value.get("integrator").and_then(|i| i.get("format")).and_then(|f| f.as_u64());
    if format != Some(groan::dynamics::state::CHECKPOINT_FORMAT as u64) {
        anyhow::bail!(
            "the checkpoint is of format {} and this groan ({}) reads format {}: it was written by another version of groan; resume it with that version, or run the case again",
            format.map_or("1 (before groan kept a format number)".to_string(), |f| f.to_string()),
            env!("CARGO_PKG_VERSION"),
            groan::dynamics::state::CHECKPOINT_FORMAT
        );
    }
    // from the text, not the parsed value: f64s must round-trip to the bit
    Ok(serde_json::from_str(text)?)
}
