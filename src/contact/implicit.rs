//! Contact in an implicit (HHT-alpha) step, pair by pair in the case's order: each paired
//! slave node's [`Constraint`] (its relative position linearised through the constraint
//! map T and the spin frames, its free motion over the step, its friction law and penalty
//! compliance; a rigid plane is a master that does not deform), the compliance (Delassus)
//! matrix kept while the pairing and its maps hold, the friction problem of the step
//! solved on it ([`super::compliance`]), and what the next step starts from: every node's
//! force, extrapolated along its last change, applied with this step's map in the next
//! free solve. The penalty springs' stretch and energy follow from the solved forces.

use super::compliance::{delassus, solve, stuck_impulse, BatchSolve, Compliance, Constraint, EndVelocity, Terms};
use super::pairing::Enforcement;
use super::settings::ContactSettings;
use super::{ContactPair, NodeContact};
use crate::fem::system::System;
use crate::kinematics::{Kinematics, Placement};
use crate::mesh::Point;

/// The compliance matrix of the last build, with the pairing and maps it was built for.
struct HCache {
    owner: Vec<(usize, usize)>,
    terms: Vec<Terms>,
    h: Vec<nalgebra::Matrix3<f64>>,
}

/// A linearised relative position as a checkpoint keeps it.
pub type TermsData = Vec<(usize, [f64; 3])>;
/// A slave node's last map and force, as a checkpoint keeps them.
type LastForce = Option<(TermsData, [f64; 3])>;
/// The paired (pair, slave) nodes and their maps, as a checkpoint keeps them.
pub type ComplianceMaps = (Vec<(usize, usize)>, Vec<TermsData>);

/// What the implicit contact carries from step to step, as a checkpoint keeps it (the
/// compliance matrix as the maps it was built for: it is built again from them, to the
/// same bits).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImplicitContactState {
    /// The contact force applied in the last step (reduced), N.
    pub fc_prev: Vec<f64>,
    /// Per pair and slave node: the map and the force last applied.
    pub last: Vec<Vec<LastForce>>,
    pub stretch: Vec<Vec<[f64; 3]>>,
    /// Per pair and slave node: the force solved for in the last step.
    pub solved: Vec<Vec<[f64; 3]>>,
    pub penalty_energy: f64,
    /// The paired nodes and maps the compliance matrix in use was built for.
    pub compliance_maps: Option<ComplianceMaps>,
    pub h_builds: usize,
}

/// The contact of the implicit integrator.
pub struct ImplicitContact {
    compliance: Compliance,
    /// HHT-alpha's gamma and beta: a force's change moves the end-of-step velocities by
    /// gamma dt A times it and the displacements by beta dt^2 A times it.
    gamma: f64,
    beta: f64,
    /// The compliance functionals of each frame's mean translation (x, y, z).
    frame_translation: Vec<[usize; 3]>,
    /// Each slave node's last contact force (global, N) and the map it was applied with.
    last: Vec<Vec<Option<(Terms, Point)>>>,
    /// Each slave node's contact force solved for in the last step (global, N; zero if
    /// it was not paired).
    solved: Vec<Vec<Point>>,
    /// Penalty pairs: each slave's tangential spring stretch, m.
    stretch: Vec<Vec<Point>>,
    /// The energy all penalty springs hold at the end of the last step, J.
    pub penalty_energy: f64,
    /// The contact force applied in the last step (reduced), N: the next step's free
    /// solve applies it.
    pub fc_prev: Vec<f64>,
    /// The work of the rigid planes' contact forces over the last step, J.
    pub plane_work: f64,
    h_cache: Option<HCache>,
    /// How often the compliance matrix was built.
    pub h_builds: usize,
    /// Sweeps of the last step's friction problem and its last change (m).
    pub sweeps: (usize, f64),
    /// The steps' friction problems so far: those left above
    /// [`ContactSettings::compliance_tolerance`], their weakening ratios and bounds.
    pub record: super::newton::SolveRecord,
    /// The last step's friction problem: its paired nodes, and the wall time of building
    /// its compliance matrix and of its sweeps (s), for profiles.
    pub timing: (usize, f64, f64),
    /// The contact solvers' settings.
    pub settings: ContactSettings,
    /// With [`ContactSettings::stick_velocity_correction`]: the last step's sticking
    /// nodes (their numbers among its constraints, maps and the velocity of their master
    /// point where that is a moving plane, m/s) and how many constraints it had.
    stuck: (Vec<(usize, Terms, Point)>, usize),
    /// The last stick velocity correction: its nodes, their largest relative speed
    /// before it (m/s), its iterations and its largest remaining relative speed (m/s).
    pub stick_correction: (usize, f64, usize, f64),
}

/// Adds to `terms` the linearisation d x / d q of node `node`'s true position, times `w`:
/// the node's own dofs through T, turned by its part's frame, and the frame's mean
/// translation (its compliance functionals `frame_translation`) by (I - R) (the turn of
/// the remainder, micrometres, left out).
pub(crate) fn node_terms(pl: &Placement, frame_translation: &[[usize; 3]], node: usize, w: f64, terms: &mut Terms) {
    let mut push = |q: usize, c: Point| match terms.iter_mut().find(|t| t.0 == q) {
        Some(t) => t.1 += c,
        None => terms.push((q, c)),
    };
    let frame = pl.frame_of(node);
    let rot = frame.map_or(nalgebra::Matrix3::identity(), |f| *pl.rotations[f].matrix());
    for i in 0..3 {
        for &(q, a) in &pl.sys.t_rows[3 * node + i] {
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

impl ImplicitContact {
    /// The contact of `contacts` on system `sys` with `kinematics`, for HHT-alpha's
    /// `gamma` and `beta`; `free_position` gives each reduced dof's position among the free ones
    /// (`usize::MAX` for a driven dof, which does not move).
    pub fn new(
        contacts: &[ContactPair],
        sys: &System,
        kinematics: &Kinematics,
        free_position: &[usize],
        gamma: f64,
        beta: f64,
    ) -> ImplicitContact {
        let n = free_position.len();
        let (compliance, frame_translation) = Compliance::for_contacts(contacts, sys, kinematics, free_position, &[]);
        let slaves: Vec<usize> = contacts.iter().map(|c| c.slave_nodes().len()).collect();
        let stretch: Vec<Vec<Point>> = slaves.iter().map(|&s| vec![Point::zeros(); s]).collect();
        ImplicitContact {
            compliance,
            gamma,
            beta,
            frame_translation,
            last: slaves.iter().map(|&s| vec![None; s]).collect(),
            solved: stretch.clone(),
            stretch,
            penalty_energy: 0.0,
            fc_prev: vec![0.0; n],
            plane_work: 0.0,
            h_cache: None,
            h_builds: 0,
            sweeps: (0, 0.0),
            record: Default::default(),
            timing: (0, 0.0, 0.0),
            settings: ContactSettings::default(),
            stuck: (Vec::new(), 0),
            stick_correction: (0, 0.0, 0, 0.0),
        }
    }

    /// The step's friction problem at the free end-of-step placement `pl` (from the
    /// placement `pl0` at the start of the step, at `time`, over `dt`, with the reduced
    /// velocities and accelerations `start` there): pairs the slave nodes, solves for the
    /// contact forces, records the nodes' `states` and the forces for the next step, and
    /// returns the change of the reduced contact force that the free solve did not apply.
    /// `solve` solves the effective matrix for a batch of right-hand sides (the
    /// compliance columns).
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        contacts: &mut [ContactPair],
        pl: &Placement,
        pl0: &Placement,
        time: f64,
        dt: f64,
        states: &mut [Vec<NodeContact>],
        start: [&[f64]; 2],
        solve_columns: &mut BatchSolve,
    ) -> Vec<f64> {
        let (u_free, q0) = (pl.q, pl0.q);
        // mu at the end-of-step speed: HHT's v1 on a node's relative quantities, the part
        // fixed at the start of the step through its map, plus a moving plane's share
        let (ga, be) = (self.gamma, self.beta);
        let rate = ga / (be * dt);
        let end_velocity = |compliance: &Compliance, terms: &Terms, plane: Point| -> Option<EndVelocity> {
            self.settings.mu_at_end_velocity.then(|| {
                let [v0, a0] = start;
                let fixed = |id: usize| {
                    (1.0 - ga / be) * compliance.value(id, v0) + dt * (1.0 - ga / (2.0 * be)) * compliance.value(id, a0)
                };
                let offset = terms.iter().map(|&(id, co)| co * fixed(id)).sum::<Point>() + plane;
                EndVelocity { rate, offset }
            })
        };
        // the velocity of each constraint's master point at the end of the step where it
        // is a moving plane (the stick velocity correction's target), m/s
        let mut master_velocity: Vec<Point> = Vec::new();
        let n = u_free.len();
        let mut cs: Vec<Constraint> = Vec::new();
        let mut owner: Vec<(usize, usize)> = Vec::new();
        // the rigid planes' constraints and how far their plane moves over the step, m
        let mut plane_travel: Vec<(usize, Point)> = Vec::new();
        let mut df = vec![0.0; n];
        let t_mid = time + 0.5 * dt;
        for (pi, pair) in contacts.iter_mut().enumerate() {
            let pair = match pair {
                ContactPair::Surface(pair) => pair,
                ContactPair::Plane(pc) => {
                    // every slave node faces the plane; the plane moves in its own plane,
                    // by its velocity at the middle of the step
                    let travel = pc.velocity * (pc.amplitude.as_ref().map_or(1.0, |a| a.at(t_mid)) * dt);
                    let v_end = pc.velocity * pc.amplitude.as_ref().map_or(1.0, |a| a.at(time + dt));
                    for (k, &g) in pc.nodes.iter().enumerate() {
                        states[pi][k] = Default::default();
                        let last = self.last[pi][k].take();
                        let mut terms: Terms = Vec::new();
                        node_terms(pl, &self.frame_translation, g, 1.0, &mut terms);
                        let normal = pc.normal;
                        let gap = (pl.position(u_free, g) - pc.point).dot(&normal);
                        let step = pl.position(u_free, g) - pl0.position(q0, g) - travel;
                        let free_motion = normal * gap + (step - normal * step.dot(&normal));
                        let applied = last.map_or(Point::zeros(), |l| l.1);
                        let (law, compliance, stretch) = (pc.law.map(Into::into), 0.0, Point::zeros());
                        plane_travel.push((cs.len(), travel));
                        // the step's motion is measured against the plane's travel
                        let end_velocity = end_velocity(&self.compliance, &terms, travel * rate - v_end);
                        master_velocity.push(v_end);
                        cs.push(Constraint {
                            terms,
                            normal,
                            free_motion,
                            applied,
                            law,
                            compliance,
                            stretch,
                            end_velocity,
                        });
                        owner.push((pi, k));
                    }
                    continue;
                }
            };
            pair.refresh_grid(pl, u_free);
            let pairings = pair.pair_all(pl, u_free);
            for (k, pairing) in pairings.into_iter().enumerate() {
                states[pi][k] = Default::default();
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
                node_terms(pl, &self.frame_translation, g, 1.0, &mut terms);
                for (&m, &w) in face.iter().zip(&p.projection.weights) {
                    node_terms(pl, &self.frame_translation, m, -w, &mut terms);
                }
                let rel = |pl: &Placement, q: &[f64]| -> Point {
                    pl.position(q, g)
                        - face.iter().zip(&p.projection.weights).map(|(&m, &w)| pl.position(q, m) * w).sum::<Point>()
                };
                let normal = pl.to_global(face[0], p.projection.normal);
                let step = rel(pl, u_free) - rel(pl0, q0);
                let compliance = match pair.enforcement {
                    Enforcement::Penalty(stiffness) => 1.0 / (stiffness * pair.slaves[k].area),
                    Enforcement::Kinematic => 0.0,
                };
                let s0 = self.stretch[pi][k];
                let stretch = s0 - normal * s0.dot(&normal);
                let free_motion = normal * p.projection.gap + (step - normal * step.dot(&normal)) + stretch;
                let applied = last.map_or(Point::zeros(), |l| l.1);
                let law = pair.step_law(k, dt);
                let end_velocity = end_velocity(&self.compliance, &terms, Point::zeros());
                master_velocity.push(Point::zeros());
                cs.push(Constraint { terms, normal, free_motion, applied, law, compliance, stretch, end_velocity });
                owner.push((pi, k));
            }
        }
        // the compliance columns the constraints need, then the friction problem
        self.compliance.ensure(cs.iter().flat_map(|c| c.terms.iter().map(|t| t.0)), solve_columns);
        let t0 = std::time::Instant::now();
        // the compliance matrix of the last step serves while the same nodes are paired
        // and no coefficient of their maps has moved by more than the tolerance
        let reuse = self.h_cache.as_ref().is_some_and(|c| {
            c.owner == owner
                && c.terms.iter().zip(&cs).all(|(t, k)| {
                    t.len() == k.terms.len()
                        && t.iter()
                            .zip(&k.terms)
                            .all(|(a, b)| a.0 == b.0 && (a.1 - b.1).amax() <= self.settings.compliance_reuse_tolerance)
                })
        });
        if !reuse {
            let terms: Vec<Terms> = cs.iter().map(|c| c.terms.clone()).collect();
            let h = delassus(&terms, &self.compliance, self.beta * dt * dt);
            self.h_cache = Some(HCache { owner: owner.clone(), terms, h });
            self.h_builds += 1;
        }
        let h = &self.h_cache.as_ref().expect("built above").h;
        let t1 = std::time::Instant::now();
        let sol = solve(&cs, h, dt, &self.settings);
        self.timing = (cs.len(), (t1 - t0).as_secs_f64(), t1.elapsed().as_secs_f64());
        self.sweeps = (sol.sweeps, sol.residual);
        // H is symmetric here: its row-major blocks are its column-major ones
        self.record.record(&cs, h, &sol, dt, self.settings.compliance_tolerance);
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
        if self.settings.stick_velocity_correction {
            let stuck = (0..cs.len())
                .filter(|&j| sol.states[j].state == super::State::Stick)
                .map(|j| (j, cs[j].terms.clone(), master_velocity[j]))
                .collect();
            self.stuck = (stuck, cs.len());
        }
        for (j, c) in cs.into_iter().enumerate() {
            let (pi, k) = owner[j];
            let f = sol.forces[j];
            for &(d, co) in &c.terms {
                self.compliance.apply(d, co.dot(&(f - c.applied)), &mut df);
            }
            states[pi][k] = sol.states[j];
            let before = std::mem::replace(&mut self.solved[pi][k], f);
            if f != Point::zeros() {
                // the next step starts from the force extrapolated along its last change
                // (while that keeps the node pressed)
                let trend = if before != Point::zeros() { 2.0 * f - before } else { f };
                let next = if trend.dot(&c.normal) > 0.0 { trend } else { f };
                self.last[pi][k] = Some((c.terms, next));
            }
        }
        super::remember_friction(contacts, states, dt);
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

    /// With [`ContactSettings::stick_velocity_correction`]: the reduced force (N) whose
    /// velocity change gamma dt A f sets the relative velocity of every node that stuck in
    /// the last step to zero (all three components; against a moving plane, to the
    /// plane's velocity), on that step's compliance matrix H, for the end-of-step reduced
    /// velocities `v1` of a step `dt`: (gamma / (beta dt)) H_SS p = -v_S. None when no
    /// node stuck.
    pub fn stick_impulse(&mut self, v1: &[f64], dt: f64) -> Option<Vec<f64>> {
        let (stuck, n) = &self.stuck;
        if !self.settings.stick_velocity_correction || stuck.is_empty() {
            return None;
        }
        let h = &self.h_cache.as_ref()?.h;
        let relative: Vec<Point> = stuck
            .iter()
            .map(|(_, terms, master)| {
                terms.iter().map(|&(id, co)| co * self.compliance.value(id, v1)).sum::<Point>() - master
            })
            .collect();
        let scale = self.beta * dt / self.gamma;
        let target: Vec<Point> = relative.iter().map(|v| -v * scale).collect();
        let nodes: Vec<usize> = stuck.iter().map(|s| s.0).collect();
        let (p, iterations, residual) = stuck_impulse(h, *n, &nodes, &target, &self.settings);
        let mut out = vec![0.0; v1.len()];
        for ((_, terms, _), p) in stuck.iter().zip(&p) {
            for &(id, co) in terms {
                self.compliance.apply(id, co.dot(p), &mut out);
            }
        }
        let before = relative.iter().map(|v| v.norm()).fold(0.0, f64::max);
        self.stick_correction = (nodes.len(), before, iterations, residual / scale);
        Some(out)
    }

    /// Columns of the contact compliance solved for so far.
    pub fn compliance_columns(&self) -> usize {
        self.compliance.solves
    }

    /// What it carries from step to step.
    pub fn state(&self) -> ImplicitContactState {
        let p3 = |p: &Point| [p.x, p.y, p.z];
        let terms3 = |t: &Terms| t.iter().map(|(d, c)| (*d, p3(c))).collect::<Vec<_>>();
        ImplicitContactState {
            fc_prev: self.fc_prev.clone(),
            last: self
                .last
                .iter()
                .map(|l| l.iter().map(|e| e.as_ref().map(|(t, f)| (terms3(t), p3(f)))).collect())
                .collect(),
            stretch: self.stretch.iter().map(|l| l.iter().map(p3).collect()).collect(),
            solved: self.solved.iter().map(|l| l.iter().map(p3).collect()).collect(),
            penalty_energy: self.penalty_energy,
            compliance_maps: self.h_cache.as_ref().map(|c| (c.owner.clone(), c.terms.iter().map(terms3).collect())),
            h_builds: self.h_builds,
        }
    }

    /// Whether `st` has this contact's pairs and slave nodes.
    pub fn fits(&self, st: &ImplicitContactState) -> bool {
        let per_node = self.last.iter().map(Vec::len).collect::<Vec<_>>();
        st.fc_prev.len() == self.fc_prev.len()
            && st.last.iter().map(Vec::len).collect::<Vec<_>>() == per_node
            && st.stretch.iter().map(Vec::len).collect::<Vec<_>>() == per_node
            && st.solved.iter().map(Vec::len).collect::<Vec<_>>() == per_node
    }

    /// Takes back a state from [`ImplicitContact::state`] of the same contact (see
    /// [`ImplicitContact::fits`]), at step `dt`, building the compliance matrix in use
    /// again with `solve_columns`.
    pub fn restore(&mut self, st: &ImplicitContactState, dt: f64, solve_columns: &mut BatchSolve) {
        let pt = |p: &[f64; 3]| Point::new(p[0], p[1], p[2]);
        let terms = |t: &[(usize, [f64; 3])]| -> Terms { t.iter().map(|(d, c)| (*d, pt(c))).collect() };
        for (k, l) in self.last.iter_mut().enumerate() {
            *l = st.last[k].iter().map(|e| e.as_ref().map(|(t, f)| (terms(t), pt(f)))).collect();
            self.stretch[k] = st.stretch[k].iter().map(pt).collect();
            self.solved[k] = st.solved[k].iter().map(pt).collect();
        }
        self.fc_prev = st.fc_prev.clone();
        self.penalty_energy = st.penalty_energy;
        self.h_builds = st.h_builds;
        self.h_cache = match &st.compliance_maps {
            Some((owner, maps)) => {
                let maps: Vec<Terms> = maps.iter().map(|t| terms(t)).collect();
                self.compliance.ensure(maps.iter().flat_map(|t| t.iter().map(|e| e.0)), solve_columns);
                let h = delassus(&maps, &self.compliance, self.beta * dt * dt);
                Some(HCache { owner: owner.clone(), terms: maps, h })
            }
            None => None,
        };
    }
}
