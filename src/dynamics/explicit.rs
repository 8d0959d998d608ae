//! Explicit central differences on the discretised model ([`crate::discrete`]): lumped
//! mass (the reduced mass T^T M_lumped T, factored once: it is diagonal but for the blocks
//! that couplings and ties create), velocities at half steps, damping forces (Rayleigh,
//! discrete dampers, bulk viscosity) lagged half a step, prescribed velocities imposed on
//! their dofs, contact (kinematic against rigid planes and between surfaces by impulses,
//! penalty between surfaces; see [`crate::contact`]), and the energy account: external
//! work (pressures and the reactions of prescribed motions) = kinetic + strain (penalty
//! springs included) + viscous + contact dissipation + the balance error.

use super::energy::CentralDifferenceStep;
use super::error::{CheckpointError, StepError};
use super::state::{Checkpoint, ExplicitExtras, State};
use crate::contact::explicit::{self as contact, ExplicitContact};
use crate::contact::pairing::PairError;
use crate::discrete::free::FreeFactor;
use crate::discrete::{sparse, DiscreteError, Discretised};
use crate::fem::assembly::{matvec, sym_matvec2, Sparse};
use crate::mesh::Point;
use crate::model::Model;
use faer::sparse::Triplet;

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
    m_ff: FreeFactor,
    /// Contact in a step, pair by pair.
    pub contact: ExplicitContact,
    /// Reduced velocities at the last half step.
    pub v_half: Vec<f64>,
    /// Steps whose kinematic impulse sweeps stopped at
    /// [`crate::contact::settings::ContactSettings::impulse_max_sweeps`] with a relative
    /// velocity still changing by more than the tolerance, and the largest such change
    /// times the step (m: the relative motion over the step it leaves unsettled).
    pub impulses_unsolved: (usize, f64),
    last_penalty_energy: f64,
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
        let c = sparse(n, &ct)?;
        let m = sparse(n, mt)?;
        let m_ff = disc.free_block(mt.iter().map(|e| (e.row, e.col, e.val)))?;
        let m_ff =
            disc.factor_free(&m_ff, "the lumped mass", "a free dof without mass, or a coupling that leaves one")?;
        // kinematic contact by impulses needs plain slave nodes with a diagonal mass
        let contact = ExplicitContact::new(&disc.contacts, |g| disc.plain_node_dofs(g), |q| disc.lumped_diagonal(q))
            .map_err(|e| {
                let c = &model.contacts[e.contact];
                let node = e.node - model.assembly.node_offsets[c.slave.part] + 1;
                DiscreteError::Contact { name: c.name.clone(), why: PairError::SlaveNode { node, why: e.why } }
            })?;
        let penalty_dt = contact::penalty_stable_step(&disc.contacts, &disc.lumped_full);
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
            contact,
            v_half: vec![0.0; n],
            impulses_unsolved: (0, 0.0),
            last_penalty_energy: 0.0,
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
        ex.contact.settings = model.solver.contact;
        Ok(ex)
    }

    fn solve_free(&self, r: &[f64]) -> Vec<f64> {
        self.disc.solve_free(&self.m_ff, r)
    }

    /// 2 / omega_max by power iteration on M_ff^-1 K_ff (free dofs), s.
    fn estimate_stable_dt(&self) -> f64 {
        let n = self.state.q.len();
        let (free, pos) = (&self.disc.free, &self.disc.free_position);
        let mut x: Vec<f64> =
            (0..n).map(|i| if pos[i] != usize::MAX { 1.0 + (i as f64 * 0.754_877_666).fract() } else { 0.0 }).collect();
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

    /// Adds the full-dof forces (or impulses) `full` to the reduced vector `r` (T^T).
    fn add_reduced(&self, full: &[(usize, f64)], r: &mut [f64]) {
        for &(d, f) in full {
            for &(q, a) in &self.disc.sys.t_rows[d] {
                r[q] += a * f;
            }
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
        let fext = self.disc.external_force(t);
        // penalty contact forces (full dofs -> reduced through T^T)
        let d = &mut self.disc;
        let (q, v_half) = (&self.state.q, &self.v_half);
        let fpen_full =
            contact::penalty_forces(&mut d.contacts, &d.kinematics, &d.sys, q, v_half, dt, &mut self.state.contact);
        let mut fpen = vec![0.0; n];
        self.add_reduced(&fpen_full, &mut fpen);
        let r: Vec<f64> = (0..n).map(|i| fext[i] - ku[i] - cv[i] + fpen[i]).collect();
        let a_free = self.solve_free(&r);
        let mut v_new = self.v_half.clone();
        for (i, &d) in self.disc.free.iter().enumerate() {
            v_new[d] += dt * a_free[i];
        }
        for dr in &self.disc.driven {
            v_new[dr.dof] = dr.velocity * dr.amplitude.at(t + 0.5 * dt);
        }
        // kinematic contact between surfaces, on the predicted end-of-step placement; the
        // turning parts' shares of the impulses go to the whole parts through the mass
        let d = &mut self.disc;
        let q = &self.state.q;
        let (impulses, shares) =
            self.contact.kinematic(&mut d.contacts, &d.kinematics, &d.sys, q, &mut v_new, dt, &mut self.state.contact);
        let left = contact::unsettled(&d.contacts);
        if left > self.contact.settings.impulse_tolerance {
            self.impulses_unsolved = (self.impulses_unsolved.0 + 1, self.impulses_unsolved.1.max(left * dt));
        }
        if let Some(shares) = shares {
            let mut r = vec![0.0; n];
            self.add_reduced(&shares, &mut r);
            let dv = self.solve_free(&r);
            for (i, &d) in self.disc.free.iter().enumerate() {
                v_new[d] += dv[i];
            }
        }
        // kinematic contact on rigid planes: correct the slave nodes' velocities
        let (d, q) = (&self.disc, &self.state.q);
        let planes = self.contact.planes(&d.contacts, &d.kinematics.x0, q, &mut v_new, t, dt, &mut self.state.contact);
        // the state at step n: velocity, energies, work
        let v_n: Vec<f64> = (0..n).map(|i| 0.5 * (self.v_half[i] + v_new[i])).collect();
        let a_n: Vec<f64> = (0..n).map(|i| (v_new[i] - self.v_half[i]) / dt).collect();
        let mut ma = vec![0.0; n];
        matvec(&self.m, &a_n, &mut ma);
        // the force the outside applies: pressures on every dof, plus the reaction that
        // keeps each driven dof on its prescribed motion
        let mut f_out = fext;
        for dr in &self.disc.driven {
            let d = dr.dof;
            f_out[d] = ma[d] + ku[d] + cv[d];
        }
        let mut mv = vec![0.0; n];
        matvec(&self.m, &v_n, &mut mv);
        let d = &self.disc;
        let pen_energy = contact::penalty_energy(&d.contacts);
        self.state.energies.add_central_difference_step(&CentralDifferenceStep {
            dt,
            q: &self.state.q,
            v: &v_n,
            ku: &ku,
            mv: &mv,
            outside: &f_out,
            damping: &cv,
            penalty: &fpen,
            contact: contact::power(&d.kinematics, &d.sys, &self.state.q, &v_n, &planes, &impulses),
            penalty_energy: [self.last_penalty_energy, pen_energy],
        });
        self.last_penalty_energy = pen_energy;
        let e = &self.state.energies;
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
        self.disc.set_plain_velocity(&mut self.v_half, v);
        self.state.v = self.v_half.clone();
    }

    /// The checkpoint of the current state.
    pub fn checkpoint(&self) -> Checkpoint<ExplicitExtras> {
        let extras = ExplicitExtras { v_half: self.v_half.clone(), last_penalty_energy: self.last_penalty_energy };
        Checkpoint::new(&self.state, &self.disc, extras)
    }

    /// Continues from a checkpoint; the integrator must come from the same case and step.
    pub fn restore(&mut self, cp: &Checkpoint<ExplicitExtras>) -> Result<(), CheckpointError> {
        let n = self.v_half.len();
        let fits = |x: &ExplicitExtras| match x.v_half.len() {
            found if found != n => Err(CheckpointError::OtherLength { what: "half-step velocity", found, here: n }),
            _ => Ok(()),
        };
        let x = cp.restore_into(&mut self.state, &mut self.disc, fits)?;
        self.v_half = x.v_half.clone();
        self.last_penalty_energy = x.last_penalty_energy;
        Ok(())
    }
}
