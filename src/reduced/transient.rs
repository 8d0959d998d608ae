//! The reduced path's time integration (issue 18): the kept modes propagated exactly over
//! each step ([`super::propagate::ModalStep`], the state-space exponential of the modal
//! system with the case's non-proportional damping) under forces held over the step, the
//! residual flexibility of the left-out modes following the forces
//! quasi-statically, and the frictional contact at the end of every step solved at the
//! velocity level ([`crate::contact::velocity`]).
//!
//! With z = [eta; eta'] the modal state, F the contact force (reduced, N) and f the loads,
//! every force of a step is held over it, the loads at their mid-step value (for a load
//! linear over the step, its mean) and the contact force at its end-of-step value, as
//! Moreau-Jean's impulses:
//!
//! z_n+1 = E z_n + (G0 + G1) Phi^T (f_n+1/2 + F_n+1),
//! q_n+1 = Phi eta_n+1 + R (f_n+1 + F_n+1),   v_n+1 = Phi eta'_n+1 + R (f + F)' ,
//!
//! the residual's rate over the step, (R (f + F)_n+1 - R (f + F)_n) / h. Why held: a
//! contact force linear over the step (the trapezoidal rule of the contact) leaves a mass
//! sticking on a stiff contact spring (omega_s h >> 1) with an undamped alternation of
//! its force, z -> -1 a step (a block on its face sheds its stick that way); a held one
//! damps it by 1 / sqrt(1 + (omega_s h)^2) a step, at first order in the force's timing.
//! And a load held as the contact force is keeps a stuck body exactly still: a load
//! linear over the step against a held contact force moves it by (f_n+1 - f_n) h^2 / 12 m
//! a step, which the velocity-level contact takes back only in the next. A driven dof
//! (a prescribed motion) is held in the modes; its motion u_d(t) acts on the free dofs as
//! the loads -K_fd u_d, -C_fd u_d' and -M_fd u_d''. Full reduced displacements and
//! velocities are formed every step (the results read them as on the other paths); R F
//! costs one pair of triangular solves with the factor of K - s M.
//!
//! Energy account: kinetic 1/2 v^T M v and strain 1/2 q^T K q of the full vectors (plus
//! the penalty springs), the dampers' and the projected bulk viscosity's dissipation on
//! the modal velocities, the pressures' and the drivers' work by trapezoids, and the
//! contact's dissipation split into friction (tangential) and impact (normal). The
//! scheme itself takes out nothing (`numerical` stays zero): the balance error is what
//! the trapezoids and the residual's massless motion leave.

use super::propagate::ModalStep;
use super::{CacheUse, Reduced, ReducedError, ReductionSettings};
use crate::contact::compliance::{BatchSolve, Compliance, SparseVector};
use crate::contact::velocity::{Applied, ModalRows, VelocityContact, VelocityContactState};
use crate::contact::State as Contact;
use crate::discrete::Discretised;
use crate::dynamics::error::{CheckpointError, StepError};
use crate::dynamics::state::{Checkpoint, State};
use crate::fem::assembly::matvec;
use crate::model::Model;
use nalgebra::{DMatrix, DVector};
use std::path::Path;

/// The largest omega h of a mode the reduced path propagates (pi / 2): under a force held
/// over the step a mode's end-of-step velocity per unit force is about sin(omega h) /
/// omega, which falls from its peak beyond pi / 2 and turns negative beyond pi (the
/// velocity-level compliance then loses its positive definiteness: at 5e-5 s a 10 kHz
/// cutoff, 99 modes up to 9.93 kHz, blew up in 0.05 s). Modes above it are carried
/// quasi-statically in the residual flexibility, which is then their exact static share.
pub const DYNAMIC_LIMIT: f64 = std::f64::consts::FRAC_PI_2;

/// What a force shape's time function is.
#[derive(Debug, Clone, Copy)]
enum Source {
    /// A load of the discretised model (its amplitude).
    Load(usize),
    /// A driven dof's displacement, velocity or acceleration (by its number among the
    /// driven dofs).
    DrivenPosition(usize),
    DrivenVelocity(usize),
    DrivenAcceleration(usize),
}

/// A force on the free dofs with its modal force and residual response.
struct Shape {
    source: Source,
    /// Phi^T f, N per unit modal mass.
    modal: Vec<f64>,
    /// R f over the reduced dofs, m.
    residual: Vec<f64>,
}

/// What the reduced scheme carries besides the [`State`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReducedExtras {
    pub modes: usize,
    pub cutoff_hz: f64,
    /// [eta; eta'].
    pub z: Vec<f64>,
    /// Phi^T F, R F and F of the contact force at the end of the last step.
    pub g_contact: Vec<f64>,
    pub r_contact: Vec<f64>,
    pub f_contact: Vec<f64>,
    /// Each driven dof's displacement, m or rad.
    pub driven: Vec<f64>,
    /// The drivers' reactions at the end of the last step but their own inertia, N.
    pub reactions: Vec<f64>,
    /// The penalty springs' normal and tangential energy, J.
    pub penalty: [f64; 2],
    pub contact: VelocityContactState,
}

/// The kept modes over all reduced dofs, and the step's end response, as the contact
/// reads them.
struct Modes<'a> {
    phi: &'a [Vec<f64>],
    g1v: &'a DMatrix<f64>,
}

impl ModalRows for Modes<'_> {
    fn row(&mut self, id: usize, compliance: &Compliance) -> Vec<f64> {
        self.phi.iter().map(|p| compliance.value(id, p)).collect()
    }
    fn end_velocity(&self) -> &DMatrix<f64> {
        self.g1v
    }
}

/// The reduced-order integrator.
pub struct ReducedTransient {
    pub disc: Discretised,
    pub state: State,
    pub reduced: Reduced,
    step: ModalStep,
    /// The response of the modal displacements and velocities at the end of the step to
    /// a modal force held over the step, G0 + G1 (s^2 and s per unit modal force).
    g1p: DMatrix<f64>,
    g1v: DMatrix<f64>,
    /// The modal damping, 1/s.
    pub damping: DMatrix<f64>,
    /// The kept modes over all reduced dofs (zero on driven ones).
    phi: Vec<Vec<f64>>,
    shapes: Vec<Shape>,
    /// Full columns K e_d, C e_d and M e_d of each driven dof (C with Rayleigh).
    driven_columns: Vec<[Vec<f64>; 3]>,
    z: Vec<f64>,
    g_contact: Vec<f64>,
    r_contact: Vec<f64>,
    f_contact: Vec<f64>,
    driven: Vec<f64>,
    reactions: Vec<f64>,
    penalty: [f64; 2],
    pub contact: VelocityContact,
    /// Wall time spent so far, s: the free motion (modal step and full vectors), the
    /// contact (pairing, compliance, sweeps), the contact force's residual solve and the
    /// rest (full vectors at the end, the energy account).
    pub timing: [f64; 4],
    /// The largest end-of-step tangential relative speed of a sticking node of a
    /// kinematic pair in the last step, m/s (its map times the reduced velocities).
    pub stuck_speed: f64,
}

impl ReducedTransient {
    /// The reduced path on `model` at step `dt` (s): the modes read from (or written to)
    /// their file in the cache folder `cache`, if given ([`super::cache::file_in`]).
    pub fn new(
        model: &Model,
        dt: f64,
        settings: &ReductionSettings,
        cache: Option<&Path>,
    ) -> Result<(ReducedTransient, CacheUse), ReducedError> {
        let disc = Discretised::build(model, None)?;
        let file = cache.map(|f| super::cache::file_in(f, &model.name, disc.free.len(), settings.cutoff_hz));
        let (mut reduced, used) = Reduced::build_cached(&disc, settings, file.as_deref())?;
        reduced.keep_below(DYNAMIC_LIMIT / dt);
        let b1 = model.solver.damping.bulk_viscosity;
        let bulk = (b1 > 0.0).then(|| crate::dynamics::bulk_viscosity::BulkViscosity::new(model, b1, None));
        let apply = |v: &[f64], f: &mut [f64]| {
            if let Some(b) = &bulk {
                b.add_forces(v, f)
            }
        };
        let damping = reduced.modal_damping(&disc, bulk.as_ref().map(|_| &apply as &dyn Fn(&[f64], &mut [f64])));
        let mut it = ReducedTransient::on(disc, reduced, damping, dt)?;
        it.contact.settings = model.solver.contact;
        Ok((it, used))
    }

    /// The reduced path on a discretised model with its reduction and modal damping.
    pub fn on(
        disc: Discretised,
        reduced: Reduced,
        damping: DMatrix<f64>,
        dt: f64,
    ) -> Result<ReducedTransient, ReducedError> {
        let n = disc.dofs();
        let m = reduced.modes();
        let phi: Vec<Vec<f64>> = reduced
            .shapes
            .iter()
            .map(|s| {
                let mut q = vec![0.0; n];
                for (i, &d) in disc.free.iter().enumerate() {
                    q[d] = s[i];
                }
                q
            })
            .collect();
        let step = ModalStep::new(&reduced.eigenvalues, &damping, dt);
        // the contact force acts over the whole step at its end-of-step value
        let held = &step.g0 + &step.g1;
        let g1p = held.rows(0, m).into_owned();
        let g1v = held.rows(m, m).into_owned();
        let modal_of = |f: &[f64]| -> Vec<f64> { phi.iter().map(|p| dot(p, f)).collect() };
        let mut shapes = Vec::new();
        for (i, l) in disc.loads.iter().enumerate() {
            let mut f = l.force.clone();
            for d in &disc.driven {
                f[d.dof] = 0.0;
            }
            shapes.push(Shape {
                source: Source::Load(i),
                modal: modal_of(&f),
                residual: reduced.residual_dense(&disc, &f),
            });
        }
        let (ra, rb) = disc.rayleigh;
        let mut driven_columns = Vec::new();
        for (j, d) in disc.driven.iter().enumerate() {
            let mut e = vec![0.0; n];
            e[d.dof] = 1.0;
            let (mut k, mut c, mut mm) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            matvec(&disc.k, &e, &mut k);
            matvec(&disc.c, &e, &mut c);
            matvec(&disc.m, &e, &mut mm);
            for i in 0..n {
                c[i] += ra * mm[i] + rb * k[i];
            }
            for (col, source) in
                [(&k, Source::DrivenPosition(j)), (&c, Source::DrivenVelocity(j)), (&mm, Source::DrivenAcceleration(j))]
            {
                let mut f: Vec<f64> = col.iter().map(|v| -v).collect();
                for dd in &disc.driven {
                    f[dd.dof] = 0.0;
                }
                if f.iter().any(|&v| v != 0.0) {
                    shapes.push(Shape { source, modal: modal_of(&f), residual: reduced.residual_dense(&disc, &f) });
                }
            }
            driven_columns.push([k, c, mm]);
        }
        let contact = VelocityContact::new(&disc.contacts, &disc.sys, &disc.kinematics, &disc.free_position);
        let state = State::at_rest(n, dt, disc.contacts.iter().map(|c| c.slave_nodes().len()));
        let nd = disc.driven.len();
        Ok(ReducedTransient {
            state,
            step,
            g1p,
            g1v,
            damping,
            phi,
            shapes,
            driven_columns,
            z: vec![0.0; 2 * m],
            g_contact: vec![0.0; m],
            r_contact: vec![0.0; n],
            f_contact: vec![0.0; n],
            driven: vec![0.0; nd],
            reactions: vec![0.0; nd],
            penalty: [0.0; 2],
            contact,
            timing: [0.0; 4],
            stuck_speed: 0.0,
            reduced,
            disc,
        })
    }

    /// Each force shape's amplitude at `t` with the driven dofs at `driven` and the step's
    /// mean driven accelerations `accel`.
    fn amplitudes(&self, t: f64, driven: &[f64], accel: &[f64]) -> Vec<f64> {
        self.shapes
            .iter()
            .map(|s| match s.source {
                Source::Load(i) => self.disc.loads[i].amplitude.at(t),
                Source::DrivenPosition(j) => driven[j],
                Source::DrivenVelocity(j) => self.driven_velocity(j, t),
                Source::DrivenAcceleration(j) => accel[j],
            })
            .collect()
    }

    fn driven_velocity(&self, j: usize, t: f64) -> f64 {
        let d = &self.disc.driven[j];
        d.velocity * d.amplitude.at(t)
    }

    /// The modal state at the end of a step from `z` at its start under the modal force
    /// `g` held over the step.
    fn hold(&self, z: &[f64], g: &[f64]) -> Vec<f64> {
        let m = g.len();
        let zv = DVector::from_column_slice(z);
        let gv = DVector::from_column_slice(g);
        let mut out = (&self.step.e * zv).as_slice().to_vec();
        let (dp, dv) = (&self.g1p * &gv, &self.g1v * &gv);
        for k in 0..m {
            out[k] += dp[k];
            out[m + k] += dv[k];
        }
        out
    }

    /// sum_k c_k phi_k over the reduced dofs.
    fn expand(&self, c: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.disc.dofs()];
        for (p, &ck) in self.phi.iter().zip(c) {
            if ck != 0.0 {
                for (o, v) in out.iter_mut().zip(p) {
                    *o += ck * v;
                }
            }
        }
        out
    }

    /// Advances one step.
    pub fn step(&mut self) -> Result<(), StepError> {
        let m = self.reduced.modes();
        let n = self.disc.dofs();
        let h = self.state.dt;
        let (t0, t1) = (self.state.time, self.state.time + h);
        // the drivers: velocities at both ends, displacement by the trapezoid
        let nd = self.disc.driven.len();
        let vd0: Vec<f64> = (0..nd).map(|j| self.driven_velocity(j, t0)).collect();
        let vd1: Vec<f64> = (0..nd).map(|j| self.driven_velocity(j, t1)).collect();
        let ud1: Vec<f64> = (0..nd).map(|j| self.driven[j] + 0.5 * h * (vd0[j] + vd1[j])).collect();
        let ad: Vec<f64> = (0..nd).map(|j| (vd1[j] - vd0[j]) / h).collect();
        let a0 = self.amplitudes(t0, &self.driven, &ad);
        let a1 = self.amplitudes(t1, &ud1, &ad);
        // every force of the step is held over it: the loads at their mid-step value (the
        // mean of a linear load), the contact force at its end-of-step value
        let ud_mid: Vec<f64> = (0..nd).map(|j| 0.5 * (self.driven[j] + ud1[j])).collect();
        let a_mid = self.amplitudes(t0 + 0.5 * h, &ud_mid, &ad);
        let mut g_held = vec![0.0; m];
        for (s, &x) in self.shapes.iter().zip(&a_mid) {
            for k in 0..m {
                g_held[k] += x * s.modal[k];
            }
        }
        // the free end of the step: no contact force
        let clock = std::time::Instant::now();
        let z0 = self.hold(&self.z, &g_held);
        let mut q0 = self.expand(&z0[..m]);
        let mut v0 = self.expand(&z0[m..]);
        for (s, (&x0, &x1)) in self.shapes.iter().zip(a0.iter().zip(&a1)) {
            let rate = (x1 - x0) / h;
            for i in 0..n {
                q0[i] += x1 * s.residual[i];
                v0[i] += rate * s.residual[i];
            }
        }
        for i in 0..n {
            v0[i] -= self.r_contact[i] / h;
        }
        for (j, d) in self.disc.driven.iter().enumerate() {
            q0[d.dof] = ud1[j];
            v0[d.dof] = vd1[j];
        }
        // contact, paired at the free end with the last contact residual held
        let t_free = clock.elapsed().as_secs_f64();
        let mut applied: Vec<Applied> = Vec::new();
        let mut f1 = vec![0.0; n];
        if !self.disc.contacts.is_empty() {
            let q_pair: Vec<f64> = q0.iter().zip(&self.r_contact).map(|(a, b)| a + b).collect();
            let d = &mut self.disc;
            let pl = d.kinematics.placement(&d.sys, &q_pair).with_velocity(&v0);
            let pl0 = d.kinematics.placement(&d.sys, &self.state.q);
            let reduced = &self.reduced;
            let mut modes = Modes { phi: &self.phi, g1v: &self.g1v };
            let (free, pos) = (&d.free, &d.free_position);
            let mut solve = |batch: &[SparseVector]| reduced.residual_columns(free, pos, batch);
            let solve: &mut BatchSolve = &mut solve;
            applied =
                self.contact.step(&mut d.contacts, &pl, &pl0, &v0, t0, h, &mut self.state.contact, &mut modes, solve);
            self.contact.add_forces(&applied, &mut f1);
        }
        for d in &self.disc.driven {
            f1[d.dof] = 0.0;
        }
        let t_contact = clock.elapsed().as_secs_f64();
        let r1 = if applied.is_empty() { vec![0.0; n] } else { self.reduced.residual_dense(&self.disc, &f1) };
        let gc1: Vec<f64> = self.phi.iter().map(|p| dot(p, &f1)).collect();
        let gcv = DVector::from_column_slice(&gc1);
        let dz_p = &self.g1p * &gcv;
        let dz_v = &self.g1v * &gcv;
        let mut z1 = z0.clone();
        for k in 0..m {
            z1[k] += dz_p[k];
            z1[m + k] += dz_v[k];
        }
        let dq = self.expand(dz_p.as_slice());
        let dv = self.expand(dz_v.as_slice());
        let mut q1 = q0;
        let mut v1 = v0;
        for i in 0..n {
            q1[i] += dq[i] + r1[i];
            v1[i] += dv[i] + r1[i] / h;
        }
        for (j, d) in self.disc.driven.iter().enumerate() {
            q1[d.dof] = ud1[j];
            v1[d.dof] = vd1[j];
        }
        let t_residual = clock.elapsed().as_secs_f64();
        // the energy account
        let mut e = self.state.energies;
        let dqs: Vec<f64> = q1.iter().zip(&self.state.q).map(|(a, b)| a - b).collect();
        let (fe0, fe1) = (self.disc.external_force(t0), self.disc.external_force(t1));
        e.external_work += (0..n).map(|i| 0.5 * (fe0[i] + fe1[i]) * dqs[i]).sum::<f64>();
        // the drivers' reactions from their rows of the full equation
        let mut g_end = g_held.clone();
        for k in 0..m {
            g_end[k] += gc1[k];
        }
        let zv = DVector::from_column_slice(&z1[m..]);
        let cz = &self.damping * &zv;
        let acc_modal: Vec<f64> = (0..m).map(|k| g_end[k] - cz[k] - self.reduced.eigenvalues[k] * z1[k]).collect();
        let a_full = self.expand(&acc_modal);
        let mut reactions = vec![0.0; nd];
        for (j, d) in self.disc.driven.iter().enumerate() {
            // the dof's own inertia under the step's constant acceleration is worked
            // exactly; the rest of the reaction by the trapezoid
            let [k, c, mm] = &self.driven_columns[j];
            let mut a = a_full.clone();
            a[d.dof] = 0.0;
            reactions[j] = dot(k, &q1) + dot(c, &v1) + dot(mm, &a) - fe1[d.dof];
            let du = ud1[j] - self.driven[j];
            e.external_work += 0.5 * (self.reactions[j] + reactions[j]) * du + mm[d.dof] * ad[j] * du;
        }
        // dissipation in the dampers: the modal (free) part and the drivers' cross terms
        let zv0 = DVector::from_column_slice(&self.z[m..]);
        let p0 = zv0.dot(&(&self.damping * &zv0));
        let p1 = zv.dot(&cz);
        let cross = |v: &[f64], vd: &[f64]| -> f64 {
            self.disc
                .driven
                .iter()
                .enumerate()
                .map(|(j, d)| {
                    let c = &self.driven_columns[j][1];
                    vd[j] * (2.0 * dot(c, v) - c[d.dof] * vd[j])
                })
                .sum()
        };
        e.viscous += 0.5 * h * (p0 + p1 + cross(&self.state.v, &vd0) + cross(&v1, &vd1));
        // contact: work on the interfaces, named by direction; moving planes' work is external
        let mut penalty = [0.0; 2];
        let mut lost = [0.0; 2];
        // the modes move under the held force, the residual quasi-statically, under the
        // force's mean over the step
        let dq_modal = {
            let d: Vec<f64> = (0..m).map(|k| z1[k] - self.z[k]).collect();
            self.expand(&d)
        };
        for a in &applied {
            let rel_modal = self.contact.relative(&a.terms, &dq_modal);
            let rel_res = self.contact.relative(&a.terms, &dqs) - rel_modal;
            let nrm = a.normal;
            let mean = (a.force + a.start_force) * 0.5;
            for (f, rel) in [(a.force, rel_modal - a.travel), (mean, rel_res)] {
                let fnn = f.dot(&nrm);
                lost[0] -= fnn * rel.dot(&nrm);
                lost[1] -= (f - nrm * fnn).dot(&(rel - nrm * rel.dot(&nrm)));
            }
            e.external_work += a.force.dot(&a.travel);
            if let Some(cc) = self.contact_compliance(a) {
                let fnn = a.force.dot(&nrm);
                penalty[0] += 0.5 * cc * fnn * fnn;
                penalty[1] += 0.5 * cc * (a.force - nrm * fnn).norm_squared();
            }
        }
        let impact = lost[0] - (penalty[0] - self.penalty[0]);
        let friction = lost[1] - (penalty[1] - self.penalty[1]);
        e.friction += impact + friction;
        e.impact += impact;
        let (mut kq, mut mv) = (vec![0.0; n], vec![0.0; n]);
        matvec(&self.disc.k, &q1, &mut kq);
        matvec(&self.disc.m, &v1, &mut mv);
        e.kinetic = 0.5 * dot(&mv, &v1);
        e.strain = 0.5 * dot(&kq, &q1) + penalty[0] + penalty[1];
        if ![e.kinetic, e.strain, e.external_work].iter().all(|v| v.is_finite()) {
            let at = self.disc.locate_worst(&v1);
            return Err(StepError::Diverged { scheme: "reduced", step: self.state.steps, time: t0, at });
        }
        // the sticking nodes' relative speed at the end of the step, on their maps (kinematic
        // pairs: a penalty pair's stuck node moves as its springs stretch)
        self.stuck_speed = 0.0;
        for a in &applied {
            if a.compliance == 0.0 && self.state.contact[a.owner.0][a.owner.1].state == Contact::Stick {
                let v = self.contact.relative(&a.terms, &v1) - a.master_velocity;
                self.stuck_speed = self.stuck_speed.max((v - a.normal * v.dot(&a.normal)).norm());
            }
        }
        let t_all = clock.elapsed().as_secs_f64();
        for (acc, t) in
            self.timing.iter_mut().zip([t_free, t_contact - t_free, t_residual - t_contact, t_all - t_residual])
        {
            *acc += t;
        }
        self.state.energies = e;
        self.penalty = penalty;
        self.reactions = reactions;
        self.driven = ud1;
        self.z = z1;
        self.g_contact = gc1;
        self.r_contact = r1;
        self.f_contact = f1;
        self.state.q = q1;
        self.state.v = v1;
        self.state.time = t1;
        self.state.steps += 1;
        Ok(())
    }

    fn contact_compliance(&self, a: &Applied) -> Option<f64> {
        (a.compliance > 0.0).then_some(a.compliance)
    }

    /// The checkpoint of the current state.
    pub fn checkpoint(&self) -> Checkpoint<ReducedExtras> {
        let extras = ReducedExtras {
            modes: self.reduced.modes(),
            cutoff_hz: self.reduced.cutoff_hz,
            z: self.z.clone(),
            g_contact: self.g_contact.clone(),
            r_contact: self.r_contact.clone(),
            f_contact: self.f_contact.clone(),
            driven: self.driven.clone(),
            reactions: self.reactions.clone(),
            penalty: self.penalty,
            contact: self.contact.state(),
        };
        Checkpoint::new(&self.state, &self.disc, extras)
    }

    /// Continues from a checkpoint of the same case, step and reduction.
    pub fn restore(&mut self, cp: &Checkpoint<ReducedExtras>) -> Result<(), CheckpointError> {
        let (modes, cutoff, n) = (self.reduced.modes(), self.reduced.cutoff_hz, self.disc.dofs());
        let contact = &self.contact;
        let fits = |x: &ReducedExtras| {
            if x.modes != modes || x.cutoff_hz.to_bits() != cutoff.to_bits() || x.z.len() != 2 * modes {
                return Err(CheckpointError::OtherReduction {
                    found: format!("{} modes below {} Hz", x.modes, x.cutoff_hz),
                    here: format!("{modes} modes below {cutoff} Hz"),
                });
            }
            if x.r_contact.len() != n {
                return Err(CheckpointError::OtherLength {
                    what: "contact residual",
                    found: x.r_contact.len(),
                    here: n,
                });
            }
            if !contact.fits(&x.contact) {
                return Err(CheckpointError::OtherSlaveNodes);
            }
            Ok(())
        };
        let x = cp.restore_into(&mut self.state, &mut self.disc, fits)?;
        self.z = x.z.clone();
        self.g_contact = x.g_contact.clone();
        self.r_contact = x.r_contact.clone();
        self.f_contact = x.f_contact.clone();
        self.driven = x.driven.clone();
        self.reactions = x.reactions.clone();
        self.penalty = x.penalty;
        let reduced = &self.reduced;
        let mut modes = Modes { phi: &self.phi, g1v: &self.g1v };
        let (free, pos) = (&self.disc.free, &self.disc.free_position);
        let mut solve = |batch: &[SparseVector]| reduced.residual_columns(free, pos, batch);
        self.contact.restore(&x.contact, self.state.dt, &mut modes, &mut solve);
        Ok(())
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
