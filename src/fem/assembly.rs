//! Global assembly: element matrices summed into sparse stiffness and mass matrices
//! (faer, compressed columns) over a dof numbering, with fixed dofs removed.
//!
//! Dof numbering of a part: node `n` has dofs 3n, 3n+1, 3n+2 (x, y, z); a full C3D8I
//! element's 9 bubble dofs follow all nodal dofs, element by element.

use super::element::{self, Formulation};
use crate::material::{Material, Orientation};
use crate::mesh::{ElementKind, PartMesh, Point};
use faer::sparse::{SparseColMat, Triplet};
use nalgebra::Matrix6;

/// Sparse matrix type of the assembled system.
pub type Sparse = SparseColMat<usize, f64>;

/// Why an assembly failed.
#[derive(Debug, thiserror::Error)]
pub enum AssemblyError {
    #[error("element {element} of part {part}: non-positive Jacobian")]
    Jacobian { part: String, element: usize },
    #[error("building the sparse matrix: {0}")]
    Sparse(#[from] faer::sparse::CreationError),
}

/// Triplet lists of K, M and the discrete dampers' C over `ndof` dofs.
#[derive(Debug, Clone, Default)]
pub struct Triplets {
    pub ndof: usize,
    pub k: Vec<Triplet<usize, usize, f64>>,
    pub m: Vec<Triplet<usize, usize, f64>>,
    /// Viscous damping of springs, spring-dampers and bushings (material damping is
    /// [`Triplets::rayleigh`]).
    pub c: Vec<Triplet<usize, usize, f64>>,
}

impl Triplets {
    /// Rayleigh damping alpha M + beta K plus the discrete dampers, as triplets.
    pub fn rayleigh(&self, alpha: f64, beta: f64) -> Vec<Triplet<usize, usize, f64>> {
        let mut out = self.c.clone();
        out.extend(self.m.iter().filter(|_| alpha != 0.0).map(|e| Triplet::new(e.row, e.col, alpha * e.val)));
        out.extend(self.k.iter().filter(|_| beta != 0.0).map(|e| Triplet::new(e.row, e.col, beta * e.val)));
        out
    }

    /// Sparse K and M (duplicates summed).
    pub fn build(&self) -> Result<(Sparse, Sparse), AssemblyError> {
        let k = Sparse::try_new_from_triplets(self.ndof, self.ndof, &self.k)?;
        let m = Sparse::try_new_from_triplets(self.ndof, self.ndof, &self.m)?;
        Ok((k, m))
    }
}

/// The material stiffness in global axes for a part.
pub fn material_stiffness(material: &Material, orientation: Option<&Orientation>) -> Matrix6<f64> {
    let c = material.elastic.stiffness();
    match orientation.and_then(|o| o.axes()) {
        Some(axes) => element::rotate_stiffness(&c, &axes),
        None => c,
    }
}

/// Number of dofs of a part under a formulation.
pub fn part_dofs(mesh: &PartMesh, formulation: Formulation) -> usize {
    let bubbles = match formulation {
        Formulation::Full => mesh.elements.iter().filter(|e| e.kind == ElementKind::C3D8I).count(),
        Formulation::Condensed => 0,
    };
    3 * mesh.nodes.len() + 9 * bubbles
}

/// Material of one element: stiffness in global axes (Pa) and density (kg/m^3).
#[derive(Debug, Clone, Copy)]
pub struct ElementMaterial {
    pub stiffness: Matrix6<f64>,
    pub density: f64,
}

impl ElementMaterial {
    pub fn new(material: &Material, orientation: Option<&Orientation>) -> Self {
        ElementMaterial { stiffness: material_stiffness(material, orientation), density: material.density }
    }
}

/// Adds a mesh's element matrices to `t`, its nodal dofs starting at `offset` and its
/// bubble dofs (full C3D8I) at `bubble_offset`; `material(e)` gives element `e`'s
/// material. Returns the number of bubble dofs used.
pub fn add_elements(
    t: &mut Triplets,
    name: &str,
    mesh: &PartMesh,
    material: impl Fn(usize) -> ElementMaterial,
    formulation: Formulation,
    offset: usize,
    bubble_offset: usize,
) -> Result<usize, AssemblyError> {
    let mut next_bubble = bubble_offset;
    let mut x: Vec<Point> = Vec::with_capacity(8);
    let mut dofs: Vec<usize> = Vec::with_capacity(33);
    for (e, el) in mesh.elements.iter().enumerate() {
        x.clear();
        x.extend(el.node_slice().iter().map(|&n| mesh.nodes[n]));
        if crate::mesh::quality::min_gauss_jacobian(mesh, e) <= 0.0 {
            return Err(AssemblyError::Jacobian { part: name.into(), element: e + 1 });
        }
        let mat = material(e);
        let em = element::matrices(el.kind, formulation, &x, &mat.stiffness, mat.density);
        dofs.clear();
        for &n in el.node_slice() {
            dofs.extend([offset + 3 * n, offset + 3 * n + 1, offset + 3 * n + 2]);
        }
        if em.stiffness.nrows() > dofs.len() {
            dofs.extend(next_bubble..next_bubble + 9);
            next_bubble += 9;
        }
        for (i, &gi) in dofs.iter().enumerate() {
            for (j, &gj) in dofs.iter().enumerate() {
                let kv = em.stiffness[(i, j)];
                if kv != 0.0 {
                    t.k.push(Triplet::new(gi, gj, kv));
                }
                let mv = em.mass[(i, j)];
                if mv != 0.0 {
                    t.m.push(Triplet::new(gi, gj, mv));
                }
            }
        }
    }
    Ok(next_bubble - bubble_offset)
}

/// K and M of one part alone (free-free), nodal dofs first.
pub fn part_system(
    name: &str,
    mesh: &PartMesh,
    material: &Material,
    orientation: Option<&Orientation>,
    formulation: Formulation,
) -> Result<Triplets, AssemblyError> {
    let mut t = Triplets { ndof: part_dofs(mesh, formulation), ..Default::default() };
    let mat = ElementMaterial::new(material, orientation);
    add_elements(&mut t, name, mesh, |_| mat, formulation, 0, 3 * mesh.nodes.len())?;
    Ok(t)
}

/// Removes the dofs flagged in `fixed` (homogeneous constraints): returns the reduced
/// triplets and, for each kept dof, its index in the full numbering.
pub fn remove_fixed(t: &Triplets, fixed: &[bool]) -> (Triplets, Vec<usize>) {
    let mut map = vec![usize::MAX; t.ndof];
    let mut kept = Vec::new();
    for i in 0..t.ndof {
        if !fixed[i] {
            map[i] = kept.len();
            kept.push(i);
        }
    }
    let filt = |v: &[Triplet<usize, usize, f64>]| -> Vec<Triplet<usize, usize, f64>> {
        v.iter()
            .filter(|e| map[e.row] != usize::MAX && map[e.col] != usize::MAX)
            .map(|e| Triplet::new(map[e.row], map[e.col], e.val))
            .collect()
    };
    (Triplets { ndof: kept.len(), k: filt(&t.k), m: filt(&t.m), c: filt(&t.c) }, kept)
}

/// y1 = A x1 and y2 = A x2 for a symmetric compressed-column matrix, in one pass over A
/// and on every core: row i of A is its column i, so each output entry is one gather,
/// made by one thread in a fixed order (the result does not depend on the number of
/// threads). Scoped threads rather than a pool: a pool's workers spin after the loop and
/// would take the cores from the serial contact work that follows.
pub fn sym_matvec2(a: &Sparse, x1: &[f64], x2: &[f64], y1: &mut [f64], y2: &mut [f64]) {
    let sym = a.symbolic();
    let cp = sym.col_ptr();
    let ri = sym.row_idx();
    let vals = a.val();
    let rows = |first: usize, o1: &mut [f64], o2: &mut [f64]| {
        for (j, (a1, a2)) in o1.iter_mut().zip(o2.iter_mut()).enumerate() {
            let c = first + j;
            let (mut s1, mut s2) = (0.0, 0.0);
            for p in cp[c]..cp[c + 1] {
                let (v, r) = (vals[p], ri[p]);
                s1 += v * x1[r];
                s2 += v * x2[r];
            }
            *a1 = s1;
            *a2 = s2;
        }
    };
    let threads = if y1.len() < 4096 { 1 } else { threads() };
    if threads <= 1 {
        rows(0, y1, y2);
        return;
    }
    // split by non-zeros, so that the threads get equal work
    let nnz = cp[a.ncols()];
    let mut bounds = vec![0];
    for t in 1..threads {
        bounds.push(cp.partition_point(|&p| p < nnz * t / threads).min(a.ncols()));
    }
    bounds.push(a.ncols());
    std::thread::scope(|s| {
        let (mut r1, mut r2) = (&mut y1[..], &mut y2[..]);
        let mut parts = Vec::new();
        for w in bounds.windows(2) {
            let (h1, t1) = r1.split_at_mut(w[1] - w[0]);
            let (h2, t2) = r2.split_at_mut(w[1] - w[0]);
            parts.push((w[0], h1, h2));
            (r1, r2) = (t1, t2);
        }
        let mut parts = parts.into_iter();
        let first = parts.next();
        for (f, o1, o2) in parts {
            s.spawn(move || rows(f, o1, o2));
        }
        if let Some((f, o1, o2)) = first {
            rows(f, o1, o2);
        }
    });
}

/// Runs `f` with faer on one thread: on the 2-core machine of BENCHMARKS.md faer's
/// parallel triangular solves spend more in waking its worker threads than those save
/// (default brake: an implicit step's two solves 0.25 s with them, 0.15 s without; the
/// first step's 1,600 compliance columns 20 s and 10 s), and the spinning workers slow
/// the contact sweeps that follow.
pub fn serial<T>(f: impl FnOnce() -> T) -> T {
    let before = faer::get_global_parallelism();
    faer::set_global_parallelism(faer::Par::Seq);
    let out = f();
    faer::set_global_parallelism(before);
    out
}

/// The number of threads the parallel loops use: the cores available (asked once; the
/// question costs system calls), or fewer if [`limit_threads`] said so first.
pub fn threads() -> usize {
    *THREADS.get_or_init(cores)
}

static THREADS: std::sync::OnceLock<usize> = std::sync::OnceLock::new();

/// The cores this process may run on.
fn cores() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// Bounds the threads the computation uses to `n` (at most the cores; at least one):
/// this crate's parallel loops ([`threads`]), faer's and the rayon pool faer runs on.
/// Takes effect only before the first parallel loop (a batch job's `--threads`, set as
/// the program starts); returns the count in use. The results do not depend on it: every
/// parallel loop here sums each output on one thread, in the same order.
pub fn limit_threads(n: usize) -> usize {
    let n = n.clamp(1, cores());
    if THREADS.set(n).is_ok() {
        faer::set_global_parallelism(if n == 1 { faer::Par::Seq } else { faer::Par::rayon(n) });
        // an error only if the pool was already built, when nothing can bound it any more
        let _ = rayon::ThreadPoolBuilder::new().num_threads(n).build_global();
    }
    threads()
}

/// The stored entries (row, column, value) of a compressed-column matrix, column by column.
pub fn entries(a: &Sparse) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
    let sym = a.symbolic();
    let (cp, ri, vals) = (sym.col_ptr(), sym.row_idx(), a.val());
    (0..a.ncols()).flat_map(move |c| (cp[c]..cp[c + 1]).map(move |p| (ri[p], c, vals[p])))
}

/// y = A x for a compressed-column matrix.
pub fn matvec(a: &Sparse, x: &[f64], y: &mut [f64]) {
    y.iter_mut().for_each(|v| *v = 0.0);
    let sym = a.symbolic();
    let cp = sym.col_ptr();
    let ri = sym.row_idx();
    let vals = a.val();
    for c in 0..a.ncols() {
        let xc = x[c];
        if xc == 0.0 {
            continue;
        }
        for p in cp[c]..cp[c + 1] {
            y[ri[p]] += vals[p] * xc;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::Elastic;
    use crate::mesh::primitives::block;

    #[test]
    fn assembled_mass_is_density_times_volume_and_rayleigh_combines_k_and_m() {
        let mesh = block([0.0, 0.0, 0.0], [0.03, 0.02, 0.01], [3, 2, 2], ElementKind::C3D8I);
        let mat =
            Material { density: 7800.0, elastic: Elastic::Isotropic { youngs_modulus: 2e11, poisson_ratio: 0.3 } };
        let t = part_system("b", &mesh, &mat, None, Formulation::Condensed).unwrap();
        let total: f64 = t.m.iter().filter(|e| e.row % 3 == 0 && e.col % 3 == 0).map(|e| e.val).sum();
        assert!((total / (7800.0 * 0.03 * 0.02 * 0.01) - 1.0).abs() < 1e-12);
        let c = t.rayleigh(2.0, 1e-5);
        let sum_c: f64 = c.iter().map(|e| e.val).sum();
        let sum_k: f64 = t.k.iter().map(|e| e.val).sum();
        let sum_m: f64 = t.m.iter().map(|e| e.val).sum();
        assert!((sum_c - (2.0 * sum_m + 1e-5 * sum_k)).abs() < 1e-9 * sum_c.abs().max(1.0));
    }

    #[test]
    fn the_threaded_symmetric_product_matches_the_serial_one() {
        // a symmetric banded matrix large enough for the threaded path
        let n = 20_000;
        let mut t = Vec::new();
        for i in 0..n {
            t.push(Triplet::new(i, i, 4.0 + (i % 7) as f64));
            for k in [1usize, 3, 97] {
                if i + k < n {
                    let v = -1.0 / (1.0 + ((i * k) % 11) as f64);
                    t.push(Triplet::new(i, i + k, v));
                    t.push(Triplet::new(i + k, i, v));
                }
            }
        }
        let a = Sparse::try_new_from_triplets(n, n, &t).unwrap();
        let x1: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let x2: Vec<f64> = (0..n).map(|i| (i as f64 * 0.11).cos()).collect();
        let (mut r1, mut r2) = (vec![0.0; n], vec![0.0; n]);
        matvec(&a, &x1, &mut r1);
        matvec(&a, &x2, &mut r2);
        let (mut y1, mut y2) = (vec![0.0; n], vec![0.0; n]);
        sym_matvec2(&a, &x1, &x2, &mut y1, &mut y2);
        for i in 0..n {
            assert!((y1[i] - r1[i]).abs() < 1e-13 * (1.0 + r1[i].abs()), "row {i}");
            assert!((y2[i] - r2[i]).abs() < 1e-13 * (1.0 + r2[i].abs()), "row {i}");
        }
    }
}
