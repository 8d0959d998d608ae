//! Explicit central differences on the constrained linear system (u = T q): lumped mass
//! (the reduced mass T^T M_lumped T, factored once: it is diagonal but for the blocks that
//! couplings and ties create), velocities at half steps, damping forces lagged half a
//! step, prescribed velocities imposed on their dofs, contact (kinematic against rigid
//! planes and between surfaces, penalty between surfaces; see [`super::surface_contact`]),
//! spin frames for parts that turn through large angles ([`super::placement`]), and an
//! energy account: external work (pressures and the reactions of prescribed motions) =
//! kinetic + strain (penalty springs included) + viscous + contact dissipation + the
//! balance error.

use crate::case::Amplitude;
use crate::fem::assembly::{matvec, sym_matvec2, Sparse};
use crate::fem::element::Formulation;
use crate::fem::system::{ContactState, Motions, System, SystemError};
use crate::model::Model;
use faer::linalg::solvers::Solve;
use faer::sparse::Triplet;

use super::placement::{Placement, SpinFrame};
use super::surface_contact::{self, NodeDofs, SurfacePair};

/// Why the integrator could not start or go on.
#[derive(Debug, thiserror::Error)]
pub enum ExplicitError {
    #[error(transparent)]
    System(#[from] SystemError),
    #[error("the lumped mass is singular: {0}")]
    Mass(String),
    #[error("building the matrices: {0}")]
    Sparse(String),
    #[error("contact {name}: {message}")]
    Contact { name: String, message: String },
    #[error("the solution diverged at step {step}, t = {time:.6} s, {location}: the step may exceed the stable step (a penalty or spring stiffness the estimate missed?) or a part is unsupported; the results up to the previous step are kept")]
    Diverged { step: u64, time: f64, location: String },
}

/// The energy account, J.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Energies {
    /// Work of pressures and of the reactions of prescribed motions.
    pub external_work: f64,
    pub kinetic: f64,
    pub strain: f64,
    /// Dissipated by Rayleigh and discrete dampers.
    pub viscous: f64,
    /// Dissipated at the contact interfaces: friction while sliding, plus the normal
    /// velocity that exact enforcement removes on impact.
    pub friction: f64,
}

impl Energies {
    /// external work - (kinetic + strain + viscous).
    pub fn balance_error(&self) -> f64 {
        self.external_work - (self.kinetic + self.strain + self.viscous + self.friction)
    }
}

struct Load {
    force: Vec<f64>,
    amplitude: Amplitude,
}

/// A kinematic contact pair against a rigid plane.
struct PlaneContact {
    /// Slave nodes: global node, reduced dofs (x, y, z), lumped mass, initial position.
    nodes: Vec<(usize, [usize; 3], f64, crate::mesh::Point)>,
    /// Tributary area of each slave node, m^2.
    areas: Vec<f64>,
    p0: crate::mesh::Point,
    normal: crate::mesh::Point,
    velocity: crate::mesh::Point,
    amplitude: Option<Amplitude>,
    law: Option<crate::case::FrictionLaw>,
}

/// Everything the integrator carries from step to step, for checkpoints (contact states
/// are recomputed by the next step). Restored into an integrator set up from the same
/// case, a run continues to the same bits as one that was never interrupted.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ExplicitState {
    pub time: f64,
    pub steps: u64,
    pub dt: f64,
    pub u: Vec<f64>,
    pub v_half: Vec<f64>,
    pub v: Vec<f64>,
    pub energies: Energies,
    pub last_penalty_energy: f64,
    pub pairs: Vec<super::surface_contact::PairState>,
}

/// Where the pair of each of the case's contacts lives.
#[derive(Debug, Clone, Copy)]
enum PairKind {
    Plane(usize),
    Surface(usize),
}

/// The explicit integrator's state.
pub struct Explicit {
    pub sys: System,
    /// Simulated time of the current state, s.
    pub time: f64,
    pub steps: u64,
    /// Time step, s.
    pub dt: f64,
    /// The stable step estimated from the highest frequency, s.
    pub stable_dt: f64,
    k: Sparse,
    /// Damping other than the stiffness-proportional part: discrete dampers and alpha M.
    c: Sparse,
    /// Rayleigh beta, s: the stiffness-proportional damping force is beta K v.
    beta: f64,
    /// Linear bulk viscosity (none when the case's coefficient is 0).
    bulk: Option<super::bulk_viscosity::BulkViscosity>,
    m: Sparse,
    m_ff: faer::sparse::linalg::solvers::Llt<usize, f64>,
    free: Vec<usize>,
    loads: Vec<Load>,
    driven: Vec<super::loads::Driven>,
    planes: Vec<PlaneContact>,
    pairs: Vec<SurfacePair>,
    kinds: Vec<PairKind>,
    /// The state of every slave node of every contact pair after the last step, in the
    /// order of the case's contacts and of [`Explicit::contact_nodes`].
    pub contact_states: Vec<Vec<crate::contact::NodeContact>>,
    /// Spin frames of the parts that turn through large angles, and of every part and
    /// node the frame (if any) and the part.
    frames: Vec<SpinFrame>,
    part_frame: Vec<Option<usize>>,
    node_part: Vec<usize>,
    /// Reduced displacements at the current step.
    pub u: Vec<f64>,
    /// Reduced velocities at the last half step.
    pub v_half: Vec<f64>,
    /// Reduced velocities at the current step (mean of the half steps around it).
    pub v: Vec<f64>,
    pub energies: Energies,
    last_penalty_energy: f64,
    /// Undeformed position of every global node, m.
    x0: Vec<crate::mesh::Point>,
    /// First global node of each part.
    master_offsets: Vec<usize>,
    /// Part names and element node lists, to name where a divergence starts.
    part_names: Vec<String>,
    part_elements: Vec<Vec<Vec<usize>>>,
}

fn sparse(n: usize, t: &[Triplet<usize, usize, f64>]) -> Result<Sparse, ExplicitError> {
    Sparse::try_new_from_triplets(n, n, t).map_err(|e| ExplicitError::Sparse(format!("{e:?}")))
}

impl Explicit {
    /// Sets up the integrator for a model: condensed C3D8I, contact open, prescribed
    /// motions driven. `dt_cap` (s) caps the step; the step used is the smaller of the
    /// cap and 0.9 of the stable step.
    pub fn new(model: &Model, dt_cap: Option<f64>) -> Result<Explicit, ExplicitError> {
        Explicit::new_scaled(model, dt_cap, None)
    }

    /// [`Explicit::new`] with the mass scaling of a [`super::mass_scaling::MassScaling`].
    pub fn new_scaled(
        model: &Model,
        dt_cap: Option<f64>,
        scaling: Option<&super::mass_scaling::MassScaling>,
    ) -> Result<Explicit, ExplicitError> {
        let factors = scaling.map(|s| s.factors.as_slice());
        let sys = System::build_with(model, Formulation::Condensed, ContactState::Open, Motions::Drive, None)?;
        let red = sys.reduced()?;
        let n = red.ndof;
        // lumped mass in the reduced dofs
        let ml = super::loads::lumped_full_mass(model, &sys, factors);
        let mut mt = Vec::new();
        for (d, &mv) in ml.iter().enumerate() {
            if mv == 0.0 {
                continue;
            }
            let row = &sys.t_rows[d];
            for &(p, a) in row {
                for &(q, b) in row {
                    mt.push(Triplet::new(p, q, a * b * mv));
                }
            }
        }
        let damping = &model.solver.damping;
        // Rayleigh damping: mass-proportional on the lumped mass and the discrete dampers
        // here; the stiffness-proportional part is applied as beta K v in the step
        let ct: Vec<_> = {
            let mut v: Vec<Triplet<usize, usize, f64>> = red.c.clone();
            if damping.rayleigh_alpha != 0.0 {
                v.extend(mt.iter().map(|e| Triplet::new(e.row, e.col, damping.rayleigh_alpha * e.val)));
            }
            v
        };
        let k = sparse(n, &red.k)?;
        let c = sparse(n, &ct)?;
        let m = sparse(n, &mt)?;
        let (driven, free, pos) = super::loads::driven_and_free(model, &sys);
        let mff: Vec<Triplet<usize, usize, f64>> = mt
            .iter()
            .filter(|e| pos[e.row] != usize::MAX && pos[e.col] != usize::MAX)
            .map(|e| Triplet::new(pos[e.row], pos[e.col], e.val))
            .collect();
        // pre-run check: every free dof carries mass (a reference point's free rotation
        // needs inertia, or nodes coupled to it)
        let mut diag_free = vec![0.0; free.len()];
        for e in &mff {
            if e.row == e.col {
                diag_free[e.row] += e.val;
            }
        }
        if let Some(i) = diag_free.iter().position(|&m| !(m > 0.0)) {
            return Err(ExplicitError::Mass(describe_dof(model, &sys, free[i])));
        }
        let m_ff = sparse(free.len(), &mff)?
            .sp_cholesky(faer::Side::Lower)
            .map_err(|e| ExplicitError::Mass(format!("the lumped mass is not positive definite ({e:?})")))?;
        // loads in the reduced dofs: T^T f
        let asm = &model.assembly;
        let loads = super::loads::reduced_pressure_loads(model, &sys)
            .into_iter()
            .map(|(force, amplitude)| Load { force, amplitude })
            .collect();
        // mass column of every reduced dof: its diagonal, and whether it couples to others
        let mut diag = vec![0.0; n];
        let mut coupled = vec![false; n];
        for e in &mt {
            if e.row == e.col {
                diag[e.row] += e.val;
            } else if e.val != 0.0 {
                coupled[e.row] = true;
            }
        }
        // a node taking part in kinematic contact: its plain dofs and inverse mass
        let plain_dofs = |g: usize| -> Result<NodeDofs, String> {
            let mut cols = [0usize; 3];
            for (i, col) in cols.iter_mut().enumerate() {
                let row = &sys.t_rows[3 * g + i];
                if row.len() != 1 || row[0].1 != 1.0 {
                    return Err("it is tied, coupled or fixed; kinematic contact needs free nodes".into());
                }
                *col = row[0].0;
                if coupled[*col] {
                    return Err("its mass is coupled to other dofs (a tie or coupling uses it as a master); kinematic contact needs a diagonal mass".into());
                }
            }
            let driven = pos[cols[0]] == usize::MAX;
            let m = diag[cols[0]];
            if !driven && !(m > 0.0) {
                return Err("it has no mass".into());
            }
            Ok(NodeDofs { node: g, cols, inv_mass: if driven { 0.0 } else { 1.0 / m } })
        };
        let any_dofs =
            |g: usize| -> Result<NodeDofs, String> { Ok(NodeDofs { node: g, cols: [usize::MAX; 3], inv_mass: 0.0 }) };
        let mut planes = Vec::new();
        let mut pairs = Vec::new();
        let mut kinds = Vec::new();
        let contact_error =
            |c: &crate::model::Contact, message: String| ExplicitError::Contact { name: c.name.clone(), message };
        for c in &model.contacts {
            if let crate::model::ContactMaster::Surface(master) = &c.master {
                let (enforcement, dofs): (_, &dyn Fn(usize) -> Result<NodeDofs, String>) = match c.enforcement {
                    crate::case::Enforcement::Kinematic => (surface_contact::Enforcement::Kinematic, &plain_dofs),
                    crate::case::Enforcement::Penalty => {
                        (surface_contact::Enforcement::Penalty(c.penalty_stiffness.unwrap_or(0.0)), &any_dofs)
                    }
                };
                let pair = SurfacePair::new(asm, c, master, enforcement, dofs).map_err(|m| contact_error(c, m))?;
                kinds.push(PairKind::Surface(pairs.len()));
                pairs.push(pair);
                continue;
            }
            let crate::model::ContactMaster::RigidPlane { point, normal, velocity, amplitude } = &c.master else {
                unreachable!("a contact's master is a surface or a rigid plane")
            };
            if c.enforcement != crate::case::Enforcement::Kinematic {
                return Err(contact_error(c, "a rigid plane takes kinematic enforcement only".into()));
            }
            let part = &asm.parts[c.slave.part];
            let mut nodes = Vec::new();
            for ln in part.nodes_of_faces(&c.slave.faces) {
                let g = asm.node_offsets[c.slave.part] + ln;
                let d = plain_dofs(g).map_err(|m| contact_error(c, format!("slave node {}: {m}", ln + 1)))?;
                nodes.push((g, d.cols, diag[d.cols[0]], part.nodes[ln]));
            }
            let area_of = surface_contact::tributary_areas(asm, &c.slave);
            let areas = nodes.iter().map(|n| area_of.get(&n.0).copied().unwrap_or(0.0)).collect();
            kinds.push(PairKind::Plane(planes.len()));
            planes.push(PlaneContact {
                nodes,
                areas,
                p0: *point,
                normal: *normal,
                velocity: *velocity,
                amplitude: amplitude.clone(),
                law: c.friction.clone(),
            });
        }
        let contact_states = kinds
            .iter()
            .map(|k| match *k {
                PairKind::Plane(i) => vec![crate::contact::NodeContact::default(); planes[i].nodes.len()],
                PairKind::Surface(i) => vec![crate::contact::NodeContact::default(); pairs[i].slaves.len()],
            })
            .collect();
        // the penalty springs' own frequency bounds the step: omega^2 = 2 k A / m_slave
        let penalty_dt = pairs
            .iter()
            .filter_map(|p| match p.enforcement {
                surface_contact::Enforcement::Penalty(k) => Some((k, p)),
                _ => None,
            })
            .flat_map(|(k, p)| p.slaves.iter().map(move |sl| (k, sl)))
            .map(|(k, sl)| 2.0 / (2.0 * k * sl.area / ml[3 * sl.dofs.node].max(1e-300)).sqrt())
            .fold(f64::INFINITY, f64::min);
        let (frames, part_frame) = super::placement::spin_frames(model, &sys, &ml);
        let node_part = asm.node_parts();
        let mut ex = Explicit {
            sys,
            time: 0.0,
            steps: 0,
            dt: 0.0,
            stable_dt: 0.0,
            k,
            c,
            beta: damping.rayleigh_beta,
            bulk: (damping.bulk_viscosity > 0.0)
                .then(|| super::bulk_viscosity::BulkViscosity::new(model, damping.bulk_viscosity, factors)),
            m,
            m_ff,
            free,
            loads,
            driven,
            planes,
            pairs,
            kinds,
            contact_states,
            frames,
            part_frame,
            node_part,
            u: vec![0.0; n],
            v_half: vec![0.0; n],
            v: vec![0.0; n],
            energies: Energies::default(),
            last_penalty_energy: 0.0,
            x0: asm.node_positions(),
            master_offsets: asm.node_offsets.clone(),
            part_names: asm.names.clone(),
            part_elements: asm
                .parts
                .iter()
                .map(|p| p.elements.iter().map(|e| e.node_slice().to_vec()).collect())
                .collect(),
        };
        ex.check_contacts(model)?;
        // the highest mode's damping shortens the stable step of central differences:
        // dt = (2 / w) (sqrt(1 + z^2) - z), z = (alpha / w + beta w) / 2
        let undamped = ex.estimate_stable_dt();
        let w = 2.0 / undamped;
        let z = 0.5 * (damping.rayleigh_alpha / w + damping.rayleigh_beta * w)
            + ex.bulk.as_ref().map_or(0.0, |b| b.damping_ratio());
        ex.stable_dt = (undamped * ((1.0 + z * z).sqrt() - z)).min(penalty_dt);
        ex.dt = match dt_cap {
            Some(cap) => cap.min(0.9 * ex.stable_dt),
            None => 0.9 * ex.stable_dt,
        };
        Ok(ex)
    }

    fn solve_free(&self, r: &[f64]) -> Vec<f64> {
        let mut b = faer::Mat::<f64>::zeros(self.free.len(), 1);
        for (i, &d) in self.free.iter().enumerate() {
            b[(i, 0)] = r[d];
        }
        self.m_ff.solve_in_place(b.as_mut());
        (0..self.free.len()).map(|i| b[(i, 0)]).collect()
    }

    /// 2 / omega_max by power iteration on M_ff^-1 K_ff (free dofs), s.
    fn estimate_stable_dt(&self) -> f64 {
        let n = self.u.len();
        let mut x: Vec<f64> = (0..n)
            .map(|i| if self.free.contains(&i) { 1.0 + (i as f64 * 0.754_877_666).fract() } else { 0.0 })
            .collect();
        let mut kx = vec![0.0; n];
        let mut lambda = 0.0;
        for _ in 0..80 {
            matvec(&self.k, &x, &mut kx);
            let y = self.solve_free(&kx);
            let mut xn = vec![0.0; n];
            for (i, &d) in self.free.iter().enumerate() {
                xn[d] = y[i];
            }
            let norm = xn.iter().map(|v| v * v).sum::<f64>().sqrt();
            if !(norm > 0.0) {
                break;
            }
            let dot: f64 = xn.iter().zip(&x).map(|(a, b)| a * b).sum::<f64>() / x.iter().map(|v| v * v).sum::<f64>();
            lambda = dot.max(lambda);
            x = xn.iter().map(|v| v / norm).collect();
        }
        // the power iteration approaches omega_max^2 from below: take a 5% margin
        if lambda > 0.0 {
            2.0 / (1.05 * lambda).sqrt()
        } else {
            f64::INFINITY
        }
    }

    /// Advances one step.
    pub fn step(&mut self) -> Result<(), ExplicitError> {
        let n = self.u.len();
        let dt = self.dt;
        let t = self.time;
        // K u and K v in one pass over K; the damping force is lagged half a step
        let mut ku = vec![0.0; n];
        let mut kv = vec![0.0; n];
        sym_matvec2(&self.k, &self.u, &self.v_half, &mut ku, &mut kv);
        let mut cv = vec![0.0; n];
        matvec(&self.c, &self.v_half, &mut cv);
        for (c, k) in cv.iter_mut().zip(&kv) {
            *c += self.beta * k;
        }
        if let Some(bulk) = &self.bulk {
            // element loop on the full nodal velocities, back through T^T
            let nd = self.sys.node_dofs;
            let v_full: Vec<f64> = (0..nd).map(|d| self.full_value(&self.v_half, d)).collect();
            let mut f_full = vec![0.0; nd];
            bulk.add_forces(&v_full, &mut f_full);
            for (d, &f) in f_full.iter().enumerate() {
                if f != 0.0 {
                    for &(q, a) in &self.sys.t_rows[d] {
                        cv[q] -= a * f;
                    }
                }
            }
        }
        let mut fext = vec![0.0; n];
        for l in &self.loads {
            let a = l.amplitude.at(t);
            if a != 0.0 {
                for (f, &g) in fext.iter_mut().zip(&l.force) {
                    *f += a * g;
                }
            }
        }
        // penalty contact forces (full dofs -> reduced through T^T)
        let fpen_full = self.penalty_forces();
        let mut fpen = vec![0.0; n];
        for &(d, f) in &fpen_full {
            for &(q, a) in &self.sys.t_rows[d] {
                fpen[q] += a * f;
            }
        }
        let r: Vec<f64> = (0..n).map(|i| fext[i] - ku[i] - cv[i] + fpen[i]).collect();
        let a_free = self.solve_free(&r);
        let mut v_new = self.v_half.clone();
        for (i, &d) in self.free.iter().enumerate() {
            v_new[d] += dt * a_free[i];
        }
        for dr in &self.driven {
            v_new[dr.dof] = dr.velocity * dr.amplitude.at(t + 0.5 * dt);
        }
        // kinematic contact between surfaces, on the predicted end-of-step placement
        let impulses = self.kinematic_contact(&mut v_new);
        // kinematic contact on rigid planes: correct the slave nodes' velocities; the
        // contact forces' work splits into the plane's (external) and the dissipated
        let mut plane_work = 0.0;
        let mut contact_power_terms: Vec<(usize, f64, f64)> = Vec::new(); // (dof, force, plane velocity)
        for (kind, states) in self.kinds.iter().zip(self.contact_states.iter_mut()) {
            let PairKind::Plane(i) = *kind else { continue };
            let pc = &self.planes[i];
            let amp = pc.amplitude.as_ref().map_or(1.0, |a| a.at(t + 0.5 * dt));
            let vp = pc.velocity * amp;
            for (k, &(_, cols, mass, x0)) in pc.nodes.iter().enumerate() {
                let mut v = crate::mesh::Point::new(v_new[cols[0]], v_new[cols[1]], v_new[cols[2]]);
                let v_before = v;
                let x_next = x0 + crate::mesh::Point::new(self.u[cols[0]], self.u[cols[1]], self.u[cols[2]]) + v * dt;
                let plane = crate::contact::Plane { point: pc.p0, normal: pc.normal, velocity: vp };
                let nc = crate::contact::rigid_plane_correction(pc.law.as_ref(), mass, dt, x_next, &mut v, &plane);
                states[k] = nc;
                if nc.state != crate::contact::State::Separated {
                    for i in 0..3 {
                        v_new[cols[i]] = v[i];
                        let f = mass * (v[i] - v_before[i]) / dt;
                        contact_power_terms.push((cols[i], f, vp[i]));
                    }
                }
            }
        }
        // the state at step n: velocity, energies, work
        let v_n: Vec<f64> = (0..n).map(|i| 0.5 * (self.v_half[i] + v_new[i])).collect();
        let a_n: Vec<f64> = (0..n).map(|i| (v_new[i] - self.v_half[i]) / dt).collect();
        let mut ma = vec![0.0; n];
        matvec(&self.m, &a_n, &mut ma);
        // the force the outside applies: pressures on every dof, plus the reaction that
        // keeps each driven dof on its prescribed motion
        let mut f_out = fext.clone();
        for dr in &self.driven {
            let d = dr.dof;
            f_out[d] = ma[d] + ku[d] + cv[d];
        }
        for &(_, f, vp) in &contact_power_terms {
            plane_work += f * vp;
        }
        let mut contact_dissipation: f64 = contact_power_terms.iter().map(|&(d, f, vp)| -f * (v_n[d] - vp)).sum();
        if !impulses.is_empty() {
            let pl = self.placement(&self.u).with_velocity(&v_n);
            for im in &impulses {
                let vm: crate::mesh::Point = im.masters.iter().map(|&(g, w, _)| pl.velocity(&v_n, g) * w).sum();
                contact_dissipation -= im.force.dot(&(pl.velocity(&v_n, im.slave) - vm));
                // the share of constrained master nodes is the constraint's work
                for &(g, w, _) in im.masters.iter().filter(|m| !m.2) {
                    plane_work += w * im.force.dot(&pl.velocity(&v_n, g));
                }
            }
        }
        let mut mv = vec![0.0; n];
        matvec(&self.m, &v_n, &mut mv);
        let e = &mut self.energies;
        // rectangle rule at the integer steps: for inertia forces it telescopes exactly
        // (sum of M a_k v_k dt = M/2 v^2 at the half step), so once accelerations stop
        // the work matches the kinetic energy; while a prescribed motion accelerates, the
        // account lags by about M v a dt / 2
        e.external_work += dt * (f_out.iter().zip(&v_n).map(|(f, v)| f * v).sum::<f64>() + plane_work);
        // the work of the damping force the step applied
        e.viscous += dt * cv.iter().zip(&v_n).map(|(f, v)| f * v).sum::<f64>();
        e.friction += dt * contact_dissipation;
        // penalty contact: its forces' work on the bodies, less the energy its springs
        // hold, is what friction dissipated
        let pen_power: f64 = fpen.iter().zip(&v_n).map(|(f, v)| f * v).sum();
        let pen_energy: f64 = self.pairs.iter().map(|p| p.energy).sum();
        e.friction += -dt * pen_power - (pen_energy - self.last_penalty_energy);
        self.last_penalty_energy = pen_energy;
        e.kinetic = 0.5 * mv.iter().zip(&v_n).map(|(a, b)| a * b).sum::<f64>();
        e.strain = 0.5 * ku.iter().zip(&self.u).map(|(a, b)| a * b).sum::<f64>() + pen_energy;
        if !e.kinetic.is_finite() || !e.strain.is_finite() {
            let location = self.locate_non_finite(&v_new);
            return Err(ExplicitError::Diverged { step: self.steps, time: t, location });
        }
        self.v = v_n;
        for i in 0..n {
            self.u[i] += dt * v_new[i];
        }
        self.v_half = v_new;
        self.time = t + dt;
        self.steps += 1;
        Ok(())
    }

    /// Where a diverging reduced vector is worst (its first non-finite entry, else its
    /// largest): the part, node and an element that uses it, or the reference point.
    fn locate_non_finite(&self, q: &[f64]) -> String {
        let bad = q
            .iter()
            .position(|v| !v.is_finite())
            .unwrap_or_else(|| (0..q.len()).max_by(|&a, &b| q[a].abs().total_cmp(&q[b].abs())).unwrap_or(0));
        let Some(full) = self.sys.t_rows.iter().position(|row| row.iter().any(|&(p, _)| p == bad)) else {
            return format!("reduced dof {bad}");
        };
        if full >= self.sys.rp_offset {
            return format!("reference point {}", (full - self.sys.rp_offset) / 6 + 1);
        }
        let node = full / 3;
        let part = self.master_offsets.partition_point(|&o| o <= node) - 1;
        let local = node - self.master_offsets[part];
        let element = self.part_elements.get(part).and_then(|els| els.iter().position(|e| e.contains(&local)));
        format!(
            "part {}, node {}{}",
            self.part_names.get(part).cloned().unwrap_or_default(),
            local + 1,
            element.map(|e| format!(", element {}", e + 1)).unwrap_or_default()
        )
    }

    /// Starts from the velocity field `v(x0)` (m/s at the undeformed position x0, global
    /// axes; call it before the first step): every node's plain (untied, uncoupled, undriven) dofs take it; the others
    /// keep theirs.
    pub fn set_initial_velocity(&mut self, v: impl Fn(crate::mesh::Point) -> crate::mesh::Point) {
        let driven: std::collections::HashSet<usize> = self.driven.iter().map(|d| d.dof).collect();
        let mut out = self.v_half.clone();
        for n in 0..self.x0.len() {
            // at the start every spin frame is the identity
            let vl = v(self.x0[n]);
            for i in 0..3 {
                if let [(p, a)] = self.sys.t_rows[3 * n + i][..] {
                    if a == 1.0 && !driven.contains(&p) {
                        out[p] = vl[i];
                    }
                }
            }
        }
        self.v_half = out.clone();
        self.v = out;
    }

    /// The state to write in a checkpoint.
    pub fn state(&self) -> ExplicitState {
        ExplicitState {
            time: self.time,
            steps: self.steps,
            dt: self.dt,
            u: self.u.clone(),
            v_half: self.v_half.clone(),
            v: self.v.clone(),
            energies: self.energies,
            last_penalty_energy: self.last_penalty_energy,
            pairs: self.pairs.iter().map(|p| p.state()).collect(),
        }
    }

    /// Continues from a checkpoint's state; the integrator must come from the same case.
    pub fn restore(&mut self, st: &ExplicitState) -> Result<(), String> {
        let n = self.u.len();
        if st.u.len() != n || st.v_half.len() != n || st.v.len() != n || st.pairs.len() != self.pairs.len() {
            return Err(format!(
                "the checkpoint is of another model ({} dofs and {} surface pairs; this case has {n} and {})",
                st.u.len(),
                st.pairs.len(),
                self.pairs.len()
            ));
        }
        if st.dt.to_bits() != self.dt.to_bits() {
            return Err(format!("the checkpoint's step {:e} s is not this case's {:e} s", st.dt, self.dt));
        }
        for (p, s) in self.pairs.iter_mut().zip(&st.pairs) {
            p.restore(s)?;
        }
        self.time = st.time;
        self.steps = st.steps;
        self.u = st.u.clone();
        self.v_half = st.v_half.clone();
        self.v = st.v.clone();
        self.energies = st.energies;
        self.last_penalty_energy = st.last_penalty_energy;
        Ok(())
    }

    /// The placement (true node positions) for reduced displacements `q`.
    pub fn placement<'a>(&'a self, q: &'a [f64]) -> Placement<'a> {
        Placement::new(&self.sys, &self.x0, &self.node_part, &self.part_frame, &self.frames, q)
    }

    /// True position of every global node at the current step, m.
    pub fn positions(&self) -> Vec<crate::mesh::Point> {
        let pl = self.placement(&self.u);
        (0..self.x0.len()).map(|n| pl.position(&self.u, n)).collect()
    }

    /// The mean turning rate of each part with a spin axis about that axis at the current
    /// step (rad/s), by part.
    pub fn spin_rates(&self) -> Vec<Option<f64>> {
        self.part_frame.iter().map(|f| f.map(|f| self.frames[f].angle(&self.v))).collect()
    }

    /// The centre (m) and unit axis of part `part`'s spin frame, if it has one.
    pub fn spin_axis(&self, part: usize) -> Option<(crate::mesh::Point, crate::mesh::Point)> {
        self.part_frame.get(part).copied().flatten().map(|f| (self.frames[f].centre, self.frames[f].axis))
    }

    /// The mean angle of each part with a spin axis about that axis (rad), by part.
    pub fn spin_angles(&self) -> Vec<Option<f64>> {
        self.part_frame.iter().map(|f| f.map(|f| self.frames[f].angle(&self.u))).collect()
    }

    /// The pre-run check of every surface pair: the slave lies over the master and the
    /// two face each other.
    fn check_contacts(&mut self, model: &Model) -> Result<(), ExplicitError> {
        let pl = Placement::new(&self.sys, &self.x0, &self.node_part, &self.part_frame, &self.frames, &self.u);
        for (c, kind) in model.contacts.iter().zip(&self.kinds) {
            let PairKind::Surface(i) = *kind else { continue };
            self.pairs[i]
                .check(&model.assembly, c, &pl, &self.u)
                .map_err(|message| ExplicitError::Contact { name: c.name.clone(), message })?;
        }
        Ok(())
    }

    /// Applies the kinematic surface pairs to the end-of-step velocities `v_new`.
    /// The turning parts' shares of the impulses are applied to the whole parts through
    /// the mass (one more solve), so that sticking holds in true space.
    fn kinematic_contact(&mut self, v_new: &mut [f64]) -> Vec<surface_contact::Impulse> {
        let mut out = Vec::new();
        if !self.pairs.iter().any(|p| matches!(p.enforcement, surface_contact::Enforcement::Kinematic)) {
            return out;
        }
        let q_next: Vec<f64> = self.u.iter().zip(v_new.iter()).map(|(u, v)| u + self.dt * v).collect();
        let mut pl = Placement::new(&self.sys, &self.x0, &self.node_part, &self.part_frame, &self.frames, &q_next)
            .with_velocity(v_new);
        for (kind, states) in self.kinds.iter().zip(self.contact_states.iter_mut()) {
            let PairKind::Surface(i) = *kind else { continue };
            let pair = &mut self.pairs[i];
            if matches!(pair.enforcement, surface_contact::Enforcement::Kinematic) {
                out.extend(pair.correct(&mut pl, &q_next, v_new, self.dt, states));
            }
        }
        if pl.shares.iter().any(|s| *s != crate::mesh::Point::zeros()) {
            let mut full = Vec::new();
            pl.spread(&pl.shares, &mut full);
            let mut r = vec![0.0; v_new.len()];
            for (d, p) in full {
                for &(q, a) in &self.sys.t_rows[d] {
                    r[q] += a * p;
                }
            }
            let dv = self.solve_free(&r);
            for (i, &d) in self.free.iter().enumerate() {
                v_new[d] += dv[i];
            }
        }
        out
    }

    /// Penalty contact forces of the current state as (full dof, force) pairs; updates
    /// the sticking springs, the states and the stored energy.
    fn penalty_forces(&mut self) -> Vec<(usize, f64)> {
        let mut out = Vec::new();
        if !self.pairs.iter().any(|p| matches!(p.enforcement, surface_contact::Enforcement::Penalty(_))) {
            return out;
        }
        let pl = Placement::new(&self.sys, &self.x0, &self.node_part, &self.part_frame, &self.frames, &self.u)
            .with_velocity(&self.v_half);
        let mut spread = vec![crate::mesh::Point::zeros(); self.frames.len()];
        for (kind, states) in self.kinds.iter().zip(self.contact_states.iter_mut()) {
            let PairKind::Surface(i) = *kind else { continue };
            let pair = &mut self.pairs[i];
            if let surface_contact::Enforcement::Penalty(k) = pair.enforcement {
                pair.penalty_forces(&pl, &self.u, &self.v_half, self.dt, k, states, &mut out, &mut spread);
            }
        }
        pl.spread(&spread, &mut out);
        out
    }

    /// The static displacement (reduced dofs) under the loads at time `t`, with the
    /// driven dofs held at zero: K_ff u_f = f_f.
    pub fn static_solution(&self, t: f64) -> Result<Vec<f64>, ExplicitError> {
        let n = self.u.len();
        let mut pos = vec![usize::MAX; n];
        for (i, &d) in self.free.iter().enumerate() {
            pos[d] = i;
        }
        let sym = self.k.symbolic();
        let (cp, ri, vals) = (sym.col_ptr(), sym.row_idx(), self.k.val());
        let mut trip = Vec::new();
        for c in 0..n {
            for p in cp[c]..cp[c + 1] {
                if pos[ri[p]] != usize::MAX && pos[c] != usize::MAX {
                    trip.push(Triplet::new(pos[ri[p]], pos[c], vals[p]));
                }
            }
        }
        let kff = sparse(self.free.len(), &trip)?
            .sp_cholesky(faer::Side::Lower)
            .map_err(|e| ExplicitError::Sparse(format!("the stiffness is singular: {e:?}")))?;
        let mut b = faer::Mat::<f64>::zeros(self.free.len(), 1);
        for l in &self.loads {
            let a = l.amplitude.at(t);
            for (i, &d) in self.free.iter().enumerate() {
                b[(i, 0)] += a * l.force[d];
            }
        }
        kff.solve_in_place(b.as_mut());
        let mut u = vec![0.0; n];
        for (i, &d) in self.free.iter().enumerate() {
            u[d] = b[(i, 0)];
        }
        Ok(u)
    }

    /// A full dof's value in a reduced vector (m or rad).
    pub fn full_value(&self, q: &[f64], dof: usize) -> f64 {
        self.sys.t_rows[dof].iter().map(|&(p, a)| a * q[p]).sum()
    }

    /// Displacement of a full dof at the current step (m or rad).
    pub fn full_displacement(&self, dof: usize) -> f64 {
        self.sys.t_rows[dof].iter().map(|&(p, a)| a * self.u[p]).sum()
    }

    /// Velocity of a full dof at the current step (m/s or rad/s).
    pub fn full_velocity(&self, dof: usize) -> f64 {
        self.sys.t_rows[dof].iter().map(|&(p, a)| a * self.v[p]).sum()
    }

    /// The full dof of reference point `name`'s degree of freedom `d` (0..6).
    pub fn reference_dof(&self, model: &Model, name: &str, d: usize) -> Option<usize> {
        self.sys.reference_dof(model, name, d)
    }

    /// Tributary areas (m^2) of the slave nodes of contact `k` (the case's order), in
    /// the order of [`Explicit::contact_states`].
    pub fn contact_areas(&self, k: usize) -> Vec<f64> {
        match self.kinds[k] {
            PairKind::Plane(i) => self.planes[i].areas.clone(),
            PairKind::Surface(i) => self.pairs[i].slaves.iter().map(|s| s.area).collect(),
        }
    }

    /// The global node numbers of the slave nodes of contact `k`.
    pub fn contact_nodes(&self, k: usize) -> Vec<usize> {
        match self.kinds[k] {
            PairKind::Plane(i) => self.planes[i].nodes.iter().map(|n| n.0).collect(),
            PairKind::Surface(i) => self.pairs[i].slave_nodes(),
        }
    }

    /// Gauss-Seidel sweeps and the worst last velocity change (m/s) of the kinematic
    /// surface pair of contact `k` in the last step.
    pub fn contact_sweeps(&self, k: usize) -> Option<(usize, f64)> {
        match self.kinds[k] {
            PairKind::Surface(i) => Some((self.pairs[i].last_sweeps, self.pairs[i].last_residual)),
            PairKind::Plane(_) => None,
        }
    }

    /// The number of reduced dofs.
    pub fn dofs(&self) -> usize {
        self.u.len()
    }
}

/// What a reduced dof is, for messages: the reference point and its degree of freedom, or
/// the part and node.
fn describe_dof(model: &Model, sys: &System, q: usize) -> String {
    const NAMES: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];
    let Some(full) = sys.t_rows.iter().position(|row| row.iter().any(|&(p, a)| p == q && a != 0.0)) else {
        return format!("reduced dof {q} has no mass");
    };
    if full >= sys.rp_offset {
        let r = (full - sys.rp_offset) / 6;
        let d = (full - sys.rp_offset) % 6;
        let name = model.reference_points.get(r).map_or("?", |r| r.name.as_str());
        return format!(
            "reference point {name}, dof {}, is free but has no {} and no nodes coupled to it: give it {} in the case, hold it in a boundary, or leave the dof out of free_dofs",
            NAMES[d],
            if d < 3 { "mass" } else { "inertia" },
            if d < 3 { "a mass" } else { "an inertia" }
        );
    }
    if full >= sys.node_dofs {
        return format!("bubble dof {full} has no mass");
    }
    let node = full / 3;
    let part = model.assembly.node_offsets.partition_point(|&o| o <= node) - 1;
    format!(
        "part {}, node {} has no mass (is its part's density zero?)",
        model.assembly.names[part],
        node - model.assembly.node_offsets[part] + 1
    )
}
