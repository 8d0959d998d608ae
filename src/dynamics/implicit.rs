//! Implicit HHT-alpha integration of the constrained linear system: consistent mass,
//! Rayleigh and discrete damping, pressures and prescribed motions. With alpha in
//! [-1/3, 0], gamma = (1 - 2 alpha) / 2 and beta = (1 - alpha)^2 / 4 the scheme is
//! unconditionally stable, second-order accurate, and damps the frequencies near the
//! step's Nyquist frequency (alpha = 0 is the trapezoidal rule, which does not). The
//! effective matrix is factored once. Contact is not in this integrator yet.
//!
//! The energy account reports the integrator's numerical dissipation: external work -
//! (kinetic + strain + viscous).

use super::explicit::Energies;
use crate::case::Amplitude;
use crate::fem::assembly::{matvec, Sparse};
use crate::fem::element::Formulation;
use crate::fem::system::{ContactState, Motions, System, SystemError};
use crate::model::Model;
use faer::linalg::solvers::Solve;
use faer::sparse::Triplet;

/// Why the implicit integrator could not start.
#[derive(Debug, thiserror::Error)]
pub enum ImplicitError {
    #[error(transparent)]
    System(#[from] SystemError),
    #[error("alpha = {0} is outside [-1/3, 0]")]
    Alpha(f64),
    #[error("the model has contact pairs; the implicit integrator does not treat contact yet")]
    Contact,
    #[error("factoring the effective matrix: {0}")]
    Factor(String),
}

/// The HHT-alpha integrator's state.
pub struct Implicit {
    pub sys: System,
    pub time: f64,
    pub steps: u64,
    pub dt: f64,
    pub alpha: f64,
    gamma: f64,
    beta: f64,
    k: Sparse,
    c: Sparse,
    m: Sparse,
    eff: faer::sparse::linalg::solvers::Llt<usize, f64>,
    free: Vec<usize>,
    loads: Vec<(Vec<f64>, Amplitude)>,
    driven: Vec<super::loads::Driven>,
    pub u: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
    /// Energies; `balance_error()` is the numerical dissipation.
    pub energies: Energies,
    f_prev: Vec<f64>,
}

fn sparse(n: usize, t: &[Triplet<usize, usize, f64>]) -> Result<Sparse, ImplicitError> {
    Sparse::try_new_from_triplets(n, n, t).map_err(|e| ImplicitError::Factor(format!("{e:?}")))
}

impl Implicit {
    /// Sets up HHT-alpha with step `dt` (s) and `alpha` in [-1/3, 0].
    pub fn new(model: &Model, dt: f64, alpha: f64) -> Result<Implicit, ImplicitError> {
        if !(-1.0 / 3.0 - 1e-12..=0.0).contains(&alpha) {
            return Err(ImplicitError::Alpha(alpha));
        }
        if !model.contacts.is_empty() {
            return Err(ImplicitError::Contact);
        }
        let sys = System::build_with(model, Formulation::Condensed, ContactState::Open, Motions::Drive, None)?;
        let red = sys.reduced()?;
        let n = red.ndof;
        let d = &model.solver.damping;
        let ct = red.rayleigh(d.rayleigh_alpha, d.rayleigh_beta);
        let (k, c, m) = (sparse(n, &red.k)?, sparse(n, &ct)?, sparse(n, &red.m)?);
        let gamma = 0.5 - alpha;
        let beta = 0.25 * (1.0 - alpha).powi(2);
        let (driven, free, pos) = super::loads::driven_and_free(model, &sys);
        let (ck, cc) = ((1.0 + alpha) * beta * dt * dt, (1.0 + alpha) * gamma * dt);
        let mut et = Vec::new();
        for (list, s) in [(&red.m, 1.0), (&red.k, ck)] {
            et.extend(list.iter().map(|e| (e.row, e.col, s * e.val)));
        }
        et.extend(ct.iter().map(|e| (e.row, e.col, cc * e.val)));
        let eff_t: Vec<Triplet<usize, usize, f64>> = et
            .into_iter()
            .filter(|&(r, c, _)| pos[r] != usize::MAX && pos[c] != usize::MAX)
            .map(|(r, c, v)| Triplet::new(pos[r], pos[c], v))
            .collect();
        let eff = sparse(free.len(), &eff_t)?
            .sp_cholesky(faer::Side::Lower)
            .map_err(|e| ImplicitError::Factor(format!("{e:?}")))?;
        let loads = super::loads::reduced_pressure_loads(model, &sys);
        let mut s = Implicit {
            sys,
            time: 0.0,
            steps: 0,
            dt,
            alpha,
            gamma,
            beta,
            k,
            c,
            m,
            eff,
            free,
            loads,
            driven,
            u: vec![0.0; n],
            v: vec![0.0; n],
            a: vec![0.0; n],
            energies: Energies::default(),
            f_prev: vec![0.0; n],
        };
        s.f_prev = s.external(0.0);
        // consistent initial acceleration of the free dofs: M_ff a = f (at rest)
        if s.f_prev.iter().any(|&v| v != 0.0) {
            let mff: Vec<Triplet<usize, usize, f64>> = red
                .m
                .iter()
                .filter(|e| pos[e.row] != usize::MAX && pos[e.col] != usize::MAX)
                .map(|e| Triplet::new(pos[e.row], pos[e.col], e.val))
                .collect();
            let llt = sparse(s.free.len(), &mff)?
                .sp_cholesky(faer::Side::Lower)
                .map_err(|e| ImplicitError::Factor(format!("mass: {e:?}")))?;
            let mut b = faer::Mat::<f64>::zeros(s.free.len(), 1);
            for (i, &d) in s.free.iter().enumerate() {
                b[(i, 0)] = s.f_prev[d];
            }
            llt.solve_in_place(b.as_mut());
            for (i, &d) in s.free.iter().enumerate() {
                s.a[d] = b[(i, 0)];
            }
        }
        Ok(s)
    }

    fn external(&self, t: f64) -> Vec<f64> {
        let mut f = vec![0.0; self.u.len()];
        for (g, amp) in &self.loads {
            let a = amp.at(t);
            if a != 0.0 {
                for (x, y) in f.iter_mut().zip(g) {
                    *x += a * y;
                }
            }
        }
        f
    }

    /// Advances one step.
    pub fn step(&mut self) {
        let n = self.u.len();
        let (dt, al, ga, be) = (self.dt, self.alpha, self.gamma, self.beta);
        let t1 = self.time + dt;
        let f1 = self.external(t1);
        // predictors
        let up: Vec<f64> = (0..n).map(|i| self.u[i] + dt * self.v[i] + dt * dt * (0.5 - be) * self.a[i]).collect();
        let vp: Vec<f64> = (0..n).map(|i| self.v[i] + dt * (1.0 - ga) * self.a[i]).collect();
        // accelerations of driven dofs, so that v reaches the prescribed velocity
        let mut a1 = vec![0.0; n];
        for d in &self.driven {
            let v1 = d.velocity * d.amplitude.at(t1);
            a1[d.dof] = (v1 - vp[d.dof]) / (ga * dt);
        }
        let mut ku = vec![0.0; n];
        let mut cv = vec![0.0; n];
        let mut kp = vec![0.0; n];
        let mut cp = vec![0.0; n];
        matvec(&self.k, &self.u, &mut ku);
        matvec(&self.c, &self.v, &mut cv);
        matvec(&self.k, &up, &mut kp);
        matvec(&self.c, &vp, &mut cp);
        // known part of the driven dofs' contribution: (M + (1+al)(ga dt C + be dt^2 K)) a1_driven
        let mut ma = vec![0.0; n];
        let mut ka = vec![0.0; n];
        let mut ca = vec![0.0; n];
        matvec(&self.m, &a1, &mut ma);
        matvec(&self.k, &a1, &mut ka);
        matvec(&self.c, &a1, &mut ca);
        let mut rhs = faer::Mat::<f64>::zeros(self.free.len(), 1);
        for (i, &d) in self.free.iter().enumerate() {
            rhs[(i, 0)] = (1.0 + al) * f1[d] - al * self.f_prev[d] - (1.0 + al) * (cp[d] + kp[d])
                + al * (cv[d] + ku[d])
                - ma[d]
                - (1.0 + al) * (ga * dt * ca[d] + be * dt * dt * ka[d]);
        }
        self.eff.solve_in_place(rhs.as_mut());
        for (i, &d) in self.free.iter().enumerate() {
            a1[d] = rhs[(i, 0)];
        }
        let u1: Vec<f64> = (0..n).map(|i| up[i] + be * dt * dt * a1[i]).collect();
        let v1: Vec<f64> = (0..n).map(|i| vp[i] + ga * dt * a1[i]).collect();
        // energies: work of pressures and of the driven dofs' reactions (trapezoid)
        let reaction = |u: &[f64], v: &[f64], a: &[f64], f: &[f64]| -> Vec<f64> {
            let (mut r1, mut r2, mut r3) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            matvec(&self.m, a, &mut r1);
            matvec(&self.c, v, &mut r2);
            matvec(&self.k, u, &mut r3);
            let mut out = f.to_vec();
            for d in &self.driven {
                out[d.dof] = r1[d.dof] + r2[d.dof] + r3[d.dof];
            }
            out
        };
        let f_old = reaction(&self.u, &self.v, &self.a, &self.f_prev);
        let f_new = reaction(&u1, &v1, &a1, &f1);
        let e = &mut self.energies;
        e.external_work += (0..n).map(|i| 0.5 * (f_old[i] + f_new[i]) * (u1[i] - self.u[i])).sum::<f64>();
        let mut c0 = vec![0.0; n];
        let mut c1 = vec![0.0; n];
        matvec(&self.c, &self.v, &mut c0);
        matvec(&self.c, &v1, &mut c1);
        e.viscous += 0.5 * dt * (0..n).map(|i| c0[i] * self.v[i] + c1[i] * v1[i]).sum::<f64>();
        let mut mv = vec![0.0; n];
        matvec(&self.m, &v1, &mut mv);
        let mut k1 = vec![0.0; n];
        matvec(&self.k, &u1, &mut k1);
        e.kinetic = 0.5 * (0..n).map(|i| mv[i] * v1[i]).sum::<f64>();
        e.strain = 0.5 * (0..n).map(|i| k1[i] * u1[i]).sum::<f64>();
        self.u = u1;
        self.v = v1;
        self.a = a1;
        self.f_prev = f1;
        self.time = t1;
        self.steps += 1;
    }

    /// Displacement of a full dof (m or rad).
    pub fn full_displacement(&self, dof: usize) -> f64 {
        self.sys.t_rows[dof].iter().map(|&(p, a)| a * self.u[p]).sum()
    }
}
