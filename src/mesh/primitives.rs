//! Primitive parts for verification rigs and simple models: a box, a cylinder (solid or
//! hollow) and an annular sector, each meshed with hexahedra and given named surfaces of
//! its faces (with the node sets of the same names).

use super::build::{extrude, levels, Quad2};
use super::{ElementKind, Face, PartMesh, Point};

/// An axis-aligned box from `origin` with edge lengths `size` (m), divided `divisions`.
/// Surfaces: xmin, xmax, ymin, ymax, zmin, zmax.
pub fn block(origin: [f64; 3], size: [f64; 3], divisions: [usize; 3], kind: ElementKind) -> PartMesh {
    let xs = levels(origin[0], origin[0] + size[0], divisions[0]);
    let ys = levels(origin[1], origin[1] + size[1], divisions[1]);
    let zs = levels(origin[2], origin[2] + size[2], divisions[2]);
    let mut m = extrude(&Quad2::grid(&xs, &ys, 0), &zs, |_, _, _| true);
    m.set_hex_kind(kind);
    let lo = Point::from(origin);
    let hi = lo + Point::from(size);
    let tol = 1e-9 * size.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
    for (name, axis, at_hi) in [
        ("xmin", 0, false),
        ("xmax", 0, true),
        ("ymin", 1, false),
        ("ymax", 1, true),
        ("zmin", 2, false),
        ("zmax", 2, true),
    ] {
        let v = if at_hi { hi[axis] } else { lo[axis] };
        let sign = if at_hi { 1.0 } else { -1.0 };
        let faces = m.boundary_faces_where(|c, n| (c[axis] - v).abs() <= tol && n[axis] * sign > 0.99);
        add(&mut m, name, faces);
    }
    m
}

/// A cylinder about an axis parallel to z through `centre` (x, y), from z0 to z1 (m), of
/// outer radius `radius` and, if `inner_radius > 0`, hollow. `n_side` sets the angular
/// divisions (4 n_side around), `radial` and `axial` the others. Surfaces: bottom, top,
/// side and (hollow only) inner.
#[allow(clippy::too_many_arguments)]
pub fn cylinder(
    centre: [f64; 2],
    z0: f64,
    z1: f64,
    radius: f64,
    inner_radius: f64,
    n_side: usize,
    radial: usize,
    axial: usize,
    kind: ElementKind,
) -> PartMesh {
    let q = if inner_radius > 0.0 {
        let n = 4 * n_side.max(1);
        let thetas: Vec<f64> = (0..=n).map(|j| 2.0 * std::f64::consts::PI * j as f64 / n as f64).collect();
        let mut q = Quad2::default();
        q.merge(&Quad2::polar(centre, &levels(inner_radius, radius, radial), &thetas, 0), 1e-9 * radius);
        q
    } else {
        Quad2::disk(centre, radius, n_side.max(1), radial.max(1), 0, 0)
    };
    let mut m = extrude(&q, &levels(z0, z1, axial), |_, _, _| true);
    m.set_hex_kind(kind);
    let tol = 1e-9 * radius.max((z1 - z0).abs());
    let bottom = m.boundary_faces_where(|c, n| (c.z - z0).abs() <= tol && n.z < -0.99);
    let top = m.boundary_faces_where(|c, n| (c.z - z1).abs() <= tol && n.z > 0.99);
    let radial_dir = |c: Point, n: Point| {
        let (dx, dy) = (c.x - centre[0], c.y - centre[1]);
        (n.x * dx + n.y * dy) / dx.hypot(dy)
    };
    let mid = 0.5 * (radius + inner_radius.max(0.0));
    let side = m.boundary_faces_where(|c, n| {
        n.z.abs() < 0.01 && radial_dir(c, n) > 0.5 && (c.x - centre[0]).hypot(c.y - centre[1]) > mid
    });
    add(&mut m, "bottom", bottom);
    add(&mut m, "top", top);
    add(&mut m, "side", side);
    if inner_radius > 0.0 {
        let inner = m.boundary_faces_where(|c, n| n.z.abs() < 0.01 && radial_dir(c, n) < -0.5);
        add(&mut m, "inner", inner);
    }
    m
}

/// An annular sector about the z axis: radii r0..r1, angles a0..a1 (rad, counter-clockwise
/// from +x), z0..z1; divisions [radial, angular, axial]. Surfaces: bottom, top, inner,
/// outer, start (at a0), end (at a1).
#[allow(clippy::too_many_arguments)]
pub fn annular_sector(
    r0: f64,
    r1: f64,
    a0: f64,
    a1: f64,
    z0: f64,
    z1: f64,
    divisions: [usize; 3],
    kind: ElementKind,
) -> PartMesh {
    let rs = levels(r0, r1, divisions[0]);
    let ts = levels(a0, a1, divisions[1]);
    let mut q = Quad2::default();
    q.merge(&Quad2::polar([0.0, 0.0], &rs, &ts, 0), 1e-9 * r1);
    let mut m = extrude(&q, &levels(z0, z1, divisions[2]), |_, _, _| true);
    m.set_hex_kind(kind);
    let tol = 1e-7 * r1.max((z1 - z0).abs());
    let rad = |c: Point| c.x.hypot(c.y);
    let bottom = m.boundary_faces_where(|c, n| (c.z - z0).abs() <= tol && n.z < -0.99);
    let top = m.boundary_faces_where(|c, n| (c.z - z1).abs() <= tol && n.z > 0.99);
    let inner = m.boundary_faces_where(|c, n| n.z.abs() < 0.01 && (n.x * c.x + n.y * c.y) / rad(c) < -0.5);
    let outer = m.boundary_faces_where(|c, n| n.z.abs() < 0.01 && (n.x * c.x + n.y * c.y) / rad(c) > 0.5);
    let at_angle = |c: Point, a: f64| {
        let d = [a.cos(), a.sin()];
        // distance from the radial plane at angle a
        (c.x * d[1] - c.y * d[0]).abs() <= tol && c.x * d[0] + c.y * d[1] > 0.0
    };
    let start = m.boundary_faces_where(|c, n| at_angle(c, a0) && n.z.abs() < 0.01);
    let end = m.boundary_faces_where(|c, n| at_angle(c, a1) && n.z.abs() < 0.01);
    add(&mut m, "bottom", bottom);
    add(&mut m, "top", top);
    add(&mut m, "inner", inner);
    add(&mut m, "outer", outer);
    add(&mut m, "start", start);
    add(&mut m, "end", end);
    m
}

/// The nodes of [`block`] (and of [`annular_sector`]) with these divisions, as a float:
/// no division count overflows it.
pub fn block_nodes(divisions: [usize; 3]) -> f64 {
    divisions.iter().map(|&d| d.max(1) as f64 + 1.0).product()
}

/// The nodes of [`cylinder`] with these divisions, as a float.
pub fn cylinder_nodes(hollow: bool, n_side: usize, radial: usize, axial: usize) -> f64 {
    let (n, r) = (n_side.max(1) as f64, radial.max(1) as f64);
    let section = if hollow { (r + 1.0) * (4.0 * n + 1.0) } else { (n + 1.0) * (n + 1.0) + 4.0 * n * r };
    section * (axial.max(1) as f64 + 1.0)
}

fn add(m: &mut PartMesh, name: &str, faces: Vec<Face>) {
    let nodes = m.nodes_of_faces(&faces);
    m.node_sets.insert(name.to_string(), nodes);
    m.surfaces.insert(name.to_string(), faces);
}
