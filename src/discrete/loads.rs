//! Equivalent nodal forces of surface pressures and the lumped mass of the assembled
//! model.

use crate::case::Amplitude;
use crate::fem::element::lumped_mass;
use crate::fem::system::System;
use crate::mesh::{Assembly, Point};
use crate::model::{Model, SurfaceRef};

/// Consistent nodal forces (N) of a unit pressure (1 Pa) pushing into a surface, over the
/// full dofs of `asm` (3 per global node).
pub fn unit_pressure_forces(asm: &Assembly, s: &SurfaceRef, ndof: usize) -> Vec<f64> {
    let mut f = vec![0.0; ndof];
    let part = &asm.parts[s.part];
    let off = asm.node_offsets[s.part];
    let g = 1.0 / 3f64.sqrt();
    for &face in &s.faces {
        let nodes = part.elements[face.element].face_nodes(face.face);
        let x: Vec<Point> = nodes.iter().map(|&n| part.nodes[n]).collect();
        if x.len() == 3 {
            // linear triangle: a third of the area vector to each node
            let an = 0.5 * (x[1] - x[0]).cross(&(x[2] - x[0]));
            for &n in &nodes {
                for c in 0..3 {
                    f[3 * (off + n) + c] -= an[c] / 3.0;
                }
            }
            continue;
        }
        let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
        for (xi, eta) in [(-g, -g), (g, -g), (g, g), (-g, g)] {
            let mut dxi = Point::zeros();
            let mut deta = Point::zeros();
            for (k, (a, b)) in corners.iter().enumerate() {
                dxi += x[k] * (0.25 * a * (1.0 + b * eta));
                deta += x[k] * (0.25 * b * (1.0 + a * xi));
            }
            // outward area vector (face nodes run counter-clockwise seen from outside)
            let an = dxi.cross(&deta);
            for (k, (a, b)) in corners.iter().enumerate() {
                let nk = 0.25 * (1.0 + a * xi) * (1.0 + b * eta);
                for c in 0..3 {
                    f[3 * (off + nodes[k]) + c] -= nk * an[c];
                }
            }
        }
    }
    f
}

/// Lumped (row-sum) mass of every full dof of a system: element masses (times the
/// optional per-element density factors of mass scaling) on the nodal dofs, mass and
/// inertia on the reference points' dofs; bubble dofs carry none.
pub fn lumped_full_mass(model: &Model, sys: &System, density_factors: Option<&[Vec<f64>]>) -> Vec<f64> {
    let asm = &model.assembly;
    let mut m = vec![0.0; sys.full.ndof];
    for (pi, part) in asm.parts.iter().enumerate() {
        let rho = model.materials[&model.part_materials[pi]].density;
        let off = asm.node_offsets[pi];
        let mut x = Vec::with_capacity(8);
        for (e, el) in part.elements.iter().enumerate() {
            x.clear();
            x.extend(el.node_slice().iter().map(|&n| part.nodes[n]));
            let f = density_factors.map_or(1.0, |d| d[pi][e]);
            for (a, &mass) in lumped_mass(el.kind, &x, rho * f).iter().enumerate() {
                let n = el.nodes[a];
                for c in 0..3 {
                    m[3 * (off + n) + c] += mass;
                }
            }
        }
    }
    for (r, rp) in model.reference_points.iter().enumerate() {
        for d in 0..6 {
            m[sys.rp_offset + 6 * r + d] += if d < 3 { rp.mass } else { rp.inertia[d - 3] };
        }
    }
    m
}

/// Every pressure of the model as a reduced force vector at full magnitude (T^T f, N) with
/// its amplitude.
pub fn reduced_pressure_loads(model: &Model, sys: &System) -> Vec<(Vec<f64>, Amplitude)> {
    model
        .pressures
        .iter()
        .map(|p| {
            let full = unit_pressure_forces(&model.assembly, &p.surface, sys.full.ndof);
            let mut f = vec![0.0; sys.reduced_dofs];
            for (d, &v) in full.iter().enumerate() {
                if v != 0.0 {
                    for &(q, a) in &sys.t_rows[d] {
                        f[q] += a * v * p.magnitude;
                    }
                }
            }
            (f, p.amplitude.clone())
        })
        .collect()
}

/// A reduced dof whose velocity a prescribed motion imposes.
#[derive(Debug, Clone)]
pub struct Driven {
    pub dof: usize,
    /// m/s or rad/s, times the amplitude.
    pub velocity: f64,
    pub amplitude: Amplitude,
}

/// The driven dofs of a system built with driven motions, the free dofs (all others, in
/// order) and each dof's position among the free ones (`usize::MAX` for driven dofs).
pub fn driven_and_free(model: &Model, sys: &System) -> (Vec<Driven>, Vec<usize>, Vec<usize>) {
    let n = sys.reduced_dofs;
    let mut is_driven = vec![false; n];
    let driven = sys
        .prescribed
        .iter()
        .map(|&(dof, mi)| {
            is_driven[dof] = true;
            let mo = &model.motions[mi];
            Driven { dof, velocity: mo.velocity, amplitude: mo.amplitude.clone() }
        })
        .collect();
    let free: Vec<usize> = (0..n).filter(|&d| !is_driven[d]).collect();
    let mut pos = vec![usize::MAX; n];
    for (i, &d) in free.iter().enumerate() {
        pos[d] = i;
    }
    (driven, free, pos)
}
