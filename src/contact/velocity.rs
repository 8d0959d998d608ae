//! Frictional contact at the velocity level, for the reduced path's step
//! ([`crate::reduced::transient`]), as in Moreau-Jean time-stepping: every paired slave
//! node's contact force at the end of the step, lambda, such that, with g its gap at the
//! start of the step and v its relative velocity at the end,
//!
//! - along the normal, g + h v_N >= 0, complementary to the normal force >= 0: a node in
//!   contact ends the step with no approaching velocity (an impact takes the approach
//!   out, inelastically), and a gap closed below zero is taken back within the next
//!   step, since g is measured on the true positions every step (so it does not drift);
//! - along the face, a sticking node's relative velocity at the end of the step is zero,
//!   and a sliding node's friction force is mu(v) times the normal force against its
//!   relative velocity at the end of the step.
//!
//! The end-of-step velocities are linear in lambda: with G_k node k's map (its position
//! relative to its master point, linearised through the constraint map T and the spin
//! frames), v_k = v0_k + G_k dv, where dv = Phi Gv Phi^T F + R F / h is the reduced
//! velocity the contact forces F = sum G^T lambda give at the end of the step (modes
//! propagated exactly with the force held over the step, residual flexibility R
//! quasi-static). The rows are taken times h, so that the friction problem has the form
//! the block Gauss-Seidel solver of [`super::compliance`] solves, d = d0 + H lambda with
//! H = G (h Phi Gv Phi^T + R) G^T (Gv the modal velocities at the end of the step per
//! unit modal force held over it); the modes' damping makes Gv, and so H, not quite
//! symmetric, and H is kept by columns. Sticking makes d_T = h v_T zero; the sliding speed
//! |d_T| / h is the end-of-step speed.

use super::compliance::{add_scaled_columns, delassus_on, BatchSolve, Compliance, Constraint, Terms};
use super::implicit::node_terms;
use super::newton::solve_columns_with;
use super::pairing::Enforcement;
use super::settings::ContactSettings;
use super::{ContactPair, NodeContact};
use crate::fem::system::System;
use crate::kinematics::{Kinematics, Placement};
use crate::mesh::Point;
use nalgebra::{DMatrix, DVector, Matrix3};

/// The modal side of a step's contact compliance: each entry's value in every kept mode,
/// and the step's response of the modes to a unit modal force at its end.
pub trait ModalRows {
    /// The value of entry `id` (a reduced dof or a functional of the contact's
    /// [`Compliance`]) in each kept mode.
    fn row(&mut self, id: usize, compliance: &Compliance) -> Vec<f64>;
    /// G1's velocity block (m x m, s per unit modal force): the modal velocities at the
    /// end of the step per unit modal force there.
    fn end_velocity(&self) -> &DMatrix<f64>;
}

/// One constraint of the last step, as the integrator applies its force.
pub struct Applied {
    /// Pair and slave node.
    pub owner: (usize, usize),
    pub terms: Terms,
    pub normal: Point,
    /// The force on the slave, N (global).
    pub force: Point,
    /// The force it had at the start of the step (zero if it was not paired), N.
    pub start_force: Point,
    /// A moving plane's travel over the step, m (zero for surfaces).
    pub travel: Point,
    /// Penalty enforcement: the compliance of the node's springs, m/N (0: kinematic).
    pub compliance: f64,
    /// A moving plane's velocity at the end of the step, m/s (zero for surfaces).
    pub master_velocity: Point,
}

/// Which paired nodes a step's friction problem takes in ([`ContactSettings::activation_gap`]).
struct Activation<'a> {
    /// The nodes of the last step's problem (pair, slave), in order.
    last: &'a [(usize, usize)],
    /// The activation gap, m.
    gap: f64,
    /// Nodes taken in that were not in the last step's problem, and their deepest start
    /// gap (m; negative: a penetration).
    taken_in: usize,
    deepest: f64,
}

impl Activation<'_> {
    /// Whether node `node`, with gap `start` at the start of the step and `free` at the
    /// end of its free motion (m), is in the step's problem.
    fn take_in(&mut self, node: (usize, usize), start: f64, free: f64) -> bool {
        let was = self.last.binary_search(&node).is_ok();
        let limit = if was { 2.0 * self.gap } else { self.gap };
        // NaN compares false: an undefined gap is taken in, where the solver reports it
        let open = free > limit;
        if !open && !was {
            self.taken_in += 1;
            self.deepest = self.deepest.min(start);
        }
        !open
    }
}

/// The compliance matrix of the last build, with the pairing and maps it was built for.
struct Mixed {
    owner: Vec<(usize, usize)>,
    terms: Vec<Terms>,
    /// Column-major blocks, m/N.
    h: Vec<Matrix3<f64>>,
    /// What the exact product with the compliance of other maps over the same entries
    /// needs: each entry's number, R over the entries (column-major, m/N), the modes at
    /// the entries (entries x modes) and h Gv (s^2 per unit modal force).
    index: std::collections::HashMap<usize, usize>,
    /// The entries in their order (`index` inverted).
    ids: Vec<usize>,
    r: Vec<f64>,
    phi: DMatrix<f64>,
    hgv: DMatrix<f64>,
    /// The values the exact products have read (for the pass count).
    read: std::cell::Cell<f64>,
}

impl Mixed {
    /// H lambda for the maps `terms` (over this matrix's entries), exactly: G (R + Phi h Gv
    /// Phi^T) G^T lambda, m.
    fn exact_product(&self, terms: &[Terms], lambda: &[Point]) -> Vec<Point> {
        let ne = self.index.len();
        let mut f = DVector::<f64>::zeros(ne);
        for (t, l) in terms.iter().zip(lambda) {
            for &(id, co) in t {
                if let Some(&e) = self.index.get(&id) {
                    f[e] += co.dot(l);
                }
            }
        }
        // R f over the entries the forces touch only (R by columns)
        let g = self.phi.tr_mul(&f);
        let mut y = &self.phi * (&self.hgv * g);
        let cols: Vec<(&[f64], f64)> =
            f.iter().enumerate().filter(|e| *e.1 != 0.0).map(|(e, &fe)| (&self.r[e * ne..(e + 1) * ne], fe)).collect();
        let read = cols.len();
        add_scaled_columns(y.as_mut_slice(), 0, &cols);
        self.read.set(self.read.get() + (ne * read + 2 * ne * self.phi.ncols()) as f64);
        terms.iter().map(|t| t.iter().filter_map(|&(id, co)| self.index.get(&id).map(|&e| co * y[e])).sum()).collect()
    }

    /// H_stale x, with this matrix's blocks, m.
    fn product(&self, x: &[Point]) -> Vec<Point> {
        let n = x.len();
        let mut out = vec![Point::zeros(); n];
        for (l, f) in x.iter().enumerate() {
            if *f != Point::zeros() {
                for (o, b) in out.iter_mut().zip(&self.h[l * n..(l + 1) * n]) {
                    *o += b * f;
                }
            }
        }
        out
    }
}

/// A slave node's force and the penalty springs, as a checkpoint keeps them.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VelocityContactState {
    pub solved: Vec<Vec<[f64; 3]>>,
    pub stretch: Vec<Vec<[f64; 3]>>,
    pub penalty_energy: f64,
    pub h_builds: usize,
    /// The paired nodes and maps the compliance matrix in use was built for (it is built
    /// again from them, to the same bits).
    pub compliance_maps: Option<super::implicit::ComplianceMaps>,
    /// Each slave node's offset of the reused matrix at the last check (m; empty in
    /// checkpoints written before it was kept: zero then).
    #[serde(default)]
    pub stale_offsets: Vec<Vec<[f64; 3]>>,
    /// The offsets of the check before it (m; empty in the same old checkpoints).
    #[serde(default)]
    pub previous_offsets: Vec<Vec<[f64; 3]>>,
    /// The reused matrix's product with the last step's forces and the build it belongs
    /// to (m; the next step starts from it).
    #[serde(default)]
    pub checked_motion: Option<(usize, Vec<[f64; 3]>)>,
    /// The Newton solver's base of its stuck nodes' factor and the build of the matrix it
    /// belongs to (None in checkpoints written before it was kept: built anew then).
    #[serde(default)]
    pub stick_base: Option<(usize, Vec<usize>)>,
}

/// The velocity-level contact of the reduced path.
pub struct VelocityContact {
    /// Residual flexibility columns R b restricted to the contact rows.
    pub compliance: Compliance,
    frame_translation: Vec<[usize; 3]>,
    /// Each slave node's force at the end of the last step (global, N; zero if unpaired).
    solved: Vec<Vec<Point>>,
    /// Penalty pairs: each slave's tangential spring stretch, m.
    stretch: Vec<Vec<Point>>,
    /// Each slave node's offset of a reused compliance matrix: the exact motion of its
    /// last checked forces less the reused matrix's, (E - H) f (m), carried to the next
    /// step for its first estimate, so that a step with a reused matrix takes one exact
    /// product (its check), not two.
    stale_offsets: Vec<Vec<Point>>,
    /// The offsets of the check before (m): the estimate is extrapolated along the two,
    /// the disc's turn moving the maps steadily.
    previous_offsets: Vec<Vec<Point>>,
    /// The reused matrix's product with the last step's forces, H f (m, in its nodes'
    /// order; from the motions the solver carried, not a product of its own), and the
    /// build of H it belongs to: the next step's warm start is those forces, so on the
    /// same matrix it is that product, not read again.
    checked_motion: Option<(usize, Vec<Point>)>,
    /// The energy the penalty springs hold at the end of the last step, J.
    pub penalty_energy: f64,
    mixed: Option<Mixed>,
    /// How often the mixed compliance matrix was built.
    pub h_builds: usize,
    /// Sweeps of the last step's friction problem and its last change (m).
    pub sweeps: (usize, f64),
    /// Wall time spent so far, s: pairing and the constraints (with new compliance
    /// columns), building the compliance matrix, and the sweeps.
    pub timing: [f64; 3],
    /// How often the sweeps were repeated on a matrix of older maps to correct them to
    /// the step's own.
    pub corrections: usize,
    /// Passes over the compliance matrix: the steps counted, their sum and the largest
    /// of one step (a pass reads the whole matrix H once: a sweep, or a product with
    /// it; an exact product counts as the bytes it reads, R over the entries and the
    /// modes there, in passes of H).
    pub passes: (usize, f64, f64),
    /// The passes' sum by what took them: the solver's own (Newton's products, Jacobians
    /// and factor solves, or sweeps), the exact products of the corrections, the products
    /// with a reused matrix.
    pub passes_by: [f64; 3],
    /// Sums over the steps of the paired nodes n and of the entries of the exact product
    /// (reduced dofs and functionals the maps touch).
    pub sizes: [f64; 2],
    /// The Newton solver's factor of its Jacobian (for one step's solves) and its counts.
    pub newton: super::newton::NewtonMemory,
    /// The steps' friction problems so far: those left above
    /// [`ContactSettings::compliance_tolerance`], their weakening ratios and bounds.
    pub record: super::newton::SolveRecord,
    /// The contact solvers' settings.
    pub settings: ContactSettings,
    /// Nodes taken into a step's problem that were not in the last one's, and the
    /// deepest start gap among them (m; negative: a node that closed while left out).
    pub taken_in: (usize, f64),
}

impl VelocityContact {
    /// The contact of `contacts` on system `sys` with `kinematics`; `free_position` gives
    /// each reduced dof's position among the free ones (`usize::MAX` for a driven dof);
    /// the compliance's columns are kept at the `extra` reduced dofs too (what the
    /// integrator observes besides the contact).
    pub fn new(
        contacts: &[ContactPair],
        sys: &System,
        kinematics: &Kinematics,
        free_position: &[usize],
        extra: &[usize],
    ) -> Self {
        let (compliance, frame_translation) = Compliance::for_contacts(contacts, sys, kinematics, free_position, extra);
        let slaves: Vec<usize> = contacts.iter().map(|c| c.slave_nodes().len()).collect();
        let zeros: Vec<Vec<Point>> = slaves.iter().map(|&s| vec![Point::zeros(); s]).collect();
        VelocityContact {
            compliance,
            frame_translation,
            solved: zeros.clone(),
            stale_offsets: zeros.clone(),
            previous_offsets: zeros.clone(),
            checked_motion: None,
            stretch: zeros,
            penalty_energy: 0.0,
            mixed: None,
            h_builds: 0,
            sweeps: (0, 0.0),
            timing: [0.0; 3],
            corrections: 0,
            passes: (0, 0.0, 0.0),
            passes_by: [0.0; 3],
            sizes: [0.0; 2],
            newton: Default::default(),
            record: Default::default(),
            settings: ContactSettings::default(),
            taken_in: (0, f64::INFINITY),
        }
    }

    /// The step's friction problem. `pl` is the placement at the free end of the step
    /// (the modes' free motion, the last step's contact residual held), `pl0` the one at
    /// its start, with `v0` the end-of-step velocities without any contact force at the
    /// end (m/s); `time` is the start of the step, `dt` its length. Records every node's
    /// state in `states` and returns the constraints with their end-of-step forces.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        contacts: &mut [ContactPair],
        pl: &Placement,
        pl0: &Placement,
        v0: &[f64],
        time: f64,
        dt: f64,
        states: &mut [Vec<NodeContact>],
        modal: &mut dyn ModalRows,
        solve_columns_of: &mut BatchSolve,
    ) -> Vec<Applied> {
        let (q, q0) = (pl.q, pl0.q);
        // the Newton solver's chord factor serves the solves of one step only (on its one
        // matrix), so that a run resumed from a checkpoint (which keeps no factor)
        // continues to the same bits
        self.newton.reset();
        let clock = std::time::Instant::now();
        let mut cs: Vec<Constraint> = Vec::new();
        let mut owner: Vec<(usize, usize)> = Vec::new();
        let mut travel: Vec<Point> = Vec::new();
        let mut master_velocity: Vec<Point> = Vec::new();
        let t_mid = time + 0.5 * dt;
        let mut active = Activation {
            last: self.mixed.as_ref().map_or(&[][..], |m| &m.owner),
            gap: self.settings.activation_gap,
            taken_in: 0,
            deepest: f64::INFINITY,
        };
        for (pi, pair) in contacts.iter_mut().enumerate() {
            match pair {
                ContactPair::Plane(pc) => {
                    let amp = |t: f64| pc.amplitude.as_ref().map_or(1.0, |a| a.at(t));
                    let v_end = pc.velocity * amp(time + dt);
                    let shift = pc.velocity * (amp(t_mid) * dt);
                    for (k, &g) in pc.nodes.iter().enumerate() {
                        states[pi][k] = Default::default();
                        let normal = pc.normal;
                        let gap = (pl0.position(q0, g) - pc.point).dot(&normal);
                        let v = pl.velocity(v0, g) - v_end;
                        let free_motion = normal * gap + v * dt;
                        if !active.take_in((pi, k), gap, normal.dot(&free_motion)) {
                            self.solved[pi][k] = Point::zeros();
                            continue;
                        }
                        let mut terms: Terms = Vec::new();
                        node_terms(pl, &self.frame_translation, g, 1.0, &mut terms);
                        cs.push(Constraint {
                            terms,
                            normal,
                            free_motion,
                            applied: Point::zeros(),
                            law: pc.law.map(Into::into),
                            compliance: 0.0,
                            stretch: Point::zeros(),
                            end_velocity: None,
                        });
                        owner.push((pi, k));
                        travel.push(shift);
                        master_velocity.push(v_end);
                    }
                }
                ContactPair::Surface(pair) => {
                    pair.refresh_grid(pl, q);
                    let pairings = pair.pair_all(pl, q);
                    for (k, pairing) in pairings.into_iter().enumerate() {
                        states[pi][k] = Default::default();
                        let Some(p) = pairing else {
                            self.solved[pi][k] = Point::zeros();
                            self.stretch[pi][k] = Point::zeros();
                            continue;
                        };
                        let g = pair.slaves[k].dofs.node;
                        let face = pair.face_nodes(p.face);
                        let normal = pl.to_global(face[0], p.projection.normal);
                        let rel = |pl: &Placement, q: &[f64]| -> Point {
                            pl.position(q, g)
                                - face
                                    .iter()
                                    .zip(&p.projection.weights)
                                    .map(|(&m, &w)| pl.position(q, m) * w)
                                    .sum::<Point>()
                        };
                        // the gap at the start of the step, at this pairing's master point
                        let gap = p.projection.gap - normal.dot(&(rel(pl, q) - rel(pl0, q0)));
                        let v = pl.velocity(v0, g)
                            - face
                                .iter()
                                .zip(&p.projection.weights)
                                .map(|(&m, &w)| pl.velocity(v0, m) * w)
                                .sum::<Point>();
                        let compliance = match pair.enforcement {
                            Enforcement::Penalty(stiffness) => 1.0 / (stiffness * pair.slaves[k].area),
                            Enforcement::Kinematic => 0.0,
                        };
                        let s0 = self.stretch[pi][k];
                        let stretch = s0 - normal * s0.dot(&normal);
                        let free_motion = normal * gap + v * dt + stretch;
                        if !active.take_in((pi, k), gap, normal.dot(&free_motion)) {
                            self.solved[pi][k] = Point::zeros();
                            self.stretch[pi][k] = Point::zeros();
                            continue;
                        }
                        // the maps of the nodes taken in only
                        let mut terms: Terms = Vec::new();
                        node_terms(pl, &self.frame_translation, g, 1.0, &mut terms);
                        for (&m, &w) in face.iter().zip(&p.projection.weights) {
                            node_terms(pl, &self.frame_translation, m, -w, &mut terms);
                        }
                        cs.push(Constraint {
                            terms,
                            normal,
                            free_motion,
                            applied: Point::zeros(),
                            law: pair.step_law(k, dt),
                            compliance,
                            stretch,
                            end_velocity: None,
                        });
                        owner.push((pi, k));
                        travel.push(Point::zeros());
                        master_velocity.push(Point::zeros());
                    }
                }
            }
        }
        let (taken_in, deepest) = (active.taken_in, active.deepest);
        self.taken_in.0 += taken_in;
        self.taken_in.1 = self.taken_in.1.min(deepest);
        self.compliance.ensure(cs.iter().flat_map(|c| c.terms.iter().map(|t| t.0)), solve_columns_of);
        let t_pairing = clock.elapsed().as_secs_f64();
        let tol = self.settings.velocity_compliance_reuse_tolerance;
        let reuse = self.mixed.as_ref().is_some_and(|c| {
            c.owner == owner
                && c.terms.iter().zip(&cs).all(|(t, k)| {
                    t.len() == k.terms.len()
                        && t.iter().zip(&k.terms).all(|(a, b)| a.0 == b.0 && (a.1 - b.1).amax() <= tol)
                })
        });
        if !reuse {
            let terms: Vec<Terms> = cs.iter().map(|c| c.terms.clone()).collect();
            let last = self.mixed.take();
            self.mixed = Some(velocity_compliance(owner.clone(), terms, &self.compliance, modal, dt, last));
            self.h_builds += 1;
        }
        // the stuck nodes' factor of H + C is kept while the matrix is: it depends on the
        // matrix and its base of nodes only (a checkpoint keeps the base), so a resumed run
        // builds it again to the same bits
        if self.settings.stick_factor {
            self.newton.on_matrix(self.h_builds);
        } else {
            self.newton.forget_matrix();
        }
        // warm start: each node's last force, the motions moved by it (on the exact maps);
        // a matrix built for maps within the tolerance of these is corrected to them: the
        // sweeps on it are repeated from the exact motions until the two agree
        let n = cs.len();
        let mixed = self.mixed.as_ref().expect("built above");
        let terms: Vec<Terms> = cs.iter().map(|c| c.terms.clone()).collect();
        let free: Vec<Point> = cs.iter().map(|c| c.free_motion).collect();
        let mut warm: Vec<Point> = owner.iter().map(|&(pi, k)| self.solved[pi][k]).collect();
        let t_build = clock.elapsed().as_secs_f64();
        let mut sweeps = 0;
        let mut corrections = 0;
        let mut stale_products = 0usize;
        mixed.read.set(0.0);
        let mut solver_passes = 0.0;
        // the motions of the warm start: exact on a matrix built for these maps; on a
        // reused one its own product plus each node's offset (E - H) f extrapolated from the
        // last two checks, which the check after the solve then measures again
        let mut offset: Vec<Point> = if reuse {
            owner.iter().map(|&(pi, k)| 2.0 * self.stale_offsets[pi][k] - self.previous_offsets[pi][k]).collect()
        } else {
            vec![Point::zeros(); n]
        };
        let checked = self.checked_motion.take().filter(|(build, m)| *build == self.h_builds && m.len() == n);
        // H times the forces the solve starts from (the reused matrix's product)
        let mut h_applied = if reuse {
            checked.map_or_else(
                || {
                    stale_products += 1;
                    mixed.product(&warm)
                },
                |(_, m)| m,
            )
        } else {
            Vec::new()
        };
        let mut exact = if reuse {
            h_applied.iter().zip(&offset).map(|(a, b)| a + b).collect()
        } else {
            mixed.exact_product(&terms, &warm)
        };
        let sol = loop {
            for ((c, f), (d0, e)) in cs.iter_mut().zip(&warm).zip(free.iter().zip(&exact)) {
                c.free_motion = d0 + e;
                c.applied = *f;
            }
            let (sol, passes) = solve_columns_with(&cs, &mixed.h, dt, &self.settings, &mut self.newton);
            sweeps += sol.sweeps;
            solver_passes += passes;
            if !reuse {
                break sol;
            }
            // the reused matrix's offset at the solution against the one the solve took;
            // H f from the motions the solver carried, d + H (f - f_applied)
            let stale: Vec<Point> = (0..n).map(|k| sol.motions[k] - cs[k].free_motion + h_applied[k]).collect();
            let exact_new = mixed.exact_product(&terms, &sol.forces);
            let offset_new: Vec<Point> = exact_new.iter().zip(&stale).map(|(a, b)| a - b).collect();
            let off = (0..n).map(|k| (offset_new[k] - offset[k]).amax()).fold(0.0, f64::max);
            offset = offset_new;
            if off <= self.settings.compliance_tolerance || corrections >= 20 {
                self.checked_motion = Some((self.h_builds, stale));
                break sol;
            }
            corrections += 1;
            warm = sol.forces;
            exact = exact_new;
            h_applied = stale;
        };
        self.previous_offsets.clone_from(&self.stale_offsets);
        if !reuse {
            self.previous_offsets.iter_mut().flatten().for_each(|o| *o = Point::zeros());
        }
        self.stale_offsets.iter_mut().flatten().for_each(|o| *o = Point::zeros());
        for (j, &(pi, k)) in owner.iter().enumerate() {
            self.stale_offsets[pi][k] = offset[j];
        }
        self.corrections += corrections;
        if n > 0 {
            let exact_passes = mixed.read.take() / (n * n * 9) as f64;
            let passes = solver_passes + stale_products as f64 + exact_passes;
            self.passes = (self.passes.0 + 1, self.passes.1 + passes, self.passes.2.max(passes));
            for (acc, p) in self.passes_by.iter_mut().zip([solver_passes, exact_passes, stale_products as f64]) {
                *acc += p;
            }
            self.sizes[0] += n as f64;
            self.sizes[1] += mixed.index.len() as f64;
        }
        let t_sweeps = clock.elapsed().as_secs_f64();
        for (acc, t) in self.timing.iter_mut().zip([t_pairing, t_build - t_pairing, t_sweeps - t_build]) {
            *acc += t;
        }
        let sol = super::compliance::Solution { sweeps, ..sol };
        self.sweeps = (sol.sweeps, sol.residual);
        self.record.record(&cs, &mixed.h, &sol, dt, self.settings.compliance_tolerance);
        self.stretch.iter_mut().flatten().for_each(|s| *s = Point::zeros());
        self.penalty_energy = 0.0;
        let mut out = Vec::with_capacity(n);
        for (j, c) in cs.into_iter().enumerate() {
            let (pi, k) = owner[j];
            let f = sol.forces[j];
            if c.compliance > 0.0 {
                let ft = f - c.normal * f.dot(&c.normal);
                self.stretch[pi][k] = -ft * c.compliance;
                self.penalty_energy += 0.5 * c.compliance * f.norm_squared();
            }
            states[pi][k] = sol.states[j];
            let start_force = std::mem::replace(&mut self.solved[pi][k], f);
            out.push(Applied {
                owner: (pi, k),
                normal: c.normal,
                compliance: c.compliance,
                terms: c.terms,
                force: f,
                start_force,
                travel: travel[j],
                master_velocity: master_velocity[j],
            });
        }
        super::remember_friction(contacts, states, dt);
        out
    }

    /// The reduced force (N) of the constraints' forces, sum G^T lambda, added into `out`.
    pub fn add_forces(&self, applied: &[Applied], out: &mut [f64]) {
        for a in applied {
            for &(id, co) in &a.terms {
                self.compliance.apply(id, co.dot(&a.force), out);
            }
        }
    }

    /// The value of the linearised relative position of `terms` on reduced `x`, m.
    pub fn relative(&self, terms: &Terms, x: &[f64]) -> Point {
        terms.iter().map(|&(id, co)| co * self.compliance.value(id, x)).sum()
    }

    /// What it carries from step to step.
    pub fn state(&self) -> VelocityContactState {
        let p3 = |p: &Point| [p.x, p.y, p.z];
        VelocityContactState {
            solved: self.solved.iter().map(|l| l.iter().map(p3).collect()).collect(),
            stretch: self.stretch.iter().map(|l| l.iter().map(p3).collect()).collect(),
            stale_offsets: self.stale_offsets.iter().map(|l| l.iter().map(p3).collect()).collect(),
            previous_offsets: self.previous_offsets.iter().map(|l| l.iter().map(p3).collect()).collect(),
            checked_motion: self.checked_motion.as_ref().map(|(b, m)| (*b, m.iter().map(p3).collect())),
            stick_base: self.newton.base().cloned(),
            penalty_energy: self.penalty_energy,
            h_builds: self.h_builds,
            compliance_maps: self.mixed.as_ref().map(|c| {
                (c.owner.clone(), c.terms.iter().map(|t| t.iter().map(|(d, co)| (*d, p3(co))).collect()).collect())
            }),
        }
    }

    /// Whether `st` has this contact's pairs and slave nodes.
    pub fn fits(&self, st: &VelocityContactState) -> bool {
        let per_node = |l: &[Vec<[f64; 3]>]| l.iter().map(Vec::len).collect::<Vec<_>>();
        let here: Vec<usize> = self.solved.iter().map(Vec::len).collect();
        per_node(&st.solved) == here && per_node(&st.stretch) == here
    }

    /// Takes back a state of [`VelocityContact::state`] (see [`VelocityContact::fits`])
    /// at step `dt`, building the compliance matrix in use again from its maps.
    pub fn restore(
        &mut self,
        st: &VelocityContactState,
        dt: f64,
        modal: &mut dyn ModalRows,
        solve_columns_of: &mut BatchSolve,
    ) {
        let pt = |p: &[f64; 3]| Point::new(p[0], p[1], p[2]);
        self.solved = st.solved.iter().map(|l| l.iter().map(pt).collect()).collect();
        self.stretch = st.stretch.iter().map(|l| l.iter().map(pt).collect()).collect();
        let sizes: Vec<usize> = self.solved.iter().map(Vec::len).collect();
        for (mine, theirs) in
            [(&mut self.stale_offsets, &st.stale_offsets), (&mut self.previous_offsets, &st.previous_offsets)]
        {
            if theirs.iter().map(Vec::len).eq(sizes.iter().copied()) {
                *mine = theirs.iter().map(|l| l.iter().map(pt).collect()).collect();
            } else {
                mine.iter_mut().flatten().for_each(|o| *o = Point::zeros());
            }
        }
        self.penalty_energy = st.penalty_energy;
        self.h_builds = st.h_builds;
        // a factor of the matrix this run had is not the restored one's: the restored
        // base's is built again, to the same bits
        self.newton.restore_base(st.stick_base.clone());
        self.checked_motion = st.checked_motion.as_ref().map(|(b, m)| (*b, m.iter().map(pt).collect()));
        self.mixed = st.compliance_maps.as_ref().map(|(owner, maps)| {
            let terms: Vec<Terms> = maps.iter().map(|t| t.iter().map(|(d, c)| (*d, pt(c))).collect()).collect();
            self.compliance.ensure(terms.iter().flat_map(|t| t.iter().map(|e| e.0)), solve_columns_of);
            velocity_compliance(owner.clone(), terms, &self.compliance, modal, dt, None)
        });
    }
}

/// The compliance of the constraints `terms` (of the nodes `owner`) at the velocity level,
/// times the step, by columns: block (k, l) = G_k R G_l^T + h B_k Gv B_l^T, B_k = G_k Phi;
/// with what its exact product for other maps over the same entries needs.
///
/// R over the entries is gathered from the compliance's columns (scattered reads of tens
/// of megabytes: most of a build's time), or taken from `last`, the matrix this one
/// replaces, when its entries are the same (the disc turned, the same faces paired).
fn velocity_compliance(
    owner: Vec<(usize, usize)>,
    terms: Vec<Terms>,
    compliance: &Compliance,
    modal: &mut dyn ModalRows,
    dt: f64,
    last: Option<Mixed>,
) -> Mixed {
    let n = terms.len();
    let gv = modal.end_velocity().clone();
    let m = gv.nrows();
    let mut index: std::collections::HashMap<usize, usize> = Default::default();
    let mut ids = Vec::new();
    for t in &terms {
        for &(id, _) in t {
            if compliance.row(id).is_some() && !index.contains_key(&id) {
                index.insert(id, ids.len());
                ids.push(id);
            }
        }
    }
    let r = match last {
        Some(last) if last.ids == ids => last.r,
        _ => compliance.block(&ids),
    };
    let hr = delassus_on(&terms, &index, &r, 1.0);
    let mut phi = DMatrix::<f64>::zeros(ids.len(), m);
    for (e, &id) in ids.iter().enumerate() {
        for (j, v) in modal.row(id, compliance).into_iter().enumerate() {
            phi[(e, j)] = v;
        }
    }
    let mut b = DMatrix::<f64>::zeros(3 * n, m);
    for (k, t) in terms.iter().enumerate() {
        for &(id, co) in t {
            let Some(&e) = index.get(&id) else { continue };
            for j in 0..m {
                for i in 0..3 {
                    b[(3 * k + i, j)] += co[i] * phi[(e, j)];
                }
            }
        }
    }
    let hgv = gv * dt;
    let modal_part = (&b * &hgv) * b.transpose();
    let mut h = vec![Matrix3::zeros(); n * n];
    for l in 0..n {
        for k in 0..n {
            let mut blk = hr[k * n + l];
            for i in 0..3 {
                for j in 0..3 {
                    blk[(i, j)] += modal_part[(3 * k + i, 3 * l + j)];
                }
            }
            h[l * n + k] = blk;
        }
    }
    Mixed { owner, terms, h, index, ids, r, phi, hgv, read: Default::default() }
}
