//! `groan modes`: the lowest modes of a case, one part of it, or an .inp model.

use super::{create_parent, load_model, ContactArg};
use anyhow::{Context, Result};
use groan::mesh::inp;
use groan::model::Target;
use std::path::Path;

#[derive(serde::Serialize)]
struct ModeJson {
    index: usize,
    frequency_hz: f64,
    dominant: String,
}

/// How the modes are computed and shown.
pub struct ModesOptions {
    pub condensed: bool,
    pub json: bool,
    pub contact: ContactArg,
    pub allow_rigid: bool,
}

/// Solves and reports the modes of `input`.
pub fn modes(
    input: &Path,
    count: Option<usize>,
    part: Option<&str>,
    save: Option<&Path>,
    opts: ModesOptions,
) -> Result<()> {
    let ModesOptions { condensed, json, contact, allow_rigid } = opts;
    use groan::fem::element::Formulation;
    use groan::modal::problem;
    let formulation = if condensed { Formulation::Condensed } else { Formulation::Full };
    let is_inp = input.extension().is_some_and(|e| e.eq_ignore_ascii_case("inp"));
    let started = std::time::Instant::now();
    // whether the model holds itself: then a rigid-body mode means a part lacks a constraint
    let mut fixed_model;
    let (label, reports, asm) = if is_inp {
        if part.is_some() {
            anyhow::bail!("--part applies to case files; an .inp model is solved whole");
        }
        let m = inp::read_model(input)?;
        for w in m.warnings.iter().filter(|w| !["HEADING", "STEP", "END STEP"].contains(&w.keyword.as_str())) {
            eprintln!(
                "warning: {}:{}: *{} skipped (it does not change the frequencies)",
                input.display(),
                w.line,
                w.keyword
            );
        }
        let n = count.or(m.frequency_count).unwrap_or(10);
        fixed_model = !m.fixed.is_empty();
        let r = problem::inp_modes(&m, n, formulation).with_context(|| format!("{}", input.display()))?;
        let mesh = m.mesh.part(None, input)?;
        (input.display().to_string(), r, groan::mesh::Assembly::new(vec![("model".to_string(), mesh)]))
    } else {
        let (_, m) = load_model(input)?;
        let n = count.unwrap_or(10);
        fixed_model = !m.boundaries.is_empty()
            || m.reference_points.iter().any(|r| r.free.iter().any(|f| !f))
            || !m.motions.is_empty();
        match part {
            Some(p) => {
                let pi = m.assembly.part_index(p).ok_or_else(|| {
                    anyhow::anyhow!("{}: no part '{p}' (parts: {})", input.display(), m.assembly.names.join(", "))
                })?;
                let r = problem::part_modes(&m, pi, n, formulation)?;
                let (lo, hi) =
                    (m.assembly.node_offsets[pi], m.assembly.node_offsets[pi] + m.assembly.parts[pi].nodes.len());
                fixed_model = m
                    .boundaries
                    .iter()
                    .any(|b| matches!(&b.target, Target::Nodes(ns) if ns.iter().any(|&x| x >= lo && x < hi)));
                let one = groan::mesh::Assembly::new(vec![(p.to_string(), m.assembly.parts[pi].clone())]);
                (format!("part {p} of {}", m.name), r, one)
            }
            None => {
                use groan::fem::system::ContactState;
                let (state, what) = match contact {
                    ContactArg::Stuck => (ContactState::Stuck, "contact closed and stuck"),
                    ContactArg::Open => (ContactState::Open, "contact open"),
                };
                // open contact lets the pads float by design
                fixed_model &= matches!(contact, ContactArg::Stuck);
                let r = problem::model_modes_with(&m, n, formulation, state)?;
                (format!("{} ({what})", m.name), r, m.assembly.clone())
            }
        }
    };
    if fixed_model && !allow_rigid {
        if let Some(r) = reports.iter().find(|r| r.frequency_hz == 0.0) {
            anyhow::bail!(
                "{}: mode {} is a rigid-body mode of {}, though the model fixes other dofs: that part lacks a constraint (a tie, coupling or boundary); pass --allow-rigid to list such modes anyway",
                input.display(),
                r.index,
                r.dominant
            );
        }
    }
    if let Some(f) = save {
        create_parent(f)?;
        let mut props = vec![("version".to_string(), groan::output::version())];
        if let Ok(text) = std::fs::read_to_string(input) {
            props.push((if is_inp { "inp" } else { "case" }.to_string(), text));
        }
        props.push(("case_file".into(), input.display().to_string()));
        props.push((
            "modes".into(),
            format!("{} modes of {label}, {:?} C3D8I", reports.len(), formulation).to_lowercase(),
        ));
        groan::output::rerun_modes::save_modes_recording(f, &label, &asm, &reports, &props)
            .with_context(|| format!("writing {}", f.display()))?;
    }
    if json {
        let v: Vec<ModeJson> = reports
            .iter()
            .map(|r| ModeJson { index: r.index, frequency_hz: r.frequency_hz, dominant: r.dominant.clone() })
            .collect();
        out!("{}", serde_json::to_string_pretty(&serde_json::json!({ "modes": v }))?);
    } else {
        out!("modes of {label} ({:.2} s):", started.elapsed().as_secs_f64());
        out!("{:>5} {:>14}  {}", "mode", "frequency [Hz]", "dominant");
        for r in &reports {
            out!("{:>5} {:>14.3}  {}", r.index, r.frequency_hz, r.dominant);
        }
        out!("(modes below {} Hz are rigid-body modes, listed as 0 Hz)", groan::modal::RIGID_THRESHOLD_HZ);
        if let Some(f) = save {
            out!("wrote {}: open it with `rerun {}` (pip install rerun-sdk==0.36.3)", f.display(), f.display());
        }
    }
    Ok(())
}
