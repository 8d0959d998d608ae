//! The assembled model: every part's elements, the rigid reference points, springs,
//! spring-dampers and bushings in one dof numbering, and the linear constraints (fixed
//! dofs, kinematic couplings, ties, and, for the stuck state, the contact pairs tied)
//! eliminated by a master-slave transformation u = T q.
//!
//! Dof numbering: all parts' nodal dofs (3 per global node), then bubble dofs (full
//! C3D8I), then 6 per reference point (x, y, z, rx, ry, rz).

use super::assembly::{add_elements, AssemblyError, ElementMaterial, Triplets};
use super::element::Formulation;
use crate::case::{CouplingKind, Dof};
use crate::mesh::Point;
use crate::model::{ContactMaster, Model, PointRef, SurfaceRef, Target};
use faer::sparse::Triplet;
use std::collections::HashMap;

/// Why the model's system could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SystemError {
    #[error(transparent)]
    Assembly(#[from] AssemblyError),
    #[error("a {dof:?} spring needs reference points at both ends")]
    SpringEnds { dof: Dof },
    #[error("coupling {coupling}: distributing couplings are not assembled yet; use kind = \"kinematic\"")]
    DistributingCoupling { coupling: String },
    #[error("{by}: {at} is already constrained by another coupling or tie")]
    AlreadyConstrained { by: Constraint, at: Location },
    #[error("tie {tie}: slave {at} does not project onto the master surface")]
    TieOffMaster { tie: String, at: Location },
    #[error("the constraints on {at} form a loop")]
    ConstraintLoop { at: Location },
    #[error("a prescribed motion drives {at}, which a coupling or tie already constrains")]
    DrivenConstrained { at: Location },
}

/// A coupling or tie of the model, by name, for messages.
#[derive(Debug, Clone, PartialEq)]
pub enum Constraint {
    Coupling(String),
    Tie(String),
}

impl std::fmt::Display for Constraint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Constraint::Coupling(name) => write!(f, "coupling {name}"),
            Constraint::Tie(name) => write!(f, "tie {name}"),
        }
    }
}

/// Where a degree of freedom lives, for messages.
#[derive(Debug, Clone, PartialEq)]
pub enum Location {
    /// A node of a part (1-based node number, as in the part's mesh), with an element
    /// that uses it (1-based) and the direction (0..3: x, y, z) when known.
    Node { part: String, node: usize, element: Option<usize>, direction: Option<usize> },
    /// A reference point's degree of freedom (0..6: x, y, z, rx, ry, rz).
    ReferencePoint { name: String, dof: usize },
    /// An incompatible-mode (bubble) dof of a C3D8I element of a part.
    Bubble { part: String },
    /// A reduced dof that no full dof maps to.
    Reduced(usize),
}

const DOF_NAMES: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Location::Node { part, node, element, direction } => {
                write!(f, "part {part}, node {node}")?;
                if let Some(d) = direction {
                    write!(f, " ({})", DOF_NAMES[*d])?;
                }
                if let Some(e) = element {
                    write!(f, ", element {e}")?;
                }
                Ok(())
            }
            Location::ReferencePoint { name, dof } => write!(f, "reference point {name}, dof {}", DOF_NAMES[*dof]),
            Location::Bubble { part } => write!(f, "an incompatible-mode dof of part {part}"),
            Location::Reduced(q) => write!(f, "reduced dof {q}"),
        }
    }
}

/// What a message calls the dofs of a model's system: each part's first global node,
/// name and elements (their node lists), and the reference points' names.
#[derive(Debug, Clone, Default)]
pub struct DofNames {
    node_offsets: Vec<usize>,
    parts: Vec<String>,
    elements: Vec<Vec<Vec<usize>>>,
    reference_points: Vec<String>,
}

/// Where a system's dofs are: nodal dofs below `node_dofs`, then the bubble dofs (9 an
/// element, of the parts `bubble_part`), then 6 per reference point from `rp_offset`.
#[derive(Debug, Clone, Copy)]
pub struct Numbering<'a> {
    pub node_dofs: usize,
    pub rp_offset: usize,
    pub bubble_part: &'a [usize],
}

impl DofNames {
    /// The names of `model`'s dofs.
    pub fn of(model: &Model) -> DofNames {
        let asm = &model.assembly;
        DofNames {
            node_offsets: asm.node_offsets.clone(),
            parts: asm.names.clone(),
            elements: asm.parts.iter().map(|p| p.elements.iter().map(|e| e.node_slice().to_vec()).collect()).collect(),
            reference_points: model.reference_points.iter().map(|r| r.name.clone()).collect(),
        }
    }

    /// Where global node `node` lives: its part, its number there and an element that
    /// uses it.
    pub fn node(&self, node: usize) -> Location {
        let part = self.node_offsets.partition_point(|&o| o <= node).saturating_sub(1);
        let local = node - self.node_offsets.get(part).copied().unwrap_or(0);
        let element = self.elements.get(part).and_then(|els| els.iter().position(|e| e.contains(&local)));
        Location::Node {
            part: self.parts.get(part).cloned().unwrap_or_default(),
            node: local + 1,
            element: element.map(|e| e + 1),
            direction: None,
        }
    }

    /// Where full dof `full` of a system numbered `at` lives.
    pub fn locate(&self, at: Numbering, full: usize) -> Location {
        if full >= at.rp_offset {
            let (r, dof) = ((full - at.rp_offset) / 6, (full - at.rp_offset) % 6);
            let name = self.reference_points.get(r).cloned().unwrap_or_else(|| format!("{}", r + 1));
            return Location::ReferencePoint { name, dof };
        }
        if full >= at.node_dofs {
            let part = at.bubble_part.get((full - at.node_dofs) / 9).and_then(|&p| self.parts.get(p)).cloned();
            return Location::Bubble { part: part.unwrap_or_default() };
        }
        match self.node(full / 3) {
            Location::Node { part, node, element, .. } => {
                Location::Node { part, node, element, direction: Some(full % 3) }
            }
            other => other,
        }
    }
}

/// Which contact pairs to tie.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactState {
    /// Every contact pair closed and stuck (tied): the model under brake pressure.
    Stuck,
    /// Contact pairs ignored.
    Open,
}

/// A linear combination of dofs.
type Combination = Vec<(usize, f64)>;

/// The assembled and constrained system.
#[derive(Debug, Clone)]
pub struct System {
    /// Unconstrained K and M over all dofs.
    pub full: Triplets,
    /// Number of nodal dofs (3 x global nodes).
    pub node_dofs: usize,
    /// First dof of the reference points.
    pub rp_offset: usize,
    /// Part (by index) of each bubble dof block, for energy shares.
    pub bubble_part: Vec<usize>,
    /// u_full = T q: for each full dof, its combination of reduced dofs.
    pub t_rows: Vec<Combination>,
    /// Number of reduced (independent) dofs.
    pub reduced_dofs: usize,
    /// With [`Motions::Drive`]: the reduced dof of each prescribed motion's target dofs,
    /// with the index of the motion in [`Model::motions`].
    pub prescribed: Vec<(usize, usize)>,
}

/// What the dofs of prescribed motions are in the system.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Motions {
    /// Held at zero (modal analysis).
    Hold,
    /// Kept as reduced dofs whose motion the integrator imposes.
    Drive,
}

/// The dof of a point for a degree of freedom, if the point has it.
fn point_dof(sys_rp_offset: usize, p: PointRef, d: Dof) -> Option<usize> {
    match p {
        PointRef::Node(n) => (!d.is_rotation()).then_some(3 * n + d.index()),
        PointRef::Reference(r) => Some(sys_rp_offset + 6 * r + d.index()),
    }
}

/// Projects `p` onto face `f` of a part (undeformed): the face's global nodes with their
/// shape function weights at the nearest point, the distance, and whether the point
/// projects inside the face.
/// Ties every node of `slaves` that projects onto `master` within `tol` metres; returns
/// (slave node, weights over master nodes) for each tied node and the untied nodes.
fn tie_nodes(
    model: &Model,
    slaves: &[usize],
    master: &SurfaceRef,
    tol: f64,
) -> (Vec<(usize, Combination)>, Vec<usize>) {
    let mut tied = Vec::new();
    let mut untied = Vec::new();
    for &s in slaves {
        let p = crate::model::node_position(&model.assembly, s);
        match crate::model::project_on_surface(&model.assembly, master, p) {
            Some((w, pr)) if pr.distance <= tol => tied.push((s, w)),
            _ => untied.push(s),
        }
    }
    (tied, untied)
}

impl System {
    /// Where its dofs are, for [`DofNames::locate`].
    pub fn numbering(&self) -> Numbering<'_> {
        Numbering { node_dofs: self.node_dofs, rp_offset: self.rp_offset, bubble_part: &self.bubble_part }
    }

    /// The full dof of reference point `name`'s degree of freedom `d` (0..6).
    pub fn reference_dof(&self, model: &Model, name: &str, d: usize) -> Option<usize> {
        model.reference_points.iter().position(|r| r.name == name).map(|r| self.rp_offset + 6 * r + d)
    }

    /// Assembles a model. Reference points' fixed dofs, boundaries and the dofs of
    /// prescribed motions are held at zero; couplings and ties are eliminated; with
    /// [`ContactState::Stuck`] every contact pair's slave nodes that lie on the master
    /// (within 1e-6 m) are tied to it.
    pub fn build(model: &Model, formulation: Formulation, contact: ContactState) -> Result<System, SystemError> {
        System::build_with(model, formulation, contact, Motions::Hold, None)
    }

    /// [`System::build`] choosing what the prescribed dofs are, and with optional
    /// per-element density factors (mass scaling: `density_factors[part][element]`).
    pub fn build_with(
        model: &Model,
        formulation: Formulation,
        contact: ContactState,
        motions: Motions,
        density_factors: Option<&[Vec<f64>]>,
    ) -> Result<System, SystemError> {
        let asm = &model.assembly;
        let node_dofs = 3 * asm.node_count();
        let mut full = Triplets::default();
        let mut bubble_part = Vec::new();
        let mut next = node_dofs;
        for (pi, mesh) in asm.parts.iter().enumerate() {
            let mat =
                ElementMaterial::new(&model.materials[&model.part_materials[pi]], model.orientations[pi].as_ref());
            let factor = |e: usize| density_factors.map_or(1.0, |f| f[pi][e]);
            let material = |e: usize| ElementMaterial { stiffness: mat.stiffness, density: mat.density * factor(e) };
            let used =
                add_elements(&mut full, &asm.names[pi], mesh, material, formulation, 3 * asm.node_offsets[pi], next)?;
            bubble_part.extend(std::iter::repeat_n(pi, used / 9));
            next += used;
        }
        let rp_offset = next;
        let numbering = Numbering { node_dofs, rp_offset, bubble_part: &bubble_part };
        let ndof = rp_offset + 6 * model.reference_points.len();
        full.ndof = ndof;
        // reference point inertia
        for (r, rp) in model.reference_points.iter().enumerate() {
            for d in 0..6 {
                let v = if d < 3 { rp.mass } else { rp.inertia[d - 3] };
                if v > 0.0 {
                    full.m.push(Triplet::new(rp_offset + 6 * r + d, rp_offset + 6 * r + d, v));
                }
            }
        }
        // springs, spring-dampers, bushings: k (e_a - e_b)(e_a - e_b)^T per component
        // k (e_a - e_b)(e_a - e_b)^T into K, and c likewise into C
        let mut add_spring = |a: PointRef, b: PointRef, d: Dof, k: f64, c: f64| -> Result<(), SystemError> {
            if k == 0.0 && c == 0.0 {
                return Ok(());
            }
            let (ia, ib) = (point_dof(rp_offset, a, d), point_dof(rp_offset, b, d));
            let (Some(ia), Some(ib)) = (ia, ib) else {
                return Err(SystemError::SpringEnds { dof: d });
            };
            for (list, v) in [(&mut full.k, k), (&mut full.c, c)] {
                if v != 0.0 {
                    list.push(Triplet::new(ia, ia, v));
                    list.push(Triplet::new(ib, ib, v));
                    list.push(Triplet::new(ia, ib, -v));
                    list.push(Triplet::new(ib, ia, -v));
                }
            }
            Ok(())
        };
        for s in &model.springs {
            for (i, d) in [Dof::X, Dof::Y, Dof::Z].into_iter().enumerate() {
                add_spring(s.between[0], s.between[1], d, s.stiffness[i], s.damping[i])?;
            }
        }
        for s in &model.spring_dampers {
            add_spring(s.between[0], s.between[1], s.dof, s.stiffness, s.damping)?;
        }
        for b in &model.bushings {
            for (i, d) in Dof::ALL.into_iter().enumerate() {
                let (k, c) = if i < 3 {
                    (b.translational_stiffness[i], b.translational_damping[i])
                } else {
                    (b.rotational_stiffness[i - 3], b.rotational_damping[i - 3])
                };
                add_spring(b.between[0], b.between[1], d, k, c)?;
            }
        }
        // elastic layers: B^T S B per slave node, B taking the slave's and the master
        // nodes' displacements to the relative one
        for layer in &model.elastic_layers {
            for spring in &layer.springs {
                spring
                    .push_stiffness(&spring.stiffness(layer.normal_stiffness, layer.tangential_stiffness), &mut full.k);
            }
        }
        // constraints: dof -> combination of other dofs (empty = fixed at zero)
        let mut con: HashMap<usize, Combination> = HashMap::new();
        let fix = |con: &mut HashMap<usize, Combination>, dof: usize| {
            con.insert(dof, Vec::new());
        };
        for (r, rp) in model.reference_points.iter().enumerate() {
            for d in 0..6 {
                if !rp.free[d] {
                    fix(&mut con, rp_offset + 6 * r + d);
                }
            }
        }
        for b in &model.boundaries {
            match &b.target {
                Target::Nodes(nodes) => {
                    for &n in nodes {
                        for d in &b.dofs {
                            fix(&mut con, 3 * n + d.index());
                        }
                    }
                }
                Target::Reference(r) => {
                    for d in &b.dofs {
                        fix(&mut con, rp_offset + 6 * r + d.index());
                    }
                }
            }
        }
        let mut driven: Vec<(usize, usize)> = Vec::new();
        for (mi, m) in model.motions.iter().enumerate() {
            let dofs: Vec<usize> = match &m.target {
                Target::Nodes(nodes) => nodes.iter().map(|&n| 3 * n + m.dof.index()).collect(),
                Target::Reference(r) => vec![rp_offset + 6 * r + m.dof.index()],
            };
            for d in dofs {
                match motions {
                    Motions::Hold => fix(&mut con, d),
                    Motions::Drive => {
                        // a driven dof must stay independent
                        con.remove(&d);
                        driven.push((d, mi));
                    }
                }
            }
        }
        let add_con = |con: &mut HashMap<usize, Combination>,
                       dof: usize,
                       c: Combination,
                       by: &dyn Fn() -> Constraint|
         -> Result<(), SystemError> {
            match con.get(&dof) {
                Some(existing) if existing.is_empty() => Ok(()), // already fixed: stays fixed
                Some(_) => {
                    Err(SystemError::AlreadyConstrained { by: by(), at: DofNames::of(model).locate(numbering, dof) })
                }
                None => {
                    con.insert(dof, c);
                    Ok(())
                }
            }
        };
        for c in &model.couplings {
            if c.kind == CouplingKind::Distributing {
                return Err(SystemError::DistributingCoupling { coupling: c.name.clone() });
            }
            let rp = &model.reference_points[c.reference_point];
            let base = rp_offset + 6 * c.reference_point;
            let rots: Vec<usize> = c.dofs.iter().filter(|d| d.is_rotation()).map(|d| d.index() - 3).collect();
            for &n in &c.nodes {
                let r = crate::model::node_position(asm, n) - rp.position;
                for d in c.dofs.iter().filter(|d| !d.is_rotation()) {
                    let i = d.index();
                    let mut comb: Combination = vec![(base + i, 1.0)];
                    for &k in &rots {
                        let mut e = Point::zeros();
                        e[k] = 1.0;
                        let v = e.cross(&r)[i];
                        if v != 0.0 {
                            comb.push((base + 3 + k, v));
                        }
                    }
                    add_con(&mut con, 3 * n + i, comb, &|| Constraint::Coupling(c.name.clone()))?;
                }
            }
        }
        for t in &model.ties {
            let (tied, untied) = tie_nodes(model, &t.slave_nodes, &t.master, 1e-3);
            if let Some(&n) = untied.first() {
                return Err(SystemError::TieOffMaster { tie: t.name.clone(), at: DofNames::of(model).node(n) });
            }
            for (s, w) in tied {
                for i in 0..3 {
                    let slave_fixed = con.get(&(3 * s + i)).is_some_and(|c| c.is_empty());
                    if slave_fixed {
                        // the slave is held, so the master point under it is: hold the
                        // master node nearest to it (exact where the meshes conform,
                        // as the generator's pin and hole do)
                        let (m0, _) = w.iter().copied().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap_or((0, 1.0));
                        con.entry(3 * m0 + i).or_default().clear();
                        continue;
                    }
                    add_con(&mut con, 3 * s + i, w.iter().map(|&(m, a)| (3 * m + i, a)).collect(), &|| {
                        Constraint::Tie(t.name.clone())
                    })?;
                }
            }
        }
        if contact == ContactState::Stuck {
            for c in &model.contacts {
                let ContactMaster::Surface(master) = &c.master else { continue };
                let part = &asm.parts[c.slave.part];
                let slaves: Vec<usize> = part
                    .nodes_of_faces(&c.slave.faces)
                    .into_iter()
                    .map(|n| asm.node_offsets[c.slave.part] + n)
                    .collect();
                let (tied, _) = tie_nodes(model, &slaves, master, 1e-6);
                for (s, w) in tied {
                    for i in 0..3 {
                        con.entry(3 * s + i).or_insert_with(|| w.iter().map(|&(m, a)| (3 * m + i, a)).collect());
                    }
                }
            }
        }
        // resolve chains (a tie's master node may itself be coupled); a loop is an error
        // at the dof where it was found
        let mut resolved: HashMap<usize, Combination> = HashMap::new();
        fn resolve(
            dof: usize,
            con: &HashMap<usize, Combination>,
            resolved: &mut HashMap<usize, Combination>,
            depth: usize,
        ) -> Result<Combination, usize> {
            if let Some(r) = resolved.get(&dof) {
                return Ok(r.clone());
            }
            let Some(c) = con.get(&dof) else { return Ok(vec![(dof, 1.0)]) };
            if depth > 16 {
                return Err(dof);
            }
            let mut acc: HashMap<usize, f64> = HashMap::new();
            for &(d, a) in c {
                for (e, b) in resolve(d, con, resolved, depth + 1)? {
                    *acc.entry(e).or_insert(0.0) += a * b;
                }
            }
            let mut out: Combination = acc.into_iter().filter(|(_, v)| v.abs() > 1e-14).collect();
            out.sort_by_key(|x| x.0);
            resolved.insert(dof, out.clone());
            Ok(out)
        }
        let mut col_of = vec![usize::MAX; ndof];
        let mut reduced = 0;
        for d in 0..ndof {
            if !con.contains_key(&d) {
                col_of[d] = reduced;
                reduced += 1;
            }
        }
        for &(d, _) in &driven {
            if con.contains_key(&d) {
                return Err(SystemError::DrivenConstrained { at: DofNames::of(model).locate(numbering, d) });
            }
        }
        let prescribed: Vec<(usize, usize)> = driven.iter().map(|&(d, mi)| (col_of[d], mi)).collect();
        let mut t_rows = Vec::with_capacity(ndof);
        for d in 0..ndof {
            let comb = resolve(d, &con, &mut resolved, 0)
                .map_err(|dof| SystemError::ConstraintLoop { at: DofNames::of(model).locate(numbering, dof) })?;
            t_rows.push(comb.into_iter().map(|(e, a)| (col_of[e], a)).collect());
        }
        Ok(System { full, node_dofs, rp_offset, bubble_part, t_rows, reduced_dofs: reduced, prescribed })
    }

    /// K and M in the reduced dofs: T^T K T and T^T M T.
    pub fn reduced(&self) -> Result<Triplets, SystemError> {
        let map = |v: &[Triplet<usize, usize, f64>]| -> Vec<Triplet<usize, usize, f64>> {
            let mut out = Vec::with_capacity(v.len());
            for e in v {
                for &(p, a) in &self.t_rows[e.row] {
                    for &(q, b) in &self.t_rows[e.col] {
                        out.push(Triplet::new(p, q, a * b * e.val));
                    }
                }
            }
            out
        };
        Ok(Triplets { ndof: self.reduced_dofs, k: map(&self.full.k), m: map(&self.full.m), c: map(&self.full.c) })
    }

    /// Expands a reduced vector to all dofs.
    pub fn expand(&self, q: &[f64]) -> Vec<f64> {
        self.t_rows.iter().map(|row| row.iter().map(|&(p, a)| a * q[p]).sum()).collect()
    }
}
