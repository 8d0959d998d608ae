//! Linear algebra on the free dofs: a reduced matrix's block over them, its L L^T factor
//! (a breakdown named where it happened), solves of reduced right-hand sides (one at a
//! time, or a batch of sparse ones on one thread), and the static solution under the
//! loads.

use super::{DiscreteError, Discretised};
use crate::fem::assembly::Sparse;
use faer::linalg::solvers::Solve;
use faer::sparse::Triplet;

/// The L L^T factor of a symmetric matrix over the free dofs.
pub type FreeFactor = faer::sparse::linalg::solvers::Llt<usize, f64>;

impl Discretised {
    /// The block over the free dofs (in their order) of a reduced matrix given by its
    /// entries (row, column, value); the entries of driven dofs are left out.
    pub fn free_block(&self, entries: impl IntoIterator<Item = (usize, usize, f64)>) -> Result<Sparse, DiscreteError> {
        let pos = &self.free_position;
        let t: Vec<Triplet<usize, usize, f64>> = entries
            .into_iter()
            .filter(|&(r, c, _)| pos[r] != usize::MAX && pos[c] != usize::MAX)
            .map(|(r, c, v)| Triplet::new(pos[r], pos[c], v))
            .collect();
        let nf = self.free.len();
        Ok(Sparse::try_new_from_triplets(nf, nf, &t)?)
    }

    /// Factors `a`, a symmetric matrix over the free dofs, as L L^T; a breakdown names
    /// the free dof where the pivot went non-positive (faer reports it in its fill-reducing
    /// order, mapped back here through the same ordering).
    pub fn factor_free(
        &self,
        a: &Sparse,
        matrix: &'static str,
        hint: &'static str,
    ) -> Result<FreeFactor, DiscreteError> {
        use faer::linalg::cholesky::llt::factor::LltError as Numeric;
        use faer::sparse::linalg::LltError;
        a.sp_cholesky(faer::Side::Lower).map_err(|e| {
            let at = match e {
                LltError::Numeric(Numeric::NonPositivePivot { index }) => {
                    let symbolic = faer::sparse::linalg::cholesky::factorize_symbolic_cholesky(
                        a.symbolic(),
                        faer::Side::Lower,
                        Default::default(),
                        Default::default(),
                    );
                    let original = symbolic.ok().and_then(|s| s.perm().map(|p| p.arrays().0[index])).unwrap_or(index);
                    self.free.get(original).map(|&q| self.locate(q))
                }
                LltError::Generic(_) => None,
            };
            DiscreteError::Factor { matrix, at, hint }
        })
    }

    /// Solves `llt` (over the free dofs) for the free entries of the reduced vector `r`;
    /// the solution over the free dofs, in their order.
    pub fn solve_free(&self, llt: &FreeFactor, r: &[f64]) -> Vec<f64> {
        let free = &self.free;
        let mut b = faer::Mat::<f64>::zeros(free.len(), 1);
        for (i, &d) in free.iter().enumerate() {
            b[(i, 0)] = r[d];
        }
        llt.solve_in_place(b.as_mut());
        (0..free.len()).map(|i| b[(i, 0)]).collect()
    }

    /// [`Discretised::solve_free`] with faer on one thread (see [`serial`]).
    pub fn solve_free_serial(&self, llt: &FreeFactor, r: &[f64]) -> Vec<f64> {
        let free = &self.free;
        let mut b = faer::Mat::<f64>::zeros(free.len(), 1);
        for (i, &d) in free.iter().enumerate() {
            b[(i, 0)] = r[d];
        }
        serial(|| llt.solve_in_place(b.as_mut()));
        (0..free.len()).map(|i| b[(i, 0)]).collect()
    }

    /// The static displacement (reduced dofs) under the loads at time `t`, with the
    /// driven dofs held at zero: K_ff u_f = f_f.
    pub fn static_solution(&self, t: f64) -> Result<Vec<f64>, DiscreteError> {
        let n = self.dofs();
        let kff = self.free_block(crate::fem::assembly::entries(&self.k))?;
        let kff = self.factor_free(&kff, "the stiffness", "a part or reference point free to move without a spring")?;
        let mut b = faer::Mat::<f64>::zeros(self.free.len(), 1);
        for l in &self.loads {
            let a = l.amplitude.at(t);
            for (i, &d) in self.free.iter().enumerate() {
                b[(i, 0)] += a * l.force[d];
            }
        }
        kff.solve_in_place(b.as_mut());
        let mut u = vec![0.0; n];
        for (i, &d) in self.free.iter().enumerate() {
            u[d] = b[(i, 0)];
        }
        Ok(u)
    }
}

pub use crate::fem::assembly::serial;

/// Solves `llt` (over the free dofs `free`, each reduced dof's position among them
/// `pos`) on one thread for a batch of sparse right-hand sides ((reduced dof, value)
/// pairs; driven dofs left out), each answered as a full reduced vector.
pub fn solve_batch(llt: &FreeFactor, free: &[usize], pos: &[usize], batch: &[Vec<(usize, f64)>]) -> Vec<Vec<f64>> {
    scatter_columns(&solve_batch_free(llt, free, pos, batch), free, pos.len())
}

/// Each column of `b` (over the free dofs `free`, in their order) as a full reduced vector
/// of `n` entries, zero on the driven dofs.
pub fn scatter_columns(b: &faer::Mat<f64>, free: &[usize], n: usize) -> Vec<Vec<f64>> {
    (0..b.ncols())
        .map(|j| {
            let mut col = vec![0.0; n];
            for (&d, &x) in free.iter().zip(b.col_as_slice(j)) {
                col[d] = x;
            }
            col
        })
        .collect()
}

/// [`solve_batch`]'s solutions over the free dofs only (a column each, in the free order).
pub fn solve_batch_free(
    llt: &FreeFactor,
    free: &[usize],
    pos: &[usize],
    batch: &[Vec<(usize, f64)>],
) -> faer::Mat<f64> {
    let mut b = faer::Mat::<f64>::zeros(free.len(), batch.len());
    for (j, rhs) in batch.iter().enumerate() {
        for &(d, w) in rhs {
            if pos[d] != usize::MAX {
                b[(pos[d], j)] += w;
            }
        }
    }
    serial(|| llt.solve_in_place(b.as_mut()));
    b
}
