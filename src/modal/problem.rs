//! Frequency problems built from a model or an `.inp` file: assembly, fixed dofs, the
//! eigen solve, and which part carries the largest share of each mode's kinetic energy.

use super::{lowest_modes, ModalError, Mode};
use crate::fem::assembly::{self, add_elements, remove_fixed, AssemblyError, ElementMaterial, Triplets};
use crate::fem::element::Formulation;
use crate::fem::system::{DofNames, Location, System, SystemError};
use crate::material::MaterialError;
use crate::mesh::inp::{InpError, InpModel};
use crate::model::{Model, Target};

/// Shift for the eigen solve: -(2 pi 5 Hz)^2, below every elastic mode and every rigid
/// one, so K - sigma M is positive definite.
pub const SHIFT: f64 = -(2.0 * std::f64::consts::PI * 5.0) * (2.0 * std::f64::consts::PI * 5.0);

/// Why a frequency analysis failed.
#[derive(Debug, thiserror::Error)]
pub enum ModesError {
    #[error(transparent)]
    Assembly(#[from] AssemblyError),
    #[error(transparent)]
    Modal(#[from] ModalError),
    #[error(transparent)]
    System(#[from] SystemError),
    /// The `.inp` model's mesh could not be taken as one part.
    #[error("{}", .0.message)]
    Mesh(InpError),
    #[error("the file has no *SOLID SECTION: every element needs a material")]
    NoSections,
    /// An element (by its id in the file) that no section gives a material.
    #[error("element {element} has no *SOLID SECTION")]
    NoSection { element: u64 },
    #[error("material {name}: {why}")]
    Material { name: String, why: MaterialError },
    #[error("{at} has neither mass nor stiffness: the model is singular there; fix that degree of freedom, couple it, or give it inertia")]
    Unheld { at: Location },
}

/// One computed mode with the group (part or element set) of largest kinetic energy.
#[derive(Debug, Clone)]
pub struct ModeReport {
    pub index: usize,
    pub frequency_hz: f64,
    pub dominant: String,
    /// Nodal displacement shape (3 per node of the system's nodes), mass-normalised.
    pub nodal_shape: Vec<f64>,
}

fn solve(
    t: &Triplets,
    fixed: &[bool],
    count: usize,
    node_dofs: usize,
    group_of_dof: impl Fn(usize) -> usize,
    groups: &[String],
) -> Result<Vec<ModeReport>, ModesError> {
    let (red, kept) = remove_fixed(t, fixed);
    let (k, m) = red.build()?;
    let modes: Vec<Mode> = lowest_modes(&k, &m, count, SHIFT)?;
    let mut out = Vec::new();
    for (i, mode) in modes.iter().enumerate() {
        let mut mx = vec![0.0; red.ndof];
        assembly::matvec(&m, &mode.shape, &mut mx);
        let mut share = vec![0.0; groups.len()];
        for (r, &full) in kept.iter().enumerate() {
            share[group_of_dof(full)] += mode.shape[r] * mx[r];
        }
        let g = (0..groups.len()).max_by(|&a, &b| share[a].total_cmp(&share[b])).unwrap_or(0);
        let mut nodal = vec![0.0; node_dofs];
        for (r, &full) in kept.iter().enumerate() {
            if full < node_dofs {
                nodal[full] = mode.shape[r];
            }
        }
        out.push(ModeReport {
            index: i + 1,
            frequency_hz: mode.frequency_hz,
            dominant: groups.get(g).cloned().unwrap_or_default(),
            nodal_shape: nodal,
        });
    }
    Ok(out)
}

/// Modes of one part of a model, free-free unless the model's boundaries fix some of its
/// nodes.
pub fn part_modes(
    model: &Model,
    part: usize,
    count: usize,
    formulation: Formulation,
) -> Result<Vec<ModeReport>, ModesError> {
    let asm = &model.assembly;
    let mesh = &asm.parts[part];
    let name = &asm.names[part];
    let mat = &model.materials[&model.part_materials[part]];
    let t = assembly::part_system(name, mesh, mat, model.orientations[part].as_ref(), formulation)?;
    let mut fixed = vec![false; t.ndof];
    let (lo, hi) = (asm.node_offsets[part], asm.node_offsets[part] + mesh.nodes.len());
    for b in &model.boundaries {
        if let Target::Nodes(nodes) = &b.target {
            for &n in nodes.iter().filter(|&&n| n >= lo && n < hi) {
                for d in &b.dofs {
                    fixed[3 * (n - lo) + d.index()] = true;
                }
            }
        }
    }
    let nd = 3 * mesh.nodes.len();
    solve(&t, &fixed, count, nd, |_| 0, std::slice::from_ref(name))
}

/// Modes of an Abaqus/CalculiX model read from an `.inp` file.
pub fn inp_modes(m: &InpModel, count: usize, formulation: Formulation) -> Result<Vec<ModeReport>, ModesError> {
    let mesh = m.mesh.part(None, std::path::Path::new("")).map_err(ModesError::Mesh)?;
    if m.sections.is_empty() {
        return Err(ModesError::NoSections);
    }
    // element -> section, node -> group (first section that uses it)
    let mut section_of = vec![usize::MAX; mesh.elements.len()];
    for (si, s) in m.sections.iter().enumerate() {
        for &e in &m.mesh.element_sets[&s.elset] {
            section_of[e] = si;
        }
    }
    if let Some(e) = section_of.iter().position(|&s| s == usize::MAX) {
        return Err(ModesError::NoSection { element: m.mesh.element_ids[e] });
    }
    let mats: Vec<ElementMaterial> = m
        .sections
        .iter()
        .map(|s| ElementMaterial::new(&m.materials[&s.material], s.orientation.as_ref().map(|o| &m.orientations[o])))
        .collect();
    for (name, mat) in &m.materials {
        mat.validate().map_err(|why| ModesError::Material { name: name.clone(), why })?;
    }
    let nd = 3 * mesh.nodes.len();
    let mut t = Triplets { ndof: assembly::part_dofs(&mesh, formulation), ..Default::default() };
    add_elements(&mut t, "model", &mesh, |e| mats[section_of[e]], formulation, 0, nd)?;
    let mut fixed = vec![false; t.ndof];
    for &(n, d) in &m.fixed {
        fixed[3 * n + d] = true;
    }
    let mut node_group = vec![0usize; mesh.nodes.len()];
    for (e, el) in mesh.elements.iter().enumerate() {
        for &n in el.node_slice() {
            node_group[n] = section_of[e];
        }
    }
    let groups: Vec<String> = m.sections.iter().map(|s| s.elset.clone()).collect();
    solve(&t, &fixed, count, nd, |dof| if dof < nd { node_group[dof / 3] } else { 0 }, &groups)
}

/// Modes of the assembled model with its contact pairs stuck (tied, as under the brake
/// pressure) or open, reference points with prescribed motion held fixed.
pub fn model_modes(model: &Model, count: usize, formulation: Formulation) -> Result<Vec<ModeReport>, ModesError> {
    model_modes_with(model, count, formulation, crate::fem::system::ContactState::Stuck)
}

/// [`model_modes`] with a chosen contact state.
pub fn model_modes_with(
    model: &Model,
    count: usize,
    formulation: Formulation,
    contact: crate::fem::system::ContactState,
) -> Result<Vec<ModeReport>, ModesError> {
    model_modes_scaled(model, count, formulation, contact, None)
}

/// [`model_modes_with`] with per-element density factors (mass scaling).
pub fn model_modes_scaled(
    model: &Model,
    count: usize,
    formulation: Formulation,
    contact: crate::fem::system::ContactState,
    density_factors: Option<&[Vec<f64>]>,
) -> Result<Vec<ModeReport>, ModesError> {
    use crate::fem::system::Motions;
    let sys = System::build_with(model, formulation, contact, Motions::Hold, density_factors)?;
    let red = sys.reduced()?;
    if let Some(at) = unheld_dof(model, &sys, &red) {
        return Err(ModesError::Unheld { at });
    }
    let (k, m) = red.build()?;
    let modes: Vec<Mode> = lowest_modes(&k, &m, count, SHIFT)?;
    let (_, m_full) = sys.full.build()?;
    let asm = &model.assembly;
    let mut groups: Vec<String> = asm.names.clone();
    groups.extend(model.reference_points.iter().map(|r| r.name.clone()));
    let nparts = asm.names.len();
    let group_of = |d: usize| -> usize {
        if d < sys.node_dofs {
            let n = d / 3;
            asm.node_offsets.partition_point(|&o| o <= n) - 1
        } else if d < sys.rp_offset {
            sys.bubble_part[(d - sys.node_dofs) / 9]
        } else {
            nparts + (d - sys.rp_offset) / 6
        }
    };
    let mut out = Vec::new();
    for (i, mode) in modes.iter().enumerate() {
        let u = sys.expand(&mode.shape);
        let mut mu = vec![0.0; u.len()];
        assembly::matvec(&m_full, &u, &mut mu);
        let mut share = vec![0.0; groups.len()];
        for d in 0..u.len() {
            share[group_of(d)] += u[d] * mu[d];
        }
        let g = (0..groups.len()).max_by(|&a, &b| share[a].total_cmp(&share[b])).unwrap_or(0);
        out.push(ModeReport {
            index: i + 1,
            frequency_hz: mode.frequency_hz,
            dominant: groups[g].clone(),
            nodal_shape: u[..sys.node_dofs].to_vec(),
        });
    }
    Ok(out)
}

/// Where a reduced dof with zero mass and zero stiffness lives, if there is one.
fn unheld_dof(model: &Model, sys: &System, red: &Triplets) -> Option<Location> {
    let mut kd = vec![0.0; red.ndof];
    let mut md = vec![0.0; red.ndof];
    for e in &red.k {
        if e.row == e.col {
            kd[e.row] += e.val.abs();
        }
    }
    for e in &red.m {
        if e.row == e.col {
            md[e.row] += e.val.abs();
        }
    }
    let p = (0..red.ndof).find(|&p| kd[p] == 0.0 && md[p] == 0.0)?;
    let d = sys.t_rows.iter().position(|row| row.len() == 1 && row[0].0 == p)?;
    Some(DofNames::of(model).locate(sys.numbering(), d))
}
