//! The integrator of a run, built on the model as its solver.method says (explicit with
//! the case's mass scaling, if it asks for it, implicit HHT-alpha, or the reduced path),
//! the warning of a step longer than the case's converged step, and the pre-run
//! report printed while it is set up: the model's size, the step and its count, the mass
//! scaling and what it shifts, each contact pair's slave nodes.

use anyhow::{Context, Result};
use groan::case::Method;
use groan::dynamics::explicit::Explicit;
use groan::dynamics::implicit::Implicit;
use groan::dynamics::mass_scaling::MassScaling;
use groan::dynamics::run::Stepper;
use groan::model::Model;
use groan::reduced::transient::ReducedTransient;
use std::path::Path;

/// Builds the integrator of `m` for a run to `end` (s) and prints its report; with the
/// mass scaling an explicit run uses.
pub fn build(
    m: &Model,
    case_path: &Path,
    end: f64,
    cache: Option<&Path>,
) -> Result<(Box<dyn Stepper>, Option<MassScaling>)> {
    let scaling = match m.solver.method {
        Method::Explicit => m.solver.mass_scaling_time_step.map(|dt| groan::dynamics::mass_scaling::plan(m, dt)),
        Method::Implicit | Method::Reduced => None,
    };
    if let Some(w) = step_warning(&m.solver) {
        eprintln!("{w}");
    }
    let t0 = std::time::Instant::now();
    let ex: Box<dyn Stepper> = match m.solver.method {
        Method::Explicit => {
            let ex = Explicit::new_scaled(m, m.solver.time_step, scaling.as_ref())?;
            report_explicit(m, case_path, &ex, end, t0.elapsed().as_secs_f64(), scaling.as_ref());
            Box::new(ex)
        }
        Method::Implicit => {
            // the case's validation makes the implicit method's step required
            let dt = m.solver.time_step.context("the implicit method needs solver.time_step")?;
            let im = Implicit::new(m, dt, m.solver.hht_alpha())?;
            report_implicit(m, case_path, &im, end, t0.elapsed().as_secs_f64());
            Box::new(im)
        }
        Method::Reduced => {
            let dt = m.solver.time_step.context("the reduced method needs solver.time_step")?;
            let folder = cache.map(Path::to_path_buf).or_else(groan::reduced::cache::default_folder);
            let (it, used) = ReducedTransient::new(m, dt, &m.solver.reduction, folder.as_deref())?;
            let f = it.reduced.frequencies_hz();
            println!("case {} ({})", m.name, case_path.display());
            println!(
                "  {} nodes, {} reduced dofs; set-up {:.1} s",
                m.assembly.node_count(),
                it.state.q.len(),
                t0.elapsed().as_secs_f64()
            );
            println!(
                "  reduced: {} modes below {} Hz (highest {:.1} Hz, {} mass), step {:.3e} s: {:.0} steps to {end} s; modes {}",
                it.reduced.modes(),
                it.reduced.cutoff_hz,
                f.last().copied().unwrap_or(0.0),
                m.solver.reduction.mass.name(),
                dt,
                end / dt,
                groan::reduced::cache::describe(&used)
            );
            Box::new(it)
        }
    };
    for (k, c) in m.contacts.iter().enumerate() {
        let d = ex.discretised();
        let tied = groan::contact::tie::describe_tied(&d.ties, k);
        println!("  contact {}: {} slave nodes{tied}", c.name, d.contact_nodes(k).len());
    }
    Ok((ex, scaling))
}

/// The pre-run report of an explicit run.
fn report_explicit(m: &Model, case_path: &Path, ex: &Explicit, end: f64, setup: f64, scaling: Option<&MassScaling>) {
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
    if im.contact.settings != groan::contact::settings::ContactSettings::default() {
        println!("  contact settings: {:?}", im.contact.settings);
    }
}

/// The warning of an implicit or reduced run whose step is longer than the case's
/// converged step (`solver.converged_time_step`), naming both.
pub fn step_warning(s: &groan::case::Solver) -> Option<String> {
    let (Some(dt), Some(converged)) = (s.time_step, s.converged_time_step) else { return None };
    (s.method != Method::Explicit && dt > converged * (1.0 + 1e-9)).then(|| {
        format!(
            "warning: the time step {dt:.3e} s is longer than this case's converged step {converged:.3e} s \
             (solver.converged_time_step; README, \"The step a run needs\"): what this run gives after \
             breakaway belongs to its step; run at {converged:.3e} s or shorter to compare with the case's figures"
        )
    })
}
