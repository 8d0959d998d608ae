//! The model built from a case: every part meshed and numbered in one [`Assembly`], and
//! every connection, contact pair, load and prescribed motion resolved from names to
//! nodes, faces and reference points. Errors point back at the case key that named the
//! missing or inconsistent thing.

use crate::case::{
    self, Amplitude, Case, CaseError, CouplingKind, Dof, Enforcement, FrictionLaw, Locator, Master, MeshSource,
};
use crate::material::{Material, Orientation};
use crate::mesh::projection::Projection;
use crate::mesh::{self, brake, inp, primitives, Assembly, Face, PartMesh, Point};
use indexmap::IndexMap;
use std::path::Path;

/// A node of the assembly (global index) or a reference point (index into
/// [`Model::reference_points`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointRef {
    Node(usize),
    Reference(usize),
}

/// Faces of one part.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceRef {
    pub part: usize,
    pub faces: Vec<Face>,
}

/// A rigid reference point.
#[derive(Debug, Clone)]
pub struct RefPoint {
    pub name: String,
    /// m.
    pub position: Point,
    /// Free degrees of freedom in the order x, y, z, rx, ry, rz.
    pub free: [bool; 6],
    /// kg.
    pub mass: f64,
    /// kg m^2 about x, y, z.
    pub inertia: [f64; 3],
}

#[derive(Debug, Clone)]
pub struct Tie {
    pub name: String,
    /// Global slave nodes.
    pub slave_nodes: Vec<usize>,
    pub master: SurfaceRef,
}

/// An elastic layer between two surfaces, resolved to one spring pair per slave node.
#[derive(Debug, Clone)]
pub struct ElasticLayer {
    pub name: String,
    /// Pa/m across the layer.
    pub normal_stiffness: f64,
    /// Pa/m along it.
    pub tangential_stiffness: f64,
    pub springs: Vec<LayerSpring>,
}

/// One slave node of an elastic layer and the master point under it.
#[derive(Debug, Clone)]
pub struct LayerSpring {
    /// Global slave node.
    pub slave: usize,
    /// Global master nodes and their weights at the projection (sum 1).
    pub master: Vec<(usize, f64)>,
    /// Unit outward normal of the master surface there.
    pub normal: Point,
    /// Tributary area of the slave node on the slave surface, m^2.
    pub area: f64,
}

impl LayerSpring {
    /// The spring's 3x3 stiffness on the relative displacement (slave minus master
    /// point), N/m, for the layer's stiffnesses per area (Pa/m).
    pub fn stiffness(&self, normal: f64, tangential: f64) -> nalgebra::Matrix3<f64> {
        let nn = self.normal * self.normal.transpose();
        (nn * normal + (nalgebra::Matrix3::identity() - nn) * tangential) * self.area
    }

    /// The relative displacement, slave minus master point, of the full displacement
    /// `u` (3 per node first), m.
    pub fn relative(&self, u: &[f64]) -> Point {
        let at = |n: usize| Point::new(u[3 * n], u[3 * n + 1], u[3 * n + 2]);
        self.master.iter().fold(at(self.slave), |d, &(m, w)| d - at(m) * w)
    }

    /// Appends B^T S B to `out` (full nodal dofs), for the 3 x 3 stiffness `s` (N/m) on
    /// the relative displacement, B = [I, -w_1 I, ..., -w_m I].
    pub fn push_stiffness(&self, s: &nalgebra::Matrix3<f64>, out: &mut Vec<faer::sparse::Triplet<usize, usize, f64>>) {
        let ends: Vec<(usize, f64)> =
            std::iter::once((self.slave, 1.0)).chain(self.master.iter().map(|&(m, w)| (m, -w))).collect();
        for &(a, wa) in &ends {
            for &(b, wb) in &ends {
                for i in 0..3 {
                    for j in 0..3 {
                        let v = wa * wb * s[(i, j)];
                        if v != 0.0 {
                            out.push(faer::sparse::Triplet::new(3 * a + i, 3 * b + j, v));
                        }
                    }
                }
            }
        }
    }
}

#[derive(Debug, Clone)]
pub struct Coupling {
    pub name: String,
    pub reference_point: usize,
    /// Global nodes.
    pub nodes: Vec<usize>,
    pub kind: CouplingKind,
    pub dofs: Vec<Dof>,
}

#[derive(Debug, Clone)]
pub struct Spring {
    pub name: String,
    pub between: [PointRef; 2],
    /// N/m along x, y, z.
    pub stiffness: [f64; 3],
    /// N s/m.
    pub damping: [f64; 3],
}

#[derive(Debug, Clone)]
pub struct SpringDamper {
    pub name: String,
    pub between: [PointRef; 2],
    pub dof: Dof,
    pub stiffness: f64,
    pub damping: f64,
}

#[derive(Debug, Clone)]
pub struct Bushing {
    pub name: String,
    pub between: [PointRef; 2],
    pub translational_stiffness: [f64; 3],
    pub rotational_stiffness: [f64; 3],
    pub translational_damping: [f64; 3],
    pub rotational_damping: [f64; 3],
}

/// What a boundary or prescribed motion acts on.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    Nodes(Vec<usize>),
    Reference(usize),
}

#[derive(Debug, Clone)]
pub struct Boundary {
    pub name: String,
    pub target: Target,
    pub dofs: Vec<Dof>,
}

impl Contact {
    /// The outward normal of the slave surface at each of its nodes in the undeformed
    /// mesh (by global node): the area-weighted mean of its faces' normals, unit length.
    pub fn slave_normals(&self, asm: &Assembly) -> std::collections::HashMap<usize, Point> {
        let part = &asm.parts[self.slave.part];
        let off = asm.node_offsets[self.slave.part];
        let mut normals = std::collections::HashMap::new();
        for &f in &self.slave.faces {
            let n = part.face_centre_normal(f).1 * part.face_area(f);
            for ln in part.elements[f.element].face_nodes(f.face) {
                *normals.entry(off + ln).or_insert_with(Point::zeros) += n;
            }
        }
        normals.values_mut().for_each(|n: &mut Point| *n = n.normalize());
        normals
    }
}

/// The master side of a contact pair.
#[derive(Debug, Clone)]
pub enum ContactMaster {
    Surface(SurfaceRef),
    RigidPlane { point: Point, normal: Point, velocity: Point, amplitude: Option<Amplitude> },
}

#[derive(Debug, Clone)]
pub struct Contact {
    pub name: String,
    pub slave: SurfaceRef,
    pub master: ContactMaster,
    pub enforcement: Enforcement,
    pub friction: Option<FrictionLaw>,
    /// The friction memory tau, s (0: instantaneous).
    pub friction_memory: f64,
    /// Penalty pairs: whether the slave nodes touching the master at the start are tied
    /// to it by the pair's springs (see [`crate::contact::tie`]).
    pub tie_touching: bool,
    pub penalty_stiffness: Option<f64>,
}

#[derive(Debug, Clone)]
pub struct Pressure {
    pub name: String,
    pub surface: SurfaceRef,
    /// Pa.
    pub magnitude: f64,
    pub amplitude: Amplitude,
}

impl Pressure {
    /// Area of the loaded surface, m^2 (its force at full amplitude is magnitude x area).
    pub fn area(&self, asm: &Assembly) -> f64 {
        self.surface.faces.iter().map(|&f| asm.parts[self.surface.part].face_area(f)).sum()
    }
}

#[derive(Debug, Clone)]
pub struct Motion {
    pub name: String,
    pub target: Target,
    pub dof: Dof,
    /// m/s or rad/s, with the disc's sense applied to rotations about z.
    pub velocity: f64,
    pub amplitude: Amplitude,
}

/// Everything a solver needs, resolved.
#[derive(Debug, Clone)]
pub struct Model {
    pub name: String,
    pub assembly: Assembly,
    /// Material name of each part.
    pub part_materials: Vec<String>,
    pub materials: IndexMap<String, Material>,
    pub orientations: Vec<Option<Orientation>>,
    /// Unit spin axis of each part that turns through large angles (`parts.*.spin_axis`).
    pub spin_axes: Vec<Option<crate::mesh::Point>>,
    pub reference_points: Vec<RefPoint>,
    pub ties: Vec<Tie>,
    pub couplings: Vec<Coupling>,
    pub springs: Vec<Spring>,
    pub spring_dampers: Vec<SpringDamper>,
    pub bushings: Vec<Bushing>,
    pub boundaries: Vec<Boundary>,
    pub elastic_layers: Vec<ElasticLayer>,
    pub contacts: Vec<Contact>,
    pub pressures: Vec<Pressure>,
    pub motions: Vec<Motion>,
    /// Output probes by name.
    pub probes: Vec<(String, PointRef)>,
    pub solver: case::Solver,
    pub output: case::Output,
    /// The generator's dimensions, if the case used it.
    pub brake: Option<brake::BrakeGeometry>,
}

fn case_dir(case: &Case) -> &Path {
    case.source.as_ref().and_then(|s| s.path.parent()).unwrap_or(Path::new("."))
}

/// Builds the meshes of a case's parts, in the case's order.
pub fn build_parts(case: &Case, loc: &Locator) -> Result<Vec<(String, PartMesh)>, CaseError> {
    let generated =
        match (&case.brake_corner, case.parts.values().any(|p| matches!(p.mesh, MeshSource::BrakeCorner(_)))) {
            (Some(g), true) => Some(g.build().map_err(|e| loc.error(format!("brake_corner.{}", e.key), e.message))?),
            _ => None,
        };
    let mut out = Vec::new();
    for (name, part) in &case.parts {
        let key = format!("parts.{name}.mesh");
        let mesh = match &part.mesh {
            MeshSource::BrakeCorner(p) => {
                generated.as_ref().and_then(|g| g.iter().find(|(n, _)| n == p)).map(|(_, m)| m.clone()).ok_or_else(
                    || loc.error(format!("{key}.brake_corner"), format!("the generator built no part '{p}'")),
                )?
            }
            MeshSource::Box(b) => primitives::block(b.origin, b.size, b.divisions, b.element),
            MeshSource::Cylinder(c) => primitives::cylinder(
                c.centre,
                c.z[0],
                c.z[1],
                c.radius,
                c.inner_radius,
                c.quarter_divisions,
                c.radial_divisions,
                c.axial_divisions,
                c.element,
            ),
            MeshSource::AnnularSector(s) => primitives::annular_sector(
                s.radius[0],
                s.radius[1],
                s.angle[0],
                s.angle[1],
                s.z[0],
                s.z[1],
                s.divisions,
                s.element,
            ),
            MeshSource::Inp(i) => {
                let path = case_dir(case).join(&i.file);
                let m = inp::read_mesh(&path).map_err(|e| loc.error(format!("{key}.inp.file"), e.to_string()))?;
                let mut p =
                    m.part(i.elset.as_deref(), &path).map_err(|e| loc.error(format!("{key}.inp"), e.to_string()))?;
                for x in &mut p.nodes {
                    *x *= i.length_scale;
                }
                p
            }
        };
        if let Some(e) = mesh::quality::first_inverted_element(&mesh) {
            return Err(loc
                .error(key, format!("element {} has a non-positive Jacobian: fix the mesh or the dimensions", e + 1)));
        }
        out.push((name.clone(), mesh));
    }
    Ok(out)
}

struct Resolver<'a> {
    asm: &'a Assembly,
    rps: &'a [RefPoint],
    loc: &'a Locator,
}

impl Resolver<'_> {
    fn split<'s>(&self, name: &'s str, key: &str) -> Result<(usize, &'s str), CaseError> {
        let (part, set) = name
            .split_once('.')
            .ok_or_else(|| self.loc.error(key, format!("'{name}' is neither a reference point nor 'part.set'")))?;
        let pi = self.asm.part_index(part).ok_or_else(|| {
            self.loc.error(key, format!("'{name}': no part '{part}' (parts: {})", self.asm.names.join(", ")))
        })?;
        Ok((pi, set))
    }

    fn nodes(&self, name: &str, key: &str) -> Result<(usize, Vec<usize>), CaseError> {
        let (pi, set) = self.split(name, key)?;
        let p = &self.asm.parts[pi];
        let nodes = p.node_sets.get(set).ok_or_else(|| {
            self.loc.error(
                key,
                format!(
                    "part '{}' has no node set or surface '{set}' (it has: {})",
                    self.asm.names[pi],
                    p.node_sets.keys().cloned().collect::<Vec<_>>().join(", ")
                ),
            )
        })?;
        if nodes.is_empty() {
            return Err(self.loc.error(key, format!("'{name}' is empty")));
        }
        Ok((pi, nodes.iter().map(|&n| self.asm.node_offsets[pi] + n).collect()))
    }

    fn surface(&self, name: &str, key: &str) -> Result<SurfaceRef, CaseError> {
        let (pi, set) = self.split(name, key)?;
        let p = &self.asm.parts[pi];
        let faces = p.surfaces.get(set).ok_or_else(|| {
            self.loc.error(
                key,
                format!(
                    "part '{}' has no surface '{set}' (it has: {})",
                    self.asm.names[pi],
                    p.surfaces.keys().cloned().collect::<Vec<_>>().join(", ")
                ),
            )
        })?;
        if faces.is_empty() {
            return Err(self.loc.error(key, format!("surface '{name}' has no faces")));
        }
        Ok(SurfaceRef { part: pi, faces: faces.clone() })
    }

    fn reference(&self, name: &str) -> Option<usize> {
        self.rps.iter().position(|r| r.name == name)
    }

    fn point(&self, name: &str, key: &str) -> Result<PointRef, CaseError> {
        if let Some(r) = self.reference(name) {
            return Ok(PointRef::Reference(r));
        }
        let (_, nodes) = self.nodes(name, key)?;
        if nodes.len() != 1 {
            return Err(self.loc.error(
                key,
                format!("'{name}' has {} nodes: a point needs a reference point or a one-node set", nodes.len()),
            ));
        }
        Ok(PointRef::Node(nodes[0]))
    }

    fn target(&self, name: &str, key: &str) -> Result<Target, CaseError> {
        if let Some(r) = self.reference(name) {
            return Ok(Target::Reference(r));
        }
        Ok(Target::Nodes(self.nodes(name, key)?.1))
    }
}

/// Distance from `p` to the triangle (a, b, c).
fn point_triangle_distance(p: Point, a: Point, b: Point, c: Point) -> f64 {
    // Ericson, Real-Time Collision Detection, 5.1.5
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return ap.norm();
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return bp.norm();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (p - (a + ab * v)).norm();
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return cp.norm();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (p - (a + ac * w)).norm();
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (p - (b + (c - b) * w)).norm();
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    (p - (a + ab * v + ac * w)).norm()
}

/// Distance from `p` to a surface of the assembly.
pub fn distance_to_surface(asm: &Assembly, s: &SurfaceRef, p: Point) -> f64 {
    let part = &asm.parts[s.part];
    let mut best = f64::INFINITY;
    for &f in &s.faces {
        let q = part.face_points(f);
        let c = q.iter().sum::<Point>() / q.len() as f64;
        for k in 0..q.len() {
            best = best.min(point_triangle_distance(p, q[k], q[(k + 1) % q.len()], c));
        }
    }
    best
}

/// Tributary area of every node of a surface (a face's area shared equally among its
/// nodes), m^2, by global node.
pub fn tributary_areas(asm: &Assembly, s: &SurfaceRef) -> std::collections::HashMap<usize, f64> {
    let part = &asm.parts[s.part];
    let mut area_of = std::collections::HashMap::new();
    for &f in &s.faces {
        let fnodes = part.elements[f.element].face_nodes(f.face);
        let a = part.face_area(f) / fnodes.len() as f64;
        for ln in fnodes {
            *area_of.entry(asm.node_offsets[s.part] + ln).or_insert(0.0) += a;
        }
    }
    area_of
}

/// The projection of `p` on the nearest face of `s` that it projects inside (of the eight
/// faces with the nearest centres): the master nodes (global) with their weights, and the
/// projection. None when `p` projects inside none of them.
pub fn project_on_surface(asm: &Assembly, s: &SurfaceRef, p: Point) -> Option<(Vec<(usize, f64)>, Projection)> {
    let part = &asm.parts[s.part];
    let mut order: Vec<(f64, Face)> =
        s.faces.iter().map(|&f| ((part.face_centre_normal(f).0 - p).norm_squared(), f)).collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut best: Option<(Vec<(usize, f64)>, Projection)> = None;
    for &(_, f) in order.iter().take(8) {
        let local = part.elements[f.element].face_nodes(f.face);
        let x: Vec<Point> = local.iter().map(|&n| part.nodes[n]).collect();
        let pr = mesh::projection::project(&x, p);
        if pr.inside && best.as_ref().is_none_or(|b| pr.distance < b.1.distance) {
            let w = local.iter().zip(&pr.weights).map(|(&n, &w)| (asm.node_offsets[s.part] + n, w)).collect();
            best = Some((w, pr));
        }
    }
    best
}

impl Model {
    /// The angle the prescribed rotations about the spin axes (the driveline's, which
    /// turns the disc) reach at time `t`, rad: the largest in magnitude, about its part's
    /// spin axis; 0 without a spin axis or a prescribed rotation. The disc itself lags it
    /// by the driveline's and hub's wind-up.
    pub fn prescribed_spin_angle(&self, t: f64) -> f64 {
        let mut angle = 0.0f64;
        for axis in self.spin_axes.iter().flatten() {
            for m in &self.motions {
                let along = match m.dof {
                    Dof::Rx => axis.x,
                    Dof::Ry => axis.y,
                    Dof::Rz => axis.z,
                    _ => continue,
                };
                let a = along * m.velocity * m.amplitude.integral(t);
                if a.abs() > angle.abs() {
                    angle = a;
                }
            }
        }
        angle
    }

    /// Builds the model of a validated case.
    pub fn build(case: &Case) -> Result<Model, CaseError> {
        let loc = Locator::for_case(case);
        let mut parts = build_parts(case, &loc)?;
        // user-defined sets and surfaces join their part under their own name
        for (name, def) in &case.node_sets {
            let key = format!("node_sets.{name}");
            let p = parts
                .iter_mut()
                .find(|(n, _)| n == &def.part)
                .ok_or_else(|| loc.error(format!("{key}.part"), format!("no part '{}'", def.part)))?;
            let mesh = &mut p.1;
            let chosen =
                [def.within.is_some(), def.nodes.is_some(), def.nearest.is_some()].iter().filter(|&&b| b).count();
            if chosen != 1 {
                return Err(loc.error(key, "give exactly one of within, nodes or nearest"));
            }
            let nodes: Vec<usize> = if let Some(b) = &def.within {
                let (lo, hi) = (Point::from(b.min), Point::from(b.max));
                mesh.nodes_where(|x| (0..3).all(|k| x[k] >= lo[k] - 1e-12 && x[k] <= hi[k] + 1e-12))
            } else if let Some(list) = &def.nodes {
                let mut v = Vec::new();
                for &n in list {
                    if n == 0 || n > mesh.nodes.len() {
                        return Err(
                            loc.error(format!("{key}.nodes"), format!("node {n} is outside 1..={}", mesh.nodes.len()))
                        );
                    }
                    v.push(n - 1);
                }
                v
            } else {
                mesh.nearest_node(Point::from(def.nearest.unwrap_or_default())).into_iter().collect()
            };
            if nodes.is_empty() {
                return Err(loc.error(key, "selects no node"));
            }
            mesh.node_sets.insert(name.clone(), nodes);
        }
        for (name, def) in &case.surfaces {
            let key = format!("surfaces.{name}");
            let p = parts
                .iter_mut()
                .find(|(n, _)| n == &def.part)
                .ok_or_else(|| loc.error(format!("{key}.part"), format!("no part '{}'", def.part)))?;
            let mesh = &mut p.1;
            let (lo, hi) = (Point::from(def.within.min), Point::from(def.within.max));
            let dir = def.normal.map(|n| Point::from(n).normalize());
            let inside = |x: &Point| (0..3).all(|k| x[k] >= lo[k] - 1e-12 && x[k] <= hi[k] + 1e-12);
            let faces: Vec<Face> = mesh
                .boundary_faces()
                .into_iter()
                .filter(|&f| mesh.face_points(f).iter().all(inside))
                .filter(|&f| dir.is_none_or(|d| mesh.face_centre_normal(f).1.dot(&d) > 25f64.to_radians().cos()))
                .collect();
            if faces.is_empty() {
                return Err(loc.error(key, "selects no face of the part's outer skin"));
            }
            let nodes = mesh.nodes_of_faces(&faces);
            mesh.node_sets.insert(name.clone(), nodes);
            mesh.surfaces.insert(name.clone(), faces);
        }
        let orientations: Vec<Option<Orientation>> = case.parts.values().map(|p| p.orientation.clone()).collect();
        let part_materials: Vec<String> = case.parts.values().map(|p| p.material.clone()).collect();
        let spin_axes = case
            .parts
            .values()
            .map(|p| p.spin_axis.map(|a| crate::mesh::Point::new(a[0], a[1], a[2]).normalize()))
            .collect();
        let asm = Assembly::new(parts);
        let rps: Vec<RefPoint> = case
            .reference_points
            .iter()
            .map(|(name, r)| {
                let mut free = [false; 6];
                for d in &r.free_dofs {
                    free[d.index()] = true;
                }
                RefPoint {
                    name: name.clone(),
                    position: Point::from(r.position),
                    free,
                    mass: r.mass,
                    inertia: r.inertia,
                }
            })
            .collect();
        let rs = Resolver { asm: &asm, rps: &rps, loc: &loc };
        let mut ties = Vec::new();
        for (i, t) in case.ties.iter().enumerate() {
            let key = format!("ties[{i}]");
            let (_, slave_nodes) = rs.nodes(&t.slave, &format!("{key}.slave"))?;
            let master = rs.surface(&t.master, &format!("{key}.master"))?;
            for &n in &slave_nodes {
                let d = distance_to_surface(&asm, &master, node_position(&asm, n));
                if d > t.position_tolerance {
                    return Err(loc.error(
                        format!("{key}.slave"),
                        format!("tie '{}': a slave node lies {d:.3e} m from the master surface, beyond position_tolerance {:.1e} m", t.name, t.position_tolerance),
                    ));
                }
            }
            ties.push(Tie { name: t.name.clone(), slave_nodes, master });
        }
        let mut couplings = Vec::new();
        for (i, c) in case.couplings.iter().enumerate() {
            let key = format!("couplings[{i}]");
            let rp = rs.reference(&c.reference_point).ok_or_else(|| {
                loc.error(format!("{key}.reference_point"), format!("no reference point '{}'", c.reference_point))
            })?;
            let (_, nodes) = rs.nodes(&c.nodes, &format!("{key}.nodes"))?;
            couplings.push(Coupling {
                name: c.name.clone(),
                reference_point: rp,
                nodes,
                kind: c.kind,
                dofs: c.dofs.clone(),
            });
        }
        let pair = |b: &[String; 2], key: &str| -> Result<[PointRef; 2], CaseError> {
            let a = rs.point(&b[0], &format!("{key}.between"))?;
            let c = rs.point(&b[1], &format!("{key}.between"))?;
            if a == c {
                return Err(loc.error(format!("{key}.between"), "the two ends are the same point"));
            }
            Ok([a, c])
        };
        let mut springs = Vec::new();
        for (i, s) in case.springs.iter().enumerate() {
            springs.push(Spring {
                name: s.name.clone(),
                between: pair(&s.between, &format!("springs[{i}]"))?,
                stiffness: s.stiffness,
                damping: s.damping,
            });
        }
        let mut spring_dampers = Vec::new();
        for (i, s) in case.spring_dampers.iter().enumerate() {
            let key = format!("spring_dampers[{i}]");
            let between = pair(&s.between, &key)?;
            if s.dof.is_rotation() && between.iter().any(|p| matches!(p, PointRef::Node(_))) {
                return Err(loc.error(
                    format!("{key}.dof"),
                    "a rotational spring-damper needs reference points at both ends (solid nodes have no rotations)",
                ));
            }
            spring_dampers.push(SpringDamper {
                name: s.name.clone(),
                between,
                dof: s.dof,
                stiffness: s.stiffness,
                damping: s.damping,
            });
        }
        let mut bushings = Vec::new();
        for (i, b) in case.bushings.iter().enumerate() {
            let key = format!("bushings[{i}]");
            let between = pair(&b.between, &key)?;
            if b.rotational_stiffness.iter().chain(&b.rotational_damping).any(|&v| v > 0.0)
                && between.iter().any(|p| matches!(p, PointRef::Node(_)))
            {
                return Err(loc.error(
                    format!("{key}.between"),
                    "rotational bushing terms need reference points at both ends (solid nodes have no rotations)",
                ));
            }
            bushings.push(Bushing {
                name: b.name.clone(),
                between,
                translational_stiffness: b.translational_stiffness,
                rotational_stiffness: b.rotational_stiffness,
                translational_damping: b.translational_damping,
                rotational_damping: b.rotational_damping,
            });
        }
        let mut boundaries = Vec::new();
        for (i, b) in case.boundaries.iter().enumerate() {
            let key = format!("boundaries[{i}]");
            let target = rs.target(&b.target, &format!("{key}.target"))?;
            if matches!(target, Target::Nodes(_)) && b.dofs.iter().any(|d| d.is_rotation()) {
                return Err(loc.error(format!("{key}.dofs"), "nodes of solids have only x, y, z"));
            }
            boundaries.push(Boundary { name: b.name.clone(), target, dofs: b.dofs.clone() });
        }
        let mut elastic_layers = Vec::new();
        for (i, l) in case.elastic_layers.iter().enumerate() {
            let key = format!("elastic_layers[{i}]");
            let slave = rs.surface(&l.slave, &format!("{key}.slave"))?;
            let master = rs.surface(&l.master, &format!("{key}.master"))?;
            if master.part == slave.part {
                return Err(loc.error(format!("{key}.master"), "master and slave are on the same part"));
            }
            let areas = tributary_areas(&asm, &slave);
            let mut nodes: Vec<usize> = areas.keys().copied().collect();
            nodes.sort_unstable();
            let mut springs = Vec::with_capacity(nodes.len());
            for n in nodes {
                let p = node_position(&asm, n);
                match project_on_surface(&asm, &master, p) {
                    Some((w, pr)) if pr.distance <= l.position_tolerance => {
                        springs.push(LayerSpring { slave: n, master: w, normal: pr.normal, area: areas[&n] })
                    }
                    found => {
                        let why = match found {
                            Some((_, pr)) => format!(
                                "lies {:.3e} m from it, beyond position_tolerance {:.1e} m",
                                pr.distance, l.position_tolerance
                            ),
                            None => "does not project onto it".to_string(),
                        };
                        return Err(loc.error(
                            format!("{key}.slave"),
                            format!("elastic layer '{}': slave node {} at ({:.4}, {:.4}, {:.4}) m {why}: choose a slave surface that lies over the master", l.name, n + 1, p.x, p.y, p.z),
                        ));
                    }
                }
            }
            elastic_layers.push(ElasticLayer {
                name: l.name.clone(),
                normal_stiffness: l.normal_stiffness,
                tangential_stiffness: l.tangential_stiffness,
                springs,
            });
        }
        let mut contacts = Vec::new();
        for (i, c) in case.contacts.iter().enumerate() {
            let key = format!("contacts[{i}]");
            let slave = rs.surface(&c.slave, &format!("{key}.slave"))?;
            let master = match &c.master {
                Master::Surface(s) => {
                    let m = rs.surface(s, &format!("{key}.master"))?;
                    if m.part == slave.part {
                        return Err(loc.error(format!("{key}.master"), "master and slave are on the same part"));
                    }
                    ContactMaster::Surface(m)
                }
                Master::Rigid(r) => ContactMaster::RigidPlane {
                    point: Point::from(r.rigid_plane.point),
                    normal: Point::from(r.rigid_plane.normal).normalize(),
                    velocity: Point::from(r.rigid_plane.velocity),
                    amplitude: r.rigid_plane.amplitude.as_ref().map(|a| case.amplitudes[a].clone()),
                },
            };
            let friction = c.friction.as_ref().map(|f| case.friction_laws[f].clone());
            contacts.push(Contact {
                name: c.name.clone(),
                slave,
                master,
                enforcement: c.enforcement,
                friction,
                friction_memory: c.friction_memory,
                tie_touching: c.tie_touching,
                penalty_stiffness: c.penalty_stiffness,
            });
        }
        let mut pressures = Vec::new();
        for (i, p) in case.pressures.iter().enumerate() {
            let surface = rs.surface(&p.surface, &format!("pressures[{i}].surface"))?;
            pressures.push(Pressure {
                name: p.name.clone(),
                surface,
                magnitude: p.magnitude,
                amplitude: case.amplitudes[&p.amplitude].clone(),
            });
        }
        let mut motions = Vec::new();
        for (i, m) in case.prescribed_motions.iter().enumerate() {
            let key = format!("prescribed_motions[{i}]");
            let target = rs.target(&m.target, &format!("{key}.target"))?;
            match &target {
                Target::Reference(r) if !rps[*r].free[m.dof.index()] => {
                    return Err(loc.error(
                        format!("{key}.dof"),
                        format!("reference point '{}' does not have {:?} among its free_dofs", rps[*r].name, m.dof),
                    ));
                }
                Target::Nodes(_) if m.dof.is_rotation() => {
                    return Err(loc.error(
                        format!("{key}.dof"),
                        "nodes of solids have only x, y, z: prescribe a rotation on a reference point",
                    ));
                }
                _ => {}
            }
            let sense = if m.dof == Dof::Rz { case.case.disc_rotation.sign() } else { 1.0 };
            motions.push(Motion {
                name: m.name.clone(),
                target,
                dof: m.dof,
                velocity: sense * m.velocity,
                amplitude: case.amplitudes[&m.amplitude].clone(),
            });
        }
        let mut probes = Vec::new();
        for (name, target) in &case.output.probes {
            probes.push((name.clone(), rs.point(target, &format!("output.probes.{name}"))?));
        }
        Ok(Model {
            name: case.case.name.clone(),
            assembly: asm,
            part_materials,
            materials: case.materials.clone(),
            orientations,
            spin_axes,
            reference_points: rps,
            ties,
            couplings,
            springs,
            spring_dampers,
            bushings,
            boundaries,
            elastic_layers,
            contacts,
            pressures,
            motions,
            probes,
            solver: case.solver.clone(),
            output: case.output.clone(),
            brake: case.brake_corner.clone(),
        })
    }

    /// The writer's section of each part.
    pub fn sections(&self) -> Vec<Option<inp::Section<'_>>> {
        (0..self.assembly.parts.len())
            .map(|i| {
                let name = &self.part_materials[i];
                Some(inp::Section {
                    material_name: name,
                    material: &self.materials[name],
                    orientation: self.orientations[i].as_ref(),
                })
            })
            .collect()
    }

    /// Total mass of the flexible parts, kg.
    pub fn part_mass(&self, part: usize) -> f64 {
        self.assembly.parts[part].volume() * self.materials[&self.part_materials[part]].density
    }
}

/// Position of global node `n`, m.
pub fn node_position(asm: &Assembly, n: usize) -> Point {
    let pi = asm.node_offsets.partition_point(|&o| o <= n) - 1;
    asm.parts[pi].nodes[n - asm.node_offsets[pi]]
}
