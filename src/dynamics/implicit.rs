//! Implicit HHT-alpha integration of the discretised model ([`crate::discrete`]):
//! consistent mass, Rayleigh and discrete damping, pressures and prescribed motions. With
//! alpha in [-1/3, 0], gamma = (1 - 2 alpha) / 2 and beta = (1 - alpha)^2 / 4 the scheme
//! is unconditionally stable, second-order accurate, and damps the frequencies near the
//! step's Nyquist frequency (alpha = 0 is the trapezoidal rule, which does not). The
//! effective matrix is factored once. Contact between surfaces (kinematic and penalty,
//! with friction, on parts with a spin frame too) is solved exactly in every step on the
//! contact compliance built from that factor ([`crate::contact::compliance`]).
//!
//! The energy account names the scheme's numerical dissipation, from the step's own
//! energy identity ([`numerical_dissipation`]), so that the balance still checks the
//! step.

use super::error::StepError;
use super::state::{Checkpoint, CheckpointError, State, CHECKPOINT_FORMAT};
use crate::contact::compliance::{delassus, solve, Compliance, Constraint, Terms};
use crate::contact::pairing;
use crate::contact::settings::ContactSettings;
use crate::contact::ContactPair;
use crate::discrete::{DiscreteError, Discretised};
use crate::fem::assembly::{matvec, sym_matvec2, Sparse};
use crate::kinematics::Placement;
use crate::mesh::Point;
use crate::model::Model;
use faer::linalg::solvers::Solve;
use faer::sparse::Triplet;

/// Why the implicit integrator could not start.
#[derive(Debug, thiserror::Error)]
pub enum ImplicitError {
    #[error(transparent)]
    Discrete(#[from] DiscreteError),
    #[error("alpha = {0} is outside [-1/3, 0]")]
    Alpha(f64),
}

/// The compliance matrix of the last build, with the pairing and maps it was built for.
struct HCache {
    owner: Vec<(usize, usize)>,
    terms: Vec<Terms>,
    h: Vec<nalgebra::Matrix3<f64>>,
}

/// A linearised relative position as a checkpoint keeps it.
type TermsData = Vec<(usize, [f64; 3])>;
/// A slave node's last map and force, as a checkpoint keeps them.
type LastForce = Option<(TermsData, [f64; 3])>;
/// The paired (pair, slave) nodes and their maps, as a checkpoint keeps them.
type ComplianceMaps = (Vec<(usize, usize)>, Vec<TermsData>);

/// What the HHT-alpha scheme carries besides the [`State`]: the accelerations, the
/// loads and contact forces of the last step, the products the next step reuses, and
/// the contact forces and maps the next step starts from.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImplicitExtras {
    pub alpha: f64,
    pub a: Vec<f64>,
    pub f_prev: Vec<f64>,
    pub fc_prev: Vec<f64>,
    pub fc_applied: Vec<f64>,
    /// K u, C v, M a and M v.
    pub products: [Vec<f64>; 4],
    /// Per pair and slave node: the map and the force last applied.
    pub last: Vec<Vec<LastForce>>,
    pub stretch: Vec<Vec<[f64; 3]>>,
    /// Per pair and slave node: the force solved for in the last step.
    pub solved: Vec<Vec<[f64; 3]>>,
    pub penalty_energy: f64,
    pub last_penalty_energy: f64,
    /// The paired nodes and maps the compliance matrix in use was built for.
    pub compliance_maps: Option<ComplianceMaps>,
    pub h_builds: usize,
    /// The driven dofs' reactions at the current step (reduced), N.
    pub reactions: Vec<f64>,
}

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
    eff: faer::sparse::linalg::solvers::Llt<usize, f64>,
    /// Reduced accelerations at the current step.
    pub a: Vec<f64>,
    f_prev: Vec<f64>,
    compliance: Compliance,
    /// Each slave node's last contact force (global, N) and the map it was applied with.
    last: Vec<Vec<Option<(Terms, Point)>>>,
    /// Each slave node's contact force solved for in the last step (global, N; zero if
    /// it was not paired).
    solved: Vec<Vec<Point>>,
    /// Penalty pairs: each slave's tangential spring stretch (m) and the energy all their
    /// springs hold (J).
    stretch: Vec<Vec<Point>>,
    penalty_energy: f64,
    last_penalty_energy: f64,
    /// The contact force applied in the last step (reduced), N.
    fc_prev: Vec<f64>,
    /// The contact force the last step applied in all (reduced), N: the reactions of
    /// driven dofs leave it out.
    fc_applied: Vec<f64>,
    /// K u, C v, M a and M v of the current state (reduced), N.
    ku: Vec<f64>,
    cv: Vec<f64>,
    ma: Vec<f64>,
    mv: Vec<f64>,
    /// The compliance functionals of each frame's mean translation (x, y, z).
    frame_translation: Vec<[usize; 3]>,
    /// Sweeps of the last step's friction problem and its last change (m).
    pub contact_sweeps: (usize, f64),
    h_cache: Option<HCache>,
    /// How often the compliance matrix was built.
    pub h_builds: usize,
    /// The last step's friction problem: its paired nodes, and the wall time of building
    /// its compliance matrix and of its sweeps (s), for profiles.
    pub contact_timing: (usize, f64, f64),
    /// The contact solvers' settings.
    pub contact_settings: ContactSettings,
    /// The work of the rigid planes' contact forces over the last step, J.
    plane_work: f64,
    /// The reactions of the driven dofs at the current step (reduced; zero elsewhere), N.
    reactions: Vec<f64>,
}

/// HHT-alpha's parameters and step, s.
#[derive(Debug, Clone, Copy)]
pub struct Hht {
    pub alpha: f64,
    pub gamma: f64,
    pub beta: f64,
    pub dt: f64,
}

/// The numerical dissipation of one HHT-alpha step (J), from the scheme's own energy
/// identity. The step's equation holds exactly on every dof (F = K u + C v the internal
/// forces, f the loads, fc the contact force applied at the end of the step, R the
/// reactions of the driven dofs). Taken with the step's displacement and the Newmark
/// relations (jumps `[x] = x1 - x0`, means `<x> = (x0 + x1) / 2`), it becomes the
/// energy identity below: dT and dV the changes of kinetic and strain energy, D this
/// function's value.
///
/// ```text
/// M a1 + (1 + alpha) F1 - alpha F0 = (1 + alpha) f1 - alpha f0 + fc1 + R1
/// du = dt <v> + dt^2 (beta - gamma / 2) [a],   dv = dt (a1 - (1 - gamma) [a])
///
/// dT + dV + du . <C v> + D = du . <f> + du . <fc> + du . <R>
///
/// D = (1/2 + alpha) du . ([K u] + [C v] - [f]) + dt (1 - gamma) <v> . M [a]
///   + dt^2 (beta - gamma / 2) [a] . M a1 - du . ([fc] + [R]) / 2
/// ```
///
/// D is the energy the scheme itself takes out (or puts in) in the step. For the
/// trapezoidal rule (alpha = 0) it is half the step's change of its equation, which holds
/// at both ends of the step: zero. The other terms are the account's external work
/// (pressures and reactions), contact work and viscous dissipation, each a trapezoid
/// computed on its own, so the balance checks the step.
#[allow(clippy::too_many_arguments)]
pub fn numerical_dissipation(
    s: Hht,
    du: &[f64],
    v: [&[f64]; 2],
    a: [&[f64]; 2],
    ku: [&[f64]; 2],
    cv: [&[f64]; 2],
    ma: [&[f64]; 2],
    f: [&[f64]; 2],
    fc: [&[f64]; 2],
    r: [&[f64]; 2],
) -> f64 {
    let mut d = 0.0;
    for i in 0..du.len() {
        let jump = ku[1][i] - ku[0][i] + cv[1][i] - cv[0][i] - (f[1][i] - f[0][i]);
        let applied = fc[1][i] - fc[0][i] + r[1][i] - r[0][i];
        d += (0.5 + s.alpha) * du[i] * jump - 0.5 * du[i] * applied
            + s.dt * (1.0 - s.gamma) * 0.5 * (v[0][i] + v[1][i]) * (ma[1][i] - ma[0][i])
            + s.dt * s.dt * (s.beta - 0.5 * s.gamma) * (a[1][i] - a[0][i]) * ma[1][i];
    }
    d
}

/// Adds to `terms` the linearisation d x / d q of node `node`'s true position, times `w`:
/// the node's own dofs through T (`t_rows`), turned by its part's frame, and the frame's
/// mean translation (its compliance functionals `frame_translation`) by (I - R) (the turn
/// of the remainder, micrometres, left out).
fn node_terms(
    pl: &Placement,
    t_rows: &[Vec<(usize, f64)>],
    frame_translation: &[[usize; 3]],
    node: usize,
    w: f64,
    terms: &mut Terms,
) {
    let mut push = |q: usize, c: Point| match terms.iter_mut().find(|t| t.0 == q) {
        Some(t) => t.1 += c,
        None => terms.push((q, c)),
    };
    let frame = pl.frame_of(node);
    let rot = frame.map_or(nalgebra::Matrix3::identity(), |f| *pl.rotations[f].matrix());
    for i in 0..3 {
        for &(q, a) in &t_rows[3 * node + i] {
            push(q, rot.column(i) * (w * a));
        }
    }
    if let Some(f) = frame {
        let rest = nalgebra::Matrix3::identity() - rot;
        for (k, &id) in frame_translation[f].iter().enumerate() {
            push(id, rest.column(k) * w);
        }
    }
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

/// Runs `f` with faer on one thread: on the 2-core machine of BENCHMARKS.md faer's
/// parallel triangular solves spend more in waking its worker threads than those save
/// (default brake: a step's two solves 0.25 s with them, 0.15 s without; the first
/// step's 1,600 compliance columns 20 s and 10 s), and the spinning workers slow the
/// contact sweeps that follow.
fn serial<T>(f: impl FnOnce() -> T) -> T {
    let before = faer::get_global_parallelism();
    faer::set_global_parallelism(faer::Par::Seq);
    let out = f();
    faer::set_global_parallelism(before);
    out
}

impl Implicit {
    /// Sets up HHT-alpha with step `dt` (s) and `alpha` in [-1/3, 0].
    pub fn new(model: &Model, dt: f64, alpha: f64) -> Result<Implicit, ImplicitError> {
        Implicit::on(Discretised::build(model, None)?, dt, alpha)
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
        let pos = &disc.free_position;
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
        let sparse = |m: usize, t: &[Triplet<usize, usize, f64>]| {
            Sparse::try_new_from_triplets(m, m, t).map_err(|e| DiscreteError::Sparse(format!("{e:?}")))
        };
        let nf = disc.free.len();
        let eff = disc.factor_free(
            &sparse(nf, &eff_t)?,
            "the effective matrix M + (1 + alpha)(gamma dt C + beta dt^2 K)",
            "a free dof without mass",
        )?;
        // the free dofs the contact nodes touch: the compliance's rows
        let mut rows = std::collections::BTreeSet::new();
        for pair in &disc.contacts {
            let masters = pair.as_surface().map_or(&[][..], |p| p.master_nodes());
            for &g in pair.slave_nodes().iter().chain(masters) {
                for d in 3 * g..3 * g + 3 {
                    rows.extend(disc.sys.t_rows[d].iter().map(|&(p, _)| p).filter(|&p| pos[p] != usize::MAX));
                }
            }
        }
        let rows: Vec<usize> = rows.into_iter().collect();
        let mut compliance = Compliance::new(&rows, n);
        // the spin frames' mean translations as functionals
        let frame_translation: Vec<[usize; 3]> = disc
            .kinematics
            .frames
            .iter()
            .map(|f| {
                [0, 1, 2].map(|k| {
                    compliance.add_functional(
                        f.translation_weights(k).iter().copied().filter(|&(p, _)| pos[p] != usize::MAX).collect(),
                    )
                })
            })
            .collect();
        let slaves: Vec<usize> = disc.contacts.iter().map(|c| c.slave_nodes().len()).collect();
        let last = slaves.iter().map(|&s| vec![None; s]).collect();
        let stretch: Vec<Vec<Point>> = slaves.iter().map(|&s| vec![Point::zeros(); s]).collect();
        let solved = stretch.clone();
        let state = State::at_rest(n, dt, slaves.iter().copied());
        let mut s = Implicit {
            state,
            alpha,
            gamma,
            beta,
            eff,
            a: vec![0.0; n],
            f_prev: vec![0.0; n],
            compliance,
            stretch,
            solved,
            penalty_energy: 0.0,
            last_penalty_energy: 0.0,
            frame_translation,
            last,
            fc_prev: vec![0.0; n],
            fc_applied: vec![0.0; n],
            ku: vec![0.0; n],
            cv: vec![0.0; n],
            ma: vec![0.0; n],
            mv: vec![0.0; n],
            contact_sweeps: (0, 0.0),
            contact_timing: (0, 0.0, 0.0),
            h_cache: None,
            h_builds: 0,
            contact_settings: ContactSettings::default(),
            plane_work: 0.0,
            reactions: vec![0.0; n],
            disc,
        };
        s.f_prev = s.external(0.0);
        // consistent initial acceleration of the free dofs: M_ff a = f (at rest)
        if s.f_prev.iter().any(|&v| v != 0.0) {
            let pos = &s.disc.free_position;
            let mff: Vec<Triplet<usize, usize, f64>> = red
                .m
                .iter()
                .filter(|e| pos[e.row] != usize::MAX && pos[e.col] != usize::MAX)
                .map(|e| Triplet::new(pos[e.row], pos[e.col], e.val))
                .collect();
            let llt = s.disc.factor_free(&sparse(nf, &mff)?, "the consistent mass", "a free dof without mass")?;
            let mut b = faer::Mat::<f64>::zeros(nf, 1);
            for (i, &d) in s.disc.free.iter().enumerate() {
                b[(i, 0)] = s.f_prev[d];
            }
            llt.solve_in_place(b.as_mut());
            for (i, &d) in s.disc.free.iter().enumerate() {
                s.a[d] = b[(i, 0)];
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

    fn external(&self, t: f64) -> Vec<f64> {
        let mut f = vec![0.0; self.state.q.len()];
        for l in &self.disc.loads {
            let a = l.amplitude.at(t);
            if a != 0.0 {
                for (x, y) in f.iter_mut().zip(&l.force) {
                    *x += a * y;
                }
            }
        }
        f
    }

    /// Advances one step.
    pub fn step(&mut self) -> Result<(), StepError> {
        let n = self.state.q.len();
        let (dt, al, ga, be) = (self.state.dt, self.alpha, self.gamma, self.beta);
        let t1 = self.state.time + dt;
        let f1 = self.external(t1);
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
        let mut rhs = faer::Mat::<f64>::zeros(free.len(), 1);
        for (i, &d) in free.iter().enumerate() {
            rhs[(i, 0)] = (1.0 + al) * f1[d] - al * self.f_prev[d] + self.fc_prev[d] - (1.0 + al) * (cp[d] + kp[d])
                + al * (cv[d] + ku[d])
                - ma[d]
                - (1.0 + al) * (ga * dt * ca[d] + be * dt * dt * ka[d]);
        }
        serial(|| self.eff.solve_in_place(rhs.as_mut()));
        for (i, &d) in free.iter().enumerate() {
            a1[d] = rhs[(i, 0)];
        }
        let mut u1: Vec<f64> = (0..n).map(|i| up[i] + be * dt * dt * a1[i]).collect();
        let mut v1: Vec<f64> = (0..n).map(|i| vp[i] + ga * dt * a1[i]).collect();
        // contact: the change of the contact forces that the end of the step needs
        let mut fc = self.fc_prev.clone();
        if !self.disc.contacts.is_empty() {
            let df = self.contact(&u1);
            let free = &self.disc.free;
            let mut r = faer::Mat::<f64>::zeros(free.len(), 1);
            for (i, &d) in free.iter().enumerate() {
                r[(i, 0)] = df[d];
            }
            serial(|| self.eff.solve_in_place(r.as_mut()));
            for (i, &d) in free.iter().enumerate() {
                let da = r[(i, 0)];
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
        // the energy account from the step's own energy identity (see `numerical_dissipation`)
        let (u0, v0) = (&self.state.q, &self.state.v);
        let du: Vec<f64> = (0..n).map(|i| u1[i] - u0[i]).collect();
        let mut e = self.state.energies;
        // pressures: the trapezoid of the loads over the step's displacement
        let mut work: f64 = (0..n).map(|i| 0.5 * (self.f_prev[i] + f1[i]) * du[i]).sum();
        // a driven dof's reaction: what the step's equation needs on it besides the loads
        // and the contact force; its work, the trapezoid
        let mut reactions = vec![0.0; n];
        for d in &self.disc.driven {
            let i = d.dof;
            reactions[i] = m1[i] + (1.0 + al) * (k1[i] + c1[i]) - al * (self.ku[i] + self.cv[i]) - (1.0 + al) * f1[i]
                + al * self.f_prev[i]
                - fc[i];
            work += 0.5 * (self.reactions[i] + reactions[i]) * du[i];
        }
        e.external_work += work;
        // the contact forces' work on the bodies (the trapezoid) is what the contact
        // dissipated
        e.friction -= (0..n).map(|i| 0.5 * (self.fc_applied[i] + fc[i]) * du[i]).sum::<f64>();
        if self.plane_work != 0.0 {
            // a moving plane's driver does work on the slaves; what the slaves did not take
            // up is dissipated
            e.external_work += self.plane_work;
            e.friction += self.plane_work;
        }
        e.viscous += (0..n).map(|i| 0.5 * (self.cv[i] + c1[i]) * du[i]).sum::<f64>();
        e.numerical += numerical_dissipation(
            Hht { alpha: al, gamma: ga, beta: be, dt },
            &du,
            [v0, &v1],
            [&self.a, &a1],
            [&self.ku, &k1],
            [&self.cv, &c1],
            [&self.ma, &m1],
            [&self.f_prev, &f1],
            [&self.fc_applied, &fc],
            [&self.reactions, &reactions],
        );
        e.kinetic = 0.5 * (0..n).map(|i| mv[i] * v1[i]).sum::<f64>();
        e.strain = 0.5 * (0..n).map(|i| k1[i] * u1[i]).sum::<f64>() + self.penalty_energy;
        e.friction -= self.penalty_energy - self.last_penalty_energy;
        if ![e.kinetic, e.strain, e.external_work].iter().all(|v| v.is_finite()) {
            let at = self.disc.locate_worst(&v1);
            return Err(StepError::Diverged { scheme: "implicit", step: self.state.steps, time: self.state.time, at });
        }
        self.state.energies = e;
        self.reactions = reactions;
        self.last_penalty_energy = self.penalty_energy;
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

    /// The step's friction problem at the free end-of-step displacements `u_free`:
    /// pairs the slave nodes, solves for the contact forces, records the states and the
    /// forces for the next step, and returns the change of the reduced contact force
    /// that the free solve did not apply.
    fn contact(&mut self, u_free: &[f64]) -> Vec<f64> {
        let n = self.state.q.len();
        let mut cs: Vec<Constraint> = Vec::new();
        let mut owner: Vec<(usize, usize)> = Vec::new();
        // the rigid planes' constraints and how far their plane moves over the step, m
        let mut plane_travel: Vec<(usize, Point)> = Vec::new();
        let mut df = vec![0.0; n];
        {
            let d = &mut self.disc;
            let pl = d.kinematics.placement(&d.sys, u_free);
            let pl0 = d.kinematics.placement(&d.sys, &self.state.q);
            let (t_mid, dt) = (self.state.time + 0.5 * self.state.dt, self.state.dt);
            for (pi, pair) in d.contacts.iter_mut().enumerate() {
                let pair = match pair {
                    ContactPair::Surface(pair) => pair,
                    ContactPair::Plane(pc) => {
                        // every slave node faces the plane; the plane moves in its own
                        // plane, by its velocity at the middle of the step
                        let travel = pc.velocity * (pc.amplitude.as_ref().map_or(1.0, |a| a.at(t_mid)) * dt);
                        for (k, &g) in pc.nodes.iter().enumerate() {
                            self.state.contact[pi][k] = Default::default();
                            let last = self.last[pi][k].take();
                            let mut terms: Terms = Vec::new();
                            node_terms(&pl, &d.sys.t_rows, &self.frame_translation, g, 1.0, &mut terms);
                            let normal = pc.normal;
                            let gap = (pl.position(u_free, g) - pc.point).dot(&normal);
                            let step = pl.position(u_free, g) - pl0.position(&self.state.q, g) - travel;
                            let free_motion = normal * gap + (step - normal * step.dot(&normal));
                            let applied = last.map_or(Point::zeros(), |l| l.1);
                            let (law, compliance, stretch) = (pc.law, 0.0, Point::zeros());
                            plane_travel.push((cs.len(), travel));
                            cs.push(Constraint { terms, normal, free_motion, applied, law, compliance, stretch });
                            owner.push((pi, k));
                        }
                        continue;
                    }
                };
                pair.refresh_grid(&pl, u_free);
                let pairings = pair.pair_all(&pl, u_free);
                for (k, pairing) in pairings.into_iter().enumerate() {
                    self.state.contact[pi][k] = Default::default();
                    let last = self.last[pi][k].take();
                    let Some(p) = pairing else {
                        self.solved[pi][k] = Point::zeros();
                        // it left the master: take back the force the free solve applied
                        if let Some((terms, f)) = last {
                            for (d, c) in terms {
                                self.compliance.apply(d, -c.dot(&f), &mut df);
                            }
                        }
                        continue;
                    };
                    let g = pair.slaves[k].dofs.node;
                    let face = pair.face_nodes(p.face);
                    let mut terms: Terms = Vec::new();
                    node_terms(&pl, &d.sys.t_rows, &self.frame_translation, g, 1.0, &mut terms);
                    for (&m, &w) in face.iter().zip(&p.projection.weights) {
                        node_terms(&pl, &d.sys.t_rows, &self.frame_translation, m, -w, &mut terms);
                    }
                    let rel = |pl: &Placement, q: &[f64]| -> Point {
                        pl.position(q, g)
                            - face
                                .iter()
                                .zip(&p.projection.weights)
                                .map(|(&m, &w)| pl.position(q, m) * w)
                                .sum::<Point>()
                    };
                    let normal = pl.to_global(face[0], p.projection.normal);
                    let step = rel(&pl, u_free) - rel(&pl0, &self.state.q);
                    let compliance = match pair.enforcement {
                        pairing::Enforcement::Penalty(stiffness) => 1.0 / (stiffness * pair.slaves[k].area),
                        pairing::Enforcement::Kinematic => 0.0,
                    };
                    let s0 = self.stretch[pi][k];
                    let stretch = s0 - normal * s0.dot(&normal);
                    let free_motion = normal * p.projection.gap + (step - normal * step.dot(&normal)) + stretch;
                    let applied = last.map_or(Point::zeros(), |l| l.1);
                    let law = pair.law;
                    cs.push(Constraint { terms, normal, free_motion, applied, law, compliance, stretch });
                    owner.push((pi, k));
                }
            }
        }
        // the compliance columns the constraints need, then the friction problem
        self.ensure_columns(cs.iter().flat_map(|c| c.terms.iter().map(|t| t.0)));
        let t0 = std::time::Instant::now();
        // the compliance matrix of the last step serves while the same nodes are paired
        // and no coefficient of their maps has moved by more than the tolerance
        let reuse = self.h_cache.as_ref().is_some_and(|c| {
            c.owner == owner
                && c.terms.iter().zip(&cs).all(|(t, k)| {
                    t.len() == k.terms.len()
                        && t.iter().zip(&k.terms).all(|(a, b)| {
                            a.0 == b.0 && (a.1 - b.1).amax() <= self.contact_settings.compliance_reuse_tolerance
                        })
                })
        });
        if !reuse {
            let terms: Vec<Terms> = cs.iter().map(|c| c.terms.clone()).collect();
            let h = delassus(&terms, &self.compliance, self.beta * self.state.dt * self.state.dt);
            self.h_cache = Some(HCache { owner: owner.clone(), terms, h });
            self.h_builds += 1;
        }
        let h = &self.h_cache.as_ref().expect("built above").h;
        let t1 = std::time::Instant::now();
        let sol = solve(&cs, h, self.state.dt, &self.contact_settings);
        self.contact_timing = (cs.len(), (t1 - t0).as_secs_f64(), t1.elapsed().as_secs_f64());
        self.contact_sweeps = (sol.sweeps, sol.residual);
        // the moving planes' work on the slaves: the driver's, external
        self.plane_work = plane_travel.iter().map(|&(j, travel)| sol.forces[j].dot(&travel)).sum();
        // penalty springs: their stretch and energy at the end of the step
        self.stretch.iter_mut().flatten().for_each(|s| *s = Point::zeros());
        self.penalty_energy = 0.0;
        for (j, c) in cs.iter().enumerate() {
            if c.compliance > 0.0 {
                let (pi, k) = owner[j];
                let f = sol.forces[j];
                let ft = f - c.normal * f.dot(&c.normal);
                self.stretch[pi][k] = -ft * c.compliance;
                self.penalty_energy += 0.5 * c.compliance * f.norm_squared();
            }
        }
        for (j, c) in cs.into_iter().enumerate() {
            let (pi, k) = owner[j];
            let f = sol.forces[j];
            for &(d, co) in &c.terms {
                self.compliance.apply(d, co.dot(&(f - c.applied)), &mut df);
            }
            self.state.contact[pi][k] = sol.states[j];
            let before = std::mem::replace(&mut self.solved[pi][k], f);
            if f != Point::zeros() {
                // the next step starts from the force extrapolated along its last change
                // (while that keeps the node pressed)
                let trend = if before != Point::zeros() { 2.0 * f - before } else { f };
                let next = if trend.dot(&c.normal) > 0.0 { trend } else { f };
                self.last[pi][k] = Some((c.terms, next));
            }
        }
        // the next step's free solve applies these forces, with this step's map
        let mut fc = vec![0.0; n];
        for (terms, f) in self.last.iter().flatten().flatten() {
            for &(d, c) in terms {
                self.compliance.apply(d, c.dot(f), &mut fc);
            }
        }
        self.fc_prev = fc;
        df
    }

    /// Solves for the compliance columns of `ids` not cached yet.
    fn ensure_columns(&mut self, ids: impl Iterator<Item = usize>) {
        let n = self.state.q.len();
        let (free, pos, eff) = (&self.disc.free, &self.disc.free_position, &self.eff);
        let mut solve = |batch: &[Vec<(usize, f64)>]| -> Vec<Vec<f64>> {
            let mut b = faer::Mat::<f64>::zeros(free.len(), batch.len());
            for (j, rhs) in batch.iter().enumerate() {
                for &(d, w) in rhs {
                    if pos[d] != usize::MAX {
                        b[(pos[d], j)] += w;
                    }
                }
            }
            serial(|| eff.solve_in_place(b.as_mut()));
            (0..batch.len())
                .map(|j| {
                    let mut col = vec![0.0; n];
                    for (i, &d) in free.iter().enumerate() {
                        col[d] = b[(i, j)];
                    }
                    col
                })
                .collect()
        };
        self.compliance.ensure(ids, &mut solve);
    }

    /// The checkpoint of the current state (the compliance matrix as the maps it was
    /// built for: it is built again from them, to the same bits).
    pub fn checkpoint(&self) -> Checkpoint<ImplicitExtras> {
        let p3 = |p: &Point| [p.x, p.y, p.z];
        let terms3 = |t: &Terms| t.iter().map(|(d, c)| (*d, p3(c))).collect::<Vec<_>>();
        Checkpoint {
            format: CHECKPOINT_FORMAT,
            state: self.state.clone(),
            pairs: self.disc.contacts.iter().map(|c| c.as_surface().map(|p| p.state())).collect(),
            extras: ImplicitExtras {
                alpha: self.alpha,
                a: self.a.clone(),
                f_prev: self.f_prev.clone(),
                fc_prev: self.fc_prev.clone(),
                fc_applied: self.fc_applied.clone(),
                products: [self.ku.clone(), self.cv.clone(), self.ma.clone(), self.mv.clone()],
                last: self
                    .last
                    .iter()
                    .map(|l| l.iter().map(|e| e.as_ref().map(|(t, f)| (terms3(t), p3(f)))).collect())
                    .collect(),
                stretch: self.stretch.iter().map(|l| l.iter().map(p3).collect()).collect(),
                solved: self.solved.iter().map(|l| l.iter().map(p3).collect()).collect(),
                penalty_energy: self.penalty_energy,
                last_penalty_energy: self.last_penalty_energy,
                compliance_maps: self.h_cache.as_ref().map(|c| (c.owner.clone(), c.terms.iter().map(terms3).collect())),
                h_builds: self.h_builds,
                reactions: self.reactions.clone(),
            },
        }
    }

    /// Continues from a checkpoint; the integrator must come from the same case with the
    /// same step and alpha.
    pub fn restore(&mut self, cp: &Checkpoint<ImplicitExtras>) -> Result<(), CheckpointError> {
        self.state.check_fits(&cp.state)?;
        let x = &cp.extras;
        if x.alpha.to_bits() != self.alpha.to_bits() {
            return Err(CheckpointError::Mismatch {
                what: "alpha",
                detail: format!("{} in the checkpoint, {} here", x.alpha, self.alpha),
            });
        }
        let fits = |l: usize, s: usize| l == s;
        let per_node = self.last.iter().map(Vec::len).collect::<Vec<_>>();
        if !fits(x.a.len(), self.a.len())
            || x.last.iter().map(Vec::len).collect::<Vec<_>>() != per_node
            || x.stretch.iter().map(Vec::len).collect::<Vec<_>>() != per_node
            || x.solved.iter().map(Vec::len).collect::<Vec<_>>() != per_node
        {
            return Err(CheckpointError::Mismatch { what: "contact forces", detail: "other slave nodes".into() });
        }
        super::state::restore_pairs(&mut self.disc, &cp.pairs)?;
        let pt = |p: &[f64; 3]| Point::new(p[0], p[1], p[2]);
        let terms = |t: &[(usize, [f64; 3])]| -> Terms { t.iter().map(|(d, c)| (*d, pt(c))).collect() };
        for (k, l) in self.last.iter_mut().enumerate() {
            *l = x.last[k].iter().map(|e| e.as_ref().map(|(t, f)| (terms(t), pt(f)))).collect();
            self.stretch[k] = x.stretch[k].iter().map(pt).collect();
            self.solved[k] = x.solved[k].iter().map(pt).collect();
        }
        self.state = cp.state.clone();
        self.a = x.a.clone();
        self.f_prev = x.f_prev.clone();
        self.fc_prev = x.fc_prev.clone();
        self.fc_applied = x.fc_applied.clone();
        [self.ku, self.cv, self.ma, self.mv] = x.products.clone();
        self.penalty_energy = x.penalty_energy;
        self.last_penalty_energy = x.last_penalty_energy;
        self.h_builds = x.h_builds;
        self.reactions = x.reactions.clone();
        self.h_cache = match &x.compliance_maps {
            Some((owner, maps)) => {
                let maps: Vec<Terms> = maps.iter().map(|t| terms(t)).collect();
                self.ensure_columns(maps.iter().flat_map(|t| t.iter().map(|e| e.0)));
                let h = delassus(&maps, &self.compliance, self.beta * self.state.dt * self.state.dt);
                Some(HCache { owner: owner.clone(), terms: maps, h })
            }
            None => None,
        };
        Ok(())
    }

    /// Columns of the contact compliance solved for so far.
    pub fn compliance_columns(&self) -> usize {
        self.compliance.solves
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
