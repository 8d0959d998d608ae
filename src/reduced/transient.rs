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
//! the loads -K_fd u_d, -C_fd u_d' and -M_fd u_d''.
//!
//! A step forms the reduced displacements and velocities only at the entries it
//! observes (`Observed`): the contact nodes' dofs, the dofs the loads and the drivers'
//! columns touch, the spin frames' mean angles and translations, and what the run asks
//! for ([`ReducedTransient::observe`]: the series' probes). Every vector there is
//! Phi_o eta + sum_k a_k (R f_k)_o + (R F)_o, the last from the contact's compliance
//! columns, kept at those rows; the other entries of the state's vectors are NaN, and
//! [`ReducedTransient::full_state`] forms them all (mesh frames, checkpoints), one pair of
//! triangular solves with the factor of K - s M for R F. The same step on full vectors,
//! with R F solved at full length every step, is kept as the reference
//! ([`ReducedTransient::full_vectors`]), pinned to it by tests.
//!
//! Energy account: the reduced model's kinetic energy 1/2 eta'^T eta' (the residual
//! flexibility carries no mass; the full-vector reference takes 1/2 v^T M v) and strain
//! energy 1/2 eta^T Omega^2 eta + 1/2 f^T R f (f every force the residual carries; equal to
//! 1/2 q^T K q to s / omega^2), with the drivers' terms and the penalty springs; the
//! dampers' and the projected bulk viscosity's dissipation on the modal velocities, the
//! pressures' and the drivers' work by trapezoids, and the contact's dissipation split
//! into friction (tangential) and impact (normal). The scheme itself takes out nothing
//! (`numerical` stays zero): the balance error is what the trapezoids leave.

use super::propagate::ModalStep;
use super::{CacheUse, Reduced, ReducedError, ReductionSettings};
use crate::contact::compliance::{add_scaled_columns, BatchSolve, Compliance, SparseVector, Terms, COLUMN_BLOCK};
use crate::contact::velocity::{Applied, ModalRows, VelocityContact, VelocityContactState};
use crate::contact::State as Contact;
use crate::discrete::Discretised;
use crate::dynamics::error::{CheckpointError, StepError};
use crate::dynamics::state::{Checkpoint, State};
use crate::fem::assembly::matvec;
use crate::kinematics::FrameValues;
use crate::mesh::Point;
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
    /// The force's non-zero entries over free dofs, N per unit amplitude.
    force: Vec<(usize, f64)>,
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
    /// R F of the contact force at the end of the last step over the reduced dofs (the
    /// full-vector reference only; empty otherwise), m.
    pub r_contact: Vec<f64>,
    /// The contact force at the start and at the end of the last step on each entry of
    /// the contact's compliance (a reduced dof or a functional), N.
    pub contact_force: [Vec<(usize, f64)>; 2],
    /// Each force shape's amplitude at the start and the end of the last step.
    pub amplitudes: [Vec<f64>; 2],
    /// The observed displacements, velocities and contact residual R F at the end of
    /// the last step (at `Observed`'s positions; empty on the full-vector reference).
    pub observed: [Vec<f64>; 3],
    /// Each driven dof's displacement, m or rad.
    pub driven: Vec<f64>,
    /// The drivers' reactions at the end of the last step but their own inertia, N.
    pub reactions: Vec<f64>,
    /// The penalty springs' normal and tangential energy, J.
    pub penalty: [f64; 2],
    pub contact: VelocityContactState,
}

/// The entries at which a step forms the reduced vectors: the row positions of the
/// contact's compliance (reduced dofs and functionals, the spin frames' mean angles and
/// translations among them), then one slot for each driven dof.
struct Observed {
    /// Each reduced dof's slot (`usize::MAX`: not observed).
    slot_of_dof: Vec<usize>,
    /// The kept modes at every slot (slots x modes; zero at driven slots).
    phi: DMatrix<f64>,
    /// Each force shape's residual response at every slot, m.
    shapes: Vec<Vec<f64>>,
    /// Each driven dof's weight at every slot it enters (its own slot, 1, and the
    /// frames' functionals).
    driven: Vec<Vec<(usize, f64)>>,
    /// Each spin frame's functionals' slots: mean angle, then mean translation x, y, z.
    frames: Vec<[usize; 4]>,
}

impl Observed {
    fn len(&self) -> usize {
        self.phi.nrows()
    }

    /// The slot of entry `id` (a reduced dof or a functional of `c`).
    fn slot(&self, id: usize, c: &Compliance) -> usize {
        if id < self.slot_of_dof.len() {
            self.slot_of_dof[id]
        } else {
            c.row(id).expect("a functional is a row")
        }
    }

    /// Phi_o c at every slot for each modal vector `c` of `cs`, in one pass over Phi_o
    /// (the products are bound by reading it: 2.3 MB on the coarse brake).
    ///
    /// Each product is summed mode after mode from the first mode's term, as nalgebra's
    /// matrix-vector product sums it (the same bits), eight modes at a time for all `K`
    /// vectors while those columns are in cache.
    fn modal<const K: usize>(&self, cs: [&[f64]; K]) -> [Vec<f64>; K] {
        let (n, m) = self.phi.shape();
        let col = |k: usize| &self.phi.as_slice()[k * n..(k + 1) * n];
        let mut out: [Vec<f64>; K] = std::array::from_fn(|_| vec![0.0; n]);
        if m == 0 {
            return out;
        }
        for (y, c) in out.iter_mut().zip(&cs) {
            for (o, a) in y.iter_mut().zip(col(0)) {
                *o = a * c[0];
            }
        }
        let mut cols: Vec<(&[f64], f64)> = Vec::with_capacity(COLUMN_BLOCK);
        for first in (1..m).step_by(COLUMN_BLOCK) {
            let block = first..(first + COLUMN_BLOCK).min(m);
            for (y, c) in out.iter_mut().zip(&cs) {
                cols.clear();
                cols.extend(block.clone().map(|k| (col(k), c[k])));
                add_scaled_columns(y, 0, &cols);
            }
        }
        out
    }

    /// Phi_o c at slot `s` alone.
    fn modal_at(&self, s: usize, c: &[f64]) -> f64 {
        c.iter().enumerate().map(|(k, &ck)| self.phi[(s, k)] * ck).sum()
    }

    /// The spin frames' values from observed displacements and velocities.
    fn frame_values(&self, q: &[f64], v: &[f64]) -> FrameValues {
        let p = |x: &[f64], f: &[usize; 4]| Point::new(x[f[1]], x[f[2]], x[f[3]]);
        FrameValues {
            angles: self.frames.iter().map(|f| q[f[0]]).collect(),
            means: self.frames.iter().map(|f| p(q, f)).collect(),
            rates: self.frames.iter().map(|f| v[f[0]]).collect(),
            mean_velocities: self.frames.iter().map(|f| p(v, f)).collect(),
        }
    }
}

/// The sparse non-zeros of a vector.
fn nonzeros(x: &[f64]) -> Vec<(usize, f64)> {
    x.iter().enumerate().filter(|(_, &v)| v != 0.0).map(|(i, &v)| (i, v)).collect()
}

/// The kept modes at the compliance's entries, and the step's end response, as the
/// contact reads them.
struct Modes<'a> {
    observed: &'a Observed,
    g1v: &'a DMatrix<f64>,
}

impl ModalRows for Modes<'_> {
    fn row(&mut self, id: usize, compliance: &Compliance) -> Vec<f64> {
        let s = self.observed.slot(id, compliance);
        self.observed.phi.row(s).iter().copied().collect()
    }
    fn end_velocity(&self) -> &DMatrix<f64> {
        self.g1v
    }
}

/// What every step starts from: the drivers over the step and the force shapes'
/// amplitudes.
struct Drive {
    vd0: Vec<f64>,
    vd1: Vec<f64>,
    ud1: Vec<f64>,
    ad: Vec<f64>,
    a0: Vec<f64>,
    a1: Vec<f64>,
    /// The loads' modal force held over the step (at mid-step).
    g_held: Vec<f64>,
}

/// The reduced-order integrator.
pub struct ReducedTransient {
    pub disc: Discretised,
    pub state: State,
    pub reduced: Reduced,
    step: ModalStep,
    /// The response of the modal displacements and velocities at the end of the step to
    /// a modal force held over the step, G0 + G1 (s^2 and s per unit modal force).
    held_p: DMatrix<f64>,
    held_v: DMatrix<f64>,
    /// The modal damping, 1/s.
    pub damping: DMatrix<f64>,
    /// The kept modes over all reduced dofs (zero on driven ones).
    phi: Vec<Vec<f64>>,
    shapes: Vec<Shape>,
    /// Full columns K e_d, C e_d and M e_d of each driven dof (C with Rayleigh), and their
    /// non-zeros.
    driven_columns: Vec<[Vec<f64>; 3]>,
    driven_sparse: Vec<[Vec<(usize, f64)>; 3]>,
    /// Each load's non-zeros over the reduced dofs, N per unit amplitude.
    load_sparse: Vec<Vec<(usize, f64)>>,
    /// Reduced dofs observed for the run (the series' probes), besides the integrator's own.
    asked: Vec<usize>,
    observed: Observed,
    /// Whether the step forms full vectors, with R F solved at full length every step:
    /// the reference the observed step is checked against (default false).
    pub full_vectors: bool,
    z: Vec<f64>,
    r_contact: Vec<f64>,
    contact_force: [Vec<(usize, f64)>; 2],
    amplitudes: [Vec<f64>; 2],
    /// Observed q, v and R F at the end of the last step.
    qo: Vec<f64>,
    vo: Vec<f64>,
    ro: Vec<f64>,
    /// Whether the state's unobserved entries are marked NaN.
    marked: bool,
    driven: Vec<f64>,
    reactions: Vec<f64>,
    penalty: [f64; 2],
    pub contact: VelocityContact,
    /// Wall time spent so far, s: the free motion (modal step and observed or full
    /// vectors), the contact (pairing, compliance, sweeps), the contact force's residual
    /// and the rest (the end of the step's vectors, the energy account).
    pub timing: [f64; 4],
    /// The largest end-of-step tangential relative speed of a sticking node of a
    /// kinematic pair in the last step, m/s (its map times the reduced velocities).
    pub stuck_speed: f64,
}

impl ReducedTransient {
    /// The reduced path on `model` at step `dt` (s): the modes read from (or written to)
    /// their file in the cache folder `cache`, if given ([`super::cache::file_in`]), with
    /// the settings' mass matrix.
    pub fn new(
        model: &Model,
        dt: f64,
        settings: &ReductionSettings,
        cache: Option<&Path>,
    ) -> Result<(ReducedTransient, CacheUse), ReducedError> {
        let mut disc = Discretised::build(model, None)?;
        if settings.mass == super::ReductionMass::Lumped {
            // the explicit path's mass in place of the consistent one, for everything the
            // reduced path takes of it (modes, driven inertia, kinetic energy, Rayleigh)
            disc.m = crate::discrete::sparse(disc.dofs(), &disc.lumped)?;
        }
        let file = cache.map(|f| super::cache::file_in(f, &model.name, &disc, settings));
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
        it.contact.settings = model.solver.contact.at_step(dt);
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
        let held_p = held.rows(0, m).into_owned();
        let held_v = held.rows(m, m).into_owned();
        let modal_of = |f: &[f64]| -> Vec<f64> { phi.iter().map(|p| dot(p, f)).collect() };
        let mut shapes = Vec::new();
        let mut load_sparse = Vec::new();
        for (i, l) in disc.loads.iter().enumerate() {
            load_sparse.push(nonzeros(&l.force));
            let mut f = l.force.clone();
            for d in &disc.driven {
                f[d.dof] = 0.0;
            }
            shapes.push(Shape {
                source: Source::Load(i),
                force: nonzeros(&f),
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
                    shapes.push(Shape {
                        source,
                        force: nonzeros(&f),
                        modal: modal_of(&f),
                        residual: reduced.residual_dense(&disc, &f),
                    });
                }
            }
            driven_columns.push([k, c, mm]);
        }
        let driven_sparse = driven_columns.iter().map(|cols| cols.each_ref().map(|c| nonzeros(c))).collect();
        let state = State::at_rest(n, dt, disc.contacts.iter().map(|c| c.slave_nodes().len()));
        let nd = disc.driven.len();
        let contact = VelocityContact::new(&disc.contacts, &disc.sys, &disc.kinematics, &disc.free_position, &[]);
        let empty = Observed {
            slot_of_dof: Vec::new(),
            phi: DMatrix::zeros(0, m),
            shapes: Vec::new(),
            driven: Vec::new(),
            frames: Vec::new(),
        };
        let mut it = ReducedTransient {
            state,
            step,
            held_p,
            held_v,
            damping,
            phi,
            shapes,
            driven_columns,
            driven_sparse,
            load_sparse,
            asked: Vec::new(),
            observed: empty,
            full_vectors: false,
            z: vec![0.0; 2 * m],
            r_contact: vec![0.0; n],
            contact_force: [Vec::new(), Vec::new()],
            amplitudes: [Vec::new(), Vec::new()],
            qo: Vec::new(),
            vo: Vec::new(),
            ro: Vec::new(),
            marked: false,
            driven: vec![0.0; nd],
            reactions: vec![0.0; nd],
            penalty: [0.0; 2],
            contact,
            timing: [0.0; 4],
            stuck_speed: 0.0,
            reduced,
            disc,
        };
        it.build_observed();
        Ok(it)
    }

    /// Observes the full dofs `full_dofs` too (what the run reads of every step's state:
    /// the series' probes), through the constraint map. Before the first step.
    pub fn observe(&mut self, full_dofs: &[usize]) {
        let sys = &self.disc.sys;
        let more: Vec<usize> = full_dofs.iter().flat_map(|&d| sys.t_rows[d].iter().map(|&(p, _)| p)).collect();
        let before = self.asked.len();
        self.asked.extend(more);
        self.asked.sort_unstable();
        self.asked.dedup();
        if self.asked.len() != before {
            self.build_observed();
        }
    }

    /// The contact's compliance kept at every entry the step observes, and the modes and
    /// the force shapes' residual responses there; the observed vectors at rest.
    fn build_observed(&mut self) {
        let d = &self.disc;
        let n = d.dofs();
        let mut extra = self.asked.clone();
        for l in &self.load_sparse {
            extra.extend(l.iter().map(|e| e.0));
        }
        for cols in &self.driven_sparse {
            for c in cols {
                extra.extend(c.iter().map(|e| e.0));
            }
        }
        let settings = self.contact.settings;
        self.contact = VelocityContact::new(&d.contacts, &d.sys, &d.kinematics, &d.free_position, &extra);
        self.contact.settings = settings;
        let c = &mut self.contact.compliance;
        let frames: Vec<[usize; 4]> = d
            .kinematics
            .frames
            .iter()
            .map(|f| {
                [
                    c.add_functional(f.angle_weights().to_vec()),
                    c.add_functional(f.translation_weights(0).to_vec()),
                    c.add_functional(f.translation_weights(1).to_vec()),
                    c.add_functional(f.translation_weights(2).to_vec()),
                ]
            })
            .collect();
        let frames: Vec<[usize; 4]> =
            frames.iter().map(|f| f.map(|id| c.row(id).expect("a functional is a row"))).collect();
        let entries = c.entries();
        let rows = entries.len();
        let slots = rows + d.driven.len();
        let mut slot_of_dof = vec![usize::MAX; n];
        for (i, &id) in entries.iter().enumerate() {
            if id < n {
                slot_of_dof[id] = i;
            }
        }
        for (j, dd) in d.driven.iter().enumerate() {
            slot_of_dof[dd.dof] = rows + j;
        }
        let mut phi = DMatrix::<f64>::zeros(slots, self.phi.len());
        for (k, p) in self.phi.iter().enumerate() {
            for (i, &id) in entries.iter().enumerate() {
                phi[(i, k)] = c.value(id, p);
            }
        }
        let shapes = self
            .shapes
            .iter()
            .map(|s| {
                let mut x: Vec<f64> = entries.iter().map(|&id| c.value(id, &s.residual)).collect();
                x.resize(slots, 0.0);
                x
            })
            .collect();
        let mut driven: Vec<Vec<(usize, f64)>> = (0..d.driven.len()).map(|j| vec![(rows + j, 1.0)]).collect();
        for (i, &id) in entries.iter().enumerate().filter(|e| *e.1 >= n) {
            let mut unit = vec![0.0; n];
            for (j, dd) in d.driven.iter().enumerate() {
                unit[dd.dof] = 1.0;
                let w = c.value(id, &unit);
                unit[dd.dof] = 0.0;
                if w != 0.0 {
                    driven[j].push((i, w));
                }
            }
        }
        self.observed = Observed { slot_of_dof, phi, shapes, driven, frames };
        self.qo = vec![0.0; slots];
        self.vo = vec![0.0; slots];
        self.ro = vec![0.0; slots];
        self.amplitudes = [vec![0.0; self.shapes.len()], vec![0.0; self.shapes.len()]];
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
        let (dp, dv) = (&self.held_p * &gv, &self.held_v * &gv);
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

    /// The drivers over the step from the current state and the force shapes'
    /// amplitudes.
    fn drive(&self) -> Drive {
        let m = self.reduced.modes();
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
        Drive { vd0, vd1, ud1, ad, a0, a1, g_held }
    }

    /// Advances one step.
    pub fn step(&mut self) -> Result<(), StepError> {
        if self.full_vectors {
            self.step_full()
        } else {
            self.step_observed()
        }
    }

    /// The contact force's value on each entry of the contact's compliance (N).
    fn entry_forces(&self, applied: &[Applied]) -> Vec<(usize, f64)> {
        // summed by row position in the constraints' order, then listed by entry
        let c = &self.contact.compliance;
        let mut acc = vec![0.0; c.rows()];
        let mut touched: Vec<(usize, usize)> = Vec::new();
        for a in applied {
            for &(id, co) in &a.terms {
                if let Some(r) = c.row(id) {
                    if acc[r] == 0.0 {
                        // a first touch, or a sum back at zero (listed twice: deduplicated)
                        touched.push((id, r));
                    }
                    acc[r] += co.dot(&a.force);
                }
            }
        }
        touched.sort_unstable();
        touched.dedup();
        touched.into_iter().map(|(id, r)| (id, acc[r])).filter(|e| e.1 != 0.0).collect()
    }

    /// The linearised relative position of `terms` on observed `x`, m.
    fn relative_observed(&self, terms: &Terms, x: &[f64]) -> Point {
        let c = &self.contact.compliance;
        terms.iter().map(|&(id, co)| co * x[self.observed.slot(id, c)]).sum()
    }

    /// One step on the observed entries only.
    fn step_observed(&mut self) -> Result<(), StepError> {
        let m = self.reduced.modes();
        let h = self.state.dt;
        let (t0, t1) = (self.state.time, self.state.time + h);
        let Drive { vd0, vd1, ud1, ad, a0, a1, g_held } = self.drive();
        let clock = std::time::Instant::now();
        let z0 = self.hold(&self.z, &g_held);
        let ob = &self.observed;
        let slots = ob.len();
        let [mut q0, mut v0] = ob.modal([&z0[..m], &z0[m..]]);
        for (x, (&x0, &x1)) in ob.shapes.iter().zip(a0.iter().zip(&a1)) {
            let rate = (x1 - x0) / h;
            for i in 0..slots {
                q0[i] += x1 * x[i];
                v0[i] += rate * x[i];
            }
        }
        for i in 0..slots {
            v0[i] -= self.ro[i] / h;
        }
        for (j, w) in ob.driven.iter().enumerate() {
            for &(i, wt) in w {
                q0[i] += wt * ud1[j];
                v0[i] += wt * vd1[j];
            }
        }
        if !self.marked {
            self.state.q.iter_mut().for_each(|x| *x = f64::NAN);
            self.state.v.iter_mut().for_each(|x| *x = f64::NAN);
            self.marked = true;
        }
        let t_free = clock.elapsed().as_secs_f64();
        // contact, paired at the free end with the last contact residual held
        let mut applied: Vec<Applied> = Vec::new();
        if !self.disc.contacts.is_empty() {
            // the start of the step from the observed values (a resumed run's state holds
            // full vectors formed otherwise), the free end likewise
            let q_pair: Vec<f64> = q0.iter().zip(&self.ro).map(|(a, b)| a + b).collect();
            let (mut qs, mut qf, mut vf) = (self.state.q.clone(), self.state.q.clone(), self.state.v.clone());
            self.scatter(&self.qo, &mut qs);
            self.scatter(&q_pair, &mut qf);
            self.scatter(&v0, &mut vf);
            let (frames0, frames) =
                (self.observed.frame_values(&self.qo, &self.vo), self.observed.frame_values(&q_pair, &v0));
            let d = &mut self.disc;
            let mut pl = d.kinematics.placement(&d.sys, &qf);
            pl.set_frames(&frames);
            let mut pl0 = d.kinematics.placement(&d.sys, &qs);
            pl0.set_frames(&frames0);
            let reduced = &self.reduced;
            let mut modes = Modes { observed: &self.observed, g1v: &self.held_v };
            let (free, pos) = (&d.free, &d.free_position);
            let mut solve = |batch: &[SparseVector]| reduced.residual_columns(free, pos, batch);
            let solve: &mut BatchSolve = &mut solve;
            applied =
                self.contact.step(&mut d.contacts, &pl, &pl0, &vf, t0, h, &mut self.state.contact, &mut modes, solve);
        }
        let t_contact = clock.elapsed().as_secs_f64();
        let forces = self.entry_forces(&applied);
        let ob = &self.observed;
        let c = &self.contact.compliance;
        let r1 = c.response(&forces, slots);
        // Phi_o^T f, a mode (one column of Phi_o) at a time
        let force_slots: Vec<(usize, f64)> = forces.iter().map(|&(id, f)| (ob.slot(id, c), f)).collect();
        let gc1: Vec<f64> =
            (0..m).map(|k| force_slots.iter().fold(0.0, |acc, &(s, f)| acc + f * ob.phi[(s, k)])).collect();
        let gcv = DVector::from_column_slice(&gc1);
        let dz_p = &self.held_p * &gcv;
        let dz_v = &self.held_v * &gcv;
        let mut z1 = z0;
        for k in 0..m {
            z1[k] += dz_p[k];
            z1[m + k] += dz_v[k];
        }
        let dz_modal: Vec<f64> = (0..m).map(|k| z1[k] - self.z[k]).collect();
        let [dq, dv, dq_modal] = ob.modal([dz_p.as_slice(), dz_v.as_slice(), &dz_modal]);
        let mut q1 = q0;
        let mut v1 = v0;
        for i in 0..slots {
            q1[i] += dq[i] + r1[i];
            v1[i] += dv[i] + r1[i] / h;
        }
        let t_residual = clock.elapsed().as_secs_f64();
        // the energy account on the observed entries
        let mut e = self.state.energies;
        let at = |x: &[f64], d: usize| x[ob.slot_of_dof[d]];
        let sparse_dot = |w: &[(usize, f64)], x: &[f64]| -> f64 { w.iter().map(|&(d, c)| c * at(x, d)).sum() };
        let dqs: Vec<f64> = q1.iter().zip(&self.qo).map(|(a, b)| a - b).collect();
        let mut fe1_driven = vec![0.0; self.disc.driven.len()];
        for (l, load) in self.disc.loads.iter().enumerate() {
            let (x0, x1) = (load.amplitude.at(t0), load.amplitude.at(t1));
            e.external_work += 0.5 * (x0 + x1) * sparse_dot(&self.load_sparse[l], &dqs);
            for (j, d) in self.disc.driven.iter().enumerate() {
                fe1_driven[j] += x1 * load.force[d.dof];
            }
        }
        let mut g_end = g_held.clone();
        for k in 0..m {
            g_end[k] += gc1[k];
        }
        let zv = DVector::from_column_slice(&z1[m..]);
        let cz = &self.damping * &zv;
        let acc_modal: Vec<f64> = (0..m).map(|k| g_end[k] - cz[k] - self.reduced.eigenvalues[k] * z1[k]).collect();
        let nd = self.disc.driven.len();
        let mut reactions = vec![0.0; nd];
        for j in 0..nd {
            // the dof's own inertia under the step's constant acceleration is worked
            // exactly; the rest of the reaction by the trapezoid (the modes are zero on
            // the driven dofs, so the observed accelerations leave the drivers out)
            let [k, cc, mm] = &self.driven_sparse[j];
            let inertia: f64 = mm.iter().map(|&(d, w)| w * ob.modal_at(ob.slot_of_dof[d], &acc_modal)).sum();
            reactions[j] = sparse_dot(k, &q1) + sparse_dot(cc, &v1) + inertia - fe1_driven[j];
            let du = ud1[j] - self.driven[j];
            let mdd = self.driven_columns[j][2][self.disc.driven[j].dof];
            e.external_work += 0.5 * (self.reactions[j] + reactions[j]) * du + mdd * ad[j] * du;
        }
        let zv0 = DVector::from_column_slice(&self.z[m..]);
        let p0 = zv0.dot(&(&self.damping * &zv0));
        let p1 = zv.dot(&cz);
        let cross = |v: &[f64], vd: &[f64]| -> f64 {
            (0..nd)
                .map(|j| {
                    let c = &self.driven_sparse[j][1];
                    let cdd = self.driven_columns[j][1][self.disc.driven[j].dof];
                    vd[j] * (2.0 * sparse_dot(c, v) - cdd * vd[j])
                })
                .sum()
        };
        e.viscous += 0.5 * h * (p0 + p1 + cross(&self.vo, &vd0) + cross(&v1, &vd1));
        // contact: work on the interfaces, named by direction; moving planes' work is external
        let penalty = book_contact(
            &applied,
            |t| (self.relative_observed(t, &dq_modal), self.relative_observed(t, &dqs)),
            self.penalty,
            &mut e,
        );
        // the reduced model's energies: modal, the residual's static 1/2 f^T R f, and the
        // drivers' terms (1/2 x^T A x of full x = free part + driven part)
        let residual: Vec<f64> = {
            let mut r = r1.clone();
            for (x, &x1) in ob.shapes.iter().zip(&a1) {
                for i in 0..slots {
                    r[i] += x1 * x[i];
                }
            }
            r
        };
        let mut f_r: f64 = forces.iter().map(|&(id, f)| f * residual[ob.slot(id, c)]).sum();
        for (s, &x1) in self.shapes.iter().zip(&a1) {
            f_r += x1 * sparse_dot(&s.force, &residual);
        }
        let modal_strain: f64 = (0..m).map(|k| self.reduced.eigenvalues[k] * z1[k] * z1[k]).sum();
        let modal_kinetic: f64 = (0..m).map(|k| z1[m + k] * z1[m + k]).sum();
        let (mut kd, mut sd) = (0.0, 0.0);
        for j in 0..nd {
            let [k, _, mm] = &self.driven_sparse[j];
            kd += ud1[j] * sparse_dot(k, &q1);
            sd += vd1[j] * sparse_dot(mm, &v1);
            for (jj, dd) in self.disc.driven.iter().enumerate() {
                kd -= 0.5 * ud1[j] * self.driven_columns[j][0][dd.dof] * ud1[jj];
                sd -= 0.5 * vd1[j] * self.driven_columns[j][2][dd.dof] * vd1[jj];
            }
        }
        e.kinetic = 0.5 * modal_kinetic + sd;
        e.strain = 0.5 * (modal_strain + f_r) + kd + penalty[0] + penalty[1];
        if ![e.kinetic, e.strain, e.external_work].iter().all(|v| v.is_finite()) {
            let full = self.full_state();
            let at = self.disc.locate_worst(&full.v);
            return Err(StepError::Diverged { scheme: "reduced", step: self.state.steps, time: t0, at });
        }
        self.stuck_speed = stuck_speed(&applied, &self.state.contact, |t| self.relative_observed(t, &v1));
        let frames = self.observed.frame_values(&q1, &v1);
        let (mut q, mut v) = (std::mem::take(&mut self.state.q), std::mem::take(&mut self.state.v));
        self.scatter(&q1, &mut q);
        self.scatter(&v1, &mut v);
        self.state.q = q;
        self.state.v = v;
        self.state.frames = Some(frames);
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
        let last = std::mem::replace(&mut self.contact_force[1], forces);
        self.contact_force[0] = last;
        self.amplitudes = [a0, a1];
        self.qo = q1;
        self.vo = v1;
        self.ro = r1;
        self.state.time = t1;
        self.state.steps += 1;
        Ok(())
    }

    /// Where the steps' wall time went (s), and the contact's counts: the velocity-level
    /// compliance's builds, the corrections of a reused one, the compliance columns
    /// solved, the last step's sweeps.
    pub fn profile(&self) -> Vec<(&'static str, f64)> {
        let [free, contact, residual, rest] = self.timing;
        let [pairing, build, sweeps] = self.contact.timing;
        let steps = self.contact.passes.0.max(1) as f64;
        vec![
            ("free motion", free),
            ("contact", contact),
            ("contact: pairing and new columns", pairing),
            ("contact: building the compliance", build),
            ("contact: sweeps", sweeps),
            ("contact force's residual", residual),
            ("energy account and state", rest),
            ("compliance builds", self.contact.h_builds as f64),
            ("corrections of a reused compliance", self.contact.corrections as f64),
            ("compliance columns solved", self.contact.compliance.solves as f64),
            ("passes over the compliance a step, mean", self.contact.passes.1 / steps),
            ("passes over the compliance a step, largest", self.contact.passes.2),
            ("passes a step, the solver's", self.contact.passes_by[0] / steps),
            ("passes a step, exact products", self.contact.passes_by[1] / steps),
            ("passes a step, products with a reused matrix", self.contact.passes_by[2] / steps),
            ("Newton iterations a step", self.contact.newton.counts[0] as f64 / steps),
            ("Newton factorizations a step", self.contact.newton.counts[1] as f64 / steps),
            ("Newton calls that gave way to the sweeps", self.contact.newton.counts[2] as f64),
            ("factorizations of the stuck nodes' blocks", self.contact.newton.counts[3] as f64),
            ("Newton calls solved again on the Jacobian", self.contact.newton.counts[4] as f64),
            ("weakening ratio of a step's sliding nodes, largest", self.contact.record.weakening_ratio),
            ("steps with a weakening ratio above 1", self.contact.record.weakening_steps as f64),
            ("weakening bound of a step's pressed nodes, largest", self.contact.record.weakening_bound),
            ("steps whose friction problem stopped above the tolerance", self.contact.record.unsolved as f64),
            ("largest residual left, m", self.contact.record.largest_residual),
            ("paired nodes, mean", self.contact.sizes[0] / steps),
            ("nodes taken into a step's problem", self.contact.taken_in.0 as f64),
            (
                "deepest gap of a node taken in, m",
                if self.contact.taken_in.0 > 0 { self.contact.taken_in.1 } else { 0.0 },
            ),
            ("entries of the exact product, mean", self.contact.sizes[1] / steps),
        ]
    }

    /// Writes observed values `x` into the reduced vector `out` at the reduced dofs they
    /// are observed at (the driven dofs included).
    fn scatter(&self, x: &[f64], out: &mut [f64]) {
        for (d, &s) in self.observed.slot_of_dof.iter().enumerate() {
            if s != usize::MAX {
                out[d] = x[s];
            }
        }
    }

    /// The state with full reduced vectors: on the observed step, the displacements and
    /// velocities at every dof formed from the modes, the force shapes and the contact
    /// force (R F by one pair of triangular solves, R (F - F_last) / h for the
    /// velocities); otherwise the state itself.
    pub fn full_state(&self) -> std::borrow::Cow<'_, State> {
        if self.full_vectors || self.state.frames.is_none() {
            return std::borrow::Cow::Borrowed(&self.state);
        }
        let m = self.reduced.modes();
        let n = self.disc.dofs();
        let h = self.state.dt;
        let mut q = self.expand(&self.z[..m]);
        let mut v = self.expand(&self.z[m..]);
        for (s, (&x0, &x1)) in self.shapes.iter().zip(self.amplitudes[0].iter().zip(&self.amplitudes[1])) {
            let rate = (x1 - x0) / h;
            for i in 0..n {
                q[i] += x1 * s.residual[i];
                v[i] += rate * s.residual[i];
            }
        }
        let c = &self.contact.compliance;
        let force = |entries: &[(usize, f64)]| {
            let mut f = vec![0.0; n];
            for &(id, x) in entries {
                c.apply(id, x, &mut f);
            }
            f
        };
        let (f0, f1) = (force(&self.contact_force[0]), force(&self.contact_force[1]));
        let df: Vec<f64> = f1.iter().zip(&f0).map(|(a, b)| a - b).collect();
        let (r1, dr) = (self.reduced.residual_dense(&self.disc, &f1), self.reduced.residual_dense(&self.disc, &df));
        for i in 0..n {
            q[i] += r1[i];
            v[i] += dr[i] / h;
        }
        for (j, d) in self.disc.driven.iter().enumerate() {
            q[d.dof] = self.driven[j];
            v[d.dof] = self.driven_velocity(j, self.state.time);
        }
        let mut st = self.state.clone();
        st.q = q;
        st.v = v;
        st.frames = None;
        std::borrow::Cow::Owned(st)
    }

    /// One step on full vectors: the reference of [`ReducedTransient::step_observed`].
    fn step_full(&mut self) -> Result<(), StepError> {
        let m = self.reduced.modes();
        let n = self.disc.dofs();
        let h = self.state.dt;
        let (t0, t1) = (self.state.time, self.state.time + h);
        let nd = self.disc.driven.len();
        let Drive { vd0, vd1, ud1, ad, a0, a1, g_held } = self.drive();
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
            let mut modes = Modes { observed: &self.observed, g1v: &self.held_v };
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
        let dz_p = &self.held_p * &gcv;
        let dz_v = &self.held_v * &gcv;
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
            // exactly; the rest of the reaction by the trapezoid (the modes are zero on
            // the driven dofs)
            let [k, c, mm] = &self.driven_columns[j];
            reactions[j] = dot(k, &q1) + dot(c, &v1) + dot(mm, &a_full) - fe1[d.dof];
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
        // the modes move under the held force, the residual quasi-statically, under the
        // force's mean over the step
        let dq_modal = {
            let d: Vec<f64> = (0..m).map(|k| z1[k] - self.z[k]).collect();
            self.expand(&d)
        };
        let penalty = book_contact(
            &applied,
            |t| (self.contact.relative(t, &dq_modal), self.contact.relative(t, &dqs)),
            self.penalty,
            &mut e,
        );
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
        self.stuck_speed = stuck_speed(&applied, &self.state.contact, |t| self.contact.relative(t, &v1));
        let t_all = clock.elapsed().as_secs_f64();
        for (acc, t) in
            self.timing.iter_mut().zip([t_free, t_contact - t_free, t_residual - t_contact, t_all - t_residual])
        {
            *acc += t;
        }
        let forces = self.entry_forces(&applied);
        let last = std::mem::replace(&mut self.contact_force[1], forces);
        self.contact_force[0] = last;
        self.amplitudes = [a0, a1];
        self.state.energies = e;
        self.penalty = penalty;
        self.reactions = reactions;
        self.driven = ud1;
        self.z = z1;
        self.r_contact = r1;
        self.state.q = q1;
        self.state.v = v1;
        self.state.time = t1;
        self.state.steps += 1;
        Ok(())
    }

    /// The checkpoint of the current state (with full vectors).
    pub fn checkpoint(&self) -> Checkpoint<ReducedExtras> {
        let observed =
            if self.full_vectors { Default::default() } else { [&self.qo, &self.vo, &self.ro].map(|x| x.clone()) };
        let extras = ReducedExtras {
            modes: self.reduced.modes(),
            cutoff_hz: self.reduced.cutoff_hz,
            z: self.z.clone(),
            r_contact: if self.full_vectors { self.r_contact.clone() } else { Vec::new() },
            contact_force: self.contact_force.clone(),
            amplitudes: self.amplitudes.clone(),
            observed,
            driven: self.driven.clone(),
            reactions: self.reactions.clone(),
            penalty: self.penalty,
            contact: self.contact.state(),
        };
        Checkpoint::new(&self.full_state(), &self.disc, extras)
    }

    /// Continues from a checkpoint of the same case, step, reduction and observed
    /// entries (see [`ReducedTransient::observe`]).
    pub fn restore(&mut self, cp: &Checkpoint<ReducedExtras>) -> Result<(), CheckpointError> {
        let (modes, cutoff, n) = (self.reduced.modes(), self.reduced.cutoff_hz, self.disc.dofs());
        let slots = if self.full_vectors { 0 } else { self.observed.len() };
        let full = self.full_vectors;
        let contact = &self.contact;
        let fits = |x: &ReducedExtras| {
            if x.modes != modes || x.cutoff_hz.to_bits() != cutoff.to_bits() || x.z.len() != 2 * modes {
                return Err(CheckpointError::OtherReduction {
                    found: format!("{} modes below {} Hz", x.modes, x.cutoff_hz),
                    here: format!("{modes} modes below {cutoff} Hz"),
                });
            }
            let (what, found, here) = if full {
                ("contact residual", x.r_contact.len(), n)
            } else {
                ("observed entries", x.observed[0].len(), slots)
            };
            if found != here || (!full && x.observed.iter().any(|o| o.len() != slots)) {
                return Err(CheckpointError::OtherLength { what, found, here });
            }
            if !contact.fits(&x.contact) {
                return Err(CheckpointError::OtherSlaveNodes);
            }
            Ok(())
        };
        let x = cp.restore_into(&mut self.state, &mut self.disc, fits)?;
        self.z = x.z.clone();
        self.r_contact = if full { x.r_contact.clone() } else { vec![0.0; n] };
        self.contact_force = x.contact_force.clone();
        self.amplitudes = x.amplitudes.clone();
        if !full {
            [self.qo, self.vo, self.ro] = x.observed.clone();
        }
        self.marked = false;
        self.driven = x.driven.clone();
        self.reactions = x.reactions.clone();
        self.penalty = x.penalty;
        let reduced = &self.reduced;
        let mut modes = Modes { observed: &self.observed, g1v: &self.held_v };
        let (free, pos) = (&self.disc.free, &self.disc.free_position);
        let mut solve = |batch: &[SparseVector]| reduced.residual_columns(free, pos, batch);
        self.contact.restore(&x.contact, self.state.dt, &mut modes, &mut solve);
        Ok(())
    }
}

/// Books the contact's work of a step into `e`, given each constraint's relative motion
/// over the step of the modes and in all (`rel`, m), from the penalty springs' energy
/// `last` at its start: the modes move under the held force, the residual
/// quasi-statically under the force's mean over the step; the loss is named by direction
/// (normal: impact, tangential: friction), a moving plane's work is external. Returns the
/// springs' normal and tangential energy at the end, J.
fn book_contact(
    applied: &[Applied],
    rel: impl Fn(&Terms) -> (Point, Point),
    last: [f64; 2],
    e: &mut crate::dynamics::energy::Energies,
) -> [f64; 2] {
    let mut penalty = [0.0; 2];
    let mut lost = [0.0; 2];
    for a in applied {
        let (rel_modal, rel_all) = rel(&a.terms);
        let rel_res = rel_all - rel_modal;
        let nrm = a.normal;
        let mean = (a.force + a.start_force) * 0.5;
        for (f, rel) in [(a.force, rel_modal - a.travel), (mean, rel_res)] {
            let fnn = f.dot(&nrm);
            lost[0] -= fnn * rel.dot(&nrm);
            lost[1] -= (f - nrm * fnn).dot(&(rel - nrm * rel.dot(&nrm)));
        }
        e.external_work += a.force.dot(&a.travel);
        if a.compliance > 0.0 {
            let fnn = a.force.dot(&nrm);
            penalty[0] += 0.5 * a.compliance * fnn * fnn;
            penalty[1] += 0.5 * a.compliance * (a.force - nrm * fnn).norm_squared();
        }
    }
    let impact = lost[0] - (penalty[0] - last[0]);
    let friction = lost[1] - (penalty[1] - last[1]);
    e.friction += impact + friction;
    e.impact += impact;
    penalty
}

/// The largest end-of-step tangential relative speed of a sticking node of a kinematic
/// pair, m/s, from each constraint's relative velocity `rel` (a penalty pair's stuck node
/// moves as its springs stretch).
fn stuck_speed(applied: &[Applied], states: &[Vec<crate::contact::NodeContact>], rel: impl Fn(&Terms) -> Point) -> f64 {
    let mut worst = 0.0f64;
    for a in applied {
        if a.compliance == 0.0 && states[a.owner.0][a.owner.1].state == Contact::Stick {
            let v = rel(&a.terms) - a.master_velocity;
            worst = worst.max((v - a.normal * v.dot(&a.normal)).norm());
        }
    }
    worst
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
