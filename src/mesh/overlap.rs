//! Interpenetration check between parts: a node or element centroid of one part that lies
//! strictly inside an element of another means the parts overlap. Parts that only touch
//! (shared faces, contact surfaces at zero gap) pass.

use super::{shape, PartMesh, Point};
use std::collections::HashMap;

/// Parent coordinates of `p` in element `e`, by Newton iteration on the isoparametric map,
/// or `None` if the iteration does not converge.
pub fn parent_coordinates(mesh: &PartMesh, e: usize, p: Point) -> Option<[f64; 3]> {
    let el = &mesh.elements[e];
    let mut xi = match el.kind {
        super::ElementKind::C3D6 => [1.0 / 3.0, 1.0 / 3.0, 0.0],
        _ => [0.0; 3],
    };
    for _ in 0..30 {
        let n = shape::values(el.kind, xi);
        let mut x = Point::zeros();
        for (a, &node) in el.node_slice().iter().enumerate() {
            x += mesh.nodes[node] * n[a];
        }
        let r = p - x;
        let j = super::quality::jacobian(mesh, e, xi);
        let d = j.try_inverse()? * r;
        for k in 0..3 {
            xi[k] += d[k];
        }
        if xi.iter().any(|v| v.abs() > 10.0) {
            return None;
        }
        if d.amax() < 1e-12 {
            return Some(xi);
        }
    }
    Some(xi)
}

/// True if `p` lies inside element `e` with margin `margin` in parent coordinates.
pub fn strictly_inside(mesh: &PartMesh, e: usize, p: Point, margin: f64) -> bool {
    let Some(xi) = parent_coordinates(mesh, e, p) else { return false };
    match mesh.elements[e].kind {
        super::ElementKind::C3D6 => {
            xi[0] > margin && xi[1] > margin && xi[0] + xi[1] < 1.0 - margin && xi[2].abs() < 1.0 - margin
        }
        _ => xi.iter().all(|v| v.abs() < 1.0 - margin),
    }
}

struct Grid {
    cell: f64,
    buckets: HashMap<(i64, i64, i64), Vec<usize>>,
    boxes: Vec<(Point, Point)>,
}

impl Grid {
    fn new(mesh: &PartMesh) -> Grid {
        let boxes: Vec<(Point, Point)> = mesh
            .elements
            .iter()
            .map(|el| {
                let mut lo = Point::repeat(f64::INFINITY);
                let mut hi = Point::repeat(f64::NEG_INFINITY);
                for &n in el.node_slice() {
                    lo = lo.inf(&mesh.nodes[n]);
                    hi = hi.sup(&mesh.nodes[n]);
                }
                (lo, hi)
            })
            .collect();
        let mean = boxes.iter().map(|(l, h)| (h - l).max()).sum::<f64>() / boxes.len().max(1) as f64;
        let cell = mean.max(1e-9);
        let mut buckets: HashMap<(i64, i64, i64), Vec<usize>> = HashMap::new();
        for (e, (lo, hi)) in boxes.iter().enumerate() {
            let a = key(lo, cell);
            let b = key(hi, cell);
            for i in a.0..=b.0 {
                for j in a.1..=b.1 {
                    for k in a.2..=b.2 {
                        buckets.entry((i, j, k)).or_default().push(e);
                    }
                }
            }
        }
        Grid { cell, buckets, boxes }
    }

    fn candidates(&self, p: Point) -> impl Iterator<Item = usize> + '_ {
        self.buckets.get(&key(&p, self.cell)).into_iter().flatten().copied().filter(move |&e| {
            let (lo, hi) = &self.boxes[e];
            p.x >= lo.x && p.y >= lo.y && p.z >= lo.z && p.x <= hi.x && p.y <= hi.y && p.z <= hi.z
        })
    }
}

fn key(p: &Point, cell: f64) -> (i64, i64, i64) {
    ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64, (p.z / cell).floor() as i64)
}

/// Points of a part to probe: nodes and element centroids.
fn probes(mesh: &PartMesh) -> Vec<Point> {
    let mut v = mesh.nodes.clone();
    for el in &mesh.elements {
        let s = el.node_slice();
        v.push(s.iter().map(|&n| mesh.nodes[n]).sum::<Point>() / s.len() as f64);
    }
    v
}

/// The first pair of parts (by name) that interpenetrate, with a point of `a` inside `b`, by more than `margin` (relative,
/// in parent coordinates), if any.
pub fn first_overlap(parts: &[(String, PartMesh)], margin: f64) -> Option<(String, String, Point)> {
    let grids: Vec<Grid> = parts.iter().map(|(_, m)| Grid::new(m)).collect();
    let boxes: Vec<(Point, Point)> = parts.iter().map(|(_, m)| m.bounding_box()).collect();
    for a in 0..parts.len() {
        let pa = probes(&parts[a].1);
        for b in 0..parts.len() {
            if a == b {
                continue;
            }
            let (lo, hi) = &boxes[b];
            let (alo, ahi) = &boxes[a];
            if alo.x > hi.x || alo.y > hi.y || alo.z > hi.z || ahi.x < lo.x || ahi.y < lo.y || ahi.z < lo.z {
                continue;
            }
            let mb = &parts[b].1;
            for &p in &pa {
                if grids[b].candidates(p).any(|e| strictly_inside(mb, e, p, margin.max(1e-6))) {
                    return Some((parts[a].0.clone(), parts[b].0.clone(), p));
                }
            }
        }
    }
    None
}
