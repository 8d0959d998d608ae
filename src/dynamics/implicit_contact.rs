//! Exact (kinematic) contact between surfaces inside the implicit HHT-alpha step: the
//! contact compliance (Delassus) matrix built from the constant factor of the effective
//! matrix, and the friction problem of a step solved on it.
//!
//! In the a-form of HHT-alpha a force f added to the step's right-hand side moves the
//! end-of-step displacements by beta dt^2 A f and the velocities by gamma dt A f, with
//! A = K_eff^-1. The contact forces of the last step are applied in the step's first
//! (free) solve, so what is solved for is their change: for the paired slave nodes k,
//! with G_k the map from reduced displacements to the slave's position relative to its
//! master point, the relative motion over the step is d_k = d_free,k + sum_l H_kl dl_l,
//! H = beta dt^2 G A G^T (m/N). Each node must end with no penetration (normal part of
//! d: the gap at the end of the step, >= 0, complementary to the normal force >= 0) and,
//! while the friction force it takes is within mu_s times the normal force, with no
//! tangential relative motion over the step (sticking, exact to [`TOLERANCE`]); otherwise
//! the friction force is mu(v) times the normal force against the sliding, v the step's
//! mean sliding speed. Block Gauss-Seidel sweeps over the nodes (each with its own 3 x 3
//! block of H) solve this to [`TOLERANCE`] or [`MAX_SWEEPS`] sweeps.
//!
//! The matrix H serves while the pairing and its maps stay within [`REUSE_TOLERANCE`]
//! of those it was built for. The columns of A that the contact touches are solved for once, when a node first
//! needs them (in batches, one pair of triangular solves per column), and kept; they are
//! restricted to the rows of the contact surfaces' dofs. Because slave and master
//! positions go through the constraint map T, tied, coupled and driven nodes take part
//! like any other (a driven or fixed dof has no column: it does not move).

use crate::contact::{NodeContact, State};
use crate::mesh::Point;
use nalgebra::Matrix3;
use std::collections::HashMap;

/// The sweeps stop once no node's relative motion over the step changes by more than
/// this, m.
pub const TOLERANCE: f64 = 1e-14;
/// At most this many sweeps per step.
pub const MAX_SWEEPS: usize = 1000;
/// The compliance matrix of a step is used again while the same nodes are paired and no
/// coefficient of their maps G (shape weights times the turn of a spin frame, of order 1)
/// has changed by more than this. The last step's forces are applied in the free solve
/// and the relative motions are measured on the true positions, so a matrix that old errs
/// only on the change of the forces over the step, by about this fraction.
pub const REUSE_TOLERANCE: f64 = 1e-3;

/// Columns of A = K_eff^-1 restricted to the contact rows, solved for on demand. Besides
/// reduced dofs, a column or row may be a *functional*, a weighted sum of reduced dofs
/// (a turning part's mean translation), numbered from the reduced dof count on.
pub struct Compliance {
    dofs: usize,
    row_of: HashMap<usize, usize>,
    functionals: Vec<Vec<(usize, f64)>>,
    columns: HashMap<usize, Vec<f64>>,
    /// Columns solved for so far.
    pub solves: usize,
}

impl Compliance {
    /// A cache over the reduced dofs `rows` (the free dofs any contact node touches) of a
    /// system of `dofs` reduced dofs.
    pub fn new(rows: &[usize], dofs: usize) -> Compliance {
        let row_of = rows.iter().enumerate().map(|(i, &r)| (r, i)).collect();
        Compliance { dofs, row_of, functionals: Vec::new(), columns: HashMap::new(), solves: 0 }
    }

    /// Adds a functional sum w_p q_p over reduced dofs; returns its number.
    pub fn add_functional(&mut self, weights: Vec<(usize, f64)>) -> usize {
        self.functionals.push(weights);
        self.dofs + self.functionals.len() - 1
    }

    /// The reduced dofs and weights of entry `id` (a dof or a functional).
    fn weights(&self, id: usize) -> Vec<(usize, f64)> {
        if id < self.dofs {
            vec![(id, 1.0)]
        } else {
            self.functionals[id - self.dofs].clone()
        }
    }

    /// The position of entry `id` among the cached columns' rows, if it is a row.
    pub fn row(&self, id: usize) -> Option<usize> {
        if id < self.dofs {
            self.row_of.get(&id).copied()
        } else {
            Some(self.row_of.len() + id - self.dofs)
        }
    }

    /// Makes sure the columns of `ids` are cached; `solve(batch)` returns A b for each
    /// right-hand side b (as reduced dof, value pairs) of the batch as a full reduced
    /// vector.
    pub fn ensure(&mut self, ids: impl Iterator<Item = usize>, solve: &mut BatchSolve) {
        let mut missing: Vec<usize> =
            ids.filter(|&d| self.row(d).is_some() && !self.columns.contains_key(&d)).collect();
        missing.sort_unstable();
        missing.dedup();
        let rows = self.row_of.len() + self.functionals.len();
        for batch in missing.chunks(64) {
            let rhs: Vec<Vec<(usize, f64)>> = batch.iter().map(|&d| self.weights(d)).collect();
            let cols = solve(&rhs);
            for (&d, full) in batch.iter().zip(cols) {
                let mut col = vec![0.0; rows];
                for (&r, &i) in &self.row_of {
                    col[i] = full[r];
                }
                for (j, f) in self.functionals.iter().enumerate() {
                    col[self.row_of.len() + j] = f.iter().map(|&(p, w)| w * full[p]).sum();
                }
                self.columns.insert(d, col);
            }
            self.solves += batch.len();
        }
    }

    /// Adds the generalised force of `coefficient . f` on entry `id` to the reduced
    /// force vector `out`.
    pub fn apply(&self, id: usize, value: f64, out: &mut [f64]) {
        if id < self.dofs {
            out[id] += value;
        } else {
            for &(p, w) in &self.functionals[id - self.dofs] {
                out[p] += w * value;
            }
        }
    }
}

/// A linearised relative position: (entry, coefficient) pairs, an entry being a reduced
/// dof or a functional.
pub type Terms = Vec<(usize, Point)>;

/// A sparse right-hand side: (reduced dof, value) pairs.
pub type SparseVector = Vec<(usize, f64)>;

/// Solves A b for a batch of sparse right-hand sides, each as a full reduced vector.
pub type BatchSolve<'a> = dyn FnMut(&[SparseVector]) -> Vec<Vec<f64>> + 'a;

/// One paired slave node in the step's friction problem.
pub struct Constraint {
    /// Its relative position's linearisation: the sum over (entry, coefficient) of
    /// coefficient * q_entry, an entry being a reduced dof or a functional.
    pub terms: Terms,
    /// Unit normal of the master face at the slave's point (towards the slave).
    pub normal: Point,
    /// The relative motion over the step after the free solve: the gap along the normal
    /// (negative: penetration) plus the tangential relative displacement, m.
    pub free_motion: Point,
    /// The contact force on the slave applied in the free solve, N (global).
    pub applied: Point,
    /// Friction: the static coefficient and the law's coefficient at a sliding speed.
    pub mu_static: f64,
    pub law: Option<crate::case::FrictionLaw>,
    /// Penalty enforcement: the compliance 1 / (k A) of the node's springs, m/N (0 for
    /// kinematic), and the tangential spring's stretch at the start of the step, m
    /// (included in `free_motion`).
    pub compliance: f64,
    pub stretch: Point,
}

/// The solution of a step's friction problem.
pub struct Solution {
    /// The total contact force on each constraint's slave, N (global).
    pub forces: Vec<Point>,
    pub states: Vec<NodeContact>,
    pub sweeps: usize,
    /// The last sweep's largest change of a relative motion, m.
    pub residual: f64,
}

/// H = beta dt^2 G A G^T over the constraints (3 x 3 blocks, row-major by constraint):
/// the entries the constraints use are gathered into a dense block of A once, then
/// Z = A G^T and H = G Z.
pub fn delassus(cs: &[Constraint], a: &Compliance, scale: f64) -> Vec<Matrix3<f64>> {
    let n = cs.len();
    // the entries with a compliance row and column, numbered locally
    let mut local: HashMap<usize, usize> = HashMap::new();
    let mut entries: Vec<(usize, &[f64])> = Vec::new();
    for c in cs {
        for &(id, _) in &c.terms {
            if let (Some(r), Some(col)) = (a.row(id), a.columns.get(&id)) {
                local.entry(id).or_insert_with(|| {
                    entries.push((r, col.as_slice()));
                    entries.len() - 1
                });
            }
        }
    }
    let m = entries.len();
    let mut dense = vec![0.0; m * m];
    for (j, &(_, col)) in entries.iter().enumerate() {
        for (i, &(r, _)) in entries.iter().enumerate() {
            dense[j * m + i] = col[r];
        }
    }
    let g: Vec<Vec<(usize, Point)>> =
        cs.iter().map(|c| c.terms.iter().filter_map(|&(id, co)| local.get(&id).map(|&e| (e, co))).collect()).collect();
    let mut h = vec![Matrix3::zeros(); n * n];
    let mut z = vec![Point::zeros(); 3 * m];
    for k in 0..n {
        // Z_k = A G_k^T: three columns over the local entries
        z.iter_mut().for_each(|v| *v = Point::zeros());
        for &(e, co) in &g[k] {
            let col = &dense[e * m..(e + 1) * m];
            for (i, &v) in col.iter().enumerate() {
                if v != 0.0 {
                    z[i] += co * v;
                }
            }
        }
        for l in k..n {
            let mut b = Matrix3::zeros();
            for &(e, co) in &g[l] {
                b += co * z[e].transpose();
            }
            h[l * n + k] = b * scale;
            h[k * n + l] = b.transpose() * scale;
        }
    }
    h
}

/// Solves the step's friction problem on H by block Gauss-Seidel; `dt` (s) turns the
/// step's tangential motion into the sliding speed of the friction law.
pub fn solve(cs: &[Constraint], h: &[Matrix3<f64>], dt: f64) -> Solution {
    let n = cs.len();
    let mut motion: Vec<Point> = cs.iter().map(|c| c.free_motion).collect();
    let mut force: Vec<Point> = cs.iter().map(|c| c.applied).collect();
    let mut states = vec![State::Separated; n];
    let mut sweeps = 0;
    let mut worst = 0.0;
    while sweeps < MAX_SWEEPS && n > 0 {
        sweeps += 1;
        worst = 0.0f64;
        for k in 0..n {
            let c = &cs[k];
            let nrm = c.normal;
            let hkk = h[k * n + k];
            let cc = c.compliance;
            // the node's own block, its springs (penalty) included
            let hb = hkk + Matrix3::identity() * cc;
            let Some(hinv) = hb.try_inverse() else { continue };
            let f_old = force[k];
            // the motion with the node's own springs stretched by its force
            let d = motion[k] + f_old * cc;
            // the force that closes the gap and stops the tangential motion exactly
            let trial = f_old - hinv * d;
            let tn = trial.dot(&nrm);
            let tt = trial - nrm * tn;
            let (f_new, state) = if tn <= 0.0 {
                (Point::zeros(), State::Separated)
            } else if let Some(law) = &c.law {
                if tt.norm() <= c.mu_static * tn {
                    (trial, State::Stick)
                } else {
                    // sliding: the normal force from the normal row with the friction
                    // force held, then mu(v) f_n along the tangential force that would
                    // stop the sliding (the tangential block taken as isotropic)
                    let fn_old = f_old.dot(&nrm);
                    let h_nn = nrm.dot(&(hb * nrm));
                    let fn_ = (fn_old - d.dot(&nrm) / h_nn).max(0.0);
                    let d1 = d + hb * (nrm * (fn_ - fn_old));
                    let d1t = d1 - nrm * d1.dot(&nrm);
                    let h_tt = 0.5 * (hb.trace() - h_nn);
                    let ft_old = f_old - nrm * fn_old;
                    let ft_trial = if h_tt > 0.0 { ft_old - d1t / h_tt } else { ft_old };
                    let m = motion[k] - c.stretch;
                    let slide = (m - nrm * m.dot(&nrm)).norm();
                    if fn_ > 0.0 && ft_trial.norm() > 0.0 {
                        (nrm * fn_ + ft_trial * (law.mu(slide / dt) * fn_ / ft_trial.norm()), State::Slip)
                    } else if fn_ > 0.0 {
                        (nrm * fn_, State::Slip)
                    } else {
                        (Point::zeros(), State::Separated)
                    }
                }
            } else {
                let h_nn = nrm.dot(&(hb * nrm));
                let fn_ = (f_old.dot(&nrm) - d.dot(&nrm) / h_nn).max(0.0);
                (nrm * fn_, if fn_ > 0.0 { State::Slip } else { State::Separated })
            };
            let df = f_new - f_old;
            if df != Point::zeros() {
                // H is symmetric: block (l, k) is block (k, l) transposed, read along row k
                for (m, b) in motion.iter_mut().zip(&h[k * n..(k + 1) * n]) {
                    *m += b.tr_mul(&df);
                }
                worst = worst.max((hkk * df).norm());
            }
            force[k] = f_new;
            states[k] = state;
        }
        if worst <= TOLERANCE {
            break;
        }
    }
    let states = (0..n)
        .map(|k| {
            let nrm = cs[k].normal;
            let fn_ = force[k].dot(&nrm);
            let m = motion[k] - cs[k].stretch;
            let t = m - nrm * m.dot(&nrm);
            NodeContact {
                state: states[k],
                normal_force: fn_,
                friction_force: force[k] - nrm * fn_,
                slip_speed: if states[k] == State::Slip { t.norm() / dt } else { 0.0 },
            }
        })
        .collect();
    Solution { forces: force, states, sweeps, residual: worst }
}
