//! Implicit HHT-alpha integration of the discretised model ([`crate::discrete`]):
//! consistent mass, Rayleigh and discrete damping, pressures and prescribed motions. With
//! alpha in [-1/3, 0], gamma = (1 - 2 alpha) / 2 and beta = (1 - alpha)^2 / 4 the scheme
//! is unconditionally stable, second-order accurate, and damps the frequencies near the
//! step's Nyquist frequency (alpha = 0 is the trapezoidal rule, which does not). The
//! effective matrix is factored once. Contact between surfaces (kinematic and penalty,
//! with friction, on parts with a spin frame too) and on rigid planes is solved exactly in
//! every step on the contact compliance built from that factor
//! ([`crate::contact::implicit`]).
//!
//! The energy account names the scheme's numerical dissipation, from the step's own
//! energy identity ([`super::energy::numerical_dissipation`]), so that the balance still
//! checks the step.

use super::energy::HhtStep;
use super::error::{CheckpointError, ImplicitError, StepError};
use super::state::{Checkpoint, ImplicitExtras, State};
use crate::contact::compliance::SparseVector;
use crate::contact::implicit::ImplicitContact;
use crate::discrete::free::{solve_batch, FreeFactor};
use crate::discrete::Discretised;
use crate::fem::assembly::{matvec, sym_matvec2};
use crate::model::Model;

/// The HHT-alpha integrator.
pub struct Implicit {
    /// The discretised model it steps.
    pub disc: Discretised,
    /// The state after the last step; `energies.balance_error()` is the numerical
    /// dissipation.
    pub state: State,
    pub alpha: f64,
    gamma: f64,
    beta: f64,
    eff: FreeFactor,
    /// Reduced accelerations at the current step.
    pub a: Vec<f64>,
    f_prev: Vec<f64>,
    /// Contact in a step, pair by pair, and the forces it carries to the next step.
    pub contact: ImplicitContact,
    last_penalty_energy: f64,
    /// The contact force the last step applied in all (reduced), N: the reactions of
    /// driven dofs leave it out.
    fc_applied: Vec<f64>,
    /// K u, C v, M a and M v of the current state (reduced), N.
    ku: Vec<f64>,
    cv: Vec<f64>,
    ma: Vec<f64>,
    mv: Vec<f64>,
    /// The reactions of the driven dofs at the current step (reduced; zero elsewhere), N.
    reactions: Vec<f64>,
}

/// The relative period error of HHT-alpha (as stepped here: a-form, gamma and beta from
/// alpha) on an undamped oscillator of `frequency` (Hz) at step `dt` (s): the period the
/// scheme gives over the true one, less 1. From the principal eigenvalues of the step's
/// amplification matrix.
pub fn period_error(alpha: f64, dt: f64, frequency: f64) -> f64 {
    let w2 = (2.0 * std::f64::consts::PI * frequency).powi(2);
    let (ga, be) = (0.5 - alpha, 0.25 * (1.0 - alpha).powi(2));
    // one step of (u, v, a) with f = 0
    let step = |u: f64, v: f64, a: f64| {
        let up = u + dt * v + dt * dt * (0.5 - be) * a;
        let vp = v + dt * (1.0 - ga) * a;
        let a1 = (-(1.0 + alpha) * w2 * up + alpha * w2 * u) / (1.0 + (1.0 + alpha) * be * dt * dt * w2);
        [up + be * dt * dt * a1, vp + ga * dt * a1, a1]
    };
    let cols = [step(1.0, 0.0, 0.0), step(0.0, 1.0, 0.0), step(0.0, 0.0, 1.0)];
    let amp = nalgebra::Matrix3::from_fn(|i, j| cols[j][i]);
    // the principal roots are the complex pair (the third, spurious one is real)
    let arg =
        amp.complex_eigenvalues().iter().filter(|z| z.im != 0.0).map(|z| z.im.atan2(z.re).abs()).fold(0.0, f64::max);
    2.0 * std::f64::consts::PI * frequency * dt / arg - 1.0
}

impl Implicit {
    /// Sets up HHT-alpha with step `dt` (s) and `alpha` in [-1/3, 0].
    pub fn new(model: &Model, dt: f64, alpha: f64) -> Result<Implicit, ImplicitError> {
        let mut s = Implicit::on(Discretised::build(model, None)?, dt, alpha)?;
        s.contact.settings = model.solver.contact.at_step(dt);
        Ok(s)
    }

    /// HHT-alpha with step `dt` (s) and `alpha` in [-1/3, 0] on a discretised model.
    pub fn on(disc: Discretised, dt: f64, alpha: f64) -> Result<Implicit, ImplicitError> {
        if !(-1.0 / 3.0 - 1e-12..=0.0).contains(&alpha) {
            return Err(ImplicitError::Alpha(alpha));
        }
        let red = disc.triplets()?;
        let n = red.ndof;
        let (ra, rb) = disc.rayleigh;
        let ct = red.rayleigh(ra, rb);
        let gamma = 0.5 - alpha;
        let beta = 0.25 * (1.0 - alpha).powi(2);
        let (ck, cc) = ((1.0 + alpha) * beta * dt * dt, (1.0 + alpha) * gamma * dt);
        let mut et = Vec::new();
        for (list, s) in [(&red.m, 1.0), (&red.k, ck)] {
            et.extend(list.iter().map(|e| (e.row, e.col, s * e.val)));
        }
        et.extend(ct.iter().map(|e| (e.row, e.col, cc * e.val)));
        let eff = disc.factor_free(
            &disc.free_block(et)?,
            "the effective matrix M + (1 + alpha)(gamma dt C + beta dt^2 K)",
            "a free dof without mass",
        )?;
        let contact =
            ImplicitContact::new(&disc.contacts, &disc.sys, &disc.kinematics, &disc.free_position, gamma, beta);
        let state = State::at_rest(n, dt, disc.contacts.iter().map(|c| c.slave_nodes().len()));
        let mut s = Implicit {
            state,
            alpha,
            gamma,
            beta,
            eff,
            a: vec![0.0; n],
            f_prev: vec![0.0; n],
            contact,
            last_penalty_energy: 0.0,
            fc_applied: vec![0.0; n],
            ku: vec![0.0; n],
            cv: vec![0.0; n],
            ma: vec![0.0; n],
            mv: vec![0.0; n],
            reactions: vec![0.0; n],
            disc,
        };
        s.f_prev = s.disc.external_force(0.0);
        // consistent initial acceleration of the free dofs: M_ff a = f (at rest)
        if s.f_prev.iter().any(|&v| v != 0.0) {
            let mff = s.disc.free_block(red.m.iter().map(|e| (e.row, e.col, e.val)))?;
            let llt = s.disc.factor_free(&mff, "the consistent mass", "a free dof without mass")?;
            let a = s.disc.solve_free(&llt, &s.f_prev);
            for (i, &d) in s.disc.free.iter().enumerate() {
                s.a[d] = a[i];
            }
            let mut ma = vec![0.0; n];
            matvec(&s.disc.m, &s.a, &mut ma);
            s.ma = ma;
        }
        // what holds each driven dof at rest against the first loads
        for d in &s.disc.driven {
            s.reactions[d.dof] = s.ma[d.dof] - s.f_prev[d.dof];
        }
        Ok(s)
    }

    /// Advances one step.
    pub fn step(&mut self) -> Result<(), StepError> {
        let n = self.state.q.len();
        let (dt, al, ga, be) = (self.state.dt, self.alpha, self.gamma, self.beta);
        let t1 = self.state.time + dt;
        let f1 = self.disc.external_force(t1);
        // predictors
        let (u0, v0) = (&self.state.q, &self.state.v);
        let up: Vec<f64> = (0..n).map(|i| u0[i] + dt * v0[i] + dt * dt * (0.5 - be) * self.a[i]).collect();
        let vp: Vec<f64> = (0..n).map(|i| v0[i] + dt * (1.0 - ga) * self.a[i]).collect();
        // accelerations of driven dofs, so that v reaches the prescribed velocity
        let mut a1 = vec![0.0; n];
        for d in &self.disc.driven {
            let v1 = d.velocity * d.amplitude.at(t1);
            a1[d.dof] = (v1 - vp[d.dof]) / (ga * dt);
        }
        // K up and K vp in one pass over K on both cores; M vp from the cached M v and M a
        let (ra, rb) = self.disc.rayleigh;
        let mut kp = vec![0.0; n];
        let mut kvp = vec![0.0; n];
        sym_matvec2(&self.disc.k, &up, &vp, &mut kp, &mut kvp);
        let mut cp = vec![0.0; n];
        matvec(&self.disc.c, &vp, &mut cp);
        for i in 0..n {
            cp[i] += ra * (self.mv[i] + dt * (1.0 - ga) * self.ma[i]) + rb * kvp[i];
        }
        // known part of the driven dofs' contribution: (M + (1+al)(ga dt C + be dt^2 K)) a1_driven
        // (a1 is zero but on the driven dofs, which the products skip)
        let mut ma = vec![0.0; n];
        let mut ka = vec![0.0; n];
        let mut ca = vec![0.0; n];
        if !self.disc.driven.is_empty() {
            matvec(&self.disc.m, &a1, &mut ma);
            matvec(&self.disc.k, &a1, &mut ka);
            matvec(&self.disc.c, &a1, &mut ca);
            for i in 0..n {
                ca[i] += ra * ma[i] + rb * ka[i];
            }
        }
        let (ku, cv) = (&self.ku, &self.cv);
        let free = &self.disc.free;
        let mut rhs = vec![0.0; n];
        for &d in free {
            rhs[d] = (1.0 + al) * f1[d] - al * self.f_prev[d] + self.contact.fc_prev[d] - (1.0 + al) * (cp[d] + kp[d])
                + al * (cv[d] + ku[d])
                - ma[d]
                - (1.0 + al) * (ga * dt * ca[d] + be * dt * dt * ka[d]);
        }
        let a_free = self.disc.solve_free_serial(&self.eff, &rhs);
        for (i, &d) in free.iter().enumerate() {
            a1[d] = a_free[i];
        }
        let mut u1: Vec<f64> = (0..n).map(|i| up[i] + be * dt * dt * a1[i]).collect();
        let mut v1: Vec<f64> = (0..n).map(|i| vp[i] + ga * dt * a1[i]).collect();
        // contact: the change of the contact forces that the end of the step needs
        let mut fc = self.contact.fc_prev.clone();
        if !self.disc.contacts.is_empty() {
            let df = {
                let d = &mut self.disc;
                let (pl, pl0) = (d.kinematics.placement(&d.sys, &u1), d.kinematics.placement(&d.sys, &self.state.q));
                let (eff, free, pos) = (&self.eff, &d.free, &d.free_position);
                let mut solve = |batch: &[SparseVector]| solve_batch(eff, free, pos, batch);
                let (t0, states) = (self.state.time, &mut self.state.contact);
                let start = [&self.state.v[..], &self.a[..]];
                self.contact.step(&mut d.contacts, &pl, &pl0, t0, dt, states, start, &mut solve)
            };
            let da_free = self.disc.solve_free_serial(&self.eff, &df);
            for (i, &d) in self.disc.free.iter().enumerate() {
                let da = da_free[i];
                a1[d] += da;
                u1[d] += be * dt * dt * da;
                v1[d] += ga * dt * da;
            }
            for (f, d) in fc.iter_mut().zip(&df) {
                *f += d;
            }
        }
        let (mut k1, mut kv) = (vec![0.0; n], vec![0.0; n]);
        let (mut m1, mut mv) = (vec![0.0; n], vec![0.0; n]);
        let mut c1 = vec![0.0; n];
        sym_matvec2(&self.disc.k, &u1, &v1, &mut k1, &mut kv);
        sym_matvec2(&self.disc.m, &a1, &v1, &mut m1, &mut mv);
        matvec(&self.disc.c, &v1, &mut c1);
        for i in 0..n {
            c1[i] += ra * mv[i] + rb * kv[i];
        }
        // a driven dof's reaction: what the step's equation needs on it besides the loads
        // and the contact force
        let mut reactions = vec![0.0; n];
        for d in &self.disc.driven {
            let i = d.dof;
            reactions[i] = m1[i] + (1.0 + al) * (k1[i] + c1[i]) - al * (self.ku[i] + self.cv[i]) - (1.0 + al) * f1[i]
                + al * self.f_prev[i]
                - fc[i];
        }
        // the energy account from the step's own energy identity
        let du: Vec<f64> = (0..n).map(|i| u1[i] - self.state.q[i]).collect();
        let mut e = self.state.energies;
        let penalty_energy = self.contact.penalty_energy;
        e.add_hht_step(&HhtStep {
            alpha: al,
            gamma: ga,
            beta: be,
            dt,
            du: &du,
            u1: &u1,
            mv1: &mv,
            v: [&self.state.v, &v1],
            a: [&self.a, &a1],
            ku: [&self.ku, &k1],
            cv: [&self.cv, &c1],
            ma: [&self.ma, &m1],
            f: [&self.f_prev, &f1],
            fc: [&self.fc_applied, &fc],
            r: [&self.reactions, &reactions],
            driven: &self.disc.driven,
            plane_work: self.contact.plane_work,
            penalty_energy: [self.last_penalty_energy, penalty_energy],
        });
        if let Some(p) = self.contact.stick_impulse(&v1, dt) {
            // the stick velocity correction: a velocity jump at the end of the step, on
            // the velocities only (the accelerations stay those of the step's equation,
            // which the next step's predictor and alpha terms take); the kinetic energy it
            // takes out is booked as the scheme's
            let dv = self.disc.solve_free_serial(&self.eff, &p);
            for (i, &d) in self.disc.free.iter().enumerate() {
                v1[d] += ga * dt * dv[i];
            }
            sym_matvec2(&self.disc.k, &u1, &v1, &mut k1, &mut kv);
            sym_matvec2(&self.disc.m, &a1, &v1, &mut m1, &mut mv);
            c1.iter_mut().for_each(|c| *c = 0.0);
            matvec(&self.disc.c, &v1, &mut c1);
            for i in 0..n {
                c1[i] += ra * mv[i] + rb * kv[i];
            }
            let kinetic = 0.5 * mv.iter().zip(&v1).map(|(a, b)| a * b).sum::<f64>();
            e.numerical += e.kinetic - kinetic;
            e.stick_correction += e.kinetic - kinetic;
            e.kinetic = kinetic;
        }
        if ![e.kinetic, e.strain, e.external_work].iter().all(|v| v.is_finite()) {
            let at = self.disc.locate_worst(&v1);
            return Err(StepError::Diverged { scheme: "implicit", step: self.state.steps, time: self.state.time, at });
        }
        self.state.energies = e;
        self.reactions = reactions;
        self.last_penalty_energy = penalty_energy;
        self.state.q = u1;
        self.state.v = v1;
        self.a = a1;
        self.ku = k1;
        self.cv = c1;
        self.ma = m1;
        self.mv = mv;
        self.f_prev = f1;
        self.fc_applied = fc;
        self.state.time = t1;
        self.state.steps += 1;
        Ok(())
    }

    /// The checkpoint of the current state.
    pub fn checkpoint(&self) -> Checkpoint<ImplicitExtras> {
        let extras = ImplicitExtras {
            alpha: self.alpha,
            a: self.a.clone(),
            f_prev: self.f_prev.clone(),
            fc_applied: self.fc_applied.clone(),
            products: [self.ku.clone(), self.cv.clone(), self.ma.clone(), self.mv.clone()],
            last_penalty_energy: self.last_penalty_energy,
            reactions: self.reactions.clone(),
            contact: self.contact.state(),
        };
        Checkpoint::new(&self.state, &self.disc, extras)
    }

    /// Continues from a checkpoint; the integrator must come from the same case with the
    /// same step and alpha.
    pub fn restore(&mut self, cp: &Checkpoint<ImplicitExtras>) -> Result<(), CheckpointError> {
        let (alpha, n, contact) = (self.alpha, self.a.len(), &self.contact);
        let fits = |x: &ImplicitExtras| {
            if x.alpha.to_bits() != alpha.to_bits() {
                return Err(CheckpointError::OtherAlpha { found: x.alpha, here: alpha });
            }
            if x.a.len() != n {
                return Err(CheckpointError::OtherLength { what: "acceleration", found: x.a.len(), here: n });
            }
            if !contact.fits(&x.contact) {
                return Err(CheckpointError::OtherSlaveNodes);
            }
            Ok(())
        };
        let x = cp.restore_into(&mut self.state, &mut self.disc, fits)?;
        self.a = x.a.clone();
        self.f_prev = x.f_prev.clone();
        self.fc_applied = x.fc_applied.clone();
        [self.ku, self.cv, self.ma, self.mv] = x.products.clone();
        self.last_penalty_energy = x.last_penalty_energy;
        self.reactions = x.reactions.clone();
        let (eff, free, pos) = (&self.eff, &self.disc.free, &self.disc.free_position);
        let mut solve = |batch: &[SparseVector]| solve_batch(eff, free, pos, batch);
        self.contact.restore(&x.contact, self.state.dt, &mut solve);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::period_error;

    #[test]
    fn the_period_error_is_the_trapezoidal_rules_at_alpha_zero_and_grows_with_damping() {
        // trapezoidal rule: omega_bar dt = 2 atan(omega dt / 2)
        let (dt, f) = (1e-4, 500.0);
        let wdt = 2.0 * std::f64::consts::PI * f * dt;
        let exact = wdt / (2.0 * (wdt / 2.0).atan()) - 1.0;
        let e0 = period_error(0.0, dt, f);
        assert!((e0 - exact).abs() < 1e-6, "{e0} vs {exact}");
        let e = period_error(-1.0 / 3.0, 5e-5, f);
        println!("alpha -1/3, 5e-5 s, 500 Hz: {:.3}%", 100.0 * e);
        assert!(e > period_error(0.0, 5e-5, f) && e < 0.005, "{e}");
    }
}
