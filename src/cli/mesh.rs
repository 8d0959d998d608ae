//! `groan mesh`: a case's meshes, their quality, the .inp export and a Rerun recording.

use super::{create_parent, load_model};
use anyhow::{Context, Result};
use groan::mesh::{inp, quality, ElementKind};
use groan::output::input_deck::{self as deck, Dialect, UnitSystem};
use std::collections::BTreeMap;
use std::path::Path;

#[derive(serde::Serialize)]
struct PartJson {
    nodes: usize,
    elements: BTreeMap<String, usize>,
    min_scaled_jacobian: f64,
    max_aspect_ratio: f64,
}

#[derive(serde::Serialize)]
struct MeshJson {
    parts: BTreeMap<String, PartJson>,
    sets: BTreeMap<String, usize>,
    total_nodes: usize,
    total_elements: usize,
}

/// `--units`.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum UnitsArg {
    /// Metre, kilogram, second.
    Si,
    /// Millimetre, tonne, second (stresses in MPa), as Abaqus decks usually are.
    #[value(name = "mm-t-s")]
    MmTS,
}

/// `--dialect`.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum DialectArg {
    /// Abaqus/Explicit: a *DYNAMIC, EXPLICIT step of the case's length.
    Abaqus,
    /// CalculiX 2.20: the static solution of the stuck brake.
    Calculix,
}

/// Builds the meshes of the case at `path` and reports, exports or records them; with
/// `deck`, `--inp` writes the whole model in that dialect and those units.
pub fn mesh(
    path: &Path,
    part: Option<&str>,
    inp_out: Option<&Path>,
    deck: Option<(DialectArg, UnitsArg)>,
    save: Option<&Path>,
    json: bool,
) -> Result<()> {
    if deck.is_some() && part.is_some() {
        anyhow::bail!("--full writes the whole model: it takes no --part");
    }
    let (c, m) = load_model(path)?;
    for f in inp_out.iter().chain(save.iter()) {
        create_parent(f)?;
    }
    let asm = &m.assembly;
    if let Some(p) = part {
        if asm.part_index(p).is_none() {
            anyhow::bail!("{}: no part '{p}' (parts: {})", path.display(), asm.names.join(", "));
        }
    }
    let chosen: Vec<usize> = (0..asm.parts.len()).filter(|&i| part.is_none_or(|p| asm.names[i] == p)).collect();
    let mut out = MeshJson { parts: BTreeMap::new(), sets: BTreeMap::new(), total_nodes: 0, total_elements: 0 };
    for &i in &chosen {
        let p = &asm.parts[i];
        let q = quality::part_quality(p);
        let mut elements: BTreeMap<String, usize> =
            [ElementKind::C3D8I, ElementKind::C3D6].iter().map(|k| (k.name().to_string(), 0)).collect();
        for (k, n) in p.element_counts() {
            *elements.entry(k.name().to_string()).or_insert(0) += n;
        }
        out.parts.insert(
            asm.names[i].clone(),
            PartJson {
                nodes: p.nodes.len(),
                elements,
                min_scaled_jacobian: q.min_scaled_jacobian,
                max_aspect_ratio: q.max_aspect_ratio,
            },
        );
        for (s, nodes) in &p.node_sets {
            out.sets.insert(format!("{}.{s}", asm.names[i]), nodes.len());
        }
        out.total_nodes += p.nodes.len();
        out.total_elements += p.elements.len();
    }
    let mut deck_notes = Vec::new();
    if let (Some(f), Some((dialect, units))) = (inp_out, deck) {
        let settings = deck::DeckSettings::new(
            match dialect {
                DialectArg::Abaqus => Dialect::Abaqus,
                DialectArg::Calculix => Dialect::Calculix,
            },
            match units {
                UnitsArg::Si => UnitSystem::Si,
                UnitsArg::MmTS => UnitSystem::MmTonneSecond,
            },
        );
        // written whole in memory first: a model the deck cannot express leaves no file
        let mut buf = Vec::new();
        let report = deck::write_deck(&mut buf, &m, &settings).with_context(|| format!("writing {}", f.display()))?;
        std::fs::write(f, buf).with_context(|| format!("cannot write {}", f.display()))?;
        deck_notes = report.notes;
    } else if let Some(f) = inp_out {
        let sub =
            groan::mesh::Assembly::new(chosen.iter().map(|&i| (asm.names[i].clone(), asm.parts[i].clone())).collect());
        let sections = m.sections();
        let sub_sections: Vec<_> = chosen.iter().map(|&i| sections[i]).collect();
        let mut w = std::io::BufWriter::new(
            std::fs::File::create(f).with_context(|| format!("cannot create {}", f.display()))?,
        );
        inp::write_assembly(&mut w, &format!("groan case {}", c.case.name), &sub, &sub_sections)
            .with_context(|| format!("writing {}", f.display()))?;
        use std::io::Write;
        w.flush()?;
    }
    if let Some(f) = save {
        let mut props = vec![("version".to_string(), groan::output::version())];
        if let Some(src) = &c.source {
            props.push(("case".into(), src.text.clone()));
        }
        props.push(("case_file".into(), path.display().to_string()));
        props.push(("mesh".into(), format!("{} nodes; part: {}", m.assembly.node_count(), part.unwrap_or("all"))));
        groan::output::rerun_mesh::save_mesh_recording(f, &m, part, &props)
            .with_context(|| format!("writing {}", f.display()))?;
    }
    for n in &deck_notes {
        eprintln!("note: {n}");
    }
    if json {
        out!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        out!("{:<18} {:>7} {:>7} {:>6} {:>10} {:>10}", "part", "nodes", "C3D8I", "C3D6", "min s.jac", "max aspect");
        for (name, p) in &out.parts {
            let hex: usize = p.elements.iter().filter(|(k, _)| k.starts_with("C3D8")).map(|(_, v)| v).sum();
            out!(
                "{:<18} {:>7} {:>7} {:>6} {:>10.3} {:>10.2}",
                name,
                p.nodes,
                hex,
                p.elements["C3D6"],
                p.min_scaled_jacobian,
                p.max_aspect_ratio
            );
        }
        out!("total: {} nodes, {} elements, {} named sets", out.total_nodes, out.total_elements, out.sets.len());
        if let Some(f) = inp_out {
            match deck {
                Some((DialectArg::Abaqus, _)) => out!("wrote {}: the whole model for Abaqus/Explicit", f.display()),
                Some((DialectArg::Calculix, _)) => {
                    out!("wrote {}: the stuck brake's static solution for CalculiX (ccx -i)", f.display())
                }
                None => out!("wrote {} (append a *STEP to solve it in CalculiX)", f.display()),
            }
        }
        if let Some(f) = save {
            out!("wrote {}: open it with `rerun {}` (pip install rerun-sdk==0.36.3)", f.display(), f.display());
        }
    }
    Ok(())
}
