//! Finite-element meshes as plain data: nodes, elements, named node sets and element-face
//! surfaces of one part, and the [`Assembly`] of parts with a global node numbering.
//!
//! Coordinates are metres in the global frame of DESIGN.md: z is the disc axis, pointing
//! from the piston side outboard; the caliper sits at +y, where X = x is tangential.
//! Element node orders and face numbers follow Abaqus/CalculiX (C3D8: faces S1..S6).

pub mod brake;
pub mod build;
pub mod inp;
pub mod overlap;
pub mod primitives;
pub mod projection;
pub mod quality;
pub mod shape;

use std::collections::{BTreeMap, HashMap};

/// The most nodes a case may mesh, over all its generated parts: a case whose dimensions
/// or division counts would give more is refused before anything is allocated. The paper's
/// mesh has 81,339 nodes and the generator's `fine` refinement 89,144; five million is
/// already beyond what a transient run can do on a workstation.
pub const NODE_LIMIT: usize = 5_000_000;

/// A node count for messages: with thousands separators, in powers of ten when huge
/// (an infinite count, from a dimension of 1e308, as "more than 1.8e308").
pub fn count_text(n: f64) -> String {
    if !n.is_finite() {
        format!("more than {:.1e}", f64::MAX)
    } else if n >= 1e15 {
        format!("{n:.1e}")
    } else {
        let digits = format!("{:.0}", n.max(0.0));
        let mut out = String::new();
        for (k, c) in digits.chars().enumerate() {
            if k > 0 && (digits.len() - k) % 3 == 0 {
                out.push(',');
            }
            out.push(c);
        }
        out
    }
}

/// The refusal of a mesh of `nodes` nodes (above [`NODE_LIMIT`]): what, how many, the limit.
pub fn too_many_nodes(what: &str, nodes: f64) -> String {
    let about = if nodes.is_finite() { "about " } else { "" };
    format!(
        "{what} would have {about}{} nodes, more than the {} a case may mesh (the paper's mesh has 81,339)",
        count_text(nodes),
        count_text(NODE_LIMIT as f64)
    )
}

/// A point or vector in the global frame, metres.
pub type Point = nalgebra::Vector3<f64>;

/// Element formulations a part can use; the names are those of Abaqus and CalculiX.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
pub enum ElementKind {
    /// 8-node hexahedron, full 2x2x2 integration.
    C3D8,
    /// 8-node hexahedron with incompatible modes (accurate in bending).
    C3D8I,
    /// 6-node wedge (pentahedron).
    C3D6,
}

impl ElementKind {
    /// Number of nodes of the element.
    pub fn node_count(self) -> usize {
        match self {
            ElementKind::C3D8 | ElementKind::C3D8I => 8,
            ElementKind::C3D6 => 6,
        }
    }

    /// The Abaqus/CalculiX name, as in `*ELEMENT, TYPE=...`.
    pub fn name(self) -> &'static str {
        match self {
            ElementKind::C3D8 => "C3D8",
            ElementKind::C3D8I => "C3D8I",
            ElementKind::C3D6 => "C3D6",
        }
    }

    /// Parses an Abaqus/CalculiX element type name (case-insensitive).
    pub fn from_name(name: &str) -> Option<Self> {
        match name.trim().to_ascii_uppercase().as_str() {
            "C3D8" => Some(ElementKind::C3D8),
            "C3D8I" => Some(ElementKind::C3D8I),
            "C3D6" => Some(ElementKind::C3D6),
            _ => None,
        }
    }

    /// Local node indices (0-based) of each face, in the order S1, S2, ...; every face's
    /// nodes run counter-clockwise seen from outside the element.
    pub fn faces(self) -> &'static [&'static [usize]] {
        match self {
            ElementKind::C3D8 | ElementKind::C3D8I => {
                &[&[0, 3, 2, 1], &[4, 5, 6, 7], &[0, 1, 5, 4], &[1, 2, 6, 5], &[2, 3, 7, 6], &[3, 0, 4, 7]]
            }
            ElementKind::C3D6 => &[&[0, 2, 1], &[3, 4, 5], &[0, 1, 4, 3], &[1, 2, 5, 4], &[2, 0, 3, 5]],
        }
    }
}

/// One element: its formulation and its node indices into the part's node list (only the
/// first [`ElementKind::node_count`] entries are used).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Element {
    pub kind: ElementKind,
    pub nodes: [usize; 8],
}

impl Element {
    /// The nodes this element uses.
    pub fn node_slice(&self) -> &[usize] {
        &self.nodes[..self.kind.node_count()]
    }

    /// Part-local node indices of face `face` (0-based: S1 is 0).
    pub fn face_nodes(&self, face: usize) -> Vec<usize> {
        self.kind.faces()[face].iter().map(|&l| self.nodes[l]).collect()
    }
}

/// One element face: element index within the part and face number (0-based, S1 = 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Face {
    pub element: usize,
    pub face: usize,
}

/// The mesh of one part, in part-local numbering.
#[derive(Debug, Clone, Default)]
pub struct PartMesh {
    /// Node coordinates, m.
    pub nodes: Vec<Point>,
    pub elements: Vec<Element>,
    /// Named node sets (part-local node indices, sorted, unique).
    pub node_sets: BTreeMap<String, Vec<usize>>,
    /// Named element sets (element indices, sorted, unique).
    pub element_sets: BTreeMap<String, Vec<usize>>,
    /// Named element-face surfaces.
    pub surfaces: BTreeMap<String, Vec<Face>>,
}

impl PartMesh {
    /// Coordinates of the nodes of face `f`.
    pub fn face_points(&self, f: Face) -> Vec<Point> {
        self.elements[f.element].face_nodes(f.face).into_iter().map(|n| self.nodes[n]).collect()
    }

    /// Centroid and outward unit normal (area-weighted over the face's triangles) of face `f`.
    pub fn face_centre_normal(&self, f: Face) -> (Point, Point) {
        let p = self.face_points(f);
        let c = p.iter().sum::<Point>() / p.len() as f64;
        let mut n = Point::zeros();
        for i in 0..p.len() {
            n += (p[i] - c).cross(&(p[(i + 1) % p.len()] - c));
        }
        let norm = n.norm();
        (c, if norm > 0.0 { n / norm } else { n })
    }

    /// Area of face `f`, m^2.
    pub fn face_area(&self, f: Face) -> f64 {
        let p = self.face_points(f);
        let c = p.iter().sum::<Point>() / p.len() as f64;
        let mut n = Point::zeros();
        for i in 0..p.len() {
            n += (p[i] - c).cross(&(p[(i + 1) % p.len()] - c));
        }
        0.5 * n.norm()
    }

    /// Faces that belong to exactly one element: the part's outer skin.
    pub fn boundary_faces(&self) -> Vec<Face> {
        let mut count: HashMap<Vec<usize>, (usize, Face)> = HashMap::new();
        for (e, el) in self.elements.iter().enumerate() {
            for face in 0..el.kind.faces().len() {
                let mut key = el.face_nodes(face);
                key.sort_unstable();
                let entry = count.entry(key).or_insert((0, Face { element: e, face }));
                entry.0 += 1;
            }
        }
        let mut faces: Vec<Face> = count.into_values().filter(|(c, _)| *c == 1).map(|(_, f)| f).collect();
        faces.sort_unstable();
        faces
    }

    /// Boundary faces whose centre and outward normal satisfy `pred`.
    pub fn boundary_faces_where(&self, pred: impl Fn(Point, Point) -> bool) -> Vec<Face> {
        self.boundary_faces()
            .into_iter()
            .filter(|&f| {
                let (c, n) = self.face_centre_normal(f);
                pred(c, n)
            })
            .collect()
    }

    /// Sorted unique nodes of a list of faces.
    pub fn nodes_of_faces(&self, faces: &[Face]) -> Vec<usize> {
        let mut nodes: Vec<usize> = faces.iter().flat_map(|&f| self.elements[f.element].face_nodes(f.face)).collect();
        nodes.sort_unstable();
        nodes.dedup();
        nodes
    }

    /// Nodes whose coordinates satisfy `pred`, sorted.
    pub fn nodes_where(&self, pred: impl Fn(Point) -> bool) -> Vec<usize> {
        (0..self.nodes.len()).filter(|&i| pred(self.nodes[i])).collect()
    }

    /// The node nearest to `p`, if the part has nodes.
    pub fn nearest_node(&self, p: Point) -> Option<usize> {
        (0..self.nodes.len())
            .min_by(|&a, &b| (self.nodes[a] - p).norm_squared().total_cmp(&(self.nodes[b] - p).norm_squared()))
    }

    /// Axis-aligned bounding box (min, max), m.
    pub fn bounding_box(&self) -> (Point, Point) {
        let mut lo = Point::repeat(f64::INFINITY);
        let mut hi = Point::repeat(f64::NEG_INFINITY);
        for p in &self.nodes {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        (lo, hi)
    }

    /// Number of elements of each kind.
    pub fn element_counts(&self) -> BTreeMap<ElementKind, usize> {
        let mut m = BTreeMap::new();
        for e in &self.elements {
            *m.entry(e.kind).or_insert(0) += 1;
        }
        m
    }

    /// Sets every element's formulation to `kind` where the node count allows it (hexahedra
    /// switch between C3D8 and C3D8I; wedges stay C3D6).
    pub fn set_hex_kind(&mut self, kind: ElementKind) {
        for e in &mut self.elements {
            if e.kind.node_count() == kind.node_count() {
                e.kind = kind;
            }
        }
    }

    /// Total volume, m^3, from the elements' Gauss-integrated Jacobians.
    pub fn volume(&self) -> f64 {
        (0..self.elements.len()).map(|e| quality::element_volume(self, e)).sum()
    }
}

/// Several parts with a global node numbering: part `i`'s node `n` is global node
/// `offsets[i] + n`.
#[derive(Debug, Clone, Default)]
pub struct Assembly {
    /// Part names, in order.
    pub names: Vec<String>,
    pub parts: Vec<PartMesh>,
    /// First global node index of each part.
    pub node_offsets: Vec<usize>,
    /// First global element index of each part.
    pub element_offsets: Vec<usize>,
}

impl Assembly {
    /// Builds the global numbering of the given parts.
    pub fn new(parts: Vec<(String, PartMesh)>) -> Self {
        let mut a = Assembly::default();
        let (mut n, mut e) = (0, 0);
        for (name, p) in parts {
            a.node_offsets.push(n);
            a.element_offsets.push(e);
            n += p.nodes.len();
            e += p.elements.len();
            a.names.push(name);
            a.parts.push(p);
        }
        a
    }

    /// Index of the part called `name`.
    pub fn part_index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Total number of nodes.
    pub fn node_count(&self) -> usize {
        self.parts.iter().map(|p| p.nodes.len()).sum()
    }

    /// The undeformed position of every global node, m.
    pub fn node_positions(&self) -> Vec<Point> {
        self.parts.iter().flat_map(|p| p.nodes.iter().copied()).collect()
    }

    /// The part of every global node.
    pub fn node_parts(&self) -> Vec<usize> {
        self.parts.iter().enumerate().flat_map(|(pi, p)| std::iter::repeat_n(pi, p.nodes.len())).collect()
    }

    /// Total number of elements.
    pub fn element_count(&self) -> usize {
        self.parts.iter().map(|p| p.elements.len()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn node_counts_read_as_numbers() {
        assert_eq!(count_text(0.0), "0");
        assert_eq!(count_text(999.0), "999");
        assert_eq!(count_text(81_339.0), "81,339");
        assert_eq!(count_text(NODE_LIMIT as f64), "5,000,000");
        assert_eq!(count_text(3.4e15), "3.4e15");
        assert_eq!(count_text(f64::INFINITY), "more than 1.8e308");
        assert!(too_many_nodes("part a", f64::INFINITY).starts_with("part a would have more than 1.8e308 nodes"));
        assert!(too_many_nodes("part a", 6e6).contains("about 6,000,000 nodes, more than the 5,000,000"));
    }

    #[test]
    fn primitive_node_counts_match_the_meshes() {
        let b = primitives::block([0.0; 3], [1.0, 2.0, 3.0], [3, 4, 5], ElementKind::C3D8);
        assert_eq!(primitives::block_nodes([3, 4, 5]), b.nodes.len() as f64);
        let s = primitives::annular_sector(0.1, 0.2, 0.0, 1.0, 0.0, 0.01, [2, 7, 3], ElementKind::C3D8);
        assert_eq!(primitives::block_nodes([2, 7, 3]), s.nodes.len() as f64);
        for (inner, n, r, a) in [(0.0, 4, 2, 4), (0.004, 3, 2, 5)] {
            let c = primitives::cylinder([0.0, 0.0], 0.0, 0.05, 0.01, inner, n, r, a, ElementKind::C3D8);
            let est = primitives::cylinder_nodes(inner > 0.0, n, r, a);
            assert!(
                est >= c.nodes.len() as f64 && est <= 1.1 * c.nodes.len() as f64,
                "{est} against {}",
                c.nodes.len()
            );
        }
        // no division count overflows the estimate
        assert!(primitives::block_nodes([usize::MAX; 3]).is_finite());
    }
}
