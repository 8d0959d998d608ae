//! A semismooth Newton method for a step's friction problem on the contact compliance
//! matrix (issue 18, point 4), in the Alart-Curnier form (Alart and Curnier 1991; as
//! Acary, Brémond and Huber 2018 compare it on FCLIB, and Hüeber, Stadler and Wohlmuth
//! 2008 as a primal-dual active set), with the velocity-dependent coefficient of
//! [`super::friction`]. With d_k = d0_k + sum_l H_kl (lambda_l - lambda0_l) + c_k lambda_k
//! node k's relative motion (m; H by blocks, c its penalty springs' compliance) and
//! rho_k = 1 / (n^T (H_kk + c_k) n), each node's equations are
//!
//! - separated (lambda_N - rho d_N <= 0): lambda_k = 0;
//! - in contact: d_N = 0, and along the face, with sigma_T = lambda_T - rho d_T,
//!   sticking (|sigma_T| <= mu_s lambda_N): d_T = 0, or sliding:
//!   lambda_T = mu(s) lambda_N sigma_T / |sigma_T|, s the sliding speed |d_T| / dt (the
//!   springs' share left out) as the Gauss-Seidel node update takes it.
//!
//! Each iteration classifies the nodes on the current iterate, sets the separated ones'
//! forces to zero, and takes a Newton step on the others' equations (the sliding rows
//! linearised in lambda_N, the direction and mu(s), which weakens with speed), damped
//! while it does not reduce the largest residual. It stops when no residual (in metres:
//! motions, and forces times 1 / rho) exceeds the sweeps' tolerance: each class is read
//! off the iterate, so that is a solution. A pass over the matrix is counted as the blocks read, over n^2:
//! the motions' update reads the columns of the nodes whose force changed, the Jacobian
//! the blocks among the nodes in contact, and each solve with its factor as many values
//! as the factor holds. The block Gauss-Seidel sweeps of
//! [`super::compliance`] stay the fallback (no convergence in
//! [`MAX_ITERATIONS`], a singular Jacobian) and the reference it is tested against.

use super::compliance::{solution, Blocks, Columns, Constraint, Solution};
use super::settings::ContactSettings;
use super::State;
use crate::mesh::Point;
use faer::linalg::solvers::Solve;
use nalgebra::{Matrix3, Vector3};

/// Newton iterations before the fallback takes over.
pub const MAX_ITERATIONS: usize = 30;

/// A chord step (on a kept factor) must shrink the residuals' sum of squares by this
/// factor, or the next iteration factors the Jacobian anew: a kept factor converges only
/// linearly, and each iteration reads the matrix once.
pub const CHORD_CONTRACTION: f64 = 1e4;

/// A damped Newton step of at most this fraction counts as a stall; after [`STALLS`] of
/// them the sweeps take over from the iterate (traced on the coarse brake after
/// breakaway: a stalled call creeps on at fractions of 1/64 to 1/256 and never reaches
/// the tolerance).
pub const STALL_STEP: f64 = 1.0 / 16.0;

/// Stalled steps before the sweeps take over.
pub const STALLS: usize = 2;

/// A node's class on an iterate, with what its equations need.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Class {
    Separated,
    Stick,
    /// Sliding: sigma_T, and the sliding speed (m/s) with its direction.
    Slip {
        sigma: Vector3<f64>,
        speed: f64,
        along: Vector3<f64>,
    },
    /// In contact without friction.
    Frictionless,
}

impl Class {
    fn state(&self) -> State {
        match self {
            Class::Separated => State::Separated,
            Class::Stick => State::Stick,
            Class::Slip { .. } | Class::Frictionless => State::Slip,
        }
    }
}

/// Two unit vectors completing `n` to an orthonormal frame.
fn face_basis(n: &Point) -> (Point, Point) {
    let probe = if n.x.abs() < 0.9 { Point::x() } else { Point::y() };
    let e1 = (probe - n * probe.dot(n)).normalize();
    (e1, n.cross(&e1))
}

/// Node `c`'s linearised equations in its class (None: separated), as three 3 x 3
/// matrices over its rows n, e1, e2 (metres): A on its own force change, B on its total
/// motion's change (the springs' included), S on its motion's change without them.
fn line(
    c: &Constraint,
    class: &Class,
    force: &Point,
    basis: &(Point, Point),
    rho: f64,
    dt: f64,
) -> Option<[Matrix3<f64>; 3]> {
    let nrm = c.normal;
    let (e1, e2) = *basis;
    let rows = |m: &Matrix3<f64>, which: [bool; 3]| -> Matrix3<f64> {
        let mut out = Matrix3::zeros();
        for (a, v) in [nrm, e1, e2].iter().enumerate() {
            if which[a] {
                out.set_row(a, &(v.transpose() * m));
            }
        }
        out
    };
    let id = Matrix3::identity();
    let z = Matrix3::zeros();
    match *class {
        Class::Separated => None,
        Class::Stick => Some([z, rows(&id, [true, true, true]), z]),
        Class::Frictionless => Some([rows(&(id / rho), [false, true, true]), rows(&id, [true, false, false]), z]),
        Class::Slip { sigma, speed, along } => {
            let law = c.law.as_ref().expect("a sliding node has a law");
            let fnn = force.dot(&nrm);
            let mu = law.mu(speed);
            // d mu / d v by a central difference (the law is smooth for v > 0)
            let (lo, hi) = ((speed * (1.0 - 1e-6)).max(0.0), speed * (1.0 + 1e-6) + 1e-12);
            let dmu = (law.mu(hi) - law.mu(lo)) / (hi - lo);
            let s = sigma.norm();
            let u = sigma / s;
            let pt = id - nrm * nrm.transpose();
            let turn = (pt - u * u.transpose()) * (mu * fnn / s);
            // F_T = (P_T l - mu(v) l_N u) / rho: on l directly, through sigma (-rho P_T D)
            // and through the speed
            let own = (pt - u * nrm.transpose() * mu - turn * pt) / rho;
            let through_d = turn * pt;
            let through_speed = -(u * along.transpose() * pt) * (fnn * dmu / dt / rho);
            let normal = rows(&id, [true, false, false]);
            Some([
                rows(&own, [false, true, true]),
                normal + rows(&through_d, [false, true, true]),
                rows(&through_speed, [false, true, true]),
            ])
        }
    }
}

/// A factor of the Jacobian kept for the chord iterations, with the nodes' states it was
/// built for; the caller keeps it while its matrix stays the same.
pub struct Chord {
    states: Vec<State>,
    lu: faer::linalg::solvers::PartialPivLu<f64>,
}

/// A factor of the stuck nodes' blocks, M = H + C over a base set of nodes (global axes),
/// with M^-1 V_k for each node k whose rows have differed from them on it. Every node of
/// the base in contact and sticking, the Newton step's Jacobian is R M (R: each node's rows
/// n, e1, e2); a node sliding changes its two face rows, a node separated all three (its
/// step is minus its force), so the step on any classes is M's solve corrected by the
/// Woodbury identity on those rows ([`kept_step`]): J = R (M + V W), V_k the node's face
/// vectors e1, e2 (sliding) or the identity (separated) at its dofs. It is a function of
/// the matrix and the base alone, both of which a checkpoint keeps
/// ([`NewtonMemory::base`]), so a resumed run builds it again to the same bits.
struct StickFactor {
    lu: faer::linalg::solvers::PartialPivLu<f64>,
    /// M^-1 V_k of the nodes whose rows have differed, by constraint and whether it was
    /// separated.
    changed: std::collections::HashMap<(usize, bool), faer::Mat<f64>>,
}

/// The rows of a base node whose equations differ from sticking: sliding (its face
/// rows) or separated (all three).
#[derive(Clone, Copy, PartialEq)]
enum Change {
    Face,
    Whole,
}

impl Change {
    /// How node k's rows differ from sticking, from its equations `line` (None:
    /// separated) and its class.
    fn of(line: &Option<[Matrix3<f64>; 3]>, class: Class) -> Option<Change> {
        match (line, class) {
            (None, _) => Some(Change::Whole),
            (Some(_), Class::Stick) => None,
            _ => Some(Change::Face),
        }
    }

    /// The rows it changes.
    fn rank(self) -> usize {
        match self {
            Change::Face => 2,
            Change::Whole => 3,
        }
    }
}

/// The Newton step over the kept factor's base nodes `base` (global axes): `rhs` holds each
/// active node's right side in its rows n, e1, e2 (its released neighbours outside the
/// base moved to it), `lines` the active nodes' equations, `force` the separated nodes'
/// forces. With g = R^T rhs (minus the force for a separated node), W the changed rows of
/// J - R M and Z = M^-1 V: x = y - Z (I + W Z)^-1 W y, y = M^-1 g. Costs two triangular
/// solves, those of the nodes new to a change, and r^2 3 nb for the r changed rows,
/// against (3 na)^3 / 1.5 for a factor of J.
#[allow(clippy::too_many_arguments)]
fn kept_step(
    kept: &mut StickFactor,
    base: &[usize],
    classes: &[Class],
    lines: &[Option<[Matrix3<f64>; 3]>],
    cs: &[Constraint],
    h: &impl Blocks,
    bases: &[(Point, Point)],
    force: &[Point],
    rhs: &[Vector3<f64>],
    passes: &mut f64,
    per_pass: f64,
) -> faer::Mat<f64> {
    let nb = base.len();
    let rows = |k: usize| {
        let (e1, e2) = bases[k];
        Matrix3::from_rows(&[cs[k].normal.transpose(), e1.transpose(), e2.transpose()])
    };
    let mut g = faer::Mat::<f64>::zeros(3 * nb, 1);
    let mut changed: Vec<(usize, usize, Change)> = Vec::new();
    for (i, &k) in base.iter().enumerate() {
        let change = Change::of(&lines[k], classes[k]);
        if let Some(c) = change {
            changed.push((i, k, c));
        }
        let v = if change == Some(Change::Whole) { -force[k] } else { rows(k).transpose() * rhs[k] };
        for r in 0..3 {
            g[(3 * i + r, 0)] = v[r];
        }
    }
    let y = crate::fem::assembly::serial(|| kept.lu.solve(&g));
    *passes += (nb * nb) as f64 / per_pass;
    if changed.is_empty() {
        return y;
    }
    // Z: each node's columns solved on their own, so that their bits do not depend on
    // which nodes changed with it
    for &(i, k, change) in &changed {
        let whole = change == Change::Whole;
        if !kept.changed.contains_key(&(k, whole)) {
            let (e1, e2) = bases[k];
            let cols: Vec<Point> = if whole { vec![Point::x(), Point::y(), Point::z()] } else { vec![e1, e2] };
            let mut v = faer::Mat::<f64>::zeros(3 * nb, cols.len());
            for (c, col) in cols.iter().enumerate() {
                for r in 0..3 {
                    v[(3 * i + r, c)] = col[r];
                }
            }
            let z = crate::fem::assembly::serial(|| kept.lu.solve(&v));
            *passes += (nb * nb) as f64 / per_pass;
            kept.changed.insert((k, whole), z);
        }
    }
    let rank: usize = changed.iter().map(|c| c.2.rank()).sum();
    let mut z = faer::Mat::<f64>::zeros(3 * nb, rank);
    let mut w = faer::Mat::<f64>::zeros(rank, 3 * nb);
    let mut at = 0;
    for &(_, k, change) in &changed {
        let whole = change == Change::Whole;
        let zk = &kept.changed[&(k, whole)];
        let width = zk.ncols();
        for c in 0..width {
            for r in 0..3 * nb {
                z[(r, at + c)] = zk[(r, c)];
            }
        }
        // the changed rows of (J - R M) in global axes: a separated node's identity less
        // its blocks of M, a sliding node's face rows of its equations less its stuck ones
        let sliding = lines[k].map(|[a, b, sp]| {
            let rk = rows(k);
            (a, b - rk, b + sp - rk)
        });
        for (j, &l) in base.iter().enumerate() {
            let (blk, first) = match sliding {
                None => {
                    let mut blk = h.block(k, l);
                    if k == l {
                        blk += Matrix3::identity() * cs[k].compliance;
                    }
                    (if k == l { Matrix3::identity() - blk } else { -blk }, 0)
                }
                Some((a, b_less, change)) => {
                    let mut d = change * h.block(k, l);
                    if k == l {
                        d += a + b_less * cs[k].compliance;
                    }
                    (d, 1)
                }
            };
            for r in 0..width {
                for col in 0..3 {
                    w[(at + r, 3 * j + col)] = blk[(first + r, col)];
                }
            }
        }
        at += width;
    }
    *passes += (rank * nb) as f64 / 3.0 / per_pass;
    let x = crate::fem::assembly::serial(|| {
        let mut capacitance = &w * &z;
        for d in 0..rank {
            capacitance[(d, d)] += 1.0;
        }
        let t = capacitance.partial_piv_lu().solve(&w * &y);
        &y - &z * &t
    });
    // W and Z are read twice: 2 (r x 3 nb) values each, in blocks of 9
    *passes += (4 * rank * 3 * nb) as f64 / 9.0 / per_pass;
    x
}

/// What the Newton solver keeps between calls: the factor of its Jacobian for the chord
/// iterations (on one matrix; the caller resets it), the stuck nodes' factor on the
/// caller's numbered matrix ([`NewtonMemory::on_matrix`]) with its base set of nodes, and
/// its counts.
#[derive(Default)]
pub struct NewtonMemory {
    chord: Option<Chord>,
    /// The number of the matrix the calls solve on (None: not said, no stick factor kept).
    matrix: Option<usize>,
    /// The base of the stuck nodes' factor (constraints, ascending) and the matrix it
    /// belongs to: the nodes in contact when it was built, with those of the base before
    /// on the same matrix.
    base: Option<(usize, Vec<usize>)>,
    stick: Option<StickFactor>,
    /// Newton iterations, factorizations of the Jacobian, calls that gave way to the
    /// sweeps, factorizations of the stuck nodes' blocks, and calls solved again on the
    /// Jacobian after failing on the stuck nodes' factor, summed over the calls.
    pub counts: [usize; 5],
}

impl NewtonMemory {
    /// Forgets the chord iterations' factor (its matrix has changed).
    pub fn reset(&mut self) {
        self.chord = None;
    }

    /// The calls that follow solve on the caller's matrix number `matrix` (a new number:
    /// a new matrix, and the stick factor of the old one is dropped).
    pub fn on_matrix(&mut self, matrix: usize) {
        if self.matrix != Some(matrix) {
            self.stick = None;
            self.base = None;
        }
        self.matrix = Some(matrix);
    }

    /// Drops every factor and the matrix's number (the caller's matrix was replaced by
    /// one of another run, whose number may be the same).
    pub fn forget_matrix(&mut self) {
        self.chord = None;
        self.stick = None;
        self.base = None;
        self.matrix = None;
    }

    /// The stuck nodes' factor's base and its matrix's number, for a checkpoint.
    pub fn base(&self) -> Option<&(usize, Vec<usize>)> {
        self.base.as_ref()
    }

    /// Takes back a checkpoint's base (its factor is built again when first used).
    pub fn restore_base(&mut self, base: Option<(usize, Vec<usize>)>) {
        self.stick = None;
        self.matrix = base.as_ref().map(|b| b.0);
        self.base = base;
    }
}

/// The dense matrix of the 3 x 3 blocks `block(k, l)` among `nodes` (row block i, column
/// block j for nodes k = nodes[i], l = nodes[j]).
fn dense_blocks(nodes: &[usize], block: impl Fn(usize, usize) -> Matrix3<f64>) -> faer::Mat<f64> {
    let n = nodes.len();
    let mut m = faer::Mat::<f64>::zeros(3 * n, 3 * n);
    for (j, &l) in nodes.iter().enumerate() {
        for (i, &k) in nodes.iter().enumerate() {
            let blk = block(k, l);
            for col in 0..3 {
                for row in 0..3 {
                    m[(3 * i + row, 3 * j + col)] = blk[(row, col)];
                }
            }
        }
    }
    m
}

/// The outcome of [`solve_newton`]: the solution (its `sweeps` are the iterations) and
/// the passes over the matrix it took, or the passes spent before it gave up with its
/// last finite iterate, from which the fallback starts.
pub(crate) enum Newton {
    Converged(Solution, f64),
    Failed {
        passes: f64,
        /// The iterate's forces, N.
        force: Vec<Point>,
        /// The iterate's motions without the springs, m.
        motion: Vec<Point>,
    },
}

/// The friction problem of `cs` on the blocks `h` (see the module's docs), from the
/// constraints' applied forces.
pub(crate) fn solve_newton(
    cs: &[Constraint],
    h: &impl Blocks,
    dt: f64,
    settings: &ContactSettings,
    memory: &mut NewtonMemory,
) -> Newton {
    let chord = &mut memory.chord;
    let stick = &mut memory.stick;
    let base = &mut memory.base;
    let matrix = memory.matrix;
    let counts = &mut memory.counts;
    let n = cs.len();
    let tol = settings.compliance_tolerance;
    let mut force: Vec<Point> = cs.iter().map(|c| c.applied).collect();
    // the motions without the springs: d0 at the applied forces
    let mut motion: Vec<Point> = cs.iter().map(|c| c.free_motion).collect();
    let diag: Vec<Matrix3<f64>> = (0..n).map(|k| h.diagonal(k) + Matrix3::identity() * cs[k].compliance).collect();
    let rho: Vec<f64> = (0..n)
        .map(|k| {
            let hn = cs[k].normal.dot(&(diag[k] * cs[k].normal));
            if hn > 0.0 {
                1.0 / hn
            } else {
                0.0
            }
        })
        .collect();
    let bases: Vec<(Point, Point)> = cs.iter().map(|c| face_basis(&c.normal)).collect();
    let mut passes = 0.0;
    let per_pass = (n * n).max(1) as f64;
    // adds H (df) to the motions, for the nodes whose force changes
    let add = |motion: &mut [Point], df: &[Point], passes: &mut f64| {
        let mut cols = 0;
        for (k, d) in df.iter().enumerate() {
            if *d != Point::zeros() {
                cols += 1;
                h.add_column(k, d, 0, motion);
            }
        }
        *passes += (cols * n) as f64 / per_pass;
    };
    // each node's class and residual (m) on the iterate
    let classify = |force: &[Point], motion: &[Point]| -> (Vec<Class>, Vec<Vector3<f64>>) {
        let mut classes = Vec::with_capacity(n);
        let mut res = Vec::with_capacity(n);
        for k in 0..n {
            let c = &cs[k];
            let nrm = c.normal;
            let (e1, e2) = bases[k];
            let f = force[k];
            let d = motion[k] + f * c.compliance;
            let r = rho[k];
            if r == 0.0 {
                // a node whose own block cannot move it takes no force
                classes.push(Class::Separated);
                res.push(Vector3::zeros());
                continue;
            }
            let fnn = f.dot(&nrm);
            let dn = d.dot(&nrm);
            if fnn - r * dn <= 0.0 {
                classes.push(Class::Separated);
                res.push(Vector3::new(fnn, f.dot(&e1), f.dot(&e2)) / r);
                continue;
            }
            let ft = f - nrm * fnn;
            let dtan = d - nrm * dn;
            let Some(law) = c.law.as_ref() else {
                classes.push(Class::Frictionless);
                res.push(Vector3::new(dn, ft.dot(&e1) / r, ft.dot(&e2) / r));
                continue;
            };
            let sigma = ft - dtan * r;
            if sigma.norm() <= law.static_mu() * fnn {
                classes.push(Class::Stick);
                res.push(Vector3::new(dn, dtan.dot(&e1), dtan.dot(&e2)));
                continue;
            }
            let m = motion[k] - c.stretch;
            let slide = m - nrm * m.dot(&nrm);
            let speed = slide.norm() / dt;
            let along = if slide.norm() > 0.0 { slide / slide.norm() } else { Vector3::zeros() };
            let mu = law.mu(speed);
            let ft_law = sigma * (mu * fnn / sigma.norm());
            let e = (ft - ft_law) / r;
            classes.push(Class::Slip { sigma, speed, along });
            res.push(Vector3::new(dn, e.dot(&e1), e.dot(&e2)));
        }
        (classes, res)
    };
    let worst = |res: &[Vector3<f64>]| res.iter().map(|r| r.amax()).fold(0.0, f64::max);
    let mut chord_ok = true;
    let mut stalls = 0;
    for iteration in 0..MAX_ITERATIONS {
        let (classes, res) = classify(&force, &motion);
        let r_max = worst(&res);
        // each class is read off the iterate, so residuals within the tolerance are a
        // solution whatever the classes were before
        if iteration > 0 {
            counts[0] += 1;
        }
        if r_max <= tol {
            let states: Vec<State> = classes.iter().map(Class::state).collect();
            return Newton::Converged(solution(cs, force, &motion, &states, dt, iteration, r_max), passes);
        }
        // the Newton step: the separated nodes let go (their force to zero), the others'
        // linearised equations J_kl = delta_kl A_k + B_k (H_kl + delta_kl c_k) + S_k H_kl,
        // rows n, e1, e2 of each node
        let lines: Vec<Option<[Matrix3<f64>; 3]>> =
            (0..n).map(|k| line(&cs[k], &classes[k], &force[k], &bases[k], rho[k], dt)).collect();
        let active: Vec<usize> = (0..n).filter(|&k| lines[k].is_some()).collect();
        let released: Vec<usize> = (0..n).filter(|&k| lines[k].is_none() && force[k] != Point::zeros()).collect();
        let na = active.len();
        let mut step = vec![Point::zeros(); n];
        for &o in &released {
            step[o] = -force[o];
        }
        let states: Vec<State> = classes.iter().map(Class::state).collect();
        // on the caller's numbered matrix, the kept factor of the stuck nodes' blocks
        // (`kept_step`), with its base for this iteration and whether it must be built: the
        // last one on the same matrix if it holds every node in contact, else that one
        // with them, else the nodes in contact; none when more than half the base's rows
        // differ from sticking (the correction would cost about what a factor does), and
        // then the chord iteration: the factor of an earlier Jacobian of the same states,
        // while it keeps contracting the residuals
        let plan: Option<(Vec<usize>, bool)> = matrix.and_then(|id| {
            let held = base.as_ref().filter(|b| b.0 == id).map(|b| &b.1);
            let (candidate, build) = match held {
                Some(b) if active.iter().all(|k| b.binary_search(k).is_ok()) => (b.clone(), false),
                Some(b) => {
                    let mut u: Vec<usize> = b.iter().chain(&active).copied().collect();
                    u.sort_unstable();
                    u.dedup();
                    (u, true)
                }
                None => (active.clone(), true),
            };
            let rank: usize =
                candidate.iter().filter_map(|&k| Change::of(&lines[k], classes[k])).map(Change::rank).sum();
            (2 * rank <= 3 * candidate.len()).then_some((candidate, build))
        });
        let reuse = plan.is_none() && chord_ok && chord.as_ref().is_some_and(|c| c.states == states);
        // each active node's right side in its rows n, e1, e2, the released nodes `moved`
        // taken over to it
        let right_sides = |moved: &[usize]| -> Vec<Vector3<f64>> {
            let mut out = vec![Vector3::zeros(); n];
            for &k in &active {
                let [_, b, sp] = lines[k].expect("an active node has its lines");
                let mut r = -res[k];
                for &o in moved {
                    r -= (b + sp) * (h.block(k, o) * step[o]);
                }
                out[k] = r;
            }
            out
        };
        if na > 0 {
            if let Some((new, build)) = plan {
                if build || stick.is_none() {
                    let nb = new.len();
                    let m = dense_blocks(&new, |k, l| {
                        let blk = h.block(k, l);
                        if k == l {
                            blk + Matrix3::identity() * cs[k].compliance
                        } else {
                            blk
                        }
                    });
                    passes += (nb * nb) as f64 / per_pass;
                    let lu = crate::fem::assembly::serial(|| m.partial_piv_lu());
                    counts[3] += 1;
                    *stick = Some(StickFactor { lu, changed: Default::default() });
                    *base = Some((matrix.expect("a plan has a matrix"), new));
                }
                let factor = stick.as_mut().expect("a factor");
                let members = &base.as_ref().expect("a base").1;
                // the released nodes outside the base move over to the right sides; those
                // in it are solved as its separated rows
                let outside: Vec<usize> =
                    released.iter().copied().filter(|o| members.binary_search(o).is_err()).collect();
                let by_node = right_sides(&outside);
                passes += (na * outside.len()) as f64 / per_pass;
                let x = kept_step(
                    factor,
                    members,
                    &classes,
                    &lines,
                    cs,
                    h,
                    &bases,
                    &force,
                    &by_node,
                    &mut passes,
                    per_pass,
                );
                if !(0..x.nrows()).all(|i| x[(i, 0)].is_finite()) {
                    *stick = None;
                    *base = None;
                    return Newton::Failed { passes, force, motion };
                }
                for (i, &k) in members.iter().enumerate() {
                    if lines[k].is_some() {
                        step[k] = Point::new(x[(3 * i, 0)], x[(3 * i + 1, 0)], x[(3 * i + 2, 0)]);
                    }
                }
            } else {
                let by_node = right_sides(&released);
                let mut rhs = faer::Mat::<f64>::zeros(3 * na, 1);
                for (i, &k) in active.iter().enumerate() {
                    for (row, v) in by_node[k].iter().enumerate() {
                        rhs[(3 * i + row, 0)] = *v;
                    }
                }
                passes += (na * released.len()) as f64 / per_pass;
                if !reuse {
                    let jac = dense_blocks(&active, |k, l| {
                        let [a, b, sp] = lines[k].expect("an active node has its lines");
                        let blk = (b + sp) * h.block(k, l);
                        if k == l {
                            blk + a + b * cs[k].compliance
                        } else {
                            blk
                        }
                    });
                    passes += (na * na) as f64 / per_pass;
                    // on one thread: the same bits whatever the machine
                    let lu = crate::fem::assembly::serial(|| jac.partial_piv_lu());
                    counts[1] += 1;
                    *chord = Some(Chord { states: states.clone(), lu });
                }
                let x = crate::fem::assembly::serial(|| chord.as_ref().expect("a factor").lu.solve(&rhs));
                // the two triangular solves read the factor, (3 na)^2 values against H's 9 n^2
                passes += (na * na) as f64 / per_pass;
                if !(0..3 * na).all(|i| x[(i, 0)].is_finite()) {
                    *chord = None;
                    return Newton::Failed { passes, force, motion };
                }
                for (i, &k) in active.iter().enumerate() {
                    step[k] = Point::new(x[(3 * i, 0)], x[(3 * i + 1, 0)], x[(3 * i + 2, 0)]);
                }
            }
        }
        // damped on the residuals' sum of squares (Armijo), halving at most ten times
        let merit = |res: &[Vector3<f64>]| res.iter().map(|r| r.norm_squared()).sum::<f64>();
        let m0 = merit(&res);
        let mut motion_step = vec![Point::zeros(); n];
        add(&mut motion_step, &step, &mut passes);
        let mut alpha = 1.0;
        let mut taken = false;
        for _ in 0..11 {
            let f1: Vec<Point> = force.iter().zip(&step).map(|(f, d)| f + d * alpha).collect();
            let d1: Vec<Point> = motion.iter().zip(&motion_step).map(|(m, d)| m + d * alpha).collect();
            let (_, r1) = classify(&f1, &d1);
            let m1 = merit(&r1);
            if m1 <= (1.0 - 1e-4 * alpha) * m0 {
                force = f1;
                motion = d1;
                taken = true;
                // a chord step that contracts the squares by less than CHORD_CONTRACTION
                // gives way to a new factor
                chord_ok = !(reuse && m1 > m0 / CHORD_CONTRACTION);
                break;
            }
            if reuse {
                break;
            }
            alpha *= 0.5;
        }
        if !taken {
            if reuse {
                chord_ok = false;
                continue;
            }
            return Newton::Failed { passes, force, motion };
        }
        // a Newton direction the merit lets through only in small fractions: the
        // iterate sits at a kink of the sliding rows, where the sweeps do better
        if !reuse && alpha <= STALL_STEP {
            stalls += 1;
            if stalls >= STALLS {
                return Newton::Failed { passes, force, motion };
            }
        }
    }
    Newton::Failed { passes, force, motion }
}

/// [`super::compliance::solve_columns`] with the solver `settings` ask for: the semismooth Newton method of
/// this module with the sweeps as its fallback, started from its last iterate (`memory`:
/// a factor of its Jacobian kept between calls on the same matrix, and the counts), or
/// the sweeps alone. Returns the
/// solution and the passes over the matrix it took (a sweep is one; Newton's iterations
/// count the blocks they read).
pub fn solve_columns_with(
    cs: &[Constraint],
    h_columns: &[Matrix3<f64>],
    dt: f64,
    settings: &ContactSettings,
    memory: &mut NewtonMemory,
) -> (Solution, f64) {
    let sweeps =
        |cs: &[Constraint]| super::compliance::solve_columns(cs, h_columns, dt, settings.anderson_depth, settings);
    if settings.velocity_solver == super::settings::VelocitySolver::GaussSeidel {
        let sol = sweeps(cs);
        let passes = sol.sweeps as f64;
        return (sol, passes);
    }
    let h = Columns(h_columns, cs.len());
    let first = solve_newton(cs, &h, dt, settings, memory);
    // a call that failed on the kept stuck factor (its steps stall at the sliding rows'
    // kinks more often than the chord iterations on the Jacobian) is solved again on the
    // Jacobian, from the start, before the sweeps take over
    let outcome = match (first, memory.matrix) {
        (Newton::Failed { passes, .. }, Some(id)) => {
            memory.matrix = None;
            let again = solve_newton(cs, &h, dt, settings, memory);
            memory.matrix = Some(id);
            memory.counts[4] += 1;
            match again {
                Newton::Converged(sol, more) => Newton::Converged(sol, passes + more),
                Newton::Failed { passes: more, force, motion } => {
                    Newton::Failed { passes: passes + more, force, motion }
                }
            }
        }
        (first, _) => first,
    };
    match outcome {
        Newton::Converged(sol, passes) => (sol, passes),
        Newton::Failed { passes, force, motion } => {
            memory.counts[2] += 1;
            // the sweeps start from Newton's last iterate: its forces applied, the
            // motions they give as the free ones
            let warm: Vec<Constraint> = cs
                .iter()
                .zip(force.iter().zip(motion))
                .map(|(c, (f, m))| Constraint { applied: *f, free_motion: m, ..c.clone() })
                .collect();
            let sol = sweeps(&warm);
            let passes = passes + sol.sweeps as f64;
            (sol, passes)
        }
    }
}

/// The weakening ratio of a step's solution `sol` on the blocks `h_columns` (column-major,
/// m/N): the largest eigenvalue of D^1/2 S D^1/2 over its sliding nodes, S_kl =
/// t_k^T (H_kl + delta_kl c_k) t_l (symmetrised) with t_k node k's sliding direction, and
/// D_k = f_N,k |mu'(v_k)| / dt the fall of its friction force with its own slip over the
/// step (N/m; v_k its sliding speed). Below 1, S^-1 - D, the sliding rows' stiffness along
/// the directions, is positive definite: the step's problem is monotone there. Above 1
/// the friction law weakens faster with the slip than the nodes stiffen against it: more
/// than one set of sliding speeds balances the step, and a Newton step can point uphill.
/// A node with mass has H_kk of about dt^2 / m, so the ratio falls with the step; a node
/// of the residual flexibility carries no mass and keeps its static compliance, so the
/// ratio grows as 1 / dt. Its diagonal, f_N |mu'| S_kk / dt, is a lower bound.
pub fn weakening_ratio(cs: &[Constraint], h_columns: &[Matrix3<f64>], sol: &Solution, dt: f64) -> f64 {
    if !(dt > 0.0) {
        return 0.0;
    }
    // the sliding nodes with a weakening law: (node, direction, sqrt(D))
    let mut sliding: Vec<(usize, Point, f64)> = Vec::new();
    for (k, (c, s)) in cs.iter().zip(&sol.states).enumerate() {
        let (Some(law), State::Slip) = (c.law.as_ref(), s.state) else {
            continue;
        };
        let f = s.friction_force.norm();
        let d = s.normal_force * law.slope(s.slip_speed).abs() / dt;
        if f > 0.0 && d > 0.0 {
            sliding.push((k, s.friction_force / f, d.sqrt()));
        }
    }
    largest_weakening(cs, h_columns, &sliding)
}

/// The weakening bound of a step: its weakening ratio ([`weakening_ratio`]) had every node
/// in contact with a friction force slid along that force at the law's steepest slope
/// (|mu'(0)| for the laws here), under the normal force it has. Above 1 the step is too
/// long (a massless contact dof's) or too short (a node with mass) for the problem to stay
/// monotone once the nodes slip, whatever their speeds; below 1 it stays monotone.
pub fn weakening_bound(cs: &[Constraint], h_columns: &[Matrix3<f64>], sol: &Solution, dt: f64) -> f64 {
    if !(dt > 0.0) {
        return 0.0;
    }
    let mut pressed: Vec<(usize, Point, f64)> = Vec::new();
    for (k, (c, s)) in cs.iter().zip(&sol.states).enumerate() {
        let Some(law) = c.law.as_ref() else { continue };
        let f = s.friction_force.norm();
        let d = s.normal_force * law.slope(0.0).abs() / dt;
        if s.state != State::Separated && f > 0.0 && d > 0.0 {
            pressed.push((k, s.friction_force / f, d.sqrt()));
        }
    }
    largest_weakening(cs, h_columns, &pressed)
}

/// The largest eigenvalue of D^1/2 S D^1/2 over `nodes` (constraint, direction t_k,
/// sqrt(D_k)), S_kl = t_k^T (H_kl + delta_kl c_k) t_l symmetrised: by power iteration from
/// the nodes together, to 1e-5 or 200 iterations, and never below its largest diagonal.
fn largest_weakening(cs: &[Constraint], h_columns: &[Matrix3<f64>], nodes: &[(usize, Point, f64)]) -> f64 {
    let h = Columns(h_columns, cs.len());
    let ns = nodes.len();
    if ns == 0 {
        return 0.0;
    }
    // symmetric: its lower triangle built, mirrored
    let mut a = nalgebra::DMatrix::zeros(ns, ns);
    for j in 0..ns {
        let (l, tl, dl) = nodes[j];
        for i in j..ns {
            let (k, tk, dk) = nodes[i];
            let mut skl = 0.5 * (tk.dot(&(h.block(k, l) * tl)) + tl.dot(&(h.block(l, k) * tk)));
            if k == l {
                skl += cs[k].compliance;
            }
            a[(i, j)] = dk * skl * dl;
            a[(j, i)] = a[(i, j)];
        }
    }
    // a symmetric matrix whose own blocks are positive: its largest eigenvalue
    let mut x = nalgebra::DVector::from_element(ns, 1.0 / (ns as f64).sqrt());
    let mut lambda = 0.0;
    for _ in 0..200 {
        let y = &a * &x;
        let next = x.dot(&y);
        let norm = y.norm();
        if !(norm > 0.0) {
            break;
        }
        x = y / norm;
        let done = (next - lambda).abs() <= 1e-5 * next.abs();
        lambda = next;
        if done {
            break;
        }
    }
    let diagonal = (0..ns).map(|i| a[(i, i)]).fold(0.0, f64::max);
    lambda.max(diagonal)
}

/// The steps between two weakening bounds ([`SolveRecord::record`]): the bound reads
/// every pressed node's blocks, a few ms on the default mesh.
pub const BOUND_EVERY: usize = 200;

/// What a run's friction problems came to, step by step: the steps the solver left above
/// its tolerance, and the weakening ratios and bounds of the steps' solutions. One record
/// serves the implicit and the reduced paths.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SolveRecord {
    /// Steps recorded.
    pub steps: usize,
    /// Steps whose solution stopped with a residual above the tolerance.
    pub unsolved: usize,
    /// The largest residual left, m.
    pub largest_residual: f64,
    /// The largest weakening ratio of a step's solution ([`weakening_ratio`]).
    pub weakening_ratio: f64,
    /// Steps whose weakening ratio exceeded 1.
    pub weakening_steps: usize,
    /// The largest weakening bound ([`weakening_bound`]), taken every [`BOUND_EVERY`]
    /// steps and at the first step with a friction force.
    pub weakening_bound: f64,
    /// Whether a bound has been taken.
    bound_taken: bool,
}

impl SolveRecord {
    /// Records a step's solution `sol` of the problem `cs` on the blocks `h_columns`
    /// (m/N), its step `dt` (s) and the solver's tolerance (m).
    pub fn record(&mut self, cs: &[Constraint], h_columns: &[Matrix3<f64>], sol: &Solution, dt: f64, tolerance: f64) {
        self.steps += 1;
        if sol.residual > tolerance {
            self.unsolved += 1;
            self.largest_residual = self.largest_residual.max(sol.residual);
        }
        let ratio = weakening_ratio(cs, h_columns, sol, dt);
        self.weakening_ratio = self.weakening_ratio.max(ratio);
        self.weakening_steps += usize::from(ratio > 1.0);
        if !self.bound_taken || self.steps.is_multiple_of(BOUND_EVERY) {
            let bound = weakening_bound(cs, h_columns, sol, dt);
            self.bound_taken |= bound > 0.0;
            self.weakening_bound = self.weakening_bound.max(bound);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::friction::FrictionLaw;
    use crate::contact::NodeContact;

    /// One node pressed along z with `normal` N, sliding along x at `speed`, with its own
    /// compliance block `a` (m/N) in the face and `b` along the normal.
    fn sliding(
        law: FrictionLaw,
        normal: f64,
        speed: f64,
        a: f64,
        b: f64,
    ) -> (Vec<Constraint>, Vec<Matrix3<f64>>, Solution) {
        let c = Constraint {
            terms: Vec::new(),
            normal: Point::z(),
            free_motion: Point::zeros(),
            applied: Point::zeros(),
            law: Some(law.into()),
            compliance: 0.0,
            stretch: Point::zeros(),
            end_velocity: None,
        };
        let friction = -Point::x() * law.mu(speed) * normal;
        let state =
            NodeContact { state: State::Slip, normal_force: normal, friction_force: friction, slip_speed: speed };
        let sol = Solution {
            forces: vec![friction + Point::z() * normal],
            states: vec![state],
            sweeps: 1,
            residual: 0.0,
            motions: vec![Point::zeros()],
        };
        (vec![c], vec![Matrix3::from_diagonal(&Vector3::new(a, a, b))], sol)
    }

    /// Four nodes pressed along tilted normals on one coupled compliance (column-major
    /// blocks, m/N, diagonally dominant and not symmetric, as the reduced path's is), each
    /// pushed along its face by `push` (m) over the step.
    fn coupled(push: f64, law: FrictionLaw) -> (Vec<Constraint>, Vec<Matrix3<f64>>) {
        let n = 4;
        let mut h = vec![Matrix3::zeros(); n * n];
        for l in 0..n {
            for k in 0..n {
                let own = if k == l { 4e-7 } else { 0.0 };
                let x = (1 + k + 3 * l) as f64;
                h[l * n + k] =
                    Matrix3::from_fn(|i, j| 2e-8 * (x + (i + 2 * j) as f64).sin()) + Matrix3::identity() * own;
            }
        }
        let cs = (0..n)
            .map(|k| {
                let normal = Point::new(0.1 * k as f64, -0.05, 1.0).normalize();
                let face = Point::new(1.0, 0.3 * k as f64, 0.0);
                let face = (face - normal * face.dot(&normal)).normalize();
                Constraint {
                    terms: Vec::new(),
                    normal,
                    free_motion: normal * (-2e-6 * (1.0 + 0.2 * k as f64)) + face * push,
                    applied: Point::zeros(),
                    law: Some(law.into()),
                    compliance: 1e-8 * k as f64,
                    stretch: Point::zeros(),
                    end_velocity: None,
                }
            })
            .collect();
        (cs, h)
    }

    #[test]
    fn stuck_nodes_solve_with_the_kept_factor_as_with_the_newton_jacobian_and_the_sweeps() {
        let settings = ContactSettings::default();
        let dt = 5e-5;
        let (cs, h) = coupled(1e-7, FrictionLaw::Coulomb { coefficient: 0.6 });
        let mut without = NewtonMemory::default();
        let (plain, _) = solve_columns_with(&cs, &h, dt, &settings, &mut without);
        assert!(plain.states.iter().all(|s| s.state == State::Stick), "{:?}", plain.states);
        assert_eq!(without.counts[3], 0, "no matrix number: no stick factor");
        let mut kept = NewtonMemory::default();
        kept.on_matrix(7);
        let (first, _) = solve_columns_with(&cs, &h, dt, &settings, &mut kept);
        kept.reset();
        let (second, _) = solve_columns_with(&cs, &h, dt, &settings, &mut kept);
        assert_eq!(kept.counts[3], 1, "one factor for two calls on one matrix");
        assert_eq!(first.forces, second.forces, "the kept factor gives the same bits");
        let sweeps = crate::contact::compliance::solve_columns(&cs, &h, dt, settings.anderson_depth, &settings);
        let scale = plain.forces.iter().map(|f| f.amax()).fold(0.0, f64::max);
        for ((a, b), c) in first.forces.iter().zip(&plain.forces).zip(&sweeps.forces) {
            assert!((a - b).amax() < 1e-10 * scale, "{a} vs {b}");
            assert!((a - c).amax() < 1e-3 * scale, "{a} vs the sweeps' {c}");
        }
        // a new matrix drops it
        kept.on_matrix(8);
        let _ = solve_columns_with(&cs, &h, dt, &settings, &mut kept);
        assert_eq!(kept.counts[3], 2);
        // nodes sliding, from the stuck forces as a step's warm start: the kept factor
        // corrected on the sliding nodes' face rows gives the full Jacobian's solution
        // without a factor of it; with every node sliding (more than half the rows
        // changed) the Jacobian is factored
        let law = FrictionLaw::Exponential { static_coefficient: 0.6, dynamic_coefficient: 0.4, decay: 80.0 };
        for push in [1.2e-6, 2e-5] {
            let (mut cs, h) = coupled(push, law);
            let n = cs.len();
            for k in 0..n {
                cs[k].applied = first.forces[k];
                cs[k].free_motion += (0..n).map(|l| h[l * n + k] * first.forces[l]).sum::<Point>();
            }
            let before = kept.counts;
            kept.reset();
            let (slid, _) = solve_columns_with(&cs, &h, dt, &settings, &mut kept);
            without.reset();
            let (full, _) = solve_columns_with(&cs, &h, dt, &settings, &mut without);
            let slipping = slid.states.iter().filter(|s| s.state == State::Slip).count();
            let factored = kept.counts[1] - before[1];
            eprintln!("push {push}: {slipping} sliding, {factored} factors of the Jacobian");
            if push > 1e-5 {
                assert_eq!(slipping, 4, "{:?}", slid.states);
                assert!(factored > 0);
            } else {
                assert!(slipping > 0 && slipping < 4, "some slide, some stick: {:?}", slid.states);
                assert_eq!(factored, 0, "no factor of the Jacobian");
            }
            assert_eq!(kept.counts[3], before[3], "the same kept factor");
            // both stop within the tolerance (1e-12 m on motions through ~4e-7 m/N)
            let scale = full.forces.iter().map(|f| f.amax()).fold(0.0, f64::max);
            for (a, b) in slid.forces.iter().zip(&full.forces) {
                assert!((a - b).amax() < 1e-6 * scale, "{a} vs {b}");
            }
            let states = |s: &Solution| s.states.iter().map(|s| s.state).collect::<Vec<_>>();
            assert_eq!(states(&slid), states(&full));
        }
    }

    #[test]
    fn the_weakening_ratio_of_a_massless_node_grows_as_the_step_shrinks() {
        let law = crate::contact::friction::PAPERS_LAW;
        // a node pressed with 8 N (the pad-on-ring rig's share), 200 kN/m in the face,
        // sliding at 0.2 mm/s
        let (cs, h, sol) = sliding(law, 8.0, 2e-4, 5e-6, 1e-7);
        let expected = 8.0 * law.slope(2e-4).abs() * 5e-6 / 2.5e-5;
        let at = |dt: f64| weakening_ratio(&cs, &h, &sol, dt);
        assert!((at(2.5e-5) / expected - 1.0).abs() < 1e-12, "{} vs {expected}", at(2.5e-5));
        // the same compliance at half the step (a massless node keeps its static one)
        assert!((at(1.25e-5) / at(2.5e-5) - 2.0).abs() < 1e-12);
        assert!(at(2.5e-5) > 1.0, "past monotone at 2.5e-5 s: {}", at(2.5e-5));
        // a sticking node, and a law constant while sliding, have none
        let stuck = Solution {
            forces: sol.forces.clone(),
            states: vec![NodeContact { state: State::Stick, ..sol.states[0] }],
            sweeps: 1,
            residual: 0.0,
            motions: sol.motions.clone(),
        };
        assert_eq!(weakening_ratio(&cs, &h, &stuck, 2.5e-5), 0.0);
        let (cs, h, sol) = sliding(FrictionLaw::Coulomb { coefficient: 0.3 }, 8.0, 2e-4, 1e-6, 1e-7);
        assert_eq!(weakening_ratio(&cs, &h, &sol, 2.5e-5), 0.0);
    }

    #[test]
    fn the_weakening_bound_slides_every_pressed_node_at_the_steepest_slope() {
        let law = crate::contact::friction::PAPERS_LAW;
        let (cs, h, sol) = sliding(law, 8.0, 2e-4, 5e-6, 1e-7);
        let steepest = 8.0 * law.slope(0.0).abs() * 5e-6 / 2.5e-5;
        // the same node stuck, sliding at 0.2 mm/s, or about to slide: the bound is the
        // ratio at zero speed, above the ratio at its speed
        let stuck = Solution {
            forces: sol.forces.clone(),
            states: vec![NodeContact { state: State::Stick, ..sol.states[0] }],
            sweeps: 1,
            residual: 0.0,
            motions: sol.motions.clone(),
        };
        for s in [&sol, &stuck] {
            let bound = weakening_bound(&cs, &h, s, 2.5e-5);
            assert!((bound / steepest - 1.0).abs() < 1e-12, "{bound} vs {steepest}");
        }
        assert!(weakening_bound(&cs, &h, &sol, 2.5e-5) > weakening_ratio(&cs, &h, &sol, 2.5e-5));
        // a separated node, one without a friction force, and a Coulomb law have none
        let open = Solution { states: vec![NodeContact { state: State::Separated, ..sol.states[0] }], ..stuck.clone() };
        assert_eq!(weakening_bound(&cs, &h, &open, 2.5e-5), 0.0);
        let unloaded = Solution {
            states: vec![NodeContact { friction_force: Point::zeros(), ..stuck.states[0] }],
            ..stuck.clone()
        };
        assert_eq!(weakening_bound(&cs, &h, &unloaded, 2.5e-5), 0.0);
        let (cs, h, sol) = sliding(FrictionLaw::Coulomb { coefficient: 0.3 }, 8.0, 2e-4, 5e-6, 1e-7);
        assert_eq!(weakening_bound(&cs, &h, &sol, 2.5e-5), 0.0);
    }

    #[test]
    fn a_record_counts_the_steps_left_unsolved_and_keeps_the_largest_ratios() {
        let law = crate::contact::friction::PAPERS_LAW;
        let (cs, h, sol) = sliding(law, 8.0, 2e-4, 5e-6, 1e-7);
        let mut record = SolveRecord::default();
        record.record(&cs, &h, &sol, 2.5e-5, 1e-9);
        let left = Solution { residual: 3e-9, ..sol.clone() };
        record.record(&cs, &h, &left, 5e-5, 1e-9);
        assert_eq!((record.steps, record.unsolved, record.largest_residual), (2, 1, 3e-9));
        // the ratio of the shorter step is the larger, and both steps exceed 1
        assert_eq!(record.weakening_ratio, weakening_ratio(&cs, &h, &sol, 2.5e-5));
        assert_eq!(record.weakening_steps, 2);
        // the bound is taken at the first step with a friction force
        assert_eq!(record.weakening_bound, weakening_bound(&cs, &h, &sol, 2.5e-5));
    }

    #[test]
    fn two_nodes_sliding_on_one_compliance_weaken_together() {
        // two equal nodes sliding the same way, each moved as much by the other's force as
        // by its own (a rigid holder's compliance between them): the pair's ratio is twice
        // a node's own
        let law = crate::contact::friction::PAPERS_LAW;
        let (mut cs, h1, sol1) = sliding(law, 8.0, 2e-4, 5e-6, 1e-7);
        cs.push(cs[0].clone());
        let b = h1[0];
        let h = vec![b, b, b, b];
        let sol = Solution {
            forces: vec![sol1.forces[0]; 2],
            states: vec![sol1.states[0]; 2],
            sweeps: 1,
            residual: 0.0,
            motions: vec![Point::zeros()],
        };
        let own = weakening_ratio(&cs[..1], &h1, &sol1, 2.5e-5);
        let pair = weakening_ratio(&cs, &h, &sol, 2.5e-5);
        assert!((pair / own - 2.0).abs() < 1e-6, "{pair} vs {own}");
        // uncoupled, the pair weakens as each node alone
        let z = Matrix3::zeros();
        let pair = weakening_ratio(&cs, &[b, z, z, b], &sol, 2.5e-5);
        assert!((pair / own - 1.0).abs() < 1e-9, "{pair} vs {own}");
    }
}
