//! Exact (kinematic) and penalty contact between surfaces inside the implicit HHT-alpha step: the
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
//! tangential relative motion over the step (sticking, exact to
//! [`ContactSettings::compliance_tolerance`]); otherwise the friction force is mu(v) times
//! the normal force against the sliding, v the step's mean sliding speed (the rule of
//! [`super::friction::rule`]). Block Gauss-Seidel sweeps over the nodes (each with its own
//! 3 x 3 block of H), accelerated by Anderson mixing of the last sweeps, solve this to
//! that tolerance or [`ContactSettings::compliance_max_sweeps`] sweeps; the plain sweeps
//! are kept as the reference.
//!
//! The matrix H serves while the pairing and its maps stay within
//! [`ContactSettings::compliance_reuse_tolerance`] of those it was built for. The columns of A that the contact touches are solved for once, when a node first
//! needs them (in batches, one pair of triangular solves per column), and kept; they are
//! restricted to the rows of the contact surfaces' dofs. Because slave and master
//! positions go through the constraint map T, tied, coupled and driven nodes take part
//! like any other (a driven or fixed dof has no column: it does not move).

use super::friction::{rule, Friction, StepLaw};
use super::settings::{ContactSettings, NodeUpdate};
use super::{NodeContact, State};
use crate::mesh::Point;
use nalgebra::Matrix3;
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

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

    /// The compliance over the free dofs any slave or master node of `contacts` touches
    /// (through the constraint map of `sys`) and the `extra` reduced dofs (driven ones
    /// left out: they do not move), with every spin frame's mean translation of
    /// `kinematics` as three functionals (returned by frame, x y z); `free_position` gives
    /// each reduced dof's position among the free ones (`usize::MAX` for a driven dof).
    pub fn for_contacts(
        contacts: &[super::ContactPair],
        sys: &crate::fem::system::System,
        kinematics: &crate::kinematics::Kinematics,
        free_position: &[usize],
        extra: &[usize],
    ) -> (Compliance, Vec<[usize; 3]>) {
        let pos = free_position;
        let mut rows = std::collections::BTreeSet::new();
        for pair in contacts {
            let masters = pair.as_surface().map_or(&[][..], |p| p.master_nodes());
            for &g in pair.slave_nodes().iter().chain(masters) {
                for d in 3 * g..3 * g + 3 {
                    rows.extend(sys.t_rows[d].iter().map(|&(p, _)| p).filter(|&p| pos[p] != usize::MAX));
                }
            }
        }
        rows.extend(extra.iter().copied().filter(|&p| pos[p] != usize::MAX));
        let rows: Vec<usize> = rows.into_iter().collect();
        let mut compliance = Compliance::new(&rows, pos.len());
        let frame_translation = kinematics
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
        (compliance, frame_translation)
    }

    /// The entry (a reduced dof or a functional) at each row position of the cached
    /// columns, in order.
    pub fn entries(&self) -> Vec<usize> {
        let mut out = vec![0; self.row_of.len()];
        for (&r, &i) in &self.row_of {
            out[i] = r;
        }
        out.extend((0..self.functionals.len()).map(|j| self.dofs + j));
        out
    }

    /// The number of row positions: the reduced dofs kept, then the functionals.
    pub fn rows(&self) -> usize {
        self.row_of.len() + self.functionals.len()
    }

    /// The cached column of entry `id` over the row positions, if solved (m/N).
    pub fn column(&self, id: usize) -> Option<&[f64]> {
        self.columns.get(&id).map(Vec::as_slice)
    }

    /// The response sum over `forces` (entry, N) of the force times the entry's cached
    /// column, over the first `len` rows (m; rows past a column's length stay zero): the
    /// reduced path's R F at its observed entries. Split over the slots on
    /// [`crate::fem::assembly::threads`] threads when large (each row summed in the
    /// forces' order on any number of threads, so the bits do not depend on them).
    ///
    /// # Panics
    /// If an entry's column is not cached ([`Compliance::ensure`] first).
    pub fn response(&self, forces: &[(usize, f64)], len: usize) -> Vec<f64> {
        let cols: Vec<(&[f64], f64)> =
            forces.iter().map(|&(id, f)| (self.column(id).expect("a paired entry's column is solved"), f)).collect();
        let rows = |lo: usize, out: &mut [f64]| add_scaled_columns(out, lo, &cols);
        let mut out = vec![0.0; len];
        let threads = if len * cols.len() < 1 << 17 { 1 } else { crate::fem::assembly::threads() };
        if threads < 2 {
            rows(0, &mut out);
            return out;
        }
        let chunk = len.div_ceil(threads);
        std::thread::scope(|s| {
            let mut parts = out.chunks_mut(chunk).enumerate();
            let first = parts.next();
            let rows = &rows;
            for (k, part) in parts {
                s.spawn(move || rows(k * chunk, part));
            }
            if let Some((_, part)) = first {
                rows(0, part);
            }
        });
        out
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

    /// The dense block of the cached columns at the entries `ids` (each with a row and a
    /// cached column): `ids.len()` squared values, column after column (m/N).
    pub fn block(&self, ids: &[usize]) -> Vec<f64> {
        let rows: Vec<usize> = ids.iter().map(|&id| self.row(id).expect("an entry with a row")).collect();
        let mut out = Vec::with_capacity(ids.len() * ids.len());
        for id in ids {
            let col = &self.columns[id];
            out.extend(rows.iter().map(|&r| col[r]));
        }
        out
    }

    /// The value of entry `id` (a dof or a functional) on the reduced vector `x`.
    pub fn value(&self, id: usize, x: &[f64]) -> f64 {
        if id < self.dofs {
            x[id]
        } else {
            self.functionals[id - self.dofs].iter().map(|&(p, w)| w * x[p]).sum()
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

/// Columns read at once by [`add_scaled_columns`].
pub(crate) const COLUMN_BLOCK: usize = 8;

/// out_i += sum_j f_j c_j[lo + i] over the columns `cols` (column c_j, factor f_j), each
/// row summed in the columns' order (one rounding a term, as one column at a time would
/// sum it: the same bits), for the rows `lo..lo + out.len()`; rows past a column's length
/// take nothing from it. The columns are read eight at a time, so that `out`
/// is loaded and stored once a block rather than once a column: the product is then bound
/// by reading the columns alone.
pub fn add_scaled_columns(out: &mut [f64], lo: usize, cols: &[(&[f64], f64)]) {
    let end = lo + out.len();
    for block in cols.chunks(COLUMN_BLOCK) {
        // a whole block over the rows all its columns reach, then each column alone over
        // the rest (a part block: over all its rows), in the block's order
        let common = block.iter().map(|(c, _)| c.len()).min().unwrap_or(0).clamp(lo, end);
        let start = if block.len() == COLUMN_BLOCK && common > lo {
            let c: [&[f64]; COLUMN_BLOCK] = std::array::from_fn(|j| &block[j].0[lo..common]);
            let f: [f64; COLUMN_BLOCK] = std::array::from_fn(|j| block[j].1);
            add_block(&mut out[..common - lo], c, f);
            common
        } else {
            lo
        };
        for &(col, f) in block {
            let hi = end.min(col.len());
            if hi > start {
                for (r, x) in out[start - lo..hi - lo].iter_mut().zip(&col[start..hi]) {
                    *r += f * x;
                }
            }
        }
    }
}

/// [`add_scaled_columns`]'s kernel on `N` columns of `out`'s length.
#[inline(always)]
fn add_block<const N: usize>(out: &mut [f64], c: [&[f64]; N], f: [f64; N]) {
    let n = out.len();
    let c: [&[f64]; N] = c.map(|c| &c[..n]);
    for (i, o) in out.iter_mut().enumerate() {
        let mut acc = *o;
        for j in 0..N {
            acc += f[j] * c[j][i];
        }
        *o = acc;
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
#[derive(Clone)]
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
    /// The friction law (none: frictionless).
    pub law: Option<StepLaw>,
    /// Penalty enforcement: the compliance 1 / (k A) of the node's springs, m/N (0 for
    /// kinematic), and the tangential spring's stretch at the start of the step, m
    /// (included in `free_motion`).
    pub compliance: f64,
    pub stretch: Point,
    /// With [`ContactSettings::mu_at_end_velocity`]: the end-of-step relative velocity
    /// as `rate` (1/s) times the relative motion over the step (less `stretch`) plus
    /// `offset` (m/s), HHT's v1 = gamma / (beta dt) d + (1 - gamma / beta) v0 +
    /// dt (1 - gamma / (2 beta)) a0 on the relative quantities; the friction coefficient
    /// of a sliding node is taken at its tangential part. None: at the step's mean
    /// sliding speed.
    pub end_velocity: Option<EndVelocity>,
}

/// A node's end-of-step relative velocity as a function of its relative motion over the
/// step (see [`Constraint::end_velocity`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EndVelocity {
    /// gamma / (beta dt), 1/s.
    pub rate: f64,
    /// The part fixed at the start of the step, m/s.
    pub offset: Point,
}

/// The solution of a step's friction problem.
#[derive(Debug, Clone)]
pub struct Solution {
    /// The total contact force on each constraint's slave, N (global).
    pub forces: Vec<Point>,
    pub states: Vec<NodeContact>,
    pub sweeps: usize,
    /// The last sweep's largest change of a relative motion, m.
    pub residual: f64,
    /// Each constraint's relative motion at these forces, free_motion + H (f - applied)
    /// (m; the springs of penalty pairs not included), as the solver carried it.
    pub motions: Vec<Point>,
}

/// H = beta dt^2 G A G^T over the constraints' maps G (3 x 3 blocks, row-major by constraint):
/// the entries the constraints use are gathered into a dense block of A once, then
/// Z = A G^T and H = G Z.
pub fn delassus(maps: &[Terms], a: &Compliance, scale: f64) -> Vec<Matrix3<f64>> {
    // the entries with a compliance row and column, numbered locally
    let mut local: HashMap<usize, usize> = HashMap::new();
    let mut entries: Vec<(usize, &[f64])> = Vec::new();
    for t in maps {
        for &(id, _) in t {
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
    delassus_on(maps, &local, &dense, scale)
}

/// [`delassus`] on A already gathered over the entries: `local` numbers them, `dense`
/// holds A over them by columns (m/N).
pub fn delassus_on(maps: &[Terms], local: &HashMap<usize, usize>, dense: &[f64], scale: f64) -> Vec<Matrix3<f64>> {
    let n = maps.len();
    let m = local.len();
    let g: Vec<Vec<(usize, Point)>> =
        maps.iter().map(|t| t.iter().filter_map(|&(id, co)| local.get(&id).map(|&e| (e, co))).collect()).collect();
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

/// Solves the step's friction problem on H by block Gauss-Seidel sweeps accelerated by
/// Anderson mixing of the last [`ContactSettings::anderson_depth`] sweeps (while no node
/// changes state; a change or a growing residual restarts the mixing); `dt` (s) turns the
/// step's tangential motion into the sliding speed of the friction law. The plain sweeps
/// are [`solve_reference`], against which this is checked.
pub fn solve(cs: &[Constraint], h: &[Matrix3<f64>], dt: f64, settings: &ContactSettings) -> Solution {
    let split = cs.len() >= settings.split_sweep_nodes && crate::fem::assembly::threads() >= 2;
    solve_on(cs, h, dt, split, settings)
}

/// [`solve`] with its sweeps on one thread or, with `split`, on two (the same bits;
/// `solve` splits them from [`ContactSettings::split_sweep_nodes`] nodes on).
pub fn solve_on(cs: &[Constraint], h: &[Matrix3<f64>], dt: f64, split: bool, settings: &ContactSettings) -> Solution {
    solve_with(cs, &Full(h, cs.len()), dt, settings.anderson_depth, split, settings)
}

/// What the sweeps read of H: the diagonal blocks, and column k times a force change
/// added to the relative motions `motion` of the nodes from `first` on.
pub(crate) trait Blocks: Sync {
    fn diagonal(&self, k: usize) -> Matrix3<f64>;
    fn add_column(&self, k: usize, df: &Point, first: usize, motion: &mut [Point]);
    /// Block (l, k): the response of constraint l's motion to a force on constraint k.
    fn block(&self, l: usize, k: usize) -> Matrix3<f64>;
}

/// H's n x n blocks, row-major.
struct Full<'a>(&'a [Matrix3<f64>], usize);

impl Blocks for Full<'_> {
    fn diagonal(&self, k: usize) -> Matrix3<f64> {
        self.0[k * self.1 + k]
    }
    fn add_column(&self, k: usize, df: &Point, first: usize, motion: &mut [Point]) {
        // H is symmetric: block (l, k) is block (k, l) transposed, read along row k
        let row = &self.0[k * self.1 + first..k * self.1 + first + motion.len()];
        for (m, b) in motion.iter_mut().zip(row) {
            *m += b.tr_mul(df);
        }
    }
    fn block(&self, l: usize, k: usize) -> Matrix3<f64> {
        self.0[l * self.1 + k]
    }
}

/// A general (not symmetric) matrix of n x n blocks stored by columns: block (l, k) at
/// `k * n + l`, so that a column is read in one run.
pub(crate) struct Columns<'a>(pub(crate) &'a [Matrix3<f64>], pub(crate) usize);

impl Blocks for Columns<'_> {
    fn diagonal(&self, k: usize) -> Matrix3<f64> {
        self.0[k * self.1 + k]
    }
    fn add_column(&self, k: usize, df: &Point, first: usize, motion: &mut [Point]) {
        let col = &self.0[k * self.1 + first..k * self.1 + first + motion.len()];
        for (m, b) in motion.iter_mut().zip(col) {
            *m += b * df;
        }
    }
    fn block(&self, l: usize, k: usize) -> Matrix3<f64> {
        self.0[k * self.1 + l]
    }
}

/// [`solve`] on a compliance matrix that need not be symmetric, given by columns
/// (block (l, k), the response of constraint l to a force on constraint k, at
/// `k * n + l`): the mixed position and velocity rows of the reduced path
/// ([`crate::contact::velocity`]). With `depth` 0 the plain sweeps (the reference).
pub fn solve_columns(
    cs: &[Constraint],
    h_columns: &[Matrix3<f64>],
    dt: f64,
    depth: usize,
    settings: &ContactSettings,
) -> Solution {
    let split = cs.len() >= settings.split_sweep_nodes && crate::fem::assembly::threads() >= 2;
    solve_with(cs, &Columns(h_columns, cs.len()), dt, depth, split, settings)
}

/// Node `k`'s new force and state in a sweep, from its relative motion `motion` (m) and
/// its force so far `f_old` (N).
///
/// With `update` [`NodeUpdate::Descent`] and mu taken at the iterate's speed, a sliding
/// node's mu is the root its own equation reaches by descent from its force so far
/// ([`descent_mu`]), and a node that was sliding (`was_sliding`) stays on its sliding
/// branch inside the static cone until that branch reaches mu_s.
fn node_update(
    c: &Constraint,
    hkk: &Matrix3<f64>,
    motion: Point,
    f_old: Point,
    dt: f64,
    update: NodeUpdate,
    was_sliding: bool,
) -> Option<(Point, State)> {
    let descent = update == NodeUpdate::Descent && c.end_velocity.is_none();
    let nrm = c.normal;
    let cc = c.compliance;
    // the node's own block, its springs (penalty) included
    let hb = hkk + Matrix3::identity() * cc;
    let hinv = hb.try_inverse()?;
    // the motion with the node's own springs stretched by its force
    let d = motion + f_old * cc;
    // the force that closes the gap and stops the tangential motion exactly
    let trial = f_old - hinv * d;
    let tn = trial.dot(&nrm);
    let tt = trial - nrm * tn;
    if tn <= 0.0 {
        return Some((Point::zeros(), State::Separated));
    }
    let slide = || {
        let m = motion - c.stretch;
        (m - nrm * m.dot(&nrm)).norm() / dt
    };
    let mut friction = rule(c.law.as_ref(), tt.norm(), tn, slide);
    if let (true, true, Friction::Stick, Some(law)) = (descent, was_sliding, friction, c.law.as_ref()) {
        // a sliding node inside the static cone: its sliding branch decides below
        friction = Friction::Slip { mu: law.static_mu() };
    }
    Some(match friction {
        Friction::Stick => (trial, State::Stick),
        Friction::Slip { mu } => {
            // sliding: the normal force from the normal row with the friction force
            // held, then mu(v) f_n along the tangential force that would stop the
            // sliding (the tangential block taken as isotropic)
            let fn_old = f_old.dot(&nrm);
            let h_nn = nrm.dot(&(hb * nrm));
            let fn_ = (fn_old - d.dot(&nrm) / h_nn).max(0.0);
            let d1 = d + hb * (nrm * (fn_ - fn_old));
            let d1t = d1 - nrm * d1.dot(&nrm);
            let h_tt = 0.5 * (hb.trace() - h_nn);
            let ft_old = f_old - nrm * fn_old;
            let ft_trial = if h_tt > 0.0 { ft_old - d1t / h_tt } else { ft_old };
            let mu = match (c.end_velocity, c.law.as_ref()) {
                (Some(end), Some(law)) if fn_ > 0.0 && ft_trial.norm() > 0.0 => {
                    // mu at the end-of-step speed that the new force gives the node (its
                    // own block of H: exact for this update), a scalar fixed point
                    let dir = ft_trial / ft_trial.norm();
                    end_mu(law, |mu| {
                        let f = nrm * fn_ + dir * (mu * fn_);
                        let v = (motion + hkk * (f - f_old) - c.stretch) * end.rate + end.offset;
                        (v - nrm * v.dot(&nrm)).norm()
                    })
                }
                (None, Some(law)) if descent && fn_ > 0.0 && ft_trial.norm() > 0.0 => {
                    // the root reached by descent from the node's own mu so far, its
                    // sliding speed that of its motion with the new force
                    let dir = ft_trial / ft_trial.norm();
                    let speed = |mu: f64| {
                        let f = nrm * fn_ + dir * (mu * fn_);
                        let v = (motion + hkk * (f - f_old) - c.stretch) / dt;
                        (v - nrm * v.dot(&nrm)).norm()
                    };
                    let from = if fn_old > 0.0 { ft_old.norm() / fn_old } else { f64::INFINITY };
                    let mu = descent_mu(law, speed, from);
                    if mu >= law.range().1 * (1.0 - 1e-12) && tt.norm() <= law.static_mu() * tn {
                        // the sliding branch ends at zero speed: the node sticks
                        return Some((trial, State::Stick));
                    }
                    mu
                }
                _ => mu,
            };
            if fn_ > 0.0 && ft_trial.norm() > 0.0 {
                (nrm * fn_ + ft_trial * (mu * fn_ / ft_trial.norm()), State::Slip)
            } else if fn_ > 0.0 {
                (nrm * fn_, State::Slip)
            } else {
                (Point::zeros(), State::Separated)
            }
        }
        Friction::Frictionless => {
            let h_nn = nrm.dot(&(hb * nrm));
            let fn_ = (f_old.dot(&nrm) - d.dot(&nrm) / h_nn).max(0.0);
            (nrm * fn_, if fn_ > 0.0 { State::Slip } else { State::Separated })
        }
    })
}

/// The root of g(mu) = mu - law.mu(speed(mu)) (speed(mu) in m/s, falling as mu rises)
/// that descent on the node's own equation reaches from `from` (clipped to the law's
/// range): g < 0 says the node slides too little for its mu and raises mu, g > 0 lowers
/// it, so the root is the first sign change met going down from `from` while g > 0, or
/// up while g < 0 (a root where g rises with mu: a stable one), found on a scan of 64
/// intervals and refined by bisection; the range's end if there is none (g(mu_d) <= 0 <=
/// g(mu_s) always).
fn descent_mu(law: &StepLaw, speed: impl Fn(f64) -> f64, from: f64) -> f64 {
    const SCAN: usize = 64;
    let (lo, hi) = law.range();
    let g = |mu: f64| mu - law.mu(speed(mu));
    let start = from.clamp(lo, hi);
    let g0 = g(start);
    if g0 == 0.0 || hi <= lo {
        return start;
    }
    let (end, down) = if g0 > 0.0 { (lo, true) } else { (hi, false) };
    let (mut a, mut ga) = (start, g0);
    for i in 1..=SCAN {
        let b = start + (end - start) * i as f64 / SCAN as f64;
        let gb = g(b);
        if (down && gb <= 0.0) || (!down && gb >= 0.0) {
            let (mut x, mut y, mut gx) = (a, b, ga);
            for _ in 0..60 {
                let m = 0.5 * (x + y);
                let gm = g(m);
                if (gm > 0.0) == (gx > 0.0) {
                    (x, gx) = (m, gm);
                } else {
                    y = m;
                }
            }
            return 0.5 * (x + y);
        }
        (a, ga) = (b, gb);
    }
    end
}

/// The root of mu = law.mu(speed(mu)) between the law's smallest and largest coefficient
/// (there g(mu) = mu - law.mu(speed(mu)) changes sign, speed(mu) in m/s), by the Illinois
/// variant of regula falsi, to 1e-14 of mu.
fn end_mu(law: &StepLaw, speed: impl Fn(f64) -> f64) -> f64 {
    let (mut lo, mut hi) = law.range();
    let g = |mu: f64| mu - law.mu(speed(mu));
    let (mut g_lo, mut g_hi) = (g(lo), g(hi));
    if g_lo >= 0.0 {
        return lo;
    }
    if g_hi <= 0.0 {
        return hi;
    }
    let mut side = 0;
    for _ in 0..100 {
        let mu = (lo * g_hi - hi * g_lo) / (g_hi - g_lo);
        let gm = g(mu);
        if gm == 0.0 || hi - lo <= 1e-14 * hi {
            return mu;
        }
        if gm < 0.0 {
            (lo, g_lo) = (mu, gm);
            if side == -1 {
                g_hi *= 0.5;
            }
            side = -1;
        } else {
            (hi, g_hi) = (mu, gm);
            if side == 1 {
                g_lo *= 0.5;
            }
            side = 1;
        }
        if gm.abs() <= 1e-14 * mu {
            return mu;
        }
    }
    0.5 * (lo + hi)
}

/// The impulse on the sticking nodes `stuck` (their numbers among the n constraints of
/// H) that moves their relative motions by `target` (m): H_SS p = target by conjugate
/// gradients, preconditioned with the nodes' own blocks, until no node's residual
/// exceeds [`ContactSettings::compliance_tolerance`] (at most
/// [`ContactSettings::compliance_max_sweeps`] iterations). Nodes whose own block is
/// singular (they cannot move) take no impulse. Returns p (N), the iterations and the
/// largest residual (m).
pub fn stuck_impulse(
    h: &[Matrix3<f64>],
    n: usize,
    stuck: &[usize],
    target: &[Point],
    settings: &ContactSettings,
) -> (Vec<Point>, usize, f64) {
    let m = stuck.len();
    let inv: Vec<Option<Matrix3<f64>>> = stuck.iter().map(|&k| h[k * n + k].try_inverse()).collect();
    let live = |i: usize| inv[i].is_some();
    let times = |x: &[Point]| -> Vec<Point> {
        (0..m)
            .map(|i| {
                if !live(i) {
                    return Point::zeros();
                }
                let row = &h[stuck[i] * n..stuck[i] * n + n];
                (0..m).filter(|&j| live(j)).map(|j| row[stuck[j]] * x[j]).sum()
            })
            .collect()
    };
    let dot = |a: &[Point], b: &[Point]| a.iter().zip(b).map(|(x, y)| x.dot(y)).sum::<f64>();
    let precondition =
        |r: &[Point]| -> Vec<Point> { r.iter().zip(&inv).map(|(r, i)| i.map_or(Point::zeros(), |i| i * r)).collect() };
    let mut x = vec![Point::zeros(); m];
    let mut r: Vec<Point> = (0..m).map(|i| if live(i) { target[i] } else { Point::zeros() }).collect();
    let worst = |r: &[Point]| r.iter().map(|v| v.amax()).fold(0.0, f64::max);
    let mut z = precondition(&r);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let mut iterations = 0;
    while worst(&r) > settings.compliance_tolerance && iterations < settings.compliance_max_sweeps {
        iterations += 1;
        let hp = times(&p);
        let php = dot(&p, &hp);
        if php <= 0.0 {
            break;
        }
        let step = rz / php;
        for i in 0..m {
            x[i] += p[i] * step;
            r[i] -= hp[i] * step;
        }
        z = precondition(&r);
        let rz_new = dot(&r, &z);
        let b = rz_new / rz;
        rz = rz_new;
        for i in 0..m {
            p[i] = z[i] + p[i] * b;
        }
    }
    let residual = worst(&r);
    (x, iterations, residual)
}

/// The nodes `first..first + motion.len()` of a sweep (their motions, forces and states),
/// the column updates of the other nodes taken from `other` as they come; each node of
/// this part publishes its force change to `mine`. Returns the part's largest change of
/// a relative motion (m) and whether one of its nodes changed state.
#[allow(clippy::too_many_arguments)]
fn sweep_part(
    cs: &[Constraint],
    h: &impl Blocks,
    dt: f64,
    first: usize,
    motion: &mut [Point],
    force: &mut [Point],
    states: &mut [State],
    update: NodeUpdate,
    hand_over: Option<(&HandOver, &HandOver)>,
) -> (f64, bool) {
    let mut worst = 0.0f64;
    let mut changed = false;
    let own = first..first + motion.len();
    for k in 0..cs.len() {
        let df = if own.contains(&k) {
            let i = k - first;
            let hkk = h.diagonal(k);
            let (f_new, state) = node_update(&cs[k], &hkk, motion[i], force[i], dt, update, states[i] == State::Slip)
                .unwrap_or((force[i], states[i]));
            let df = f_new - force[i];
            if df != Point::zeros() {
                worst = worst.max((hkk * df).norm());
            }
            force[i] = f_new;
            changed |= states[i] != state;
            states[i] = state;
            if let Some((mine, _)) = hand_over {
                mine.publish(k, df);
            }
            df
        } else {
            hand_over.expect("a part of the nodes has a hand-over").1.take(k)
        };
        if df != Point::zeros() {
            h.add_column(k, &df, first, motion);
        }
    }
    (worst, changed)
}

/// One part's force changes in a sweep, handed to the thread of the other part: the
/// changes' bits and how many nodes have published theirs.
struct HandOver {
    published: AtomicUsize,
    changes: Vec<[AtomicU64; 3]>,
}

impl HandOver {
    fn new(n: usize) -> HandOver {
        HandOver { published: AtomicUsize::new(0), changes: (0..n).map(|_| Default::default()).collect() }
    }
    fn publish(&self, k: usize, df: Point) {
        for (c, v) in self.changes[k].iter().zip(df.iter()) {
            c.store(v.to_bits(), Ordering::Relaxed);
        }
        self.published.store(k + 1, Ordering::Release);
    }
    /// Node k's change, once the other part's thread has published it.
    fn take(&self, k: usize) -> Point {
        let mut spins = 0u32;
        while self.published.load(Ordering::Acquire) <= k {
            spins += 1;
            if spins < 1000 {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
        let [x, y, z] = &self.changes[k];
        Point::new(
            f64::from_bits(x.load(Ordering::Relaxed)),
            f64::from_bits(y.load(Ordering::Relaxed)),
            f64::from_bits(z.load(Ordering::Relaxed)),
        )
    }
}

/// One block Gauss-Seidel sweep over the nodes: returns the largest change of a node's
/// relative motion (m) and whether any node changed state; with `split`, on two
/// threads, to the same bits.
#[allow(clippy::too_many_arguments)]
fn sweep(
    cs: &[Constraint],
    h: &impl Blocks,
    dt: f64,
    motion: &mut [Point],
    force: &mut [Point],
    states: &mut [State],
    split: bool,
    update: NodeUpdate,
) -> (f64, bool) {
    let n = cs.len();
    if !split || n < 2 {
        return sweep_part(cs, h, dt, 0, motion, force, states, update, None);
    }
    let half = n / 2;
    let (first, second) = (HandOver::new(n), HandOver::new(n));
    let (m0, m1) = motion.split_at_mut(half);
    let (f0, f1) = force.split_at_mut(half);
    let (s0, s1) = states.split_at_mut(half);
    let (a, b) = std::thread::scope(|s| {
        let (fh, sh) = (&first, &second);
        let other = s.spawn(move || sweep_part(cs, h, dt, half, m1, f1, s1, update, Some((sh, fh))));
        let mine = sweep_part(cs, h, dt, 0, m0, f0, s0, update, Some((fh, sh)));
        (mine, other.join().expect("the sweep's second thread"))
    });
    (a.0.max(b.0), a.1 || b.1)
}

/// The reference path: plain block Gauss-Seidel sweeps, no mixing.
pub fn solve_reference(cs: &[Constraint], h: &[Matrix3<f64>], dt: f64, settings: &ContactSettings) -> Solution {
    solve_with(cs, &Full(h, cs.len()), dt, 0, false, settings)
}

/// One sweep's input and output: forces (N) and the relative motions they give (m),
/// flattened.
struct Iterate {
    force_in: Vec<f64>,
    force_out: Vec<f64>,
    motion_out: Vec<f64>,
}

fn flatten(v: &[Point]) -> Vec<f64> {
    v.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
}

fn solve_with(
    cs: &[Constraint],
    h: &impl Blocks,
    dt: f64,
    depth: usize,
    split: bool,
    settings: &ContactSettings,
) -> Solution {
    let n = cs.len();
    // descent takes no Anderson mixing: a mixed iterate need not descend
    let update = settings.node_update;
    let depth = if update == NodeUpdate::Descent { 0 } else { depth };
    let mut motion: Vec<Point> = cs.iter().map(|c| c.free_motion).collect();
    let mut force: Vec<Point> = cs.iter().map(|c| c.applied).collect();
    let mut states = vec![State::Separated; n];
    let mut sweeps = 0;
    let mut worst = 0.0;
    let mut history: std::collections::VecDeque<Iterate> = std::collections::VecDeque::new();
    let mut last_residual = f64::INFINITY;
    while sweeps < settings.compliance_max_sweeps && n > 0 {
        sweeps += 1;
        let force_in = if depth > 0 { flatten(&force) } else { Vec::new() };
        let changed;
        (worst, changed) = sweep(cs, h, dt, &mut motion, &mut force, &mut states, split, update);
        if worst <= settings.compliance_tolerance {
            break;
        }
        if depth == 0 {
            continue;
        }
        let it = Iterate { force_in, force_out: flatten(&force), motion_out: flatten(&motion) };
        let residual = it.force_out.iter().zip(&it.force_in).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
        if changed || residual > last_residual {
            history.clear();
        }
        last_residual = residual;
        history.push_back(it);
        if history.len() > depth + 1 {
            history.pop_front();
        }
        if history.len() < 2 {
            continue;
        }
        // gamma minimising |r_k - dR gamma|, dR the differences of successive residuals
        let r: Vec<Vec<f64>> =
            history.iter().map(|i| i.force_out.iter().zip(&i.force_in).map(|(a, b)| a - b).collect()).collect();
        let k = history.len() - 1;
        let d: Vec<Vec<f64>> = (0..k).map(|j| r[j + 1].iter().zip(&r[j]).map(|(a, b)| a - b).collect()).collect();
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let mut a = nalgebra::DMatrix::<f64>::zeros(k, k);
        let mut b = nalgebra::DVector::<f64>::zeros(k);
        for i in 0..k {
            for j in 0..k {
                a[(i, j)] = dot(&d[i], &d[j]);
            }
            b[i] = dot(&d[i], &r[k]);
        }
        let scale = (0..k).map(|i| a[(i, i)]).fold(0.0, f64::max);
        for i in 0..k {
            a[(i, i)] += 1e-12 * scale;
        }
        let Some(gamma) = a.cholesky().map(|c| c.solve(&b)) else {
            history.clear();
            continue;
        };
        // the mixed forces, and their motions (affine in the forces, so mixed alike)
        let last = &history[k];
        let mut f = last.force_out.clone();
        let mut m = last.motion_out.clone();
        for j in 0..k {
            let (p, q) = (&history[j], &history[j + 1]);
            for i in 0..3 * n {
                f[i] -= gamma[j] * (q.force_out[i] - p.force_out[i]);
                m[i] -= gamma[j] * (q.motion_out[i] - p.motion_out[i]);
            }
        }
        for i in 0..n {
            force[i] = Point::new(f[3 * i], f[3 * i + 1], f[3 * i + 2]);
            motion[i] = Point::new(m[3 * i], m[3 * i + 1], m[3 * i + 2]);
        }
    }
    solution(cs, force, &motion, &states, dt, sweeps, worst)
}

/// The solution of forces `force` (N) with their relative motions `motion` (m, the
/// springs' stretch left out) and the nodes' states, after `sweeps` sweeps (or passes)
/// with a last change of `residual` (m).
pub(crate) fn solution(
    cs: &[Constraint],
    force: Vec<Point>,
    motion: &[Point],
    states: &[State],
    dt: f64,
    sweeps: usize,
    residual: f64,
) -> Solution {
    let n = cs.len();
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
    Solution { forces: force, states, sweeps, residual, motions: motion.to_vec() }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::friction::FrictionLaw;

    #[test]
    fn columns_read_in_blocks_sum_as_one_at_a_time_to_the_bit() {
        // columns of unequal lengths (rows past a column's end take nothing from it), in
        // blocks of eight and a part block, on windows of rows starting anywhere
        let lens = [50, 61, 61, 40, 61, 3, 61, 61, 61, 0, 61, 59, 61, 61, 61, 61, 61, 61, 20];
        let cols: Vec<Vec<f64>> = lens
            .iter()
            .enumerate()
            .map(|(j, &l)| (0..l).map(|i| ((i * 7 + j * 13) as f64 * 0.37).sin() * 1e-7).collect())
            .collect();
        let f: Vec<f64> = (0..lens.len()).map(|j| 1e3 * ((j as f64) * 1.3).cos()).collect();
        for (lo, len) in [(0, 61), (0, 70), (5, 30), (45, 25), (60, 1), (61, 4), (0, 0)] {
            let start: Vec<f64> = (0..len).map(|i| (i as f64) * 1e-9).collect();
            let mut plain = start.clone();
            for (c, &fj) in cols.iter().zip(&f) {
                for (i, r) in plain.iter_mut().enumerate() {
                    if let Some(x) = c.get(lo + i) {
                        *r += fj * x;
                    }
                }
            }
            let mut got = start;
            let pairs: Vec<(&[f64], f64)> = cols.iter().map(Vec::as_slice).zip(f.iter().copied()).collect();
            add_scaled_columns(&mut got, lo, &pairs);
            assert!(got.iter().zip(&plain).all(|(a, b)| a.to_bits() == b.to_bits()), "rows {lo}..{}", lo + len);
        }
    }

    #[test]
    fn the_response_to_entry_forces_is_the_plain_sum_to_the_bit() {
        // 700 rows, 300 entries: large enough to be split over the threads
        let (n, used) = (700, 300);
        let rows: Vec<usize> = (0..n).collect();
        let mut c = Compliance::new(&rows, n);
        let value = |r: usize, d: usize| ((r * 31 + d * 17) % 101) as f64 * 1e-9 / (1.0 + (r as f64 - d as f64).abs());
        let mut solve = |batch: &[SparseVector]| -> Vec<Vec<f64>> {
            batch.iter().map(|b| (0..n).map(|r| b.iter().map(|&(d, w)| w * value(r, d)).sum()).collect()).collect()
        };
        c.ensure(0..used, &mut solve);
        let forces: Vec<(usize, f64)> = (0..used).map(|d| (d, 100.0 * ((d as f64) * 0.7).sin())).collect();
        let mut plain = vec![0.0; n + 5];
        for &(id, f) in &forces {
            for (r, x) in plain.iter_mut().zip(c.column(id).unwrap()) {
                *r += f * x;
            }
        }
        let got = c.response(&forces, n + 5);
        assert!(got.iter().zip(&plain).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(got[n..].iter().all(|&x| x == 0.0), "rows past the columns stay zero");
        // a short product on one thread gives the same bits as its part of the long one
        let short = c.response(&forces[..3], 10);
        let mut by_hand = vec![0.0; 10];
        for &(id, f) in &forces[..3] {
            for (r, x) in by_hand.iter_mut().zip(c.column(id).unwrap()) {
                *r += f * x;
            }
        }
        assert_eq!(short, by_hand);
    }

    /// A pad-like friction problem: a 12 x 12 grid of nodes 4 mm apart whose compliance
    /// is a smooth (exponential) kernel, as an elastic body's is, pressed into contact
    /// (free motion: 1 um penetration, a tilt that lifts one edge) and dragged
    /// tangentially by a motion that grows across the grid, so that part of it sticks,
    /// part slips and an edge separates.
    fn pad() -> (Vec<Constraint>, Vec<Matrix3<f64>>) {
        let side = 12;
        let xs: Vec<(f64, f64)> =
            (0..side * side).map(|i| (0.004 * (i % side) as f64, 0.004 * (i / side) as f64)).collect();
        let n = xs.len();
        let law = FrictionLaw::Exponential { static_coefficient: 0.45, dynamic_coefficient: 0.35, decay: 20.0 };
        let law = StepLaw::from(law);
        let cs: Vec<Constraint> = xs
            .iter()
            .map(|&(x, _)| Constraint {
                terms: Vec::new(),
                normal: Point::z(),
                free_motion: Point::new(2e-7 * x / 0.044, 0.5e-7, -1e-6 + 3e-5 * x),
                applied: Point::new(0.0, 0.0, 1.0),
                law: Some(law),
                compliance: 0.0,
                stretch: Point::zeros(),
                end_velocity: None,
            })
            .collect();
        let mut h = vec![Matrix3::zeros(); n * n];
        for k in 0..n {
            for l in 0..n {
                let r = ((xs[k].0 - xs[l].0).powi(2) + (xs[k].1 - xs[l].1).powi(2)).sqrt();
                let w = 1e-8 * (-r / 0.02).exp();
                // normal and tangential compliances coupled a little, symmetric
                h[k * n + l] = Matrix3::new(w, 0.0, 0.1 * w, 0.0, w, 0.0, 0.1 * w, 0.0, 1.5 * w);
            }
        }
        (cs, h)
    }

    #[test]
    fn descent_reaches_the_stable_root_on_its_own_side() {
        // g(mu) = mu - mu(v(mu)) with v = 2 (0.31 - mu) m/s: two sliding roots, near
        // 0.2965 (stable: g rises through it) and 0.3015 (unstable), and g < 0 above the
        // second up to mu_s, where the node stops
        let law = StepLaw::from(crate::contact::friction::PAPERS_LAW);
        let speed = |mu: f64| 2.0 * (0.31 - mu).max(0.0);
        let g = |mu: f64| mu - law.mu(speed(mu));
        let low = descent_mu(&law, speed, 0.300);
        assert!(g(low).abs() < 1e-12 && (low - 0.29646).abs() < 1e-4, "{low}");
        assert!(g(low - 1e-6) < 0.0 && g(low + 1e-6) > 0.0, "a stable root");
        // no root between the start and the one reached: g keeps its sign there
        assert!((0..=100).all(|i| g(low + (0.300 - low) * (i as f64 + 0.5) / 101.0) > 0.0));
        // from above the unstable root the node's equation climbs to mu_s; from below the
        // stable one it comes up to it; from mu_d too
        let high = descent_mu(&law, speed, 0.305);
        assert!((high - 0.3283).abs() < 1e-9, "{high}");
        for from in [0.2925, 0.294, f64::NEG_INFINITY] {
            let mu = descent_mu(&law, speed, from);
            assert!((mu - low).abs() < 1e-9, "from {from}: {mu}");
        }
        // a monotone equation has one root, reached from either side
        let gentle = |mu: f64| 0.1 * (0.31 - mu).max(0.0);
        let a = descent_mu(&law, gentle, 0.2925);
        let b = descent_mu(&law, gentle, 0.3283);
        assert!((a - b).abs() < 1e-12 && (a - law.mu(gentle(a))).abs() < 1e-12, "{a} {b}");
    }

    #[test]
    fn sweeps_on_two_threads_give_the_same_bits_as_on_one() {
        let (cs, h) = pad();
        let dt = 5e-5;
        let full = Full(&h, cs.len());
        // sweep by sweep from the same start, with the state changes of the first sweeps
        let start = || -> (Vec<Point>, Vec<Point>, Vec<State>) {
            (
                cs.iter().map(|c| c.free_motion).collect(),
                cs.iter().map(|c| c.applied).collect(),
                vec![State::Separated; cs.len()],
            )
        };
        let (mut m1, mut f1, mut s1) = start();
        let (mut m2, mut f2, mut s2) = start();
        for sweep_no in 0..20 {
            let one = sweep(&cs, &full, dt, &mut m1, &mut f1, &mut s1, false, NodeUpdate::Iterate);
            let two = sweep(&cs, &full, dt, &mut m2, &mut f2, &mut s2, true, NodeUpdate::Iterate);
            assert_eq!(one, two, "sweep {sweep_no}");
            assert!(m1 == m2 && f1 == f2 && s1 == s2, "sweep {sweep_no}");
        }
        // and the whole mixed solve
        let settings = ContactSettings::default();
        let a = solve_with(&cs, &full, dt, settings.anderson_depth, false, &settings);
        let b = solve_with(&cs, &full, dt, settings.anderson_depth, true, &settings);
        assert_eq!((a.sweeps, a.residual), (b.sweeps, b.residual));
        assert_eq!(a.forces, b.forces);
        for (x, y) in a.states.iter().zip(&b.states) {
            assert_eq!(
                (x.state, x.normal_force, x.friction_force, x.slip_speed),
                (y.state, y.normal_force, y.friction_force, y.slip_speed)
            );
        }
    }

    /// The relative motions (m) that the forces of `sol` give the constraints on H.
    fn motions(cs: &[Constraint], h: &[Matrix3<f64>], sol: &Solution) -> Vec<Point> {
        let n = cs.len();
        (0..n)
            .map(|k| cs[k].free_motion + (0..n).map(|l| h[k * n + l] * (sol.forces[l] - cs[l].applied)).sum::<Point>())
            .collect()
    }

    #[test]
    fn mu_at_the_end_velocity_slides_each_node_with_the_coefficient_of_its_end_speed() {
        let (mut cs, h) = pad();
        let dt = 5e-5;
        // HHT-alpha -1/3: v1 = 1.875 d / dt - 0.875 v0 (+ a small acceleration part),
        // the nodes sliding at 3 mm/s along x at the start of the step
        let (ga, be) = (0.5 + 1.0 / 3.0, 0.25 * (4.0f64 / 3.0).powi(2));
        let offset = Point::new((1.0 - ga / be) * 3e-3, 0.0, 0.0);
        let end = EndVelocity { rate: ga / (be * dt), offset };
        let settings = ContactSettings::default();
        let mean = solve(&cs, &h, dt, &settings);
        cs.iter_mut().for_each(|c| c.end_velocity = Some(end));
        let at_end = solve(&cs, &h, dt, &settings);
        let law = cs[0].law.expect("a friction law");
        let speed = |m: Point| (m - Point::z() * m.z).norm();
        let ratio = |sol: &Solution, k: usize| sol.states[k].friction_force.norm() / sol.states[k].normal_force;
        let mut worst = [0.0f64; 2];
        let mut apart: f64 = 0.0;
        let mut slipping = 0;
        for (sol, switched) in [(&mean, false), (&at_end, true)] {
            assert!(sol.residual <= settings.compliance_tolerance, "{}", sol.residual);
            let m = motions(&cs, &h, sol);
            for k in (0..cs.len()).filter(|&k| sol.states[k].state == State::Slip) {
                let (v_mean, v_end) = (speed(m[k]) / dt, speed(m[k] * end.rate + end.offset));
                let (own, other) = if switched { (v_end, v_mean) } else { (v_mean, v_end) };
                worst[switched as usize] = worst[switched as usize].max((ratio(sol, k) - law.mu(own)).abs());
                apart = apart.max((ratio(sol, k) - law.mu(other)).abs());
                slipping += switched as usize;
            }
        }
        println!("{slipping} nodes slip; |mu - mu(v)| {worst:?} at its own speed, {apart:.2e} at the other");
        assert!(slipping > 0, "no node slips");
        // the sweeps stop on 1e-12 m of 1e-7 m motions: the coefficients to about 1e-5
        assert!(worst[0] < 1e-5 && worst[1] < 1e-5, "{worst:?}");
        assert!(apart > 1e-3, "the end speed changes no coefficient: {apart}");
    }

    #[test]
    fn the_stuck_nodes_impulse_moves_them_by_the_target_on_h() {
        let (cs, h) = pad();
        let n = cs.len();
        let stuck: Vec<usize> = (0..n).step_by(3).collect();
        let target: Vec<Point> = stuck.iter().map(|&k| Point::new(1e-7, -2e-8 * k as f64 / n as f64, 3e-8)).collect();
        let settings = ContactSettings::default();
        let (p, iterations, residual) = stuck_impulse(&h, n, &stuck, &target, &settings);
        let worst = stuck
            .iter()
            .zip(&target)
            .map(|(&k, t)| ((0..stuck.len()).map(|j| h[k * n + stuck[j]] * p[j]).sum::<Point>() - t).amax())
            .fold(0.0, f64::max);
        println!("{iterations} iterations, residual {residual:.2e} m, checked {worst:.2e} m");
        assert!(residual <= settings.compliance_tolerance && worst <= 2.0 * settings.compliance_tolerance, "{worst}");
    }

    #[test]
    fn anderson_mixing_reaches_the_plain_sweeps_solution_in_fewer_sweeps() {
        let (cs, h) = pad();
        let dt = 5e-5;
        let settings = ContactSettings::default();
        let plain = solve_reference(&cs, &h, dt, &settings);
        let fast = solve(&cs, &h, dt, &settings);
        let tol = settings.compliance_tolerance;
        assert!(plain.residual <= tol && fast.residual <= tol, "{} {}", plain.residual, fast.residual);
        let count = |s: &Solution, st: State| s.states.iter().filter(|c| c.state == st).count();
        for st in [State::Stick, State::Slip, State::Separated] {
            assert!(count(&plain, st) > 0, "the problem has no {st:?} node");
        }
        let total: f64 = plain.forces.iter().map(|f| f.norm()).sum();
        let diff: f64 = plain.forces.iter().zip(&fast.forces).map(|(a, b)| (a - b).norm()).sum();
        // both stop once a sweep changes no motion by more than the tolerance (1e-6 of this
        // problem's motions), on a kernel whose condition makes that 1e-4 of the forces
        assert!(diff <= 1e-3 * total, "forces differ by {diff} N of {total} N");
        for (a, b) in plain.states.iter().zip(&fast.states) {
            assert_eq!(a.state, b.state);
        }
        println!("plain {} sweeps, mixed {} sweeps", plain.sweeps, fast.sweeps);
        assert!(fast.sweeps < plain.sweeps, "mixing took {} sweeps, plain {}", fast.sweeps, plain.sweeps);
    }
    /// The semismooth Newton method of [`super::super::newton`] on the pad's problem
    /// (nodes sticking, sliding and separated): the plain sweeps' solution, the same
    /// states, in a handful of iterations and a fraction of the sweeps' passes; from its
    /// own solution it stops at once. With penalty springs on the nodes and a drag fast
    /// enough to slide every node down the exponential law (mu(v) falling), likewise.
    #[test]
    fn the_semismooth_newton_method_reaches_the_sweeps_solution_in_few_passes() {
        use crate::contact::newton::{solve_newton, Newton};
        let dt = 5e-5;
        let settings = ContactSettings::default();
        let (pad_cs, h) = pad();
        let (mut sliding, _) = pad();
        for c in sliding.iter_mut() {
            c.free_motion.x *= 200.0;
            c.compliance = 2e-9;
        }
        for (name, cs) in [("pad", pad_cs), ("sliding pad with springs", sliding)] {
            let plain = solve_reference(&cs, &h, dt, &settings);
            let Newton::Converged(newton, passes) =
                solve_newton(&cs, &Columns(&h, cs.len()), dt, &settings, &mut Default::default())
            else {
                panic!("{name}: Newton did not converge")
            };
            let total: f64 = plain.forces.iter().map(|f| f.norm()).sum();
            let diff: f64 = plain.forces.iter().zip(&newton.forces).map(|(a, b)| (a - b).norm()).sum();
            let count = |s: &Solution, st: State| s.states.iter().filter(|c| c.state == st).count();
            println!(
                "{name}: plain sweeps {}, Newton {} iterations, {passes:.2} passes; stick/slip/open {}/{}/{}; forces differ by {:.2e} of their sum",
                plain.sweeps,
                newton.sweeps,
                count(&newton, State::Stick),
                count(&newton, State::Slip),
                count(&newton, State::Separated),
                diff / total
            );
            assert!(diff <= 1e-3 * total, "{name}: forces differ by {diff} N of {total} N");
            for (a, b) in plain.states.iter().zip(&newton.states) {
                assert_eq!(a.state, b.state, "{name}");
            }
            assert!(newton.sweeps <= 20, "{name}: {} iterations", newton.sweeps);
            assert!(passes < plain.sweeps as f64 / 5.0, "{name}: {passes} passes, sweeps {}", plain.sweeps);
            // from its own solution: no iteration
            let n = cs.len();
            let warm: Vec<Constraint> = (0..n)
                .map(|k| {
                    let c = &cs[k];
                    let mut d = c.free_motion;
                    for l in 0..n {
                        d += h[k * n + l] * (newton.forces[l] - cs[l].applied);
                    }
                    Constraint { free_motion: d, applied: newton.forces[k], terms: Vec::new(), ..*c }
                })
                .collect();
            let Newton::Converged(again, p2) =
                solve_newton(&warm, &Columns(&h, cs.len()), dt, &settings, &mut Default::default())
            else {
                panic!("{name}: no convergence from the solution")
            };
            assert_eq!((again.sweeps, p2), (0, 0.0), "{name}");
        }
    }
}
