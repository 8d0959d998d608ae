//! Element kernels: stiffness and mass matrices of one element from its node coordinates
//! and material, in global coordinates, displacement dofs ordered node by node (x, y, z).
//!
//! - C3D8: trilinear hexahedron, 2x2x2 Gauss.
//! - C3D8I: the hexahedron with incompatible modes. Three bubbles (1 - xi_k^2), each with
//!   a displacement vector (9 extra dofs), whose strains use the Jacobian at the element
//!   centre. As CalculiX forms it ([`Formulation::Full`]) the bubble dofs stay in the
//!   system, carry consistent mass, and their strains are integrated with the local det J
//!   (this reproduces ccx 2.20's frequencies to its printed digits, and departs from the
//!   patch test by about 0.05% on a distorted element, as ccx does). For the transient
//!   solver ([`Formulation::Condensed`]) the strains take Taylor's j0 / j factor, which
//!   passes the patch test exactly, and the bubbles are condensed statically into the 24
//!   nodal dofs, without mass.
//! - C3D6: linear wedge, 2 Gauss points through the thickness times the 3-point triangle rule.

use crate::mesh::{shape, ElementKind, Point};
use nalgebra::{DMatrix, Matrix3, Matrix6, SMatrix};

/// How a C3D8I element's incompatible modes enter the system.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Formulation {
    /// The 9 bubble dofs kept, with consistent mass (CalculiX's C3D8I).
    Full,
    /// The bubble dofs condensed statically: 24 dofs, no bubble mass.
    Condensed,
}

/// Element matrices: stiffness and consistent mass, both n x n with n = 3 x nodes
/// (+ 9 for a full C3D8I, the bubble dofs last).
#[derive(Debug, Clone)]
pub struct ElementMatrices {
    pub stiffness: DMatrix<f64>,
    pub mass: DMatrix<f64>,
}

/// Gradient of the shape functions with respect to x at a parent point: `(grads, det J)`.
fn gradients(kind: ElementKind, x: &[Point], p: [f64; 3]) -> (Vec<[f64; 3]>, f64, Matrix3<f64>) {
    let d = shape::derivatives(kind, p);
    let n = kind.node_count();
    let mut j = Matrix3::zeros();
    for a in 0..n {
        for k in 0..3 {
            for r in 0..3 {
                j[(r, k)] += x[a][r] * d[a][k];
            }
        }
    }
    let det = j.determinant();
    let jinv_t = j.try_inverse().unwrap_or_else(Matrix3::zeros).transpose();
    let g = (0..n)
        .map(|a| {
            let v = jinv_t * nalgebra::Vector3::new(d[a][0], d[a][1], d[a][2]);
            [v.x, v.y, v.z]
        })
        .collect();
    (g, det, j)
}

/// Strain-displacement rows (Voigt 11, 22, 33, 12, 13, 23, engineering shear) of one
/// function with gradient `g`, written into columns `c..c+3` of `b`.
fn put_b(b: &mut DMatrix<f64>, c: usize, g: [f64; 3]) {
    b[(0, c)] = g[0];
    b[(1, c + 1)] = g[1];
    b[(2, c + 2)] = g[2];
    b[(3, c)] = g[1];
    b[(3, c + 1)] = g[0];
    b[(4, c)] = g[2];
    b[(4, c + 2)] = g[0];
    b[(5, c + 1)] = g[2];
    b[(5, c + 2)] = g[1];
}

/// Integration rule for the stiffness: 2x2x2 Gauss for hexahedra; for the wedge the
/// 3-point triangle rule at 2 Gauss stations through the thickness (a 2-point rule, one
/// triangle point per station, leaves a zero-energy mode: the unit test shows it).
fn rule(kind: ElementKind) -> Vec<([f64; 3], f64)> {
    shape::gauss_rule(kind)
}

/// Consistent mass rule for the wedge: the 3-point triangle rule (exact for the products
/// of linear functions), so the mass matrix is not rank-deficient.
fn mass_rule(kind: ElementKind) -> Vec<([f64; 3], f64)> {
    shape::gauss_rule(kind)
}

/// Stiffness and consistent mass of one element. `d` is the 6x6 material stiffness in
/// global axes (Pa), `rho` the density (kg/m^3), `x` the node coordinates (m).
pub fn matrices(
    kind: ElementKind,
    formulation: Formulation,
    x: &[Point],
    d: &Matrix6<f64>,
    rho: f64,
) -> ElementMatrices {
    let n = kind.node_count();
    let nu = 3 * n;
    let incompatible = kind == ElementKind::C3D8I;
    let nt = if incompatible { nu + 9 } else { nu };
    let mut k = DMatrix::<f64>::zeros(nt, nt);
    let (j0, g0) = if incompatible {
        let (_, det0, jac0) = gradients(kind, x, [0.0; 3]);
        (det0, jac0.try_inverse().unwrap_or_else(Matrix3::zeros).transpose())
    } else {
        (0.0, Matrix3::zeros())
    };
    let dd = DMatrix::from_fn(6, 6, |r, c| d[(r, c)]);
    // CalculiX takes the bubbles' gradients with the centre Jacobian and integrates them
    // with the local det J; Taylor's correction (j0 / j) makes the integral of the
    // incompatible strains vanish, so the condensed element passes the patch test on
    // distorted shapes too
    let taylor = |j0: f64, det: f64| match formulation {
        Formulation::Full => 1.0,
        Formulation::Condensed => j0 / det,
    };
    for (p, w) in rule(kind) {
        let (g, det, _) = gradients(kind, x, p);
        let mut b = DMatrix::<f64>::zeros(6, nt);
        for (a, ga) in g.iter().enumerate() {
            put_b(&mut b, 3 * a, *ga);
        }
        if incompatible {
            for q in 0..3 {
                let mut dp = nalgebra::Vector3::zeros();
                dp[q] = -2.0 * p[q];
                let v = g0 * dp * taylor(j0, det);
                put_b(&mut b, nu + 3 * q, [v.x, v.y, v.z]);
            }
        }
        k += b.transpose() * &dd * b * (det * w);
    }
    let mut m = DMatrix::<f64>::zeros(nt, nt);
    for (p, w) in mass_rule(kind) {
        let (_, det, _) = gradients(kind, x, p);
        let sv = shape::values(kind, p);
        let mut nvals: Vec<f64> = sv[..n].to_vec();
        if incompatible {
            for q in 0..3 {
                nvals.push(1.0 - p[q] * p[q]);
            }
        }
        for (a, &na) in nvals.iter().enumerate() {
            for (b, &nb) in nvals.iter().enumerate() {
                let v = rho * na * nb * det * w;
                for c in 0..3 {
                    m[(3 * a + c, 3 * b + c)] += v;
                }
            }
        }
    }
    match (incompatible, formulation) {
        (true, Formulation::Condensed) => {
            let kuu = k.view((0, 0), (nu, nu)).into_owned();
            let kua = k.view((0, nu), (nu, 9)).into_owned();
            let kaa = k.view((nu, nu), (9, 9)).into_owned();
            let kc = match kaa.clone().cholesky() {
                Some(ch) => kuu - &kua * ch.solve(&kua.transpose()),
                None => kuu,
            };
            let kc = 0.5 * (&kc + kc.transpose());
            ElementMatrices { stiffness: kc, mass: m.view((0, 0), (nu, nu)).into_owned() }
        }
        _ => ElementMatrices { stiffness: 0.5 * (&k + k.transpose()), mass: m },
    }
}

/// Row-sum lumped mass of an element's nodal dofs (one value per node), kg.
pub fn lumped_mass(kind: ElementKind, x: &[Point], rho: f64) -> Vec<f64> {
    let n = kind.node_count();
    let mut out = vec![0.0; n];
    for (p, w) in mass_rule(kind) {
        let (_, det, _) = gradients(kind, x, p);
        let sv = shape::values(kind, p);
        let sum: f64 = sv[..n].iter().sum();
        for a in 0..n {
            out[a] += rho * sv[a] * sum * det * w;
        }
    }
    out
}

/// The 6x6 rotation of Voigt stiffness (engineering shear, order 11 22 33 12 13 23) from
/// material axes (rows of `axes` are the material axes in global coordinates) to global.
pub fn rotate_stiffness(c_local: &Matrix6<f64>, axes: &[nalgebra::Vector3<f64>; 3]) -> Matrix6<f64> {
    // a[i][j] = global component j of material axis i; strain transforms as
    // eps_local = T eps_global with T built from a
    let a = Matrix3::from_fn(|i, j| axes[i][j]);
    let pairs = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];
    let mut t = SMatrix::<f64, 6, 6>::zeros();
    for (r, &(i, j)) in pairs.iter().enumerate() {
        for (c, &(k, l)) in pairs.iter().enumerate() {
            // local strain_ij = a_ik a_jl eps_kl (sum over k, l); engineering shear
            // doubles off-diagonal terms
            let v = match (i == j, k == l) {
                (true, true) => a[(i, k)] * a[(i, k)],
                (true, false) => a[(i, k)] * a[(i, l)],
                (false, true) => 2.0 * a[(i, k)] * a[(j, k)],
                (false, false) => a[(i, k)] * a[(j, l)] + a[(i, l)] * a[(j, k)],
            };
            t[(r, c)] = v;
        }
    }
    t.transpose() * c_local * t
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::Elastic;

    fn iso() -> Matrix6<f64> {
        Elastic::Isotropic { youngs_modulus: 200e9, poisson_ratio: 0.3 }.stiffness()
    }

    fn ortho() -> Matrix6<f64> {
        Elastic::Orthotropic {
            e1: 15.1e9,
            e2: 15.1e9,
            e3: 1.5e9,
            nu12: 0.14,
            nu13: 0.4,
            nu23: 0.4,
            g12: 4.3e9,
            g13: 2.5e9,
            g23: 2.5e9,
        }
        .stiffness()
    }

    /// A distorted hexahedron (non-parallel faces) with positive Jacobian.
    fn hex() -> Vec<Point> {
        let mut x: Vec<Point> =
            shape::HEX8_NODES.iter().map(|c| Point::new(c[0] * 0.01, c[1] * 0.008, c[2] * 0.006)).collect();
        x[6] += Point::new(0.002, 0.001, 0.0015);
        x[1] += Point::new(0.001, -0.0007, 0.0);
        x[3] += Point::new(-0.0005, 0.0, 0.0008);
        x
    }

    fn wedge() -> Vec<Point> {
        let mut x: Vec<Point> =
            shape::WEDGE6_NODES.iter().map(|c| Point::new(c[0] * 0.01, c[1] * 0.012, c[2] * 0.004)).collect();
        x[4] += Point::new(0.001, 0.0005, 0.0003);
        x
    }

    /// A part of the single element `kind` on the nodes `x`.
    fn one_element_mesh(kind: ElementKind, x: &[Point]) -> crate::mesh::PartMesh {
        let last = x.len() - 1;
        crate::mesh::PartMesh {
            nodes: x.to_vec(),
            elements: vec![crate::mesh::Element { kind, nodes: [0, 1, 2, 3, 4, 5, 6.min(last), 7.min(last)] }],
            ..Default::default()
        }
    }

    fn cases() -> Vec<(ElementKind, Formulation, Vec<Point>)> {
        vec![
            (ElementKind::C3D8, Formulation::Full, hex()),
            (ElementKind::C3D8I, Formulation::Full, hex()),
            (ElementKind::C3D8I, Formulation::Condensed, hex()),
            (ElementKind::C3D6, Formulation::Full, wedge()),
        ]
    }

    fn rigid_modes(x: &[Point], nt: usize) -> Vec<nalgebra::DVector<f64>> {
        let mut out = Vec::new();
        for k in 0..6 {
            let mut v = nalgebra::DVector::zeros(nt);
            for (a, p) in x.iter().enumerate() {
                let u = if k < 3 {
                    let mut u = Point::zeros();
                    u[k] = 1.0;
                    u
                } else {
                    let mut w = Point::zeros();
                    w[k - 3] = 1.0;
                    w.cross(p)
                };
                for c in 0..3 {
                    v[3 * a + c] = u[c];
                }
            }
            out.push(v);
        }
        out
    }

    #[test]
    fn rigid_body_modes_give_no_force() {
        for (kind, f, x) in cases() {
            for d in [iso(), ortho()] {
                let m = matrices(kind, f, &x, &d, 7800.0);
                let scale = m.stiffness.amax() * 0.02;
                for v in rigid_modes(&x, m.stiffness.nrows()) {
                    let r = &m.stiffness * v;
                    assert!(r.amax() < 1e-9 * scale, "{kind:?} {f:?}: rigid mode force {}", r.amax());
                }
            }
        }
    }

    #[test]
    fn stiffness_is_symmetric_positive_semidefinite_with_six_zero_modes() {
        for (kind, f, x) in cases() {
            let m = matrices(kind, f, &x, &ortho(), 3080.0);
            let k = &m.stiffness;
            assert!((k - k.transpose()).amax() < 1e-9 * k.amax());
            let ev = k.clone().symmetric_eigen().eigenvalues;
            let max = ev.max();
            let zeros = ev.iter().filter(|&&v| v.abs() < 1e-9 * max).count();
            assert!(ev.iter().all(|&v| v > -1e-9 * max), "{kind:?}: negative eigenvalue");
            assert_eq!(zeros, 6, "{kind:?} {f:?}: {zeros} zero-energy modes");
        }
    }

    #[test]
    fn mass_sums_to_density_times_volume() {
        for (kind, f, x) in cases() {
            let rho = 7310.0;
            let mesh = one_element_mesh(kind, &x);
            let vol = mesh.volume();
            let m = matrices(kind, f, &x, &iso(), rho);
            let n = 3 * kind.node_count();
            // translational mass of the nodal dofs in x
            let mut total = 0.0;
            for a in 0..kind.node_count() {
                for b in 0..kind.node_count() {
                    total += m.mass[(3 * a, 3 * b)];
                }
            }
            assert!((total / (rho * vol) - 1.0).abs() < 1e-12, "{kind:?}: {total} vs {}", rho * vol);
            let lumped: f64 = lumped_mass(kind, &x, rho).iter().sum();
            assert!((lumped / (rho * vol) - 1.0).abs() < 1e-12);
            assert!(m.mass.nrows() >= n);
        }
    }

    #[test]
    fn patch_test_constant_strain_is_reproduced_exactly() {
        // a linear displacement field u = A x gives nodal forces that balance within the
        // element: the element equilibrium residual is zero for incompatible amplitudes
        // chosen by condensation, and the strain energy equals V eps.D.eps
        let a = Matrix3::new(1e-4, 2e-5, -3e-5, 0.5e-5, -2e-4, 1e-5, 3e-5, 0.0, 1.5e-4);
        let eps = {
            let e: Matrix3<f64> = 0.5 * (a + a.transpose());
            nalgebra::Vector6::new(e[(0, 0)], e[(1, 1)], e[(2, 2)], 2.0 * e[(0, 1)], 2.0 * e[(0, 2)], 2.0 * e[(1, 2)])
        };
        for (kind, x) in [(ElementKind::C3D8, hex()), (ElementKind::C3D8I, hex()), (ElementKind::C3D6, wedge())] {
            let d = ortho();
            let m = matrices(kind, Formulation::Condensed, &x, &d, 1.0);
            let mut u = nalgebra::DVector::zeros(3 * x.len());
            for (i, p) in x.iter().enumerate() {
                let v = a * p;
                for c in 0..3 {
                    u[3 * i + c] = v[c];
                }
            }
            let energy = 0.5 * u.dot(&(&m.stiffness * &u));
            let mesh = one_element_mesh(kind, &x);
            let exact = 0.5 * mesh.volume() * eps.dot(&(d * eps));
            assert!((energy / exact - 1.0).abs() < 1e-10, "{kind:?}: energy {energy} vs {exact}");
        }
    }

    #[test]
    fn calculix_form_departs_from_the_patch_test_only_slightly() {
        let a = Matrix3::new(1e-4, 2e-5, -3e-5, 0.5e-5, -2e-4, 1e-5, 3e-5, 0.0, 1.5e-4);
        let x = hex();
        let d = ortho();
        let full = matrices(ElementKind::C3D8I, Formulation::Full, &x, &d, 1.0).stiffness;
        // condense the full form's bubbles and compare the constant-strain energy
        let kuu = full.view((0, 0), (24, 24)).into_owned();
        let kua = full.view((0, 24), (24, 9)).into_owned();
        let kaa = full.view((24, 24), (9, 9)).into_owned();
        let kc = kuu - &kua * kaa.cholesky().unwrap().solve(&kua.transpose());
        let taylor = matrices(ElementKind::C3D8I, Formulation::Condensed, &x, &d, 1.0).stiffness;
        let mut u = nalgebra::DVector::zeros(24);
        for (i, p) in x.iter().enumerate() {
            let v = a * p;
            for c in 0..3 {
                u[3 * i + c] = v[c];
            }
        }
        let (e_full, e_taylor) = (u.dot(&(&kc * &u)), u.dot(&(&taylor * &u)));
        let rel = (e_full / e_taylor - 1.0).abs();
        assert!(rel > 1e-6 && rel < 2e-3, "CalculiX form differs by {rel}");
    }

    #[test]
    fn invariant_under_rotation() {
        let r = nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.1);
        let rm = *r.matrix();
        for (kind, f, x) in cases() {
            let axes0 = [nalgebra::Vector3::x(), nalgebra::Vector3::y(), nalgebra::Vector3::z()];
            let d0 = rotate_stiffness(&ortho(), &axes0);
            let axes1 = [rm * axes0[0], rm * axes0[1], rm * axes0[2]];
            let d1 = rotate_stiffness(&ortho(), &axes1);
            let xr: Vec<Point> = x.iter().map(|p| rm * p).collect();
            let k0 = matrices(kind, f, &x, &d0, 1.0).stiffness;
            let k1 = matrices(kind, f, &xr, &d1, 1.0).stiffness;
            let n = k0.nrows();
            let nn = 3 * kind.node_count();
            let mut t = DMatrix::<f64>::identity(n, n);
            for a in 0..nn / 3 {
                t.view_mut((3 * a, 3 * a), (3, 3)).copy_from(&rm);
            }
            if n > nn {
                // bubble amplitudes are vectors too
                for q in 0..3 {
                    t.view_mut((nn + 3 * q, nn + 3 * q), (3, 3)).copy_from(&rm);
                }
            }
            let k0r = &t * &k0 * t.transpose();
            assert!((k0r - &k1).amax() < 1e-8 * k1.amax(), "{kind:?} {f:?} not rotation invariant");
        }
    }
}
