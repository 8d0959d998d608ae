//! Implicit HHT-alpha integration of the constrained linear system: consistent mass,
//! Rayleigh and discrete damping, pressures and prescribed motions. With alpha in
//! [-1/3, 0], gamma = (1 - 2 alpha) / 2 and beta = (1 - alpha)^2 / 4 the scheme is
//! unconditionally stable, second-order accurate, and damps the frequencies near the
//! step's Nyquist frequency (alpha = 0 is the trapezoidal rule, which does not). The
//! effective matrix is factored once. Kinematic (exact) contact between surfaces with
//! friction is solved in every step on the contact compliance built from that factor
//! ([`super::implicit_contact`]); rigid-plane and penalty pairs, and contact on parts
//! with a spin frame, are the explicit integrator's for now.
//!
//! The energy account reports the integrator's numerical dissipation: external work -
//! (kinetic + strain + viscous + contact dissipation).

use super::explicit::Energies;
use crate::case::Amplitude;
use crate::fem::assembly::{matvec, sym_matvec2, Sparse};
use crate::fem::element::Formulation;
use crate::fem::system::{ContactState, Motions, System, SystemError};
use crate::mesh::Point;
use crate::model::Model;
use faer::linalg::solvers::Solve;
use faer::sparse::Triplet;

use super::implicit_contact::{Compliance, Constraint, Terms};
use super::placement::{Placement, SpinFrame};
use super::surface_contact::{NodeDofs, SurfacePair};

/// Why the implicit integrator could not start.
#[derive(Debug, thiserror::Error)]
pub enum ImplicitError {
    #[error(transparent)]
    System(#[from] SystemError),
    #[error("alpha = {0} is outside [-1/3, 0]")]
    Alpha(f64),
    #[error("contact {name}: {message}")]
    Contact { name: String, message: String },
    #[error("factoring the effective matrix: {0}")]
    Factor(String),
}

/// The compliance matrix of the last build, with the pairing and maps it was built for.
struct HCache {
    owner: Vec<(usize, usize)>,
    terms: Vec<Terms>,
    h: Vec<nalgebra::Matrix3<f64>>,
}

/// What a checkpoint keeps of the HHT-alpha integrator: its state and the contact
/// forces and maps the next step starts from.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ImplicitState {
    pub time: f64,
    pub steps: u64,
    pub dt: f64,
    pub alpha: f64,
    pub u: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
    pub energies: Energies,
    pub f_prev: Vec<f64>,
    pub fc_prev: Vec<f64>,
    pub fc_applied: Vec<f64>,
    /// K u, C v, M a and M v.
    pub products: [Vec<f64>; 4],
    /// Per pair and slave node: the map and the force last applied.
    #[allow(clippy::type_complexity)]
    pub last: Vec<Vec<Option<(Vec<(usize, [f64; 3])>, [f64; 3])>>>,
    pub stretch: Vec<Vec<[f64; 3]>>,
    /// Per pair and slave node: the force solved for in the last step.
    pub solved: Vec<Vec<[f64; 3]>>,
    pub penalty_energy: f64,
    pub last_penalty_energy: f64,
    pub pairs: Vec<super::surface_contact::PairState>,
    /// The paired nodes and maps the compliance matrix in use was built for.
    #[allow(clippy::type_complexity)]
    pub compliance_maps: Option<(Vec<(usize, usize)>, Vec<Vec<(usize, [f64; 3])>>)>,
    pub h_builds: usize,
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
    m: Sparse,
    /// The damping C = rayleigh.0 M + rayleigh.1 K + c_discrete: the products with K and
    /// M serve for C's.
    c_discrete: Sparse,
    rayleigh: (f64, f64),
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
    pos: Vec<usize>,
    pairs: Vec<SurfacePair>,
    /// The state of every slave node of every contact pair after the last step.
    pub contact_states: Vec<Vec<crate::contact::NodeContact>>,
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
    x0: Vec<Point>,
    node_part: Vec<usize>,
    part_frame: Vec<Option<usize>>,
    frames: Vec<SpinFrame>,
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

fn sparse(n: usize, t: &[Triplet<usize, usize, f64>]) -> Result<Sparse, ImplicitError> {
    Sparse::try_new_from_triplets(n, n, t).map_err(|e| ImplicitError::Factor(format!("{e:?}")))
}

impl Implicit {
    /// Sets up HHT-alpha with step `dt` (s) and `alpha` in [-1/3, 0].
    pub fn new(model: &Model, dt: f64, alpha: f64) -> Result<Implicit, ImplicitError> {
        if !(-1.0 / 3.0 - 1e-12..=0.0).contains(&alpha) {
            return Err(ImplicitError::Alpha(alpha));
        }
        let sys = System::build_with(model, Formulation::Condensed, ContactState::Open, Motions::Drive, None)?;
        let red = sys.reduced()?;
        let n = red.ndof;
        let d = &model.solver.damping;
        let ct = red.rayleigh(d.rayleigh_alpha, d.rayleigh_beta);
        let (k, m, c_discrete) = (sparse(n, &red.k)?, sparse(n, &red.m)?, sparse(n, &red.c)?);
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
        // contact pairs, and the free dofs their nodes touch (the compliance's rows)
        let asm = &model.assembly;
        let mut pairs = Vec::new();
        let mut rows = std::collections::BTreeSet::new();
        for c in &model.contacts {
            let err = |message: String| ImplicitError::Contact { name: c.name.clone(), message };
            let crate::model::ContactMaster::Surface(master) = &c.master else {
                return Err(err(
                    "contact on a rigid plane is not in the implicit integrator yet; use the explicit one".into(),
                ));
            };
            let dofs = |g: usize| -> Result<NodeDofs, String> {
                Ok(NodeDofs { node: g, cols: [usize::MAX; 3], inv_mass: 0.0 })
            };
            let enforcement = match c.enforcement {
                crate::case::Enforcement::Kinematic => super::surface_contact::Enforcement::Kinematic,
                crate::case::Enforcement::Penalty => {
                    super::surface_contact::Enforcement::Penalty(c.penalty_stiffness.unwrap_or(0.0))
                }
            };
            let pair = SurfacePair::new(asm, c, master, enforcement, &dofs).map_err(err)?;
            for &g in pair.slave_nodes().iter().chain(pair.master_nodes()) {
                for d in 3 * g..3 * g + 3 {
                    rows.extend(sys.t_rows[d].iter().map(|&(p, _)| p).filter(|&p| pos[p] != usize::MAX));
                }
            }
            pairs.push(pair);
        }
        let rows: Vec<usize> = rows.into_iter().collect();
        let mut compliance = Compliance::new(&rows, n);
        // spin frames of the turning parts, with their mean translations as functionals
        let ml = super::loads::lumped_full_mass(model, &sys, None);
        let (frames, part_frame) = super::placement::spin_frames(model, &sys, &ml);
        let frame_translation: Vec<[usize; 3]> = frames
            .iter()
            .map(|f| {
                [0, 1, 2].map(|k| {
                    compliance.add_functional(
                        f.translation_weights(k).iter().copied().filter(|&(p, _)| pos[p] != usize::MAX).collect(),
                    )
                })
            })
            .collect();
        let contact_states = pairs.iter().map(|p| vec![Default::default(); p.slaves.len()]).collect();
        let last = pairs.iter().map(|p| vec![None; p.slaves.len()]).collect();
        let stretch: Vec<Vec<Point>> = pairs.iter().map(|p| vec![Point::zeros(); p.slaves.len()]).collect();
        let solved = stretch.clone();
        let mut s = Implicit {
            sys,
            time: 0.0,
            steps: 0,
            dt,
            alpha,
            gamma,
            beta,
            k,
            m,
            c_discrete,
            rayleigh: (d.rayleigh_alpha, d.rayleigh_beta),
            eff,
            free,
            loads,
            driven,
            u: vec![0.0; n],
            v: vec![0.0; n],
            a: vec![0.0; n],
            energies: Energies::default(),
            f_prev: vec![0.0; n],
            pos,
            pairs,
            contact_states,
            compliance,
            stretch,
            solved,
            penalty_energy: 0.0,
            last_penalty_energy: 0.0,
            frames,
            frame_translation,
            last,
            fc_prev: vec![0.0; n],
            fc_applied: vec![0.0; n],
            ku: vec![0.0; n],
            cv: vec![0.0; n],
            ma: vec![0.0; n],
            mv: vec![0.0; n],
            x0: asm.node_positions(),
            node_part: asm.node_parts(),
            part_frame,
            contact_sweeps: (0, 0.0),
            contact_timing: (0, 0.0, 0.0),
            h_cache: None,
            h_builds: 0,
        };
        // pre-run check: every pair's slave lies over its master and faces it
        {
            let pl = Placement::new(&s.sys, &s.x0, &s.node_part, &s.part_frame, &s.frames, &s.u);
            for (c, pair) in model.contacts.iter().zip(s.pairs.iter_mut()) {
                pair.check(asm, c, &pl, &s.u)
                    .map_err(|message| ImplicitError::Contact { name: c.name.clone(), message })?;
            }
        }
        s.f_prev = s.external(0.0);
        // consistent initial acceleration of the free dofs: M_ff a = f (at rest)
        if s.f_prev.iter().any(|&v| v != 0.0) {
            let mff: Vec<Triplet<usize, usize, f64>> = red
                .m
                .iter()
                .filter(|e| s.pos[e.row] != usize::MAX && s.pos[e.col] != usize::MAX)
                .map(|e| Triplet::new(s.pos[e.row], s.pos[e.col], e.val))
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
            let mut ma = vec![0.0; n];
            matvec(&s.m, &s.a, &mut ma);
            s.ma = ma;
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
        // K up and K vp in one pass over K on both cores; M vp from the cached M v and M a
        let (ra, rb) = self.rayleigh;
        let mut kp = vec![0.0; n];
        let mut kvp = vec![0.0; n];
        sym_matvec2(&self.k, &up, &vp, &mut kp, &mut kvp);
        let mut cp = vec![0.0; n];
        matvec(&self.c_discrete, &vp, &mut cp);
        for i in 0..n {
            cp[i] += ra * (self.mv[i] + dt * (1.0 - ga) * self.ma[i]) + rb * kvp[i];
        }
        // known part of the driven dofs' contribution: (M + (1+al)(ga dt C + be dt^2 K)) a1_driven
        // (a1 is zero but on the driven dofs, which the products skip)
        let mut ma = vec![0.0; n];
        let mut ka = vec![0.0; n];
        let mut ca = vec![0.0; n];
        if !self.driven.is_empty() {
            matvec(&self.m, &a1, &mut ma);
            matvec(&self.k, &a1, &mut ka);
            matvec(&self.c_discrete, &a1, &mut ca);
            for i in 0..n {
                ca[i] += ra * ma[i] + rb * ka[i];
            }
        }
        let (ku, cv) = (&self.ku, &self.cv);
        let mut rhs = faer::Mat::<f64>::zeros(self.free.len(), 1);
        for (i, &d) in self.free.iter().enumerate() {
            rhs[(i, 0)] = (1.0 + al) * f1[d] - al * self.f_prev[d] + self.fc_prev[d] - (1.0 + al) * (cp[d] + kp[d])
                + al * (cv[d] + ku[d])
                - ma[d]
                - (1.0 + al) * (ga * dt * ca[d] + be * dt * dt * ka[d]);
        }
        serial(|| self.eff.solve_in_place(rhs.as_mut()));
        for (i, &d) in self.free.iter().enumerate() {
            a1[d] = rhs[(i, 0)];
        }
        let mut u1: Vec<f64> = (0..n).map(|i| up[i] + be * dt * dt * a1[i]).collect();
        let mut v1: Vec<f64> = (0..n).map(|i| vp[i] + ga * dt * a1[i]).collect();
        // contact: the change of the contact forces that the end of the step needs
        let mut fc = self.fc_prev.clone();
        if !self.pairs.is_empty() {
            let df = self.contact(&u1);
            let mut r = faer::Mat::<f64>::zeros(self.free.len(), 1);
            for (i, &d) in self.free.iter().enumerate() {
                r[(i, 0)] = df[d];
            }
            serial(|| self.eff.solve_in_place(r.as_mut()));
            for (i, &d) in self.free.iter().enumerate() {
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
        sym_matvec2(&self.k, &u1, &v1, &mut k1, &mut kv);
        sym_matvec2(&self.m, &a1, &v1, &mut m1, &mut mv);
        matvec(&self.c_discrete, &v1, &mut c1);
        for i in 0..n {
            c1[i] += ra * mv[i] + rb * kv[i];
        }
        // energies: work of pressures and of the driven dofs' reactions (trapezoid); the
        // reaction of a driven dof is what holds it on its motion, less the contact force
        let e = &mut self.energies;
        let mut work = 0.0;
        for i in 0..n {
            work += 0.5 * (self.f_prev[i] + f1[i]) * (u1[i] - self.u[i]);
        }
        for d in &self.driven {
            let i = d.dof;
            let old = self.ma[i] + self.cv[i] + self.ku[i] - self.fc_applied[i];
            let new = m1[i] + c1[i] + k1[i] - fc[i];
            work += 0.5 * (old + new - self.f_prev[i] - f1[i]) * (u1[i] - self.u[i]);
        }
        e.external_work += work;
        // the contact forces' work on the bodies is what the contact dissipated
        e.friction -= (0..n).map(|i| fc[i] * (u1[i] - self.u[i])).sum::<f64>();
        e.viscous += 0.5 * dt * (0..n).map(|i| self.cv[i] * self.v[i] + c1[i] * v1[i]).sum::<f64>();
        e.kinetic = 0.5 * (0..n).map(|i| mv[i] * v1[i]).sum::<f64>();
        e.strain = 0.5 * (0..n).map(|i| k1[i] * u1[i]).sum::<f64>() + self.penalty_energy;
        e.friction -= self.penalty_energy - self.last_penalty_energy;
        self.last_penalty_energy = self.penalty_energy;
        self.u = u1;
        self.v = v1;
        self.a = a1;
        self.ku = k1;
        self.cv = c1;
        self.ma = m1;
        self.mv = mv;
        self.f_prev = f1;
        self.fc_applied = fc;
        self.time = t1;
        self.steps += 1;
    }

    /// The step's friction problem at the free end-of-step displacements `u_free`:
    /// pairs the slave nodes, solves for the contact forces, records the states and the
    /// forces for the next step, and returns the change of the reduced contact force
    /// that the free solve did not apply.
    fn contact(&mut self, u_free: &[f64]) -> Vec<f64> {
        let n = self.u.len();
        let frames = &self.frames;
        let mut cs: Vec<Constraint> = Vec::new();
        let mut owner: Vec<(usize, usize)> = Vec::new();
        let mut df = vec![0.0; n];
        {
            let pl = Placement::new(&self.sys, &self.x0, &self.node_part, &self.part_frame, frames, u_free);
            let pl0 = Placement::new(&self.sys, &self.x0, &self.node_part, &self.part_frame, frames, &self.u);
            for (pi, pair) in self.pairs.iter_mut().enumerate() {
                pair.refresh_grid(&pl, u_free);
                let pairings = pair.pair_all(&pl, u_free);
                for (k, pairing) in pairings.into_iter().enumerate() {
                    self.contact_states[pi][k] = Default::default();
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
                    let mut push = |q: usize, c: Point| match terms.iter_mut().find(|t| t.0 == q) {
                        Some(t) => t.1 += c,
                        None => terms.push((q, c)),
                    };
                    // d x / d q: the node's own dofs through T, turned by its part's frame,
                    // and the frame's mean translation by (I - R) (the turn of the
                    // remainder, micrometres, left out)
                    let mut add = |node: usize, w: f64| {
                        let frame = pl.frame_of(node);
                        let rot = frame.map_or(nalgebra::Matrix3::identity(), |f| *pl.rotations[f].matrix());
                        for i in 0..3 {
                            for &(q, a) in &self.sys.t_rows[3 * node + i] {
                                push(q, rot.column(i) * (w * a));
                            }
                        }
                        if let Some(f) = frame {
                            let rest = nalgebra::Matrix3::identity() - rot;
                            for (k, &id) in self.frame_translation[f].iter().enumerate() {
                                push(id, rest.column(k) * w);
                            }
                        }
                    };
                    add(g, 1.0);
                    for (&m, &w) in face.iter().zip(&p.projection.weights) {
                        add(m, -w);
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
                    let step = rel(&pl, u_free) - rel(&pl0, &self.u);
                    let compliance = match pair.enforcement {
                        super::surface_contact::Enforcement::Penalty(stiffness) => {
                            1.0 / (stiffness * pair.slaves[k].area)
                        }
                        super::surface_contact::Enforcement::Kinematic => 0.0,
                    };
                    let s0 = self.stretch[pi][k];
                    let stretch = s0 - normal * s0.dot(&normal);
                    let free_motion = normal * p.projection.gap + (step - normal * step.dot(&normal)) + stretch;
                    let applied = last.map_or(Point::zeros(), |l| l.1);
                    let (mu_static, law) = match &pair.law {
                        Some(l) => (l.static_mu(), Some(l.clone())),
                        None => (0.0, None),
                    };
                    cs.push(Constraint { terms, normal, free_motion, applied, mu_static, law, compliance, stretch });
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
                        && t.iter()
                            .zip(&k.terms)
                            .all(|(a, b)| a.0 == b.0 && (a.1 - b.1).amax() <= super::implicit_contact::REUSE_TOLERANCE)
                })
        });
        if !reuse {
            let terms: Vec<Terms> = cs.iter().map(|c| c.terms.clone()).collect();
            let h = super::implicit_contact::delassus(&terms, &self.compliance, self.beta * self.dt * self.dt);
            self.h_cache = Some(HCache { owner: owner.clone(), terms, h });
            self.h_builds += 1;
        }
        let h = &self.h_cache.as_ref().expect("built above").h;
        let t1 = std::time::Instant::now();
        let sol = super::implicit_contact::solve(&cs, h, self.dt);
        self.contact_timing = (cs.len(), (t1 - t0).as_secs_f64(), t1.elapsed().as_secs_f64());
        self.contact_sweeps = (sol.sweeps, sol.residual);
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
            self.contact_states[pi][k] = sol.states[j];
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
        let n = self.u.len();
        let (free, pos, eff) = (&self.free, &self.pos, &self.eff);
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

    /// The state to write in a checkpoint (the compliance matrix as the maps it was
    /// built for: it is built again from them, to the same bits).
    pub fn state(&self) -> ImplicitState {
        let p3 = |p: &Point| [p.x, p.y, p.z];
        let terms3 = |t: &Terms| t.iter().map(|(d, c)| (*d, p3(c))).collect::<Vec<_>>();
        ImplicitState {
            time: self.time,
            steps: self.steps,
            dt: self.dt,
            alpha: self.alpha,
            u: self.u.clone(),
            v: self.v.clone(),
            a: self.a.clone(),
            energies: self.energies,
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
            pairs: self.pairs.iter().map(|p| p.state()).collect(),
            compliance_maps: self.h_cache.as_ref().map(|c| (c.owner.clone(), c.terms.iter().map(terms3).collect())),
            h_builds: self.h_builds,
        }
    }

    /// Continues from a checkpoint's state; the integrator must come from the same case
    /// with the same step and alpha.
    pub fn restore(&mut self, st: &ImplicitState) -> Result<(), String> {
        let n = self.u.len();
        if st.u.len() != n
            || st.pairs.len() != self.pairs.len()
            || st.last.len() != self.pairs.len()
            || st.solved.len() != self.pairs.len()
        {
            return Err(format!(
                "the checkpoint is of another model ({} dofs and {} surface pairs; this case has {n} and {})",
                st.u.len(),
                st.pairs.len(),
                self.pairs.len()
            ));
        }
        if st.dt.to_bits() != self.dt.to_bits() || st.alpha.to_bits() != self.alpha.to_bits() {
            return Err(format!(
                "the checkpoint's step {:e} s and alpha {} are not this case's {:e} s and {}",
                st.dt, st.alpha, self.dt, self.alpha
            ));
        }
        let pt = |p: &[f64; 3]| Point::new(p[0], p[1], p[2]);
        let terms = |t: &[(usize, [f64; 3])]| -> Terms { t.iter().map(|(d, c)| (*d, pt(c))).collect() };
        for (p, s) in self.pairs.iter_mut().zip(&st.pairs) {
            p.restore(s)?;
        }
        for (k, (l, s)) in self.last.iter_mut().zip(&st.last).enumerate() {
            if l.len() != s.len()
                || self.stretch[k].len() != st.stretch[k].len()
                || self.solved[k].len() != st.solved[k].len()
            {
                return Err(format!("contact {k}: the checkpoint's pair has other nodes"));
            }
            *l = s.iter().map(|e| e.as_ref().map(|(t, f)| (terms(t), pt(f)))).collect();
            self.stretch[k] = st.stretch[k].iter().map(pt).collect();
            self.solved[k] = st.solved[k].iter().map(pt).collect();
        }
        self.time = st.time;
        self.steps = st.steps;
        self.u = st.u.clone();
        self.v = st.v.clone();
        self.a = st.a.clone();
        self.energies = st.energies;
        self.f_prev = st.f_prev.clone();
        self.fc_prev = st.fc_prev.clone();
        self.fc_applied = st.fc_applied.clone();
        [self.ku, self.cv, self.ma, self.mv] = st.products.clone();
        self.penalty_energy = st.penalty_energy;
        self.last_penalty_energy = st.last_penalty_energy;
        self.h_builds = st.h_builds;
        self.h_cache = match &st.compliance_maps {
            Some((owner, maps)) => {
                let maps: Vec<Terms> = maps.iter().map(|t| terms(t)).collect();
                self.ensure_columns(maps.iter().flat_map(|t| t.iter().map(|e| e.0)));
                let h = super::implicit_contact::delassus(&maps, &self.compliance, self.beta * self.dt * self.dt);
                Some(HCache { owner: owner.clone(), terms: maps, h })
            }
            None => None,
        };
        Ok(())
    }

    /// The global nodes of the slave nodes of contact `k`.
    pub fn contact_nodes(&self, k: usize) -> Vec<usize> {
        self.pairs[k].slave_nodes()
    }

    /// Tributary areas (m^2) of the slave nodes of contact `k`.
    pub fn contact_areas(&self, k: usize) -> Vec<f64> {
        self.pairs[k].slaves.iter().map(|s| s.area).collect()
    }

    /// The placement (true node positions) for reduced displacements `q`.
    pub fn placement<'a>(&'a self, q: &'a [f64]) -> Placement<'a> {
        Placement::new(&self.sys, &self.x0, &self.node_part, &self.part_frame, &self.frames, q)
    }

    /// The centre (m) and unit axis of part `part`'s spin frame, if it has one.
    pub fn spin_axis(&self, part: usize) -> Option<(Point, Point)> {
        self.part_frame.get(part).copied().flatten().map(|f| (self.frames[f].centre, self.frames[f].axis))
    }

    /// The mean turning rate of each part with a spin axis (rad/s), by part.
    pub fn spin_rates(&self) -> Vec<Option<f64>> {
        self.part_frame.iter().map(|f| f.map(|f| self.frames[f].angle(&self.v))).collect()
    }

    /// Columns of the contact compliance solved for so far.
    pub fn compliance_columns(&self) -> usize {
        self.compliance.solves
    }

    /// The full dof of reference point `name`'s degree of freedom `d` (0..6).
    pub fn reference_dof(&self, model: &Model, name: &str, d: usize) -> Option<usize> {
        self.sys.reference_dof(model, name, d)
    }

    /// Displacement of a full dof (m or rad).
    pub fn full_displacement(&self, dof: usize) -> f64 {
        self.sys.t_rows[dof].iter().map(|&(p, a)| a * self.u[p]).sum()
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
