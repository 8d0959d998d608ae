//! Explicit central differences on the discretised model ([`crate::discrete`]): lumped
//! mass (the reduced mass T^T M_lumped T, factored once: it is diagonal but for the blocks
//! that couplings and ties create), velocities at half steps, damping forces (Rayleigh,
//! discrete dampers, bulk viscosity) lagged half a step, prescribed velocities imposed on
//! their dofs, contact (kinematic against rigid planes and between surfaces by impulses,
//! penalty between surfaces; see [`crate::contact`]), and the energy account: external
//! work (pressures and the reactions of prescribed motions) = kinetic + strain (penalty
//! springs included) + viscous + contact dissipation + the balance error.

use super::error::StepError;
use super::state::{Checkpoint, CheckpointError, State, CHECKPOINT_FORMAT};
use crate::contact::impulse::Impulse;
use crate::contact::pairing;
use crate::contact::rigid_plane::{rigid_plane_correction, Plane};
use crate::contact::settings::ContactSettings;
use crate::contact::ContactPair;
use crate::discrete::{DiscreteError, Discretised};
use crate::fem::assembly::{matvec, sym_matvec2, Sparse};
use crate::mesh::Point;
use crate::model::Model;
use faer::linalg::solvers::Solve;
use faer::sparse::Triplet;

/// What the explicit scheme carries besides the [`State`]: the velocities at the last
/// half step and the energy the penalty springs held after the last step.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExplicitExtras {
    pub v_half: Vec<f64>,
    pub last_penalty_energy: f64,
}

/// A rigid plane's slave node: its reduced dofs (x, y, z) and lumped mass, kg.
type PlaneNode = ([usize; 3], f64);

/// The explicit integrator.
pub struct Explicit {
    /// The discretised model it steps.
    pub disc: Discretised,
    /// The state after the last step.
    pub state: State,
    /// The stable step estimated from the highest frequency, s.
    pub stable_dt: f64,
    /// Damping other than the stiffness-proportional part: discrete dampers and alpha M.
    c: Sparse,
    /// Rayleigh beta, s: the stiffness-proportional damping force is beta K v.
    beta: f64,
    /// Linear bulk viscosity (none when the case's coefficient is 0).
    bulk: Option<super::bulk_viscosity::BulkViscosity>,
    /// The lumped mass, and its factor over the free dofs.
    m: Sparse,
    m_ff: faer::sparse::linalg::solvers::Llt<usize, f64>,
    /// Per contact: for a rigid plane, each slave node's reduced dofs and lumped mass.
    plane_dofs: Vec<Option<Vec<PlaneNode>>>,
    /// Reduced velocities at the last half step.
    pub v_half: Vec<f64>,
    last_penalty_energy: f64,
    /// The contact solvers' settings.
    pub contact_settings: ContactSettings,
}

impl Explicit {
    /// Sets up the integrator for a model: condensed C3D8I, contact open, prescribed
    /// motions driven. `dt_cap` (s) caps the step; the step used is the smaller of the
    /// cap and 0.9 of the stable step.
    pub fn new(model: &Model, dt_cap: Option<f64>) -> Result<Explicit, DiscreteError> {
        Explicit::new_scaled(model, dt_cap, None)
    }

    /// [`Explicit::new`] with the mass scaling of a [`super::mass_scaling::MassScaling`].
    pub fn new_scaled(
        model: &Model,
        dt_cap: Option<f64>,
        scaling: Option<&super::mass_scaling::MassScaling>,
    ) -> Result<Explicit, DiscreteError> {
        let factors = scaling.map(|s| s.factors.as_slice());
        let disc = Discretised::build(model, factors)?;
        Explicit::on(disc, model, dt_cap, factors)
    }

    /// The integrator on a discretised model (built with the mass scaling's
    /// `density_factors`, if any).
    pub fn on(
        disc: Discretised,
        model: &Model,
        dt_cap: Option<f64>,
        density_factors: Option<&[Vec<f64>]>,
    ) -> Result<Explicit, DiscreteError> {
        let n = disc.dofs();
        let damping = &model.solver.damping;
        // Rayleigh damping: mass-proportional on the lumped mass and the discrete dampers
        // here; the stiffness-proportional part is applied as beta K v in the step
        let mt = &disc.lumped;
        let ct: Vec<_> = {
            let mut v: Vec<Triplet<usize, usize, f64>> = disc.damper_triplets.clone();
            if damping.rayleigh_alpha != 0.0 {
                v.extend(mt.iter().map(|e| Triplet::new(e.row, e.col, damping.rayleigh_alpha * e.val)));
            }
            v
        };
        let sparse = |t: &[Triplet<usize, usize, f64>]| {
            Sparse::try_new_from_triplets(n, n, t).map_err(|e| DiscreteError::Sparse(format!("{e:?}")))
        };
        let c = sparse(&ct)?;
        let m = sparse(mt)?;
        let pos = &disc.free_position;
        let mff: Vec<Triplet<usize, usize, f64>> = mt
            .iter()
            .filter(|e| pos[e.row] != usize::MAX && pos[e.col] != usize::MAX)
            .map(|e| Triplet::new(pos[e.row], pos[e.col], e.val))
            .collect();
        let m_ff = Sparse::try_new_from_triplets(disc.free.len(), disc.free.len(), &mff)
            .map_err(|e| DiscreteError::Sparse(format!("{e:?}")))?;
        let m_ff =
            disc.factor_free(&m_ff, "the lumped mass", "a free dof without mass, or a coupling that leaves one")?;
        // kinematic contact by impulses needs plain slave nodes with a diagonal mass
        let mut plane_dofs = Vec::new();
        for (c, pair) in model.contacts.iter().zip(&disc.contacts) {
            let slave = |g: usize| {
                let node = g - model.assembly.node_offsets[c.slave.part] + 1;
                disc.plain_node_dofs(g).map_err(|why| DiscreteError::Contact {
                    name: c.name.clone(),
                    why: pairing::PairError::SlaveNode { node, why },
                })
            };
            match pair {
                ContactPair::Surface(p) => {
                    if matches!(p.enforcement, pairing::Enforcement::Kinematic) {
                        for g in p.slave_nodes() {
                            slave(g)?;
                        }
                    }
                    plane_dofs.push(None);
                }
                ContactPair::Plane(p) => {
                    let mut dofs = Vec::new();
                    for &g in &p.nodes {
                        let d = slave(g)?;
                        dofs.push((d.cols, disc.lumped_diagonal(d.cols[0])));
                    }
                    plane_dofs.push(Some(dofs));
                }
            }
        }
        // the penalty springs' own frequency bounds the step: omega^2 = 2 k A / m_slave
        let ml = &disc.lumped_full;
        let penalty_dt = disc
            .contacts
            .iter()
            .filter_map(ContactPair::as_surface)
            .filter_map(|p| match p.enforcement {
                pairing::Enforcement::Penalty(k) => Some((k, p)),
                _ => None,
            })
            .flat_map(|(k, p)| p.slaves.iter().map(move |sl| (k, sl)))
            .map(|(k, sl)| 2.0 / (2.0 * k * sl.area / ml[3 * sl.dofs.node].max(1e-300)).sqrt())
            .fold(f64::INFINITY, f64::min);
        let state = State::at_rest(n, 0.0, disc.contacts.iter().map(|c| c.slave_nodes().len()));
        let mut ex = Explicit {
            state,
            stable_dt: 0.0,
            c,
            beta: damping.rayleigh_beta,
            bulk: (damping.bulk_viscosity > 0.0)
                .then(|| super::bulk_viscosity::BulkViscosity::new(model, damping.bulk_viscosity, density_factors)),
            m,
            m_ff,
            plane_dofs,
            v_half: vec![0.0; n],
            last_penalty_energy: 0.0,
            contact_settings: ContactSettings::default(),
            disc,
        };
        // the highest mode's damping shortens the stable step of central differences:
        // dt = (2 / w) (sqrt(1 + z^2) - z), z = (alpha / w + beta w) / 2
        let undamped = ex.estimate_stable_dt();
        let w = 2.0 / undamped;
        let z = 0.5 * (damping.rayleigh_alpha / w + damping.rayleigh_beta * w)
            + ex.bulk.as_ref().map_or(0.0, |b| b.damping_ratio());
        ex.stable_dt = (undamped * ((1.0 + z * z).sqrt() - z)).min(penalty_dt);
        ex.state.dt = match dt_cap {
            Some(cap) => cap.min(0.9 * ex.stable_dt),
            None => 0.9 * ex.stable_dt,
        };
        Ok(ex)
    }

    fn solve_free(&self, r: &[f64]) -> Vec<f64> {
        let free = &self.disc.free;
        let mut b = faer::Mat::<f64>::zeros(free.len(), 1);
        for (i, &d) in free.iter().enumerate() {
            b[(i, 0)] = r[d];
        }
        self.m_ff.solve_in_place(b.as_mut());
        (0..free.len()).map(|i| b[(i, 0)]).collect()
    }

    /// 2 / omega_max by power iteration on M_ff^-1 K_ff (free dofs), s.
    fn estimate_stable_dt(&self) -> f64 {
        let n = self.state.q.len();
        let free = &self.disc.free;
        let mut x: Vec<f64> =
            (0..n).map(|i| if free.contains(&i) { 1.0 + (i as f64 * 0.754_877_666).fract() } else { 0.0 }).collect();
        let mut kx = vec![0.0; n];
        let mut lambda = 0.0;
        for _ in 0..80 {
            matvec(&self.disc.k, &x, &mut kx);
            let y = self.solve_free(&kx);
            let mut xn = vec![0.0; n];
            for (i, &d) in free.iter().enumerate() {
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
    pub fn step(&mut self) -> Result<(), StepError> {
        let n = self.state.q.len();
        let dt = self.state.dt;
        let t = self.state.time;
        // K u and K v in one pass over K; the damping force is lagged half a step
        let mut ku = vec![0.0; n];
        let mut kv = vec![0.0; n];
        sym_matvec2(&self.disc.k, &self.state.q, &self.v_half, &mut ku, &mut kv);
        let mut cv = vec![0.0; n];
        matvec(&self.c, &self.v_half, &mut cv);
        for (c, k) in cv.iter_mut().zip(&kv) {
            *c += self.beta * k;
        }
        if let Some(bulk) = &self.bulk {
            // element loop on the full nodal velocities, back through T^T
            let nd = self.disc.sys.node_dofs;
            let v_full: Vec<f64> = (0..nd).map(|d| self.disc.full_value(&self.v_half, d)).collect();
            let mut f_full = vec![0.0; nd];
            bulk.add_forces(&v_full, &mut f_full);
            for (d, &f) in f_full.iter().enumerate() {
                if f != 0.0 {
                    for &(q, a) in &self.disc.sys.t_rows[d] {
                        cv[q] -= a * f;
                    }
                }
            }
        }
        let mut fext = vec![0.0; n];
        for l in &self.disc.loads {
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
            for &(q, a) in &self.disc.sys.t_rows[d] {
                fpen[q] += a * f;
            }
        }
        let r: Vec<f64> = (0..n).map(|i| fext[i] - ku[i] - cv[i] + fpen[i]).collect();
        let a_free = self.solve_free(&r);
        let mut v_new = self.v_half.clone();
        for (i, &d) in self.disc.free.iter().enumerate() {
            v_new[d] += dt * a_free[i];
        }
        for dr in &self.disc.driven {
            v_new[dr.dof] = dr.velocity * dr.amplitude.at(t + 0.5 * dt);
        }
        // kinematic contact between surfaces, on the predicted end-of-step placement
        let impulses = self.kinematic_contact(&mut v_new);
        // kinematic contact on rigid planes: correct the slave nodes' velocities; the
        // contact forces' work splits into the plane's (external) and the dissipated
        let mut plane_work = 0.0;
        let mut contact_power_terms: Vec<(usize, f64, f64)> = Vec::new(); // (dof, force, plane velocity)
        let x0 = &self.disc.kinematics.x0;
        let planes = self.disc.contacts.iter().zip(&self.plane_dofs).zip(self.state.contact.iter_mut());
        for ((pair, dofs), states) in planes {
            let (ContactPair::Plane(pc), Some(dofs)) = (pair, dofs) else { continue };
            let amp = pc.amplitude.as_ref().map_or(1.0, |a| a.at(t + 0.5 * dt));
            let vp = pc.velocity * amp;
            for (k, (&(cols, mass), &g)) in dofs.iter().zip(&pc.nodes).enumerate() {
                let q = &self.state.q;
                let mut v = Point::new(v_new[cols[0]], v_new[cols[1]], v_new[cols[2]]);
                let v_before = v;
                let x_next = x0[g] + Point::new(q[cols[0]], q[cols[1]], q[cols[2]]) + v * dt;
                let plane = Plane { point: pc.point, normal: pc.normal, velocity: vp };
                let nc = rigid_plane_correction(pc.law.as_ref(), mass, dt, x_next, &mut v, &plane);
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
        for dr in &self.disc.driven {
            let d = dr.dof;
            f_out[d] = ma[d] + ku[d] + cv[d];
        }
        for &(_, f, vp) in &contact_power_terms {
            plane_work += f * vp;
        }
        let mut contact_dissipation: f64 = contact_power_terms.iter().map(|&(d, f, vp)| -f * (v_n[d] - vp)).sum();
        if !impulses.is_empty() {
            let pl = self.disc.placement(&self.state.q).with_velocity(&v_n);
            for im in &impulses {
                let vm: Point = im.masters.iter().map(|&(g, w, _)| pl.velocity(&v_n, g) * w).sum();
                contact_dissipation -= im.force.dot(&(pl.velocity(&v_n, im.slave) - vm));
                // the share of constrained master nodes is the constraint's work
                for &(g, w, _) in im.masters.iter().filter(|m| !m.2) {
                    plane_work += w * im.force.dot(&pl.velocity(&v_n, g));
                }
            }
        }
        let mut mv = vec![0.0; n];
        matvec(&self.m, &v_n, &mut mv);
        let e = &mut self.state.energies;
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
        let pen_energy: f64 = self.disc.contacts.iter().filter_map(ContactPair::as_surface).map(|p| p.energy).sum();
        e.friction += -dt * pen_power - (pen_energy - self.last_penalty_energy);
        self.last_penalty_energy = pen_energy;
        e.kinetic = 0.5 * mv.iter().zip(&v_n).map(|(a, b)| a * b).sum::<f64>();
        e.strain = 0.5 * ku.iter().zip(&self.state.q).map(|(a, b)| a * b).sum::<f64>() + pen_energy;
        if !e.kinetic.is_finite() || !e.strain.is_finite() {
            let at = self.disc.locate_worst(&v_new);
            return Err(StepError::Diverged { scheme: "explicit", step: self.state.steps, time: t, at });
        }
        self.state.v = v_n;
        for i in 0..n {
            self.state.q[i] += dt * v_new[i];
        }
        self.v_half = v_new;
        self.state.time = t + dt;
        self.state.steps += 1;
        Ok(())
    }

    /// Starts from the velocity field `v(x0)` (m/s at the undeformed position x0, global
    /// axes; call it before the first step): every node's plain (untied, uncoupled,
    /// undriven) dofs take it; the others keep theirs.
    pub fn set_initial_velocity(&mut self, v: impl Fn(Point) -> Point) {
        let driven: std::collections::HashSet<usize> = self.disc.driven.iter().map(|d| d.dof).collect();
        let mut out = self.v_half.clone();
        for (n, &x0) in self.disc.kinematics.x0.iter().enumerate() {
            // at the start every spin frame is the identity
            let vl = v(x0);
            for i in 0..3 {
                if let [(p, a)] = self.disc.sys.t_rows[3 * n + i][..] {
                    if a == 1.0 && !driven.contains(&p) {
                        out[p] = vl[i];
                    }
                }
            }
        }
        self.v_half = out.clone();
        self.state.v = out;
    }

    /// The checkpoint of the current state.
    pub fn checkpoint(&self) -> Checkpoint<ExplicitExtras> {
        Checkpoint {
            format: CHECKPOINT_FORMAT,
            state: self.state.clone(),
            pairs: self.disc.contacts.iter().map(|c| c.as_surface().map(|p| p.state())).collect(),
            extras: ExplicitExtras { v_half: self.v_half.clone(), last_penalty_energy: self.last_penalty_energy },
        }
    }

    /// Continues from a checkpoint; the integrator must come from the same case and step.
    pub fn restore(&mut self, cp: &Checkpoint<ExplicitExtras>) -> Result<(), CheckpointError> {
        self.state.check_fits(&cp.state)?;
        if cp.extras.v_half.len() != self.v_half.len() {
            return Err(CheckpointError::Mismatch { what: "half-step velocity", detail: "another dof count".into() });
        }
        super::state::restore_pairs(&mut self.disc, &cp.pairs)?;
        self.state = cp.state.clone();
        self.v_half = cp.extras.v_half.clone();
        self.last_penalty_energy = cp.extras.last_penalty_energy;
        Ok(())
    }

    /// True position of every global node at the current step, m.
    pub fn positions(&self) -> Vec<Point> {
        let q = &self.state.q;
        let pl = self.disc.placement(q);
        (0..self.disc.kinematics.x0.len()).map(|n| pl.position(q, n)).collect()
    }

    /// Applies the kinematic surface pairs to the end-of-step velocities `v_new`.
    /// The turning parts' shares of the impulses are applied to the whole parts through
    /// the mass (one more solve), so that sticking holds in true space.
    fn kinematic_contact(&mut self, v_new: &mut [f64]) -> Vec<Impulse> {
        let mut out = Vec::new();
        let kinematic =
            |c: &ContactPair| c.as_surface().is_some_and(|p| matches!(p.enforcement, pairing::Enforcement::Kinematic));
        if !self.disc.contacts.iter().any(kinematic) {
            return out;
        }
        let dt = self.state.dt;
        let q_next: Vec<f64> = self.state.q.iter().zip(v_new.iter()).map(|(u, v)| u + dt * v).collect();
        let r = {
            let d = &mut self.disc;
            let mut pl = d.kinematics.placement(&d.sys, &q_next).with_velocity(v_new);
            for (pair, states) in d.contacts.iter_mut().zip(self.state.contact.iter_mut()) {
                let ContactPair::Surface(pair) = pair else { continue };
                if matches!(pair.enforcement, pairing::Enforcement::Kinematic) {
                    out.extend(pair.correct(&mut pl, &q_next, v_new, dt, states, &self.contact_settings));
                }
            }
            if !pl.shares.iter().any(|s| *s != Point::zeros()) {
                return out;
            }
            let mut full = Vec::new();
            pl.spread(&pl.shares, &mut full);
            let mut r = vec![0.0; v_new.len()];
            for (dof, p) in full {
                for &(q, a) in &d.sys.t_rows[dof] {
                    r[q] += a * p;
                }
            }
            r
        };
        let dv = self.solve_free(&r);
        for (i, &d) in self.disc.free.iter().enumerate() {
            v_new[d] += dv[i];
        }
        out
    }

    /// Penalty contact forces of the current state as (full dof, force) pairs; updates
    /// the sticking springs, the states and the stored energy.
    fn penalty_forces(&mut self) -> Vec<(usize, f64)> {
        let mut out = Vec::new();
        let penalty =
            |c: &ContactPair| c.as_surface().is_some_and(|p| matches!(p.enforcement, pairing::Enforcement::Penalty(_)));
        if !self.disc.contacts.iter().any(penalty) {
            return out;
        }
        let d = &mut self.disc;
        let (q, dt) = (&self.state.q, self.state.dt);
        let pl = d.kinematics.placement(&d.sys, q).with_velocity(&self.v_half);
        let mut spread = vec![Point::zeros(); d.kinematics.frames.len()];
        for (pair, states) in d.contacts.iter_mut().zip(self.state.contact.iter_mut()) {
            let ContactPair::Surface(pair) = pair else { continue };
            if let pairing::Enforcement::Penalty(k) = pair.enforcement {
                pair.penalty_forces(&pl, q, &self.v_half, dt, k, states, &mut out, &mut spread);
            }
        }
        pl.spread(&spread, &mut out);
        out
    }

    /// The static displacement (reduced dofs) under the loads at time `t`, with the
    /// driven dofs held at zero: K_ff u_f = f_f.
    pub fn static_solution(&self, t: f64) -> Result<Vec<f64>, DiscreteError> {
        let disc = &self.disc;
        let n = disc.dofs();
        let pos = &disc.free_position;
        let sym = disc.k.symbolic();
        let (cp, ri, vals) = (sym.col_ptr(), sym.row_idx(), disc.k.val());
        let mut trip = Vec::new();
        for c in 0..n {
            for p in cp[c]..cp[c + 1] {
                if pos[ri[p]] != usize::MAX && pos[c] != usize::MAX {
                    trip.push(Triplet::new(pos[ri[p]], pos[c], vals[p]));
                }
            }
        }
        let kff = Sparse::try_new_from_triplets(disc.free.len(), disc.free.len(), &trip)
            .map_err(|e| DiscreteError::Sparse(format!("{e:?}")))?;
        let kff = disc.factor_free(&kff, "the stiffness", "a part or reference point free to move without a spring")?;
        let mut b = faer::Mat::<f64>::zeros(disc.free.len(), 1);
        for l in &disc.loads {
            let a = l.amplitude.at(t);
            for (i, &d) in disc.free.iter().enumerate() {
                b[(i, 0)] += a * l.force[d];
            }
        }
        kff.solve_in_place(b.as_mut());
        let mut u = vec![0.0; n];
        for (i, &d) in disc.free.iter().enumerate() {
            u[d] = b[(i, 0)];
        }
        Ok(u)
    }

    /// Gauss-Seidel sweeps and the worst last velocity change (m/s) of the kinematic
    /// surface pair of contact `k` in the last step.
    pub fn contact_sweeps(&self, k: usize) -> Option<(usize, f64)> {
        self.disc.contacts[k].as_surface().map(|p| (p.last_sweeps, p.last_residual))
    }
}
