//! The discretised model, built once from a [`Model`] before any integrator exists: the
//! constrained system (u = T q), its stiffness, consistent and lumped mass and discrete
//! damping in the reduced dofs, the free and driven dofs, the loads, the kinematics (the
//! placement of every node from q, with the spin frames of parts that turn through large
//! angles), the contact pairs, and every pre-run check (each contact's slave surface lies
//! over its master and faces it; every free dof carries mass). A model is fully checked
//! when [`Discretised::build`] succeeds. The integrators take it and keep only what their
//! time-stepping formula adds; [`free`] holds the linear algebra on its free dofs that
//! they share.

pub mod free;
pub mod loads;

use crate::case::Amplitude;
use crate::contact::friction::FrictionLaw;
use crate::contact::pairing::{self, NodeDofs, NodeError, PairError, SurfacePair};
use crate::contact::rigid_plane::PlanePair;
use crate::contact::ContactPair;
use crate::fem::assembly::{Sparse, Triplets};
use crate::fem::element::Formulation;
use crate::fem::system::{ContactState, DofNames, Location, Motions, System, SystemError};
use crate::kinematics::{Kinematics, Placement};
use crate::mesh::Point;
use crate::model::{ContactMaster, Model};
use faer::sparse::Triplet;

pub use loads::Driven;

/// Why a model cannot be discretised, or a discretised model not solved.
#[derive(Debug, thiserror::Error)]
pub enum DiscreteError {
    #[error(transparent)]
    System(#[from] SystemError),
    #[error("building the sparse matrices: {0}")]
    Sparse(#[from] faer::sparse::CreationError),
    #[error("{at} is free but has no mass: {hint}", hint = mass_hint(at))]
    NoMass { at: Location },
    #[error("contact {name}: {why}")]
    Contact { name: String, why: PairError },
    #[error("contact {name}: {why}")]
    RigidPlaneEnforcement { name: String, why: &'static str },
    #[error("{matrix} is not positive definite{}: {hint}", at.as_ref().map(|l| format!(" at {l}")).unwrap_or_default())]
    Factor {
        /// Which matrix ("the lumped mass", "the effective matrix", ...).
        matrix: &'static str,
        /// Where its factorisation broke down, when faer names the pivot.
        at: Option<Location>,
        /// What to look at.
        hint: &'static str,
    },
}

/// What to do about a free dof without mass.
fn mass_hint(at: &Location) -> String {
    match at {
        Location::ReferencePoint { dof, .. } => {
            let give = if *dof < 3 { "a mass" } else { "an inertia" };
            format!(
                "give it {give} in the case or couple nodes to it, hold it in a boundary, or leave the dof out of free_dofs"
            )
        }
        Location::Node { .. } => "is its part's density zero?".into(),
        _ => "check the model's masses".into(),
    }
}

/// A pressure as a reduced force vector at full magnitude (T^T f, N) with its amplitude.
pub struct Load {
    pub force: Vec<f64>,
    pub amplitude: Amplitude,
}

/// The discretised model: what every integrator steps.
pub struct Discretised {
    /// The constrained system: u_full = T q, the reduced dofs and the driven ones.
    pub sys: System,
    /// T^T K T, N/m.
    pub k: Sparse,
    /// T^T M T with the consistent mass, kg.
    pub m: Sparse,
    /// T^T M_lumped T (row-sum lumped element masses, reference points' masses and
    /// inertias), kg, as triplets (diagonal but for the blocks couplings and ties make).
    pub lumped: Vec<Triplet<usize, usize, f64>>,
    /// Lumped mass of every full dof, kg (kg m^2 for rotations).
    pub lumped_full: Vec<f64>,
    /// Discrete dampers (springs-dampers, bushings) T^T C T, N s/m, and its triplets.
    pub c: Sparse,
    pub damper_triplets: Vec<Triplet<usize, usize, f64>>,
    /// Rayleigh damping: alpha (1/s) and beta (s) of C = alpha M + beta K.
    pub rayleigh: (f64, f64),
    /// The free reduced dofs in order, each reduced dof's position among them
    /// (`usize::MAX` for a driven dof), and the driven dofs with their motions.
    pub free: Vec<usize>,
    pub free_position: Vec<usize>,
    pub driven: Vec<Driven>,
    pub loads: Vec<Load>,
    /// The undeformed positions and the spin frames of the parts that turn through
    /// large angles.
    pub kinematics: Kinematics,
    /// The contact pairs in the case's order.
    pub contacts: Vec<ContactPair>,
    /// The penalty pairs' slave nodes tied into the stiffness (`tie_touching`; their
    /// springs are in `k`).
    pub ties: Vec<crate::contact::tie::PenaltyTie>,
    /// Whether each reduced dof's lumped mass couples it to others, and its diagonal.
    lumped_coupled: Vec<bool>,
    lumped_diagonal: Vec<f64>,
    /// What messages call the dofs, to name where something happens.
    names: DofNames,
}

/// The n x n sparse matrix of triplets `t` (duplicates summed).
pub fn sparse(n: usize, t: &[Triplet<usize, usize, f64>]) -> Result<Sparse, DiscreteError> {
    Ok(Sparse::try_new_from_triplets(n, n, t)?)
}

impl Discretised {
    /// Discretises `model` (condensed C3D8I, contact open, prescribed motions driven) and
    /// runs every pre-run check. `density_factors` (per part and element) scale the
    /// lumped mass, for the explicit integrator's mass scaling.
    pub fn build(model: &Model, density_factors: Option<&[Vec<f64>]>) -> Result<Discretised, DiscreteError> {
        let sys = System::build_with(model, Formulation::Condensed, ContactState::Open, Motions::Drive, None)?;
        let red = sys.reduced()?;
        let n = red.ndof;
        let lumped_full = loads::lumped_full_mass(model, &sys, density_factors);
        let mut lumped = Vec::new();
        for (d, &mv) in lumped_full.iter().enumerate() {
            if mv == 0.0 {
                continue;
            }
            let row = &sys.t_rows[d];
            for &(p, a) in row {
                for &(q, b) in row {
                    lumped.push(Triplet::new(p, q, a * b * mv));
                }
            }
        }
        let (k, m, c) = (sparse(n, &red.k)?, sparse(n, &red.m)?, sparse(n, &red.c)?);
        let (driven, free, free_position) = loads::driven_and_free(model, &sys);
        let mut lumped_diagonal = vec![0.0; n];
        let mut lumped_coupled = vec![false; n];
        for e in &lumped {
            if e.row == e.col {
                lumped_diagonal[e.row] += e.val;
            } else if e.val != 0.0 {
                lumped_coupled[e.row] = true;
            }
        }
        let loads = loads::reduced_pressure_loads(model, &sys)
            .into_iter()
            .map(|(force, amplitude)| Load { force, amplitude })
            .collect();
        let kinematics = Kinematics::new(model, &sys, &lumped_full);
        let mut disc = Discretised {
            sys,
            k,
            m,
            lumped,
            lumped_full,
            c,
            damper_triplets: red.c.clone(),
            rayleigh: (model.solver.damping.rayleigh_alpha, model.solver.damping.rayleigh_beta),
            free,
            free_position,
            driven,
            loads,
            kinematics,
            contacts: Vec::new(),
            ties: Vec::new(),
            lumped_coupled,
            lumped_diagonal,
            names: DofNames::of(model),
        };
        disc.check_free_mass()?;
        disc.contacts = disc.contact_pairs(model)?;
        disc.check_contacts(model)?;
        disc.tie_touching(model)?;
        Ok(disc)
    }

    /// The reduced K (the ties' springs included), M and C as triplets, for an integrator
    /// that assembles a matrix of its own from them (assembled again: the system keeps
    /// only the full ones).
    pub fn triplets(&self) -> Result<Triplets, DiscreteError> {
        let mut t = self.sys.reduced()?;
        t.k.extend(crate::contact::tie::tie_triplets(&self.ties));
        Ok(t)
    }

    /// Ties the touching slave nodes of every penalty pair with `tie_touching` into the
    /// stiffness ([`crate::contact::tie`]), leaving them out of their pairs.
    fn tie_touching(&mut self, model: &Model) -> Result<(), DiscreteError> {
        let q = vec![0.0; self.dofs()];
        let pl = self.kinematics.placement(&self.sys, &q);
        let mut ties = Vec::new();
        for (i, (c, pair)) in model.contacts.iter().zip(self.contacts.iter_mut()).enumerate() {
            let ContactPair::Surface(p) = pair else { continue };
            let pairing::Enforcement::Penalty(k) = p.enforcement else { continue };
            if !c.tie_touching {
                continue;
            }
            let frame = &self.kinematics.part_frame;
            if frame[c.slave.part].is_some() || frame[p.master_part].is_some() {
                return Err(DiscreteError::Contact { name: c.name.clone(), why: PairError::TieSpinning });
            }
            ties.extend(crate::contact::tie::tie_touching(&self.sys, &pl, p, i, k));
        }
        if ties.is_empty() {
            return Ok(());
        }
        let mut t: Vec<Triplet<usize, usize, f64>> =
            crate::fem::assembly::entries(&self.k).map(|(r, c, v)| Triplet::new(r, c, v)).collect();
        t.extend(crate::contact::tie::tie_triplets(&ties));
        self.k = sparse(self.dofs(), &t)?;
        self.ties = ties;
        Ok(())
    }

    /// Number of reduced dofs.
    pub fn dofs(&self) -> usize {
        self.sys.reduced_dofs
    }

    /// The pre-run check: every free dof carries lumped mass (a reference point's free
    /// rotation needs inertia, or nodes coupled to it).
    fn check_free_mass(&self) -> Result<(), DiscreteError> {
        let pos = &self.free_position;
        let mut diag_free = vec![0.0; self.free.len()];
        for e in &self.lumped {
            if e.row == e.col && pos[e.row] != usize::MAX && pos[e.col] != usize::MAX {
                diag_free[pos[e.row]] += e.val;
            }
        }
        match diag_free.iter().position(|&m| !(m > 0.0)) {
            Some(i) => Err(DiscreteError::NoMass { at: self.locate(self.free[i]) }),
            None => Ok(()),
        }
    }

    /// A node's three reduced dofs and inverse lumped mass (0 when driven), if it is a
    /// plain node: untied, uncoupled, unfixed, with a diagonal lumped mass. Otherwise why
    /// it is not (kinematic contact by impulses needs plain nodes).
    pub fn plain_node_dofs(&self, g: usize) -> Result<NodeDofs, NodeError> {
        let mut cols = [0usize; 3];
        for (i, col) in cols.iter_mut().enumerate() {
            let row = &self.sys.t_rows[3 * g + i];
            if row.len() != 1 || row[0].1 != 1.0 {
                return Err(NodeError::Constrained);
            }
            *col = row[0].0;
            if self.lumped_coupled[*col] {
                return Err(NodeError::CoupledMass);
            }
        }
        let driven = self.free_position[cols[0]] == usize::MAX;
        let m = self.lumped_diagonal[cols[0]];
        if !driven && !(m > 0.0) {
            return Err(NodeError::NoMass);
        }
        Ok(NodeDofs { node: g, cols, inv_mass: if driven { 0.0 } else { 1.0 / m } })
    }

    /// The lumped mass on reduced dof `q`'s diagonal, kg.
    pub fn lumped_diagonal(&self, q: usize) -> f64 {
        self.lumped_diagonal[q]
    }

    /// The contact pairs of the model. A node that is not plain takes part with no dofs of
    /// its own (an integrator that needs plain nodes checks them itself).
    fn contact_pairs(&self, model: &Model) -> Result<Vec<ContactPair>, DiscreteError> {
        let asm = &model.assembly;
        let dofs = |g: usize| -> Result<NodeDofs, NodeError> {
            Ok(self.plain_node_dofs(g).unwrap_or(NodeDofs { node: g, cols: [usize::MAX; 3], inv_mass: 0.0 }))
        };
        let mut out = Vec::new();
        for c in &model.contacts {
            let error = |why: PairError| DiscreteError::Contact { name: c.name.clone(), why };
            match &c.master {
                ContactMaster::Surface(master) => {
                    let enforcement = match c.enforcement {
                        crate::case::Enforcement::Kinematic => pairing::Enforcement::Kinematic,
                        crate::case::Enforcement::Penalty => {
                            pairing::Enforcement::Penalty(c.penalty_stiffness.unwrap_or(0.0))
                        }
                    };
                    let pair = SurfacePair::new(asm, c, master, enforcement, &dofs).map_err(error)?;
                    out.push(ContactPair::Surface(pair));
                }
                ContactMaster::RigidPlane { point, normal, velocity, amplitude } => {
                    if c.enforcement != crate::case::Enforcement::Kinematic {
                        return Err(DiscreteError::RigidPlaneEnforcement {
                            name: c.name.clone(),
                            why: "a rigid plane takes kinematic enforcement only",
                        });
                    }
                    let part = &asm.parts[c.slave.part];
                    let nodes: Vec<usize> = part
                        .nodes_of_faces(&c.slave.faces)
                        .into_iter()
                        .map(|ln| asm.node_offsets[c.slave.part] + ln)
                        .collect();
                    let area_of = crate::model::tributary_areas(asm, &c.slave);
                    let areas = nodes.iter().map(|g| area_of.get(g).copied().unwrap_or(0.0)).collect();
                    out.push(ContactPair::Plane(PlanePair {
                        name: c.name.clone(),
                        nodes,
                        areas,
                        point: *point,
                        normal: *normal,
                        velocity: *velocity,
                        amplitude: amplitude.clone(),
                        law: c.friction.as_ref().map(FrictionLaw::from),
                    }));
                }
            }
        }
        Ok(out)
    }

    /// The pre-run check of every surface pair: the slave lies over the master and the
    /// two face each other.
    fn check_contacts(&mut self, model: &Model) -> Result<(), DiscreteError> {
        let q = vec![0.0; self.dofs()];
        let pl = self.kinematics.placement(&self.sys, &q);
        for (c, pair) in model.contacts.iter().zip(self.contacts.iter_mut()) {
            if let ContactPair::Surface(p) = pair {
                p.check(&model.assembly, c, &pl, &q)
                    .map_err(|why| DiscreteError::Contact { name: c.name.clone(), why })?;
            }
        }
        Ok(())
    }

    /// The placement (true node positions) for reduced displacements `q`.
    pub fn placement<'a>(&'a self, q: &'a [f64]) -> Placement<'a> {
        self.kinematics.placement(&self.sys, q)
    }

    /// True position of every global node for reduced displacements `q`, m.
    pub fn positions(&self, q: &[f64]) -> Vec<Point> {
        let pl = self.placement(q);
        (0..self.kinematics.x0.len()).map(|n| pl.position(q, n)).collect()
    }

    /// The loads' reduced force at time `t`, N.
    pub fn external_force(&self, t: f64) -> Vec<f64> {
        let mut f = vec![0.0; self.dofs()];
        for l in &self.loads {
            let a = l.amplitude.at(t);
            if a != 0.0 {
                for (x, y) in f.iter_mut().zip(&l.force) {
                    *x += a * y;
                }
            }
        }
        f
    }

    /// Gives the plain (untied, uncoupled, undriven) dofs of every node in the reduced
    /// velocities `v` the velocity field `field(x0)` (m/s at the undeformed position x0,
    /// global axes, with every spin frame at its start); the other dofs keep theirs.
    pub fn set_plain_velocity(&self, v: &mut [f64], field: impl Fn(Point) -> Point) {
        for (n, &x0) in self.kinematics.x0.iter().enumerate() {
            let vl = field(x0);
            for i in 0..3 {
                if let [(p, a)] = self.sys.t_rows[3 * n + i][..] {
                    if a == 1.0 && self.free_position[p] != usize::MAX {
                        v[p] = vl[i];
                    }
                }
            }
        }
    }

    /// A full dof's value in a reduced vector (m or rad, m/s or rad/s).
    pub fn full_value(&self, q: &[f64], dof: usize) -> f64 {
        self.sys.t_rows[dof].iter().map(|&(p, a)| a * q[p]).sum()
    }

    /// The full dof of reference point `name`'s degree of freedom `d` (0..6).
    pub fn reference_dof(&self, model: &Model, name: &str, d: usize) -> Option<usize> {
        self.sys.reference_dof(model, name, d)
    }

    /// The global nodes of contact `k`'s slave nodes (the case's order of contacts).
    pub fn contact_nodes(&self, k: usize) -> Vec<usize> {
        self.contacts[k].slave_nodes()
    }

    /// Tributary areas (m^2) of contact `k`'s slave nodes.
    pub fn contact_areas(&self, k: usize) -> Vec<f64> {
        self.contacts[k].slave_areas()
    }

    /// Where reduced dof `q` lives: the first full dof that maps to it (a reference
    /// point's dof, a node's direction and an element that uses the node, or a bubble).
    pub fn locate(&self, q: usize) -> Location {
        let Some(full) = self.sys.t_rows.iter().position(|row| row.iter().any(|&(p, a)| p == q && a != 0.0)) else {
            return Location::Reduced(q);
        };
        self.locate_full(full)
    }

    /// Where global node `node` lives: its part, its number there and an element that
    /// uses it.
    pub fn locate_node(&self, node: usize) -> Location {
        self.names.node(node)
    }

    /// Where full dof `full` lives.
    pub fn locate_full(&self, full: usize) -> Location {
        self.names.locate(self.sys.numbering(), full)
    }

    /// Where a diverging reduced vector is worst: its first non-finite entry, else its
    /// largest.
    pub fn locate_worst(&self, q: &[f64]) -> Location {
        let bad = q
            .iter()
            .position(|v| !v.is_finite())
            .unwrap_or_else(|| (0..q.len()).max_by(|&a, &b| q[a].abs().total_cmp(&q[b].abs())).unwrap_or(0));
        self.locate(bad)
    }
}
