//! The end of a run: the stages of the caliper acceleration found in its series as
//! written (a resumed run's whole series), DIR/summary.json, the recording's last events
//! (the solver's stop, the first slip, the stages) and what the run prints as it ends.

use super::prepare::Prepared;
use super::recording::Logger;
use super::solver::Produced;
use anyhow::{Context, Result};
use groan::case::Method;
use groan::dynamics::mass_scaling::MassScaling;
use groan::dynamics::run::{SpanEnd, Stepper};
use groan::output::rerun_run::Target;
use groan::results::frames::Frame;
use groan::results::run_analysis::{lining_slips, RunAnalysis};
use groan::results::series::SeriesRecorder;

/// A run that has ended, its records written.
pub struct Ended<'a> {
    pub run: &'a Prepared,
    pub ex: &'a dyn Stepper,
    pub recorder: &'a SeriesRecorder,
    pub produced: Produced,
    pub scaling: Option<&'a MassScaling>,
    pub resumed: bool,
}

/// Analyses the series, writes summary.json, finishes the recording and reports; the
/// solver's error if it diverged.
pub fn finish(end: Ended, logger: Option<Logger>) -> Result<()> {
    let Ended { run, ex, recorder, produced, scaling, resumed } = end;
    let m = &run.model;
    let Produced { result, worst, steps_before, started, mesh_dropped } = produced;
    let wall = started.elapsed().as_secs_f64();
    let steps = ex.state().steps - steps_before;
    let series_path = run.dir.join("series.csv");
    let ended = match &result {
        Ok(SpanEnd::Finished) => "finished",
        Ok(SpanEnd::Stopped) => "stopped",
        Err(_) => "diverged",
    };
    // the linings' slip and the stages of the caliper acceleration, from the series as
    // written (a resumed run's whole series)
    let record = groan::records::read_csv(&series_path);
    let slips = record.as_ref().map_or(Vec::new(), |r| lining_slips(r, f64::NEG_INFINITY, f64::INFINITY));
    let mut linings = serde_json::Map::new();
    for l in &slips {
        linings.insert(
            l.lining.clone(),
            serde_json::json!({
                "first_slip_time_s": l.slip.first_slip,
                "first_excursion_time_s": l.first_excursion,
                "stick_slip_cycles": l.slip.cycles,
            }),
        );
    }
    let first_slip = slips.iter().filter_map(|l| l.slip.first_slip).reduce(f64::min);
    let first_excursion = slips.iter().filter_map(|l| l.first_excursion).reduce(f64::min);
    let cycles = slips.iter().map(|l| l.slip.cycles).max().unwrap_or(0);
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
        Method::Reduced => serde_json::json!({
            "method": "reduced: modes propagated exactly, residual flexibility, velocity-level contact",
            "cutoff_hz": m.solver.reduction.cutoff_hz,
            "mass": m.solver.reduction.mass.name(),
        }),
    };
    // the friction ratio columns (lining and single node), for their (unfiltered) maxima
    let raw = recorder.raw_maxima();
    let friction_max: serde_json::Map<String, serde_json::Value> = recorder
        .columns()
        .iter()
        .enumerate()
        .filter(|(_, c)| c.name.ends_with(" friction ratio"))
        .map(|(i, c)| (c.name.trim_end_matches(" friction ratio").to_string(), serde_json::json!(raw[i])))
        .collect();
    let analysis = record
        .as_ref()
        .map_err(|e| anyhow::anyhow!("{e}"))
        .and_then(|r| Ok(groan::results::run_analysis::analyze_run(r)?));
    let (stages, stages_note) = match &analysis {
        Ok(a) => (serde_json::to_value(&a.caliper_x.stages)?, a.caliper_x.stages_error.clone()),
        Err(e) => (serde_json::json!([]), Some(format!("{e:#}"))),
    };
    let mut summary = serde_json::json!({
        "first_slip_time_s": first_slip,
        "first_excursion_time_s": first_excursion,
        "stages": stages,
        "stages_channel": groan::results::run_analysis::CALIPER_ACCELERATION[0],
        "stages_note": stages_note,
        "caliper_acceleration_rms_m_s2": analysis.as_ref().ok().map(|a| a.caliper_rms),
        "subsystems": !m.spring_dampers.is_empty(),
        "stick_slip_cycles": cycles,
        "linings": linings,
        "slip_threshold": format!(
            "lining speed relative to the disc above {} of the disc's speed (at least {} m/s), both smoothed by the Gaussian of gain 1/2 at {} Hz; sticking again below half of that (first_excursion_time_s: the same threshold unfiltered)",
            groan::results::slip::SLIP_THRESHOLD,
            groan::results::slip::SLIP_FLOOR,
            groan::results::slip::SLIP_BAND_HZ
        ),
        "case": m.name,
        "nodes": m.assembly.node_count(),
        "refinement": run.case.brake_corner.as_ref().map(|g| serde_json::to_value(g.refinement).unwrap_or_default()),
        "ended": ended,
        "end_time_s": ex.state().time,
        "steps": ex.state().steps,
        "time_step_s": ex.state().dt,
        // the case's converged step, s, and whether this run's step was longer (it warned)
        "converged_time_step_s": m.solver.converged_time_step,
        "step_warning": super::stepper::step_warning(&m.solver),
        "integrator": integrator,
        "added_mass_fraction": scaling.map_or(0.0, |s| s.added_fraction()),
        "energy_balance_error": worst,
        "friction_ratio_max": friction_max,
        "wall_time_s": wall,
        "steps_per_second": steps as f64 / wall.max(1e-9),
        "resumed": resumed,
        // the case values given with --set, instead of the file's
        "case_values_set": run.values_set.iter().map(|(k, v)| (k.clone(), serde_json::json!(v))).collect::<serde_json::Map<_, _>>(),
        // each contact pair's friction memory tau, s (0: the law acts instantaneously)
        "friction_memory_s": m.contacts.iter().map(|c| (c.name.clone(), serde_json::json!(c.friction_memory))).collect::<serde_json::Map<_, _>>(),
    });
    {
        // the contact's dissipation, and the share of it the normal forces took (named
        // apart by the reduced path; zero on the others)
        let e = ex.state().energies;
        summary["contact_dissipation_j"] = e.friction.into();
        summary["impact_dissipation_j"] = e.impact.into();
    }
    let profile = ex.profile();
    if !profile.is_empty() {
        // where a timed integrator's wall time went, over this span
        summary["step_profile"] = profile.into_iter().map(|(k, v)| (k.to_string(), serde_json::json!(v))).collect();
    }
    let counted = ex.unsolved_contact();
    if let Some((ratio, bound)) = counted.and_then(|u| u.weakening_ratio.zip(u.weakening_bound)) {
        summary["contact_weakening_ratio"] = ratio.into();
        summary["contact_weakening_bound"] = bound.into();
    }
    let unsolved = counted.filter(|u| u.steps > 0);
    if let Some(u) = unsolved {
        summary["unsolved_contact_steps"] = u.steps.into();
        summary["unsolved_contact_largest_residual_m"] = u.largest_residual.into();
    }
    let disc = ex.discretised();
    let ties = recorder.ties();
    if !disc.ties.is_empty() {
        // the penalty pairs' nodes tied into the stiffness: how many, and whether they held
        let count = |k: usize| disc.ties.iter().filter(|t| t.pair == k).count();
        let node = |n: usize| disc.locate_node(n).to_string();
        summary["tied_nodes"] = m
            .contacts
            .iter()
            .enumerate()
            .filter(|&(k, _)| count(k) > 0)
            .map(|(k, c)| (c.name.clone(), serde_json::json!(count(k))))
            .collect::<serde_json::Map<_, _>>()
            .into();
        summary["ties_held"] = ties.held().into();
        summary["tie_largest_friction_ratio"] = ties.largest_ratio.into();
        summary["tie_largest_friction_ratio_at"] =
            ties.ratio_at.map(|(t, n)| serde_json::json!({ "time_s": t, "node": node(n) })).into();
        summary["tie_largest_pull_n"] = ties.largest_pull.into();
        summary["tie_first_failure"] =
            ties.first_failure.map(|(t, n)| serde_json::json!({ "time_s": t, "node": node(n) })).into();
        summary["tie_last_failure"] =
            ties.last_failure.map(|(t, n)| serde_json::json!({ "time_s": t, "node": node(n) })).into();
    }
    if m.solver.contact != groan::contact::settings::ContactSettings::default() {
        // a run with other contact settings says so, with what the stick correction took
        let e = ex.state().energies;
        summary["contact_settings"] = serde_json::to_value(m.solver.contact)?;
        summary["numerical_dissipation_j"] = e.numerical.into();
        summary["stick_correction_energy_j"] = e.stick_correction.into();
    }
    if let Some(l) = logger {
        let error = result.as_ref().err().map(|e| (ex.state().time, e.to_string()));
        finish_recording(l, error, first_slip, analysis.as_ref().ok(), mesh_dropped)?;
    }
    let summary_path = run.dir.join("summary.json");
    std::fs::write(&summary_path, serde_json::to_string_pretty(&summary)? + "\n")
        .with_context(|| format!("writing {}", summary_path.display()))?;
    // the figures, from the series as written; a run that drew none still has its results
    let figures = record.as_ref().ok().map(|r| {
        let figs = groan::output::figures::run::run_figures(r, analysis.as_ref().ok());
        let dir = run.dir.join("figures");
        (dir.clone(), groan::output::figures::write_all(&figs, &dir))
    });
    let report = |how: &str| {
        println!(
            "{how} at t = {:.6} s after {} steps in {wall:.1} s ({:.0} steps/s); largest energy balance error {:.3}% of the external work",
            ex.state().time,
            ex.state().steps,
            steps as f64 / wall.max(1e-9),
            100.0 * worst
        );
        println!("series: {}; summary: {}", series_path.display(), summary_path.display());
        match &figures {
            Some((dir, Ok(w))) => println!("figures: {} SVG and {} PNG in {}", w.svg.len(), w.png.len(), dir.display()),
            Some((dir, Err(e))) => eprintln!("warning: no figures in {}: {e}", dir.display()),
            None => {}
        }
        if let Some((t, n)) = ties.first_failure {
            eprintln!(
                "warning: a tied penalty node stopped holding at t = {t:.6} s ({}; largest pull {:.3e} N, largest \
                 face force {:.2} of mu_s times the normal force): from there the ties are not the contact they \
                 stand for; drop tie_touching from that pair to have those nodes in the contact problem",
                ex.discretised().locate_node(n),
                ties.largest_pull,
                ties.largest_ratio
            );
        }
        if let Some(u) = unsolved {
            eprintln!(
                "warning: in {} of {} steps the friction problem stopped above the solver's tolerance \
                 (largest residual {:.2e} m against {:.0e} m): those steps' stick and slip are not a solution.{}{}",
                u.steps,
                steps,
                u.largest_residual,
                u.tolerance,
                u.weakening_ratio.map_or(String::new(), |r| format!(
                    " The largest weakening ratio of a step's sliding nodes was {r:.2}"
                )),
                if u.weakening_ratio.is_some_and(|r| r > 1.0) {
                    " (above 1: the friction law weakens faster with a node's slip over the step than the node \
                     stiffens against it, so a step's problem can have more than one solution; on the reduced \
                     path the contact nodes carry no mass of their own and the ratio grows as the step shrinks; \
                     BENCHMARKS.md, \"The weakening ratio\")"
                } else {
                    ""
                }
            );
        }
    };
    match result {
        Ok(SpanEnd::Finished) => report("finished"),
        Ok(SpanEnd::Stopped) => {
            report("stopped (Ctrl-C or SIGTERM)");
            return Err(crate::cli::exit::Interrupted::run(ex.state().time, &run.dir).into());
        }
        Err(e) => {
            report("diverged");
            return Err(e.into());
        }
    }
    Ok(())
}

/// Sends the recording its last events (the solver's error at its time, the first slip of
/// a lining, and the stages and their excerpts when the series could be analysed: a rig
/// without the caliper's accelerometer has no stages, but its first slip), waits for the
/// logger and says what it logged.
fn finish_recording(
    l: Logger,
    error: Option<(f64, String)>,
    first_slip: Option<f64>,
    analysis: Option<&RunAnalysis>,
    mesh_dropped: usize,
) -> Result<()> {
    if let Some((time, e)) = error {
        l.send(Frame::Event { time, text: format!("the solver stopped: {e}") });
    }
    if let Some(t) = first_slip {
        l.send(Frame::Event { time: t, text: format!("first slip of a lining at {t:.4} s") });
    }
    if let Some(a) = analysis {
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
    Ok(())
}
