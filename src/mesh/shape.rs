//! Shape functions of the 8-node hexahedron and the 6-node wedge, their derivatives in the
//! parent coordinates, and the Gauss rules used to integrate over them.
//!
//! Parent coordinates: hexahedron (xi, eta, zeta) in [-1, 1]^3 with Abaqus node order;
//! wedge (r, s) on the unit triangle times zeta in [-1, 1].

use super::ElementKind;

/// Parent coordinates of the 8 hexahedron nodes, Abaqus order.
pub const HEX8_NODES: [[f64; 3]; 8] = [
    [-1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0],
    [1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [-1.0, -1.0, 1.0],
    [1.0, -1.0, 1.0],
    [1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0],
];

/// Parent coordinates of the 6 wedge nodes (r, s, zeta), Abaqus order.
pub const WEDGE6_NODES: [[f64; 3]; 6] =
    [[0.0, 0.0, -1.0], [1.0, 0.0, -1.0], [0.0, 1.0, -1.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]];

/// Shape function values at `p` (first `kind.node_count()` entries used).
pub fn values(kind: ElementKind, p: [f64; 3]) -> [f64; 8] {
    let mut n = [0.0; 8];
    match kind {
        ElementKind::C3D8 | ElementKind::C3D8I => {
            for (a, c) in HEX8_NODES.iter().enumerate() {
                n[a] = 0.125 * (1.0 + c[0] * p[0]) * (1.0 + c[1] * p[1]) * (1.0 + c[2] * p[2]);
            }
        }
        ElementKind::C3D6 => {
            let t = [1.0 - p[0] - p[1], p[0], p[1]];
            for a in 0..3 {
                n[a] = 0.5 * t[a] * (1.0 - p[2]);
                n[a + 3] = 0.5 * t[a] * (1.0 + p[2]);
            }
        }
    }
    n
}

/// Derivatives of the shape functions with respect to the parent coordinates at `p`:
/// `d[a][k]` = dN_a / d(parent coordinate k).
pub fn derivatives(kind: ElementKind, p: [f64; 3]) -> [[f64; 3]; 8] {
    let mut d = [[0.0; 3]; 8];
    match kind {
        ElementKind::C3D8 | ElementKind::C3D8I => {
            for (a, c) in HEX8_NODES.iter().enumerate() {
                let f = [1.0 + c[0] * p[0], 1.0 + c[1] * p[1], 1.0 + c[2] * p[2]];
                d[a] = [0.125 * c[0] * f[1] * f[2], 0.125 * c[1] * f[0] * f[2], 0.125 * c[2] * f[0] * f[1]];
            }
        }
        ElementKind::C3D6 => {
            let t = [1.0 - p[0] - p[1], p[0], p[1]];
            let dt = [[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]];
            for a in 0..3 {
                for (off, sz) in [(0usize, -1.0f64), (3, 1.0)] {
                    let fz = 0.5 * (1.0 + sz * p[2]);
                    d[a + off] = [dt[a][0] * fz, dt[a][1] * fz, 0.5 * sz * t[a]];
                }
            }
        }
    }
    d
}

/// A Gauss rule: points in parent coordinates and their weights.
pub fn gauss_rule(kind: ElementKind) -> Vec<([f64; 3], f64)> {
    let g = 1.0 / 3f64.sqrt();
    match kind {
        ElementKind::C3D8 | ElementKind::C3D8I => {
            HEX8_NODES.iter().map(|c| ([c[0] * g, c[1] * g, c[2] * g], 1.0)).collect()
        }
        ElementKind::C3D6 => {
            // 3-point triangle rule times 2-point Gauss in zeta
            let tri = [[1.0 / 6.0, 1.0 / 6.0], [2.0 / 3.0, 1.0 / 6.0], [1.0 / 6.0, 2.0 / 3.0]];
            let mut r = Vec::new();
            for z in [-g, g] {
                for t in tri {
                    r.push(([t[0], t[1], z], 1.0 / 6.0));
                }
            }
            r
        }
    }
}

/// Parent coordinates of the nodes of an element kind.
pub fn node_coordinates(kind: ElementKind) -> &'static [[f64; 3]] {
    match kind {
        ElementKind::C3D8 | ElementKind::C3D8I => &HEX8_NODES,
        ElementKind::C3D6 => &WEDGE6_NODES,
    }
}
