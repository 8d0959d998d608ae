//! Building blocks of the structured mesh generators: 2-D quadrilateral patches (grids,
//! polar sectors, O-grids around holes, filled disks) merged at shared edges, then extruded
//! along z into hexahedra with a keep-mask per cell and layer.
//!
//! Every part of the brake corner is prismatic along the disc axis in pieces, so one 2-D
//! cross-section with tagged cells plus a list of z levels describes it.

use super::{Element, ElementKind, PartMesh, Point};
use std::collections::HashMap;

/// 2-D point (x, y), m.
pub type P2 = [f64; 2];

/// What a 2-D cell is, so that extrusion can keep or drop it layer by layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Tag {
    /// Region of the cross-section (generator-specific).
    pub region: u32,
    /// Row index within the region (radial or y), for masks such as vanes.
    pub i: u32,
    /// Column index within the region (angular or x).
    pub j: u32,
}

impl Tag {
    pub fn region(region: u32) -> Self {
        Tag { region, i: 0, j: 0 }
    }
}

/// A 2-D mesh of quadrilaterals with tagged cells. Quads run counter-clockwise.
#[derive(Debug, Clone, Default)]
pub struct Quad2 {
    pub points: Vec<P2>,
    pub quads: Vec<[usize; 4]>,
    pub tags: Vec<Tag>,
}

fn lerp(a: P2, b: P2, t: f64) -> P2 {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]
}

/// Evenly spaced values from `a` to `b` with `n` intervals (n + 1 values).
pub fn levels(a: f64, b: f64, n: usize) -> Vec<f64> {
    let n = n.max(1);
    (0..=n).map(|i| a + (b - a) * i as f64 / n as f64).collect()
}

/// Concatenates level lists that share their end points.
pub fn join_levels(parts: &[Vec<f64>]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for p in parts {
        for &v in p {
            if out.last().is_none_or(|&l| (v - l).abs() > 1e-12) {
                out.push(v);
            }
        }
    }
    out
}

impl Quad2 {
    /// Appends another patch, merging points that coincide within `tol` metres.
    pub fn merge(&mut self, other: &Quad2, tol: f64) {
        let key = |p: P2| ((p[0] / tol).round() as i64, (p[1] / tol).round() as i64);
        let mut index: HashMap<(i64, i64), usize> = HashMap::new();
        for (i, &p) in self.points.iter().enumerate() {
            index.insert(key(p), i);
        }
        let mut map = Vec::with_capacity(other.points.len());
        for &p in &other.points {
            let k = key(p);
            // look in the neighbouring cells too, so points straddling a cell edge merge
            let mut found = None;
            'search: for dx in -1..=1 {
                for dy in -1..=1 {
                    if let Some(&i) = index.get(&(k.0 + dx, k.1 + dy)) {
                        let q = self.points[i];
                        if (q[0] - p[0]).abs() <= tol && (q[1] - p[1]).abs() <= tol {
                            found = Some(i);
                            break 'search;
                        }
                    }
                }
            }
            let i = found.unwrap_or_else(|| {
                self.points.push(p);
                index.insert(k, self.points.len() - 1);
                self.points.len() - 1
            });
            map.push(i);
        }
        for (q, t) in other.quads.iter().zip(&other.tags) {
            self.quads.push([map[q[0]], map[q[1]], map[q[2]], map[q[3]]]);
            self.tags.push(*t);
        }
    }

    /// A structured grid of `rows x cols` cells whose points come from `f(i, j)`, i along the
    /// first and j along the second parameter. Cells are oriented counter-clockwise
    /// whatever the mapping's handedness.
    pub fn structured(ni: usize, nj: usize, region: u32, f: impl Fn(usize, usize) -> P2) -> Quad2 {
        let mut q = Quad2::default();
        for i in 0..=ni {
            for j in 0..=nj {
                q.points.push(f(i, j));
            }
        }
        let id = |i: usize, j: usize| i * (nj + 1) + j;
        for i in 0..ni {
            for j in 0..nj {
                let mut c = [id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)];
                if signed_area(&q.points, &c) < 0.0 {
                    c.reverse();
                }
                q.quads.push(c);
                q.tags.push(Tag { region, i: i as u32, j: j as u32 });
            }
        }
        q
    }

    /// A Cartesian grid over the given x and y levels.
    pub fn grid(xs: &[f64], ys: &[f64], region: u32) -> Quad2 {
        Quad2::structured(ys.len() - 1, xs.len() - 1, region, |i, j| [xs[j], ys[i]])
    }

    /// A polar grid about `centre`: radii `rs` (tag i) by angles `thetas` (rad, tag j).
    pub fn polar(centre: P2, rs: &[f64], thetas: &[f64], region: u32) -> Quad2 {
        Quad2::structured(rs.len() - 1, thetas.len() - 1, region, |i, j| {
            [centre[0] + rs[i] * thetas[j].cos(), centre[1] + rs[i] * thetas[j].sin()]
        })
    }

    /// A ring of cells between two closed polylines with the same number of points,
    /// `layers` cells thick (tag i is the layer, j the segment).
    pub fn blend_ring(inner: &[P2], outer: &[P2], layers: usize, region: u32) -> Quad2 {
        let n = inner.len();
        assert_eq!(n, outer.len(), "blend_ring needs polylines of equal length");
        let mut q = Quad2::default();
        for l in 0..=layers {
            let t = l as f64 / layers as f64;
            for k in 0..n {
                q.points.push(lerp(inner[k], outer[k], t));
            }
        }
        for l in 0..layers {
            for k in 0..n {
                let k1 = (k + 1) % n;
                let mut c = [l * n + k, l * n + k1, (l + 1) * n + k1, (l + 1) * n + k];
                if signed_area(&q.points, &c) < 0.0 {
                    c.reverse();
                }
                q.quads.push(c);
                q.tags.push(Tag { region, i: l as u32, j: k as u32 });
            }
        }
        q
    }

    /// An O-grid between a circular hole (centre, radius) and a closed outer polyline: each
    /// outer point is joined to its radial projection on the hole.
    pub fn ogrid_around_hole(outer: &[P2], centre: P2, radius: f64, layers: usize, region: u32) -> Quad2 {
        let inner = hole_points(outer, centre, radius);
        Quad2::blend_ring(&inner, outer, layers, region)
    }

    /// A filled disk: a square core of `n_side x n_side` cells (region `core`) and a ring of
    /// `layers` cells (region `ring`) out to the circle. The circle's points are the radial
    /// projections of a square's uniformly spaced boundary points, so the disk matches the
    /// hole of [`Quad2::square_with_hole`] with the same `n_side`.
    pub fn disk(centre: P2, radius: f64, n_side: usize, layers: usize, core: u32, ring: u32) -> Quad2 {
        let h = 0.45 * radius;
        let mut q = Quad2::structured(n_side, n_side, core, |i, j| {
            let u = -1.0 + 2.0 * j as f64 / n_side as f64;
            let v = -1.0 + 2.0 * i as f64 / n_side as f64;
            [centre[0] + h * u, centre[1] + h * v]
        });
        let sq = square_loop(centre, h, h, n_side, n_side);
        let circle = hole_points(&sq, centre, radius);
        q.merge(&Quad2::blend_ring(&sq, &circle, layers, ring), 1e-9 * radius.max(1e-3));
        q
    }

    /// A square of half-width `half` about `centre` with a round hole of `radius`: an O-grid
    /// whose outer edge has `n_side` uniform segments per side.
    pub fn square_with_hole(centre: P2, half: f64, radius: f64, n_side: usize, layers: usize, region: u32) -> Quad2 {
        let outer = square_loop(centre, half, half, n_side, n_side);
        Quad2::ogrid_around_hole(&outer, centre, radius, layers, region)
    }

    /// Centroid of cell `c`.
    pub fn centroid(&self, c: usize) -> P2 {
        let q = self.quads[c];
        let mut s = [0.0, 0.0];
        for &i in &q {
            s[0] += self.points[i][0] / 4.0;
            s[1] += self.points[i][1] / 4.0;
        }
        s
    }
}

/// The closed counter-clockwise boundary of a rectangle with `nx` segments on the bottom
/// and top sides and `ny` on the left and right, starting at the bottom-left corner.
pub fn square_loop(centre: P2, hx: f64, hy: f64, nx: usize, ny: usize) -> Vec<P2> {
    let (x0, x1, y0, y1) = (centre[0] - hx, centre[0] + hx, centre[1] - hy, centre[1] + hy);
    let mut pts = Vec::new();
    for k in 0..nx {
        pts.push(lerp([x0, y0], [x1, y0], k as f64 / nx as f64));
    }
    for k in 0..ny {
        pts.push(lerp([x1, y0], [x1, y1], k as f64 / ny as f64));
    }
    for k in 0..nx {
        pts.push(lerp([x1, y1], [x0, y1], k as f64 / nx as f64));
    }
    for k in 0..ny {
        pts.push(lerp([x0, y1], [x0, y0], k as f64 / ny as f64));
    }
    pts
}

/// The closed counter-clockwise boundary of the rectangle `[x0, x1, y0, y1]` with `nx`
/// segments along x and `ny` along y, starting at (x0, y0).
pub fn rect_loop(bounds: [f64; 4], nx: usize, ny: usize) -> Vec<P2> {
    let [x0, x1, y0, y1] = bounds;
    let c = [0.5 * (x0 + x1), 0.5 * (y0 + y1)];
    square_loop(c, 0.5 * (x1 - x0), 0.5 * (y1 - y0), nx, ny)
}

/// Points on the circle (centre `c`, radius `r`) matched to the points of a closed
/// counter-clockwise polyline around it: the polyline's corners (turns of more than 20
/// degrees) go to their radial projections, and the points between two corners are spread
/// evenly in angle between them. Two loops of the same shape and counts give the same
/// points, so O-grids and filled disks built from them join.
pub fn hole_points(outer: &[P2], c: P2, r: f64) -> Vec<P2> {
    // the angles of the corners' projections, then the points between two corners spread
    // so that the hole's edges are as even as the corners allow: each side gets a share
    // of the circle proportional to its number of segments, blended half-way with the
    // share its projection spans (which keeps the quads between polyline and hole from
    // shearing near the corners)
    let n = outer.len();
    let angle = |p: P2| (p[1] - c[1]).atan2(p[0] - c[0]);
    let mut corners: Vec<usize> = (0..n)
        .filter(|&k| {
            let a = outer[(k + n - 1) % n];
            let b = outer[k];
            let d = outer[(k + 1) % n];
            let (u, v) = ([b[0] - a[0], b[1] - a[1]], [d[0] - b[0], d[1] - b[1]]);
            let cross = u[0] * v[1] - u[1] * v[0];
            let dot = u[0] * v[0] + u[1] * v[1];
            cross.atan2(dot).abs() > 20f64.to_radians()
        })
        .collect();
    if corners.len() < 2 {
        corners = vec![0];
    }
    let two_pi = 2.0 * std::f64::consts::PI;
    let m = corners.len();
    // projected angle of every corner, unwrapped to increase from the first
    let a_first = angle(outer[corners[0]]);
    let mut proj = Vec::with_capacity(m + 1);
    for ci in 0..m {
        let mut a = angle(outer[corners[ci]]);
        while ci > 0 && a <= proj[ci - 1] {
            a += two_pi;
        }
        proj.push(a);
    }
    proj.push(a_first + two_pi);
    // segment counts per side and the blended corner angles
    let seg = |ci: usize| -> usize {
        let k0 = corners[ci];
        let k1 = if ci + 1 < m { corners[ci + 1] } else { corners[0] + n };
        k1 - k0
    };
    let mut blended = vec![a_first];
    for ci in 0..m {
        let even = two_pi * seg(ci) as f64 / n as f64;
        let spanned = proj[ci + 1] - proj[ci];
        blended.push(blended[ci] + 0.5 * (even + spanned));
    }
    // rescale so the blended corners close the circle
    let total = blended[m] - blended[0];
    let mut out = vec![[0.0; 2]; n];
    for ci in 0..m {
        let k0 = corners[ci];
        let k1 = k0 + seg(ci);
        let a0 = a_first + (blended[ci] - a_first) * two_pi / total;
        let a1 = a_first + (blended[ci + 1] - a_first) * two_pi / total;
        for k in k0..k1 {
            let t = (k - k0) as f64 / (k1 - k0) as f64;
            let a = a0 + (a1 - a0) * t;
            out[k % n] = [c[0] + r * a.cos(), c[1] + r * a.sin()];
        }
    }
    out
}

fn signed_area(pts: &[P2], q: &[usize; 4]) -> f64 {
    let mut a = 0.0;
    for k in 0..4 {
        let p = pts[q[k]];
        let r = pts[q[(k + 1) % 4]];
        a += p[0] * r[1] - r[0] * p[1];
    }
    0.5 * a
}

/// Extrudes a cross-section along z through `zs` (increasing), keeping cell `c` in layer
/// `k` (between `zs[k]` and `zs[k+1]`) where `keep(tag, centroid, k)` says so. Only nodes
/// that kept cells use are created. Elements are C3D8I hexahedra with positive volume.
pub fn extrude(q: &Quad2, zs: &[f64], keep: impl Fn(Tag, P2, usize) -> bool) -> PartMesh {
    extrude_mapped(q, zs, keep, |p, z| Point::new(p[0], p[1], z))
}

/// As [`extrude`], with the 3-D position of a node given by `map(point, z)`; the map must
/// keep each column of nodes in z order and preserve orientation.
pub fn extrude_mapped(
    q: &Quad2,
    zs: &[f64],
    keep: impl Fn(Tag, P2, usize) -> bool,
    map: impl Fn(P2, f64) -> Point,
) -> PartMesh {
    let np = q.points.len();
    let mut node_of: Vec<Option<usize>> = vec![None; np * zs.len()];
    let mut mesh = PartMesh::default();
    for k in 0..zs.len() - 1 {
        for (c, quad) in q.quads.iter().enumerate() {
            if !keep(q.tags[c], q.centroid(c), k) {
                continue;
            }
            let mut nodes = [0usize; 8];
            for (l, &p) in quad.iter().enumerate() {
                for (layer, slot) in [(k, l), (k + 1, l + 4)] {
                    let key = layer * np + p;
                    let id = *node_of[key].get_or_insert_with(|| {
                        mesh.nodes.push(map(q.points[p], zs[layer]));
                        mesh.nodes.len() - 1
                    });
                    nodes[slot] = id;
                }
            }
            mesh.elements.push(Element { kind: ElementKind::C3D8I, nodes });
        }
    }
    mesh
}

/// Merges nodes of a part that coincide within `tol` metres and renumbers the elements.
pub fn merge_coincident_nodes(mesh: &mut PartMesh, tol: f64) {
    let key = |p: &Point| ((p.x / tol).round() as i64, (p.y / tol).round() as i64, (p.z / tol).round() as i64);
    let mut index: HashMap<(i64, i64, i64), usize> = HashMap::new();
    let mut map = vec![0usize; mesh.nodes.len()];
    let mut nodes = Vec::new();
    for (i, p) in mesh.nodes.iter().enumerate() {
        let k = key(p);
        let mut found = None;
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(&j) = index.get(&(k.0 + dx, k.1 + dy, k.2 + dz)) {
                        let q: &Point = &nodes[j];
                        if (q - p).amax() <= tol {
                            found = Some(j);
                            break 'search;
                        }
                    }
                }
            }
        }
        map[i] = found.unwrap_or_else(|| {
            nodes.push(*p);
            index.insert(k, nodes.len() - 1);
            nodes.len() - 1
        });
    }
    mesh.nodes = nodes;
    for e in &mut mesh.elements {
        let n = e.kind.node_count();
        for v in &mut e.nodes[..n] {
            *v = map[*v];
        }
    }
    for set in mesh.node_sets.values_mut() {
        for v in set.iter_mut() {
            *v = map[*v];
        }
        set.sort_unstable();
        set.dedup();
    }
}
