//! Element quality: Jacobian determinants at the integration points (which must be
//! positive), the scaled Jacobian at the corners (1 for a perfect brick) and the aspect
//! ratio (longest over shortest edge).

use super::{shape, ElementKind, PartMesh, Point};
use nalgebra::Matrix3;

/// The Jacobian matrix dx/dparent of element `e` at parent point `p` (columns are the
/// derivatives of x with respect to each parent coordinate).
pub fn jacobian(mesh: &PartMesh, e: usize, p: [f64; 3]) -> Matrix3<f64> {
    let el = &mesh.elements[e];
    let d = shape::derivatives(el.kind, p);
    let mut j = Matrix3::zeros();
    for (a, &n) in el.node_slice().iter().enumerate() {
        let x: Point = mesh.nodes[n];
        for k in 0..3 {
            for r in 0..3 {
                j[(r, k)] += x[r] * d[a][k];
            }
        }
    }
    j
}

/// Smallest Jacobian determinant over the element's integration points, m^3 per unit
/// parent volume.
pub fn min_gauss_jacobian(mesh: &PartMesh, e: usize) -> f64 {
    shape::gauss_rule(mesh.elements[e].kind)
        .iter()
        .map(|(p, _)| jacobian(mesh, e, *p).determinant())
        .fold(f64::INFINITY, f64::min)
}

/// Volume of element `e`, m^3.
pub fn element_volume(mesh: &PartMesh, e: usize) -> f64 {
    shape::gauss_rule(mesh.elements[e].kind).iter().map(|(p, w)| w * jacobian(mesh, e, *p).determinant()).sum()
}

/// Smallest scaled Jacobian over the corners: the determinant of the unit edge vectors
/// that meet at each corner (1 for a rectangular brick, <= 0 for an inverted corner).
pub fn scaled_jacobian(mesh: &PartMesh, e: usize) -> f64 {
    let el = &mesh.elements[e];
    let corners = shape::node_coordinates(el.kind);
    let mut worst = f64::INFINITY;
    for c in corners {
        let j = jacobian(mesh, e, *c);
        let cols: Vec<f64> = (0..3).map(|k| j.column(k).norm()).collect();
        let denom = cols[0] * cols[1] * cols[2];
        let s = if denom > 0.0 { j.determinant() / denom } else { 0.0 };
        // the wedge's triangle corner angle is 90 degrees in parent space; normalise by
        // the ideal equilateral value so a regular wedge scores 1
        let s = if el.kind == ElementKind::C3D6 { (s / (3f64.sqrt() / 2.0)).min(1.0) } else { s };
        worst = worst.min(s);
    }
    worst
}

/// Longest edge over shortest edge.
pub fn aspect_ratio(mesh: &PartMesh, e: usize) -> f64 {
    let el = &mesh.elements[e];
    let edges: &[(usize, usize)] = match el.kind {
        ElementKind::C3D8 | ElementKind::C3D8I => {
            &[(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7)]
        }
        ElementKind::C3D6 => &[(0, 1), (1, 2), (2, 0), (3, 4), (4, 5), (5, 3), (0, 3), (1, 4), (2, 5)],
    };
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for &(a, b) in edges {
        let l = (mesh.nodes[el.nodes[a]] - mesh.nodes[el.nodes[b]]).norm();
        lo = lo.min(l);
        hi = hi.max(l);
    }
    if lo > 0.0 {
        hi / lo
    } else {
        f64::INFINITY
    }
}

/// Quality figures of a whole part.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PartQuality {
    pub min_scaled_jacobian: f64,
    pub max_aspect_ratio: f64,
    /// Smallest Jacobian determinant at any integration point.
    pub min_gauss_jacobian: f64,
    /// Element with the smallest integration-point Jacobian (0-based), if any.
    pub worst_element: Option<usize>,
}

/// Measures every element of a part.
pub fn part_quality(mesh: &PartMesh) -> PartQuality {
    let mut q = PartQuality {
        min_scaled_jacobian: f64::INFINITY,
        max_aspect_ratio: 0.0,
        min_gauss_jacobian: f64::INFINITY,
        worst_element: None,
    };
    for e in 0..mesh.elements.len() {
        q.min_scaled_jacobian = q.min_scaled_jacobian.min(scaled_jacobian(mesh, e));
        q.max_aspect_ratio = q.max_aspect_ratio.max(aspect_ratio(mesh, e));
        let g = min_gauss_jacobian(mesh, e);
        if g < q.min_gauss_jacobian {
            q.min_gauss_jacobian = g;
            q.worst_element = Some(e);
        }
    }
    q
}

/// The first element (0-based) with a non-positive Jacobian at an integration point.
pub fn first_inverted_element(mesh: &PartMesh) -> Option<usize> {
    (0..mesh.elements.len()).find(|&e| !(min_gauss_jacobian(mesh, e) > 0.0))
}
