//! Linear bulk viscosity, as Abaqus/Explicit's (its default coefficient 0.06 is what the
//! paper's run had): a pressure p = b1 rho c_d L_e (dV/dt)/V in every element, from the
//! volumetric strain rate at the element's centre (one point, as Abaqus' C3D8), with
//! c_d = sqrt(C_max / rho) the dilatational wave speed (C_max the largest normal stiffness
//! of the material) and L_e = V / (largest face area) the element's characteristic length
//! (its thickness across its thinnest direction). The nodal forces V p g (g the centroid
//! gradients of the shape functions) damp the volumetric ringing of the highest mesh
//! frequencies and leave rigid motion, shear and bending alone. Applied matrix-free, an
//! element at a time; in the energy account it is viscous dissipation.

use crate::mesh::{shape, Point};
use crate::model::Model;

/// Elements from which [`BulkViscosity::add_forces`] splits its work into [`PARTS`].
pub const PARALLEL_ELEMENTS: usize = 2048;

/// The fixed parts [`BulkViscosity::add_forces`] splits a large model's elements into
/// (two: the machine of BENCHMARKS.md has two cores, and the bits are those it always gave).
pub const PARTS: usize = 2;

/// The bulk viscosity of every element of a model.
pub struct BulkViscosity {
    /// For each element: its full nodal dofs' first index (3 n), its centroid gradients
    /// g_a (1/m) and the coefficient b1 rho c_d L_e V (N s / m).
    elements: Vec<(Vec<usize>, Vec<Point>, f64)>,
    /// Coefficient b1.
    pub coefficient: f64,
}

impl BulkViscosity {
    /// For coefficient `b1` (dimensionless); `density_factors` as mass scaling sets them.
    pub fn new(model: &Model, b1: f64, density_factors: Option<&[Vec<f64>]>) -> BulkViscosity {
        let asm = &model.assembly;
        let mut elements = Vec::new();
        for (pi, part) in asm.parts.iter().enumerate() {
            let mat = &model.materials[&model.part_materials[pi]];
            let c = crate::fem::assembly::material_stiffness(mat, model.orientations[pi].as_ref());
            let cmax = (0..3).map(|i| c[(i, i)]).fold(0.0, f64::max);
            let off = asm.node_offsets[pi];
            for (e, el) in part.elements.iter().enumerate() {
                let rho = mat.density * density_factors.map_or(1.0, |d| d[pi][e]);
                let nodes = el.node_slice();
                let x: Vec<Point> = nodes.iter().map(|&n| part.nodes[n]).collect();
                let centre = match el.kind {
                    crate::mesh::ElementKind::C3D6 => [1.0 / 3.0, 1.0 / 3.0, 0.0],
                    _ => [0.0, 0.0, 0.0],
                };
                let d = shape::derivatives(el.kind, centre);
                let mut jac = nalgebra::Matrix3::<f64>::zeros();
                for (a, xa) in x.iter().enumerate() {
                    for k in 0..3 {
                        for l in 0..3 {
                            jac[(k, l)] += xa[k] * d[a][l];
                        }
                    }
                }
                let Some(jinv) = jac.try_inverse() else { continue };
                let g: Vec<Point> = (0..x.len())
                    .map(|a| jinv.transpose() * nalgebra::Vector3::new(d[a][0], d[a][1], d[a][2]))
                    .collect();
                let volume = crate::mesh::quality::element_volume(part, e);
                let max_face = (0..el.kind.faces().len())
                    .map(|f| part.face_area(crate::mesh::Face { element: e, face: f }))
                    .fold(0.0, f64::max);
                if !(volume > 0.0 && max_face > 0.0 && rho > 0.0) {
                    continue;
                }
                let length = volume / max_face;
                let cd = (cmax / rho).sqrt();
                let dofs = nodes.iter().map(|&n| 3 * (off + n)).collect();
                elements.push((dofs, g, b1 * rho * cd * length * volume));
            }
        }
        BulkViscosity { elements, coefficient: b1 }
    }

    /// Adds the bulk-viscous forces (N, resisting) for the full velocities `v` (m/s) to `f`.
    /// From [`PARALLEL_ELEMENTS`] elements on, the elements are split into [`PARTS`] fixed
    /// parts: the first added into `f`, each other into a vector of its own, added to `f`
    /// in the parts' order, the parts computed on as many threads as there are (up to
    /// [`PARTS`]): so the bits depend neither on timing nor on the number of threads.
    pub fn add_forces(&self, v: &[f64], f: &mut [f64]) {
        self.add_forces_on(crate::fem::assembly::threads(), v, f);
    }

    /// [`Self::add_forces`] on `threads` threads (two or more: the parts at once).
    fn add_forces_on(&self, threads: usize, v: &[f64], f: &mut [f64]) {
        if self.elements.len() < PARALLEL_ELEMENTS {
            Self::add_element_forces(&self.elements, v, f);
            return;
        }
        let chunk = self.elements.len().div_ceil(PARTS);
        let (first, rest) = self.elements.split_at(chunk.min(self.elements.len()));
        let own = |els: &[(Vec<usize>, Vec<Point>, f64)]| {
            let mut g = vec![0.0; v.len()];
            Self::add_element_forces(els, v, &mut g);
            g
        };
        let parts: Vec<Vec<f64>> = if threads >= 2 {
            std::thread::scope(|s| {
                let handles: Vec<_> = rest.chunks(chunk).map(|els| s.spawn(move || own(els))).collect();
                Self::add_element_forces(first, v, f);
                handles.into_iter().map(|h| h.join().expect("a bulk viscosity thread panicked")).collect()
            })
        } else {
            Self::add_element_forces(first, v, f);
            rest.chunks(chunk).map(own).collect()
        };
        for g in parts {
            for (a, b) in f.iter_mut().zip(g) {
                *a += b;
            }
        }
    }

    fn add_element_forces(elements: &[(Vec<usize>, Vec<Point>, f64)], v: &[f64], f: &mut [f64]) {
        for (dofs, g, coef) in elements {
            let mut rate = 0.0;
            for (&d, ga) in dofs.iter().zip(g) {
                rate += ga.x * v[d] + ga.y * v[d + 1] + ga.z * v[d + 2];
            }
            let p = coef * rate;
            for (&d, ga) in dofs.iter().zip(g) {
                f[d] -= p * ga.x;
                f[d + 1] -= p * ga.y;
                f[d + 2] -= p * ga.z;
            }
        }
    }

    /// The largest fraction of critical damping it gives an element's highest mode
    /// (b1: Abaqus' reduction of the stable step, dt = (2 / w)(sqrt(1 + b1^2) - b1)).
    pub fn damping_ratio(&self) -> f64 {
        if self.elements.is_empty() {
            0.0
        } else {
            self.coefficient
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A steel block of `size` (m) in `divisions` elements, with the bulk viscosity.
    fn block_of(size: [f64; 3], divisions: [usize; 3]) -> Model {
        let text = format!(
            r#"
[case]
name = "bulk"
description = "bulk viscosity"
[materials.steel]
density = 7850.0
elastic.isotropic = {{ youngs_modulus = 210.0e9, poisson_ratio = 0.3 }}
[parts.block]
mesh.box = {{ origin = [0.0, 0.0, 0.0], size = {size:?}, divisions = {divisions:?}, element = "C3D8I" }}
material = "steel"
[solver]
method = "explicit"
end_time = 0.001
damping = {{ rayleigh_alpha = 0.0, rayleigh_beta = 0.0, bulk_viscosity = 0.06 }}
[output]
history_rate = 1000.0
mesh_rate = 100.0
"#
        );
        let case = crate::case::parse(&text, std::path::Path::new("bulk.toml")).expect("case");
        Model::build(&case).expect("model")
    }

    fn block() -> Model {
        block_of([0.02, 0.01, 0.005], [2, 2, 1])
    }

    fn forces(m: &Model, b: &BulkViscosity, v: impl Fn(Point) -> Point) -> Vec<f64> {
        let nodes = &m.assembly.parts[0].nodes;
        let vf: Vec<f64> = nodes.iter().flat_map(|x| v(*x).iter().copied().collect::<Vec<_>>()).collect();
        let mut f = vec![0.0; vf.len()];
        b.add_forces(&vf, &mut f);
        f
    }

    #[test]
    fn the_forces_of_a_large_model_have_the_same_bits_on_one_thread_or_two() {
        // a block of 4,096 elements: past the split into parts
        let m = block_of([0.08, 0.08, 0.04], [16, 16, 16]);
        let b = BulkViscosity::new(&m, 0.06, None);
        assert!(b.elements.len() >= PARALLEL_ELEMENTS);
        let nodes = &m.assembly.parts[0].nodes;
        // a dilatation with a wave on it, so that every element has its own rate
        let v: Vec<f64> =
            nodes.iter().flat_map(|x| [x.x * (1.0 + (40.0 * x.y).sin()), x.y * (30.0 * x.z).cos(), x.z]).collect();
        let on = |threads: usize| {
            let mut f = vec![0.5; v.len()];
            b.add_forces_on(threads, &v, &mut f);
            f
        };
        let one = on(1);
        assert!(one.iter().any(|&x| (x - 0.5).abs() > 1e-6), "no forces");
        for threads in [2, 3, 8] {
            let f = on(threads);
            assert!(one.iter().zip(&f).all(|(a, b)| a.to_bits() == b.to_bits()), "{threads} threads: other bits");
        }
    }

    #[test]
    fn rigid_motion_and_shear_are_not_damped_and_a_dilatation_is() {
        let m = block();
        let b = BulkViscosity::new(&m, 0.06, None);
        let max = |f: &[f64]| f.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let rigid = forces(&m, &b, |x| Point::new(1.0 - 3.0 * x.y, 2.0 + 3.0 * x.x, 0.5));
        let shear = forces(&m, &b, |x| Point::new(0.7 * x.y, 0.0, 0.0));
        let rate = 0.1; // 1/s along each axis: dV/dt / V = 0.3
        let dil = forces(&m, &b, |x| x * rate);
        assert!(max(&rigid) < 1e-9 * max(&dil) && max(&shear) < 1e-9 * max(&dil), "{} {}", max(&rigid), max(&shear));
        // the dissipated power: sum over elements of b1 rho c_d L_e V (3 rate)^2
        let nodes = &m.assembly.parts[0].nodes;
        let power: f64 = -nodes
            .iter()
            .enumerate()
            .map(|(i, x)| (x * rate).dot(&Point::new(dil[3 * i], dil[3 * i + 1], dil[3 * i + 2])))
            .sum::<f64>();
        let c = crate::fem::assembly::material_stiffness(&m.materials["steel"], None);
        let cd = (c[(0, 0)] / 7850.0).sqrt();
        // four 10 x 5 x 5 mm elements: L_e = V / 50 mm^2 = 5 mm
        let expected = 4.0 * 0.06 * 7850.0 * cd * 0.005 * 2.5e-7 * (3.0 * rate).powi(2);
        assert!((power / expected - 1.0).abs() < 1e-9, "power {power} vs {expected}");
    }
}
