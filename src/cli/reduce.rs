//! `groan reduce`: the reduced-order model of a case (its modes below the cutoff, built
//! as a run of the reduced path builds it), and with `--verify` its modes with the
//! contact stuck and open against the full model's.

use anyhow::Result;
use groan::case::overrides::{Override, Setting};
use groan::discrete::Discretised;
use groan::fem::element::Formulation;
use groan::fem::system::ContactState;
use groan::mesh::brake::RefinementLevel;
use groan::model::Model;
use groan::reduced::{stuck_rows, Reduced, ReductionSettings};
use std::path::Path;

/// What `groan reduce` was asked.
pub struct ReduceOptions {
    pub cutoff_hz: f64,
    pub refinement: Option<RefinementLevel>,
    /// Compare the modes up to this frequency (Hz) with the full model's.
    pub verify_hz: Option<f64>,
    /// The cache folder instead of the user's.
    pub cache: Option<std::path::PathBuf>,
}

/// Builds and reports the reduction of `case_path`.
pub fn reduce(case_path: &Path, opts: ReduceOptions) -> Result<()> {
    let overrides: Vec<Override> = opts
        .refinement
        .map(|r| Override::new(Setting::Refinement(r), format!("--refinement {r:?}").to_lowercase()))
        .into_iter()
        .collect();
    let case = groan::case::load_with(case_path, &overrides)?;
    let model = Model::build(&case)?;
    let started = std::time::Instant::now();
    let mut disc = Discretised::build(&model, None)?;
    let built = started.elapsed().as_secs_f64();
    let folder = opts.cache.clone().or_else(groan::reduced::cache::default_folder);
    // the consistent mass, as `groan modes` has on the full model
    let settings = ReductionSettings { cutoff_hz: opts.cutoff_hz, ..ReductionSettings::default() };
    let file = folder.map(|f| groan::reduced::cache::file_in(&f, &case.case.name, &disc, &settings));
    let (red, used) = Reduced::build_cached(&disc, &settings, file.as_deref())?;
    let f = red.frequencies_hz();
    println!(
        "case {} ({}): {} free dofs; discretised in {built:.1} s",
        case.case.name,
        case_path.display(),
        disc.free.len()
    );
    println!(
        "  {} modes below {} Hz (highest {:.1} Hz; {} rigid), in {:.1} s",
        red.modes(),
        opts.cutoff_hz,
        f.last().copied().unwrap_or(0.0),
        f.iter().filter(|&&x| x < 1.0).count(),
        started.elapsed().as_secs_f64() - built
    );
    println!("  modes {}", groan::reduced::cache::describe(&used));
    // the case's damping on the kept modes: each mode's own share
    let b1 = model.solver.damping.bulk_viscosity;
    let bulk = (b1 > 0.0).then(|| groan::dynamics::bulk_viscosity::BulkViscosity::new(&model, b1, None));
    let apply = |v: &[f64], f: &mut [f64]| {
        if let Some(b) = &bulk {
            b.add_forces(v, f)
        }
    };
    let c = red.modal_damping(&disc, bulk.as_ref().map(|_| &apply as &dyn Fn(&[f64], &mut [f64])));
    let zeta: Vec<String> = f
        .iter()
        .enumerate()
        .filter(|&(_, &hz)| hz >= 1.0)
        .take(8)
        .map(|(k, &hz)| format!("{hz:.1} Hz {:.3}%", 100.0 * c[(k, k)] / (2.0 * red.eigenvalues[k].sqrt())))
        .collect();
    println!(
        "  the case's damping (dampers, Rayleigh, bulk viscosity {b1}) as a fraction of critical: {}",
        zeta.join(", ")
    );
    let Some(top) = opts.verify_hz else { return Ok(()) };
    use groan::statics::StaticSettings;
    verify_statics(&model, &disc, &red, &StaticSettings::default(), "the disc as meshed")?;
    let end = model.solver.end_time;
    let angle = model.prescribed_spin_angle(end);
    if angle != 0.0 {
        let turned = StaticSettings { spin_angle: angle, ..StaticSettings::default() };
        verify_statics(
            &model,
            &disc,
            &red,
            &turned,
            &format!("the disc turned {angle:.4} rad (the run's end, {end} s)"),
        )?;
    }
    let rows = stuck_rows(&mut disc);
    let t0 = std::time::Instant::now();
    let stuck = red.constrained_frequencies(&disc, &rows)?;
    let reduced_s = t0.elapsed().as_secs_f64();
    let count = stuck.iter().filter(|&&x| x <= top).count().max(1);
    let t1 = std::time::Instant::now();
    let full = groan::modal::problem::model_modes_with(&model, count, Formulation::Condensed, ContactState::Stuck)?;
    println!(
        "  contact stuck ({} constraint rows): reduced {reduced_s:.1} s, full {:.1} s",
        rows.len(),
        t1.elapsed().as_secs_f64()
    );
    let mut worst = 0.0f64;
    for (r, s) in full.iter().zip(&stuck) {
        if r.frequency_hz < 1.0 {
            continue;
        }
        let d = s / r.frequency_hz - 1.0;
        worst = worst.max(d.abs());
        println!(
            "    mode {:>3}: full {:>9.3} Hz, reduced {:>9.3} Hz ({:+.4}%), {}",
            r.index,
            r.frequency_hz,
            s,
            100.0 * d,
            r.dominant
        );
    }
    println!("  largest difference with the contact stuck, 1 Hz to {top} Hz: {:.4}%", 100.0 * worst);
    let open_count = f.iter().filter(|&&x| x <= top).count().max(1);
    let full_open =
        groan::modal::problem::model_modes_with(&model, open_count, Formulation::Condensed, ContactState::Open)?;
    let worst_open = full_open
        .iter()
        .zip(&f)
        .filter(|(r, _)| r.frequency_hz >= 1.0)
        .map(|(r, s)| (s / r.frequency_hz - 1.0).abs())
        .fold(0.0, f64::max);
    println!(
        "  largest difference with the contact open, 1 Hz to {top} Hz ({open_count} modes): {:.4}%",
        100.0 * worst_open
    );
    Ok(())
}

/// The stuck brake's static solution through the reduction against the full model's:
/// each pair's normal force and the rms difference of its nodes' pressures, with the
/// disc where `settings` turns it (`at` says where).
fn verify_statics(
    model: &Model,
    disc: &Discretised,
    red: &Reduced,
    settings: &groan::statics::StaticSettings,
    at: &str,
) -> Result<()> {
    use groan::statics::StuckBrake;
    let t0 = std::time::Instant::now();
    let full = match StuckBrake::solve_with(model, disc, settings) {
        Ok(f) => f,
        Err(e) => {
            println!("  statics: no static solution of the full model ({e}); not compared");
            return Ok(());
        }
    };
    let t1 = std::time::Instant::now();
    let reduced = StuckBrake::solve_reduced(model, disc, red, settings)?;
    println!(
        "  static solution, loads at their peak, {at}: full {:.1} s, reduced {:.1} s",
        (t1 - t0).as_secs_f64(),
        t1.elapsed().as_secs_f64()
    );
    for (f, r) in full.pairs.iter().zip(&reduced.pairs) {
        if f.normal_force_n.abs() < 1e-9 && r.normal_force_n.abs() < 1e-9 {
            continue;
        }
        let pressure = |p: &groan::statics::PairLoad| -> std::collections::HashMap<usize, f64> {
            p.node_forces.iter().map(|&(n, f, a)| (n, f / a)).collect()
        };
        let (pf, pr) = (pressure(f), pressure(r));
        let nodes: std::collections::BTreeSet<usize> = pf.keys().chain(pr.keys()).copied().collect();
        let rms = |v: &mut dyn Iterator<Item = f64>| {
            let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
            (s / n.max(1) as f64).sqrt()
        };
        let get = |m: &std::collections::HashMap<usize, f64>, n: &usize| m.get(n).copied().unwrap_or(0.0);
        let diff = rms(&mut nodes.iter().map(|n| get(&pr, n) - get(&pf, n)));
        let scale = rms(&mut nodes.iter().map(|n| get(&pf, n)));
        println!(
            "    {}: normal force full {:.3} N, reduced {:.3} N (relative difference {:+.1e}); pressing nodes {} / {}; node pressures differ by {:.1e} rms of the full's rms",
            f.name,
            f.normal_force_n,
            r.normal_force_n,
            r.normal_force_n / f.normal_force_n - 1.0,
            f.pressing_nodes,
            r.pressing_nodes,
            diff / scale.max(1e-300)
        );
    }
    Ok(())
}
