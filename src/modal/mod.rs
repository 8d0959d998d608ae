//! Modal analysis: the lowest natural frequencies and mode shapes of K x = lambda M x by
//! shift-invert Lanczos on faer's sparse Cholesky factor of K - sigma M.
//!
//! The shift sigma is negative, so K - sigma M is positive definite even when K is
//! singular (free parts): rigid-body modes come out as eigenvalues near zero. Modes whose
//! frequency is below [`RIGID_THRESHOLD_HZ`] are reported as 0 Hz, as CalculiX lists them.

use crate::fem::assembly::{entries, matvec, Sparse};
use faer::linalg::solvers::Solve;
use faer::Side;

pub mod problem;

/// Modes below this frequency are rigid-body modes and reported as 0 Hz. No brake
/// component or subsystem mode of interest (20-500 Hz for creep groan) comes near it.
pub const RIGID_THRESHOLD_HZ: f64 = 1.0;

/// A natural mode.
#[derive(Debug, Clone)]
pub struct Mode {
    /// Eigenvalue omega^2, (rad/s)^2.
    pub eigenvalue: f64,
    /// Frequency, Hz (0 below [`RIGID_THRESHOLD_HZ`]).
    pub frequency_hz: f64,
    /// Mass-normalised shape over the system's dofs.
    pub shape: Vec<f64>,
}

/// Why an eigenproblem could not be solved.
#[derive(Debug, thiserror::Error)]
pub enum ModalError {
    #[error("K - sigma M is not positive definite ({0}): the model has a mechanism that mass does not hold, or a negative stiffness")]
    Factorisation(faer::sparse::linalg::LltError),
    #[error("building the sparse matrix: {0}")]
    Sparse(#[from] faer::sparse::CreationError),
    #[error("the model has {available} degrees of freedom; {requested} modes cannot be computed (ask for at most {available})")]
    TooManyModes { requested: usize, available: usize },
    #[error("the model has no free degree of freedom")]
    Empty,
    #[error("Lanczos did not converge for {requested} modes within {basis} vectors")]
    NotConverged { requested: usize, basis: usize },
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Wall time of the phases of one eigen solve, s.
#[derive(Debug, Clone, Copy, Default)]
pub struct SolveStats {
    /// Forming K - sigma M and its sparse Cholesky factor (ordering included).
    pub factor_s: f64,
    /// Lanczos iterations, Ritz vectors and any restarts.
    pub lanczos_s: f64,
    /// Size of the Lanczos basis that converged.
    pub basis: usize,
}

/// The `count` lowest modes of (K, M). `shift` is sigma in (rad/s)^2 (negative).
pub fn lowest_modes(k: &Sparse, m: &Sparse, count: usize, shift: f64) -> Result<Vec<Mode>, ModalError> {
    lowest_modes_with_stats(k, m, count, shift).map(|(modes, _)| modes)
}

/// [`lowest_modes`] with the time each phase took.
pub fn lowest_modes_with_stats(
    k: &Sparse,
    m: &Sparse,
    count: usize,
    shift: f64,
) -> Result<(Vec<Mode>, SolveStats), ModalError> {
    let started = std::time::Instant::now();
    let mut stats = SolveStats::default();
    let n = k.nrows();
    if n == 0 {
        return Err(ModalError::Empty);
    }
    if count > n {
        return Err(ModalError::TooManyModes { requested: count, available: n });
    }
    // A = K - sigma M
    let a = shifted(k, m, shift)?;
    let llt = a.sp_cholesky(Side::Lower).map_err(ModalError::Factorisation)?;
    stats.factor_s = started.elapsed().as_secs_f64();
    let (modes, basis) = converged_lanczos(&llt, m, n, count, shift)?;
    stats.lanczos_s = started.elapsed().as_secs_f64() - stats.factor_s;
    stats.basis = basis;
    Ok((modes, stats))
}

/// K - `shift` M of two square sparse matrices of the same size.
pub fn shifted(k: &Sparse, m: &Sparse, shift: f64) -> Result<Sparse, faer::sparse::CreationError> {
    let n = k.nrows();
    let mut trip = Vec::new();
    for (mat, s) in [(k, 1.0), (m, -shift)] {
        trip.extend(entries(mat).map(|(r, c, v)| faer::sparse::Triplet::new(r, c, s * v)));
    }
    Sparse::try_new_from_triplets(n, n, &trip)
}

/// The `count` lowest modes by Lanczos on the factor `llt` of K - `shift` M, the basis
/// grown until they converge; with the basis size used.
fn converged_lanczos(
    llt: &faer::sparse::linalg::solvers::Llt<usize, f64>,
    m: &Sparse,
    n: usize,
    count: usize,
    shift: f64,
) -> Result<(Vec<Mode>, usize), ModalError> {
    let mut basis = (2 * count + 20).max(count + 30).min(n);
    loop {
        match lanczos(llt, m, n, count, basis, shift) {
            Some(modes) => return Ok((modes, basis)),
            None if basis < n => basis = (basis * 3 / 2).min(n),
            None => return Err(ModalError::NotConverged { requested: count, basis }),
        }
    }
}

/// Every mode of K x = lambda M x below `cutoff_hz` (Hz), by shift-invert Lanczos on
/// one factor of K - `shift` M: the count asked for grows (from `first_count`) until the
/// highest mode found lies above the cutoff, or every dof is a mode. Also returns the
/// factor, for solves on the same shifted matrix (a residual flexibility).
pub fn modes_below(
    k: &Sparse,
    m: &Sparse,
    cutoff_hz: f64,
    shift: f64,
    first_count: usize,
) -> Result<(Vec<Mode>, faer::sparse::linalg::solvers::Llt<usize, f64>), ModalError> {
    let n = k.nrows();
    if n == 0 {
        return Err(ModalError::Empty);
    }
    let a = shifted(k, m, shift)?;
    let llt = a.sp_cholesky(Side::Lower).map_err(ModalError::Factorisation)?;
    let mut count = first_count.clamp(1, n);
    loop {
        let (mut modes, _) = converged_lanczos(&llt, m, n, count, shift)?;
        let top = modes.last().map_or(0.0, |md| md.eigenvalue.max(0.0).sqrt() / (2.0 * std::f64::consts::PI));
        if top >= cutoff_hz || count == n {
            modes.retain(|md| md.eigenvalue.max(0.0).sqrt() / (2.0 * std::f64::consts::PI) < cutoff_hz);
            return Ok((modes, llt));
        }
        count = (2 * count).min(n);
    }
}

fn lanczos(
    llt: &faer::sparse::linalg::solvers::Llt<usize, f64>,
    m: &Sparse,
    n: usize,
    count: usize,
    basis: usize,
    shift: f64,
) -> Option<Vec<Mode>> {
    // deterministic start vector
    let mut q: Vec<f64> = (0..n).map(|i| 1.0 + 0.37 * ((i as f64 * 0.618_033_988_7).fract() - 0.5)).collect();
    let mut mq = vec![0.0; n];
    matvec(m, &q, &mut mq);
    let nrm = dot(&q, &mq).sqrt();
    if !(nrm > 0.0) {
        return None;
    }
    q.iter_mut().for_each(|v| *v /= nrm);
    mq.iter_mut().for_each(|v| *v /= nrm);
    let mut qs: Vec<Vec<f64>> = vec![q];
    let mut mqs: Vec<Vec<f64>> = vec![mq];
    let mut alpha = Vec::new();
    let mut beta: Vec<f64> = Vec::new();
    let mut w = faer::Mat::<f64>::zeros(n, 1);
    for j in 0..basis {
        for i in 0..n {
            w[(i, 0)] = mqs[j][i];
        }
        llt.solve_in_place(w.as_mut());
        let mut wv: Vec<f64> = (0..n).map(|i| w[(i, 0)]).collect();
        let a_j = dot(&wv, &mqs[j]);
        alpha.push(a_j);
        // full reorthogonalisation (twice) in the M inner product
        for _ in 0..2 {
            for (qi, mqi) in qs.iter().zip(&mqs) {
                let c = dot(&wv, mqi);
                for (x, y) in wv.iter_mut().zip(qi) {
                    *x -= c * y;
                }
            }
        }
        let mut mw = vec![0.0; n];
        matvec(m, &wv, &mut mw);
        let b = dot(&wv, &mw).max(0.0).sqrt();
        if j + 1 == basis || b < 1e-14 * a_j.abs().max(1e-300) {
            break;
        }
        beta.push(b);
        wv.iter_mut().for_each(|v| *v /= b);
        mw.iter_mut().for_each(|v| *v /= b);
        qs.push(wv);
        mqs.push(mw);
    }
    let mdim = alpha.len();
    let t = nalgebra::DMatrix::from_fn(mdim, mdim, |r, c| {
        if r == c {
            alpha[r]
        } else if r + 1 == c {
            beta[r]
        } else if c + 1 == r {
            beta[c]
        } else {
            0.0
        }
    });
    let eig = t.symmetric_eigen();
    let mut order: Vec<usize> = (0..mdim).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let want = count.min(mdim);
    let last_beta = if mdim == basis { beta.last().copied().unwrap_or(0.0) } else { 0.0 };
    let mut modes = Vec::with_capacity(want);
    for &o in order.iter().take(want) {
        let theta = eig.eigenvalues[o];
        if !(theta > 0.0) {
            return None;
        }
        let s = eig.eigenvectors.column(o);
        // residual estimate of the Ritz pair in the shifted-inverted problem
        let resid = (last_beta * s[mdim - 1]).abs();
        if mdim < n && resid > 1e-8 * theta {
            return None;
        }
        let lambda = shift + 1.0 / theta;
        let mut x = vec![0.0; n];
        for (k, qk) in qs.iter().enumerate().take(mdim) {
            let c = s[k];
            for (xi, qi) in x.iter_mut().zip(qk) {
                *xi += c * qi;
            }
        }
        let f = lambda.max(0.0).sqrt() / (2.0 * std::f64::consts::PI);
        modes.push(Mode { eigenvalue: lambda, frequency_hz: if f < RIGID_THRESHOLD_HZ { 0.0 } else { f }, shape: x });
    }
    if modes.len() < count {
        return None;
    }
    modes.sort_by(|a, b| a.eigenvalue.total_cmp(&b.eigenvalue));
    Some(modes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::sparse::Triplet;

    #[test]
    fn spring_mass_chain_matches_dense_eigenvalues() {
        // free-free chain of 40 masses: one rigid mode, then known frequencies
        let n = 40;
        let (kk, mm) = (1.0e6, 0.5);
        let mut kt = Vec::new();
        let mut mt = Vec::new();
        for i in 0..n {
            mt.push(Triplet::new(i, i, mm * (1.0 + 0.01 * i as f64)));
        }
        for i in 0..n - 1 {
            kt.push(Triplet::new(i, i, kk));
            kt.push(Triplet::new(i + 1, i + 1, kk));
            kt.push(Triplet::new(i, i + 1, -kk));
            kt.push(Triplet::new(i + 1, i, -kk));
        }
        let k = Sparse::try_new_from_triplets(n, n, &kt).unwrap();
        let m = Sparse::try_new_from_triplets(n, n, &mt).unwrap();
        let modes = lowest_modes(&k, &m, 8, -100.0).unwrap();
        let kd = nalgebra::DMatrix::from_fn(n, n, |r, c| {
            kt.iter().filter(|t| t.row == r && t.col == c).map(|t| t.val).sum::<f64>()
        });
        let md = nalgebra::DVector::from_fn(n, |i, _| mm * (1.0 + 0.01 * i as f64));
        let minv_sqrt = md.map(|v| 1.0 / v.sqrt());
        let a = nalgebra::DMatrix::from_fn(n, n, |r, c| kd[(r, c)] * minv_sqrt[r] * minv_sqrt[c]);
        let mut ev: Vec<f64> = a.symmetric_eigen().eigenvalues.iter().copied().collect();
        ev.sort_by(f64::total_cmp);
        assert_eq!(modes[0].frequency_hz, 0.0);
        for i in 1..8 {
            assert!((modes[i].eigenvalue / ev[i] - 1.0).abs() < 1e-9, "mode {i}: {} vs {}", modes[i].eigenvalue, ev[i]);
        }
    }
}
