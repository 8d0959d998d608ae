//! Abaqus/CalculiX `.inp` input: reading meshes (nodes, elements, node and element sets,
//! element-face surfaces) and writing an assembly with materials and sections that
//! CalculiX reads.
//!
//! Names are case-insensitive in the format; the reader lower-cases them. Keywords the
//! reader does not know are returned as warnings with their line, so a caller can decide
//! whether skipping them can change its answer.

use super::{Assembly, Element, ElementKind, Face, PartMesh, Point};
use crate::material::{Elastic, Material, Orientation};
use std::collections::{BTreeMap, HashMap};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// An error in an `.inp` file, with the line it was found on (1-based, 0 if none).
#[derive(Debug, thiserror::Error)]
#[error("{}:{line}: {message}", path.display())]
pub struct InpError {
    pub path: PathBuf,
    pub line: usize,
    pub message: String,
}

/// A keyword the reader skipped.
#[derive(Debug, Clone, PartialEq)]
pub struct InpWarning {
    pub line: usize,
    pub keyword: String,
}

/// One keyword line and its data lines, with 1-based line numbers.
#[derive(Debug, Clone)]
pub struct Block {
    /// Upper-case keyword without the star, e.g. "SOLID SECTION".
    pub keyword: String,
    /// Parameters (upper-case keys; values as written, trimmed).
    pub params: Vec<(String, Option<String>)>,
    pub line: usize,
    /// Data lines: fields split at commas and trimmed, with their line numbers.
    pub data: Vec<(usize, Vec<String>)>,
}

impl Block {
    /// The value of parameter `key` (upper case), if given.
    pub fn param(&self, key: &str) -> Option<&str> {
        self.params.iter().find(|(k, _)| k == key).and_then(|(_, v)| v.as_deref())
    }

    /// True if parameter `key` appears (with or without a value).
    pub fn has(&self, key: &str) -> bool {
        self.params.iter().any(|(k, _)| k == key)
    }
}

/// Splits a file into keyword blocks (comments `**` dropped).
pub fn blocks(text: &str, path: &Path) -> Result<Vec<Block>, InpError> {
    let mut out: Vec<Block> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let s = raw.trim();
        if s.is_empty() || s.starts_with("**") {
            continue;
        }
        if let Some(rest) = s.strip_prefix('*') {
            let mut parts = rest.split(',');
            let keyword = parts.next().unwrap_or("").trim().to_ascii_uppercase();
            let params = parts
                .filter(|p| !p.trim().is_empty())
                .map(|p| match p.split_once('=') {
                    Some((k, v)) => (k.trim().to_ascii_uppercase(), Some(v.trim().to_string())),
                    None => (p.trim().to_ascii_uppercase(), None),
                })
                .collect();
            out.push(Block { keyword, params, line, data: Vec::new() });
        } else {
            let Some(b) = out.last_mut() else {
                return Err(InpError { path: path.into(), line, message: "data line before any keyword".into() });
            };
            let fields: Vec<String> = s.split(',').map(|f| f.trim().to_string()).filter(|f| !f.is_empty()).collect();
            b.data.push((line, fields));
        }
    }
    Ok(out)
}

/// A mesh read from an `.inp` file, in the file's order, with its own ids kept.
#[derive(Debug, Clone, Default)]
pub struct InpMesh {
    /// Node coordinates, in the file's units.
    pub nodes: Vec<Point>,
    /// The file's node ids, parallel to `nodes`.
    pub node_ids: Vec<u64>,
    pub elements: Vec<Element>,
    /// The file's element ids, parallel to `elements`.
    pub element_ids: Vec<u64>,
    /// Node sets (indices into `nodes`), lower-case names.
    pub node_sets: BTreeMap<String, Vec<usize>>,
    /// Element sets (indices into `elements`), lower-case names.
    pub element_sets: BTreeMap<String, Vec<usize>>,
    /// Surfaces, lower-case names.
    pub surfaces: BTreeMap<String, Vec<Face>>,
    /// Keywords skipped by the mesh reader.
    pub skipped: Vec<InpWarning>,
}

fn parse_num<T: std::str::FromStr>(s: &str, path: &Path, line: usize, what: &str) -> Result<T, InpError> {
    s.trim().parse::<T>().map_err(|_| InpError {
        path: path.into(),
        line,
        message: format!("{what}: cannot read '{s}' as a number"),
    })
}

/// Keywords the mesh reader handles itself.
const MESH_KEYWORDS: [&str; 6] = ["HEADING", "NODE", "ELEMENT", "NSET", "ELSET", "SURFACE"];

/// Reads the mesh of an `.inp` file.
pub fn read_mesh(path: &Path) -> Result<InpMesh, InpError> {
    let text = std::fs::read_to_string(path).map_err(|e| InpError {
        path: path.into(),
        line: 0,
        message: format!("cannot read the file: {e}"),
    })?;
    parse_mesh(&text, path)
}

/// Parses the mesh of an `.inp` text; `path` labels errors.
pub fn parse_mesh(text: &str, path: &Path) -> Result<InpMesh, InpError> {
    let bl = blocks(text, path)?;
    parse_mesh_blocks(&bl, path)
}

/// Element types of springs, dashpots, masses and connectors, which the mesh reader
/// skips (with a warning): they belong to the connections of a whole-model deck.
const DISCRETE_ELEMENTS: [&str; 10] =
    ["SPRING1", "SPRING2", "SPRINGA", "DASHPOT1", "DASHPOT2", "DASHPOTA", "MASS", "ROTARYI", "CONN3D2", "CONN2D2"];

/// Parses the mesh keywords of already split blocks.
pub fn parse_mesh_blocks(bl: &[Block], path: &Path) -> Result<InpMesh, InpError> {
    let mut m = InpMesh::default();
    let mut node_index: HashMap<u64, usize> = HashMap::new();
    let mut elem_index: HashMap<u64, usize> = HashMap::new();
    let e = |line: usize, message: String| InpError { path: path.into(), line, message };
    for b in bl {
        if b.keyword == "INCLUDE" {
            return Err(e(b.line, "*INCLUDE is not supported: paste the included file in place".into()));
        }
        match b.keyword.as_str() {
            "NODE" => {
                let set = b.param("NSET").map(|s| s.to_ascii_lowercase());
                for (line, f) in &b.data {
                    if f.len() < 4 {
                        return Err(e(*line, format!("*NODE needs 'id, x, y, z', found {} fields", f.len())));
                    }
                    let id: u64 = parse_num(&f[0], path, *line, "node id")?;
                    let x: [f64; 3] = [
                        parse_num(&f[1], path, *line, "x")?,
                        parse_num(&f[2], path, *line, "y")?,
                        parse_num(&f[3], path, *line, "z")?,
                    ];
                    if node_index.insert(id, m.nodes.len()).is_some() {
                        return Err(e(*line, format!("node {id} is defined twice")));
                    }
                    m.nodes.push(Point::from(x));
                    m.node_ids.push(id);
                    if let Some(s) = &set {
                        m.node_sets.entry(s.clone()).or_default().push(m.nodes.len() - 1);
                    }
                }
            }
            "ELEMENT" => {
                let ty = b.param("TYPE").ok_or_else(|| e(b.line, "*ELEMENT without TYPE=".into()))?;
                if DISCRETE_ELEMENTS.contains(&ty.to_ascii_uppercase().as_str()) {
                    // springs, dashpots, masses and connectors of a whole-model deck
                    m.skipped.push(InpWarning { line: b.line, keyword: format!("ELEMENT, TYPE={ty}") });
                    continue;
                }
                let kind = ElementKind::from_name(ty).ok_or_else(|| {
                    e(b.line, format!("element type {ty} is not supported (use C3D8, C3D8I or C3D6)"))
                })?;
                let set = b.param("ELSET").map(|s| s.to_ascii_lowercase());
                let nn = kind.node_count();
                // an element's node list may continue on the next data lines
                let mut pending: Vec<(usize, String)> = Vec::new();
                for (line, f) in &b.data {
                    for v in f {
                        pending.push((*line, v.clone()));
                    }
                    while pending.len() > nn {
                        let fields: Vec<(usize, String)> = pending.drain(..=nn).collect();
                        let ln = fields[0].0;
                        let id: u64 = parse_num(&fields[0].1, path, ln, "element id")?;
                        let mut nodes = [0usize; 8];
                        for (k, (l, v)) in fields[1..].iter().enumerate() {
                            let nid: u64 = parse_num(v, path, *l, "node id")?;
                            nodes[k] = *node_index.get(&nid).ok_or_else(|| {
                                e(*l, format!("element {id} uses node {nid}, which no *NODE defines"))
                            })?;
                        }
                        if elem_index.insert(id, m.elements.len()).is_some() {
                            return Err(e(ln, format!("element {id} is defined twice")));
                        }
                        m.elements.push(Element { kind, nodes });
                        m.element_ids.push(id);
                        if let Some(s) = &set {
                            m.element_sets.entry(s.clone()).or_default().push(m.elements.len() - 1);
                        }
                    }
                }
                if !pending.is_empty() {
                    return Err(e(pending[0].0, format!("incomplete {ty} element: {} needs {nn} nodes", pending[0].1)));
                }
            }
            "NSET" | "ELSET" => {
                let key = if b.keyword == "NSET" { "NSET" } else { "ELSET" };
                let name =
                    b.param(key).ok_or_else(|| e(b.line, format!("*{key} without {key}=")))?.to_ascii_lowercase();
                let generate = b.has("GENERATE");
                let mut members: Vec<usize> = Vec::new();
                for (line, f) in &b.data {
                    if generate {
                        if f.len() < 2 {
                            return Err(e(*line, "GENERATE needs 'first, last[, step]'".into()));
                        }
                        let a: u64 = parse_num(&f[0], path, *line, "first id")?;
                        let z: u64 = parse_num(&f[1], path, *line, "last id")?;
                        let s: u64 = if f.len() > 2 { parse_num(&f[2], path, *line, "step")? } else { 1 };
                        if s == 0 || z < a {
                            return Err(e(*line, "GENERATE needs first <= last and a positive step".into()));
                        }
                        let mut id = a;
                        while id <= z {
                            let idx = if key == "NSET" { node_index.get(&id) } else { elem_index.get(&id) };
                            members
                                .push(*idx.ok_or_else(|| e(*line, format!("{key} {name}: id {id} is not defined")))?);
                            id += s;
                        }
                    } else {
                        for v in f {
                            if let Ok(id) = v.parse::<u64>() {
                                let idx = if key == "NSET" { node_index.get(&id) } else { elem_index.get(&id) };
                                members.push(
                                    *idx.ok_or_else(|| e(*line, format!("{key} {name}: id {id} is not defined")))?,
                                );
                            } else {
                                let other = v.to_ascii_lowercase();
                                let src = if key == "NSET" { &m.node_sets } else { &m.element_sets };
                                let set = src
                                    .get(&other)
                                    .ok_or_else(|| e(*line, format!("{key} {name}: unknown set {v}")))?;
                                members.extend(set.iter().copied());
                            }
                        }
                    }
                }
                let target = if key == "NSET" { &mut m.node_sets } else { &mut m.element_sets };
                let entry = target.entry(name).or_default();
                entry.extend(members);
                entry.sort_unstable();
                entry.dedup();
            }
            "SURFACE" => {
                let name =
                    b.param("NAME").ok_or_else(|| e(b.line, "*SURFACE without NAME=".into()))?.to_ascii_lowercase();
                let ty = b.param("TYPE").unwrap_or("ELEMENT").to_ascii_uppercase();
                if ty == "NODE" {
                    // a node-based surface (a whole-model deck's ties and couplings)
                    m.skipped.push(InpWarning { line: b.line, keyword: "SURFACE, TYPE=NODE".into() });
                    continue;
                }
                if ty != "ELEMENT" {
                    return Err(e(b.line, format!("*SURFACE, TYPE={ty} is not supported: use TYPE=ELEMENT")));
                }
                let mut faces = Vec::new();
                for (line, f) in &b.data {
                    if f.len() < 2 {
                        return Err(e(*line, "surface lines read 'element or elset, Sn'".into()));
                    }
                    let side = f[1].to_ascii_uppercase();
                    let k: usize = side
                        .strip_prefix('S')
                        .and_then(|s| s.parse().ok())
                        .ok_or_else(|| e(*line, format!("face label {} is not S1..S6", f[1])))?;
                    let els: Vec<usize> = if let Ok(id) = f[0].parse::<u64>() {
                        vec![*elem_index.get(&id).ok_or_else(|| e(*line, format!("element {id} is not defined")))?]
                    } else {
                        m.element_sets
                            .get(&f[0].to_ascii_lowercase())
                            .cloned()
                            .ok_or_else(|| e(*line, format!("unknown element set {}", f[0])))?
                    };
                    for el in els {
                        let nf = m.elements[el].kind.faces().len();
                        if k == 0 || k > nf {
                            return Err(e(
                                *line,
                                format!("face S{k} does not exist on a {}", m.elements[el].kind.name()),
                            ));
                        }
                        faces.push(Face { element: el, face: k - 1 });
                    }
                }
                m.surfaces.entry(name).or_default().extend(faces);
            }
            "HEADING" => {}
            other => m.skipped.push(InpWarning { line: b.line, keyword: other.to_string() }),
        }
    }
    let _ = MESH_KEYWORDS;
    Ok(m)
}

impl InpMesh {
    /// The part made of the elements of `elset` (all elements if `None`), with compact
    /// numbering; node sets and surfaces are restricted to it (sets left empty dropped).
    pub fn part(&self, elset: Option<&str>, path: &Path) -> Result<PartMesh, InpError> {
        let els: Vec<usize> = match elset {
            None => (0..self.elements.len()).collect(),
            Some(name) => self.element_sets.get(&name.to_ascii_lowercase()).cloned().ok_or_else(|| InpError {
                path: path.into(),
                line: 0,
                message: format!(
                    "no element set '{name}' (the file has: {})",
                    self.element_sets.keys().cloned().collect::<Vec<_>>().join(", ")
                ),
            })?,
        };
        if els.is_empty() {
            return Err(InpError { path: path.into(), line: 0, message: "the file defines no elements".into() });
        }
        // the nodes the elements use, numbered in the file's order
        let mut used: Vec<usize> = els.iter().flat_map(|&e| self.elements[e].node_slice().to_vec()).collect();
        used.sort_unstable();
        used.dedup();
        let node_map: HashMap<usize, usize> = used.iter().enumerate().map(|(i, &n)| (n, i)).collect();
        let mut elem_map: HashMap<usize, usize> = HashMap::new();
        let mut p = PartMesh { nodes: used.iter().map(|&n| self.nodes[n]).collect(), ..Default::default() };
        for &e in &els {
            let mut el = self.elements[e];
            for v in el.nodes.iter_mut().take(el.kind.node_count()) {
                *v = node_map[v];
            }
            elem_map.insert(e, p.elements.len());
            p.elements.push(el);
        }
        for (name, set) in &self.node_sets {
            let mut v: Vec<usize> = set.iter().filter_map(|n| node_map.get(n).copied()).collect();
            v.sort_unstable();
            if !v.is_empty() {
                p.node_sets.insert(name.clone(), v);
            }
        }
        for (name, set) in &self.element_sets {
            let mut v: Vec<usize> = set.iter().filter_map(|n| elem_map.get(n).copied()).collect();
            v.sort_unstable();
            if !v.is_empty() {
                p.element_sets.insert(name.clone(), v);
            }
        }
        for (name, faces) in &self.surfaces {
            let v: Vec<Face> = faces
                .iter()
                .filter_map(|f| elem_map.get(&f.element).map(|&e| Face { element: e, face: f.face }))
                .collect();
            if !v.is_empty() {
                p.surfaces.insert(name.clone(), v);
            }
        }
        Ok(p)
    }
}

/// What the writer needs to know of a part's section.
#[derive(Debug, Clone, Copy)]
pub struct Section<'a> {
    pub material_name: &'a str,
    pub material: &'a Material,
    pub orientation: Option<&'a Orientation>,
}

/// The `.inp` name of a part's set: PART__SET in upper case (CalculiX upper-cases names).
pub fn set_name(part: &str, set: &str) -> String {
    format!("{}__{}", part, set).to_ascii_uppercase()
}

fn write_ids(w: &mut impl Write, ids: impl Iterator<Item = usize>) -> io::Result<()> {
    let ids: Vec<usize> = ids.collect();
    for chunk in ids.chunks(8) {
        let s: Vec<String> = chunk.iter().map(|i| i.to_string()).collect();
        writeln!(w, "{},", s.join(", "))?;
    }
    Ok(())
}

/// The units a writer puts a model in: the factors that turn SI lengths, stresses and
/// densities into the file's, and how the header names them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scale<'a> {
    /// The header's list of units, as "m, kg, s, N, Pa".
    pub label: &'a str,
    /// File length per metre.
    pub length: f64,
    /// File stress per pascal.
    pub stress: f64,
    /// File density per kg/m^3.
    pub density: f64,
}

impl Scale<'_> {
    /// SI: every factor 1.
    pub const SI: Scale<'static> = Scale { label: "m, kg, s, N, Pa", length: 1.0, stress: 1.0, density: 1.0 };
}

/// Writes an assembly as an Abaqus/CalculiX input: nodes and elements with global 1-based
/// ids, an ELSET per part, each part's node sets and surfaces, and, for parts with a
/// section, its material, orientation and `*SOLID SECTION`. No `*STEP` is written.
pub fn write_assembly(w: &mut impl Write, title: &str, asm: &Assembly, sections: &[Option<Section>]) -> io::Result<()> {
    write_assembly_in(w, title, asm, sections, &Scale::SI, &[])
}

/// [`write_assembly`] in the units of `scale`, with the comment lines `notes` (written
/// as `** ` lines) after the header.
pub fn write_assembly_in(
    w: &mut impl Write,
    title: &str,
    asm: &Assembly,
    sections: &[Option<Section>],
    scale: &Scale,
    notes: &[String],
) -> io::Result<()> {
    writeln!(w, "*HEADING")?;
    writeln!(w, "{title}")?;
    writeln!(w, "** written by groan {}; units: {}", env!("CARGO_PKG_VERSION"), scale.label)?;
    for n in notes {
        writeln!(w, "** {n}")?;
    }
    writeln!(w, "*NODE, NSET=NALL")?;
    let l = scale.length;
    for (pi, p) in asm.parts.iter().enumerate() {
        for (i, x) in p.nodes.iter().enumerate() {
            // 13 decimals keep every field within the 20 characters CalculiX reads
            writeln!(w, "{}, {:.13e}, {:.13e}, {:.13e}", asm.node_offsets[pi] + i + 1, l * x.x, l * x.y, l * x.z)?;
        }
    }
    for (pi, p) in asm.parts.iter().enumerate() {
        let name = asm.names[pi].to_ascii_uppercase();
        for kind in [ElementKind::C3D8I, ElementKind::C3D8, ElementKind::C3D6] {
            let els: Vec<(usize, &Element)> = p.elements.iter().enumerate().filter(|(_, e)| e.kind == kind).collect();
            if els.is_empty() {
                continue;
            }
            writeln!(w, "*ELEMENT, TYPE={}, ELSET={name}", kind.name())?;
            for (i, e) in els {
                let ids: Vec<String> =
                    e.node_slice().iter().map(|&n| (asm.node_offsets[pi] + n + 1).to_string()).collect();
                writeln!(w, "{}, {}", asm.element_offsets[pi] + i + 1, ids.join(", "))?;
            }
        }
    }
    for (pi, p) in asm.parts.iter().enumerate() {
        for (set, nodes) in &p.node_sets {
            if nodes.is_empty() {
                continue;
            }
            writeln!(w, "*NSET, NSET={}", set_name(&asm.names[pi], set))?;
            write_ids(w, nodes.iter().map(|&n| asm.node_offsets[pi] + n + 1))?;
        }
        for (set, els) in &p.element_sets {
            if els.is_empty() {
                continue;
            }
            writeln!(w, "*ELSET, ELSET={}", set_name(&asm.names[pi], set))?;
            write_ids(w, els.iter().map(|&e| asm.element_offsets[pi] + e + 1))?;
        }
        for (surf, faces) in &p.surfaces {
            if faces.is_empty() {
                continue;
            }
            writeln!(w, "*SURFACE, NAME={}, TYPE=ELEMENT", set_name(&asm.names[pi], surf))?;
            for f in faces {
                writeln!(w, "{}, S{}", asm.element_offsets[pi] + f.element + 1, f.face + 1)?;
            }
        }
    }
    let mut written: Vec<&str> = Vec::new();
    for (pi, s) in sections.iter().enumerate() {
        let Some(s) = s else { continue };
        if !written.contains(&s.material_name) {
            written.push(s.material_name);
            writeln!(w, "*MATERIAL, NAME={}", s.material_name.to_ascii_uppercase())?;
            let st = scale.stress;
            match s.material.elastic {
                Elastic::Isotropic { youngs_modulus, poisson_ratio } => {
                    writeln!(w, "*ELASTIC, TYPE=ISO")?;
                    writeln!(w, "{:.9e}, {poisson_ratio}", st * youngs_modulus)?;
                }
                Elastic::Orthotropic { e1, e2, e3, nu12, nu13, nu23, g12, g13, g23 } => {
                    writeln!(w, "*ELASTIC, TYPE=ENGINEERING CONSTANTS")?;
                    writeln!(
                        w,
                        "{:.9e}, {:.9e}, {:.9e}, {nu12}, {nu13}, {nu23}, {:.9e}, {:.9e}",
                        st * e1,
                        st * e2,
                        st * e3,
                        st * g12,
                        st * g13
                    )?;
                    writeln!(w, "{:.9e}", st * g23)?;
                }
            }
            writeln!(w, "*DENSITY")?;
            if scale.density == 1.0 {
                writeln!(w, "{}", s.material.density)?;
            } else {
                writeln!(w, "{:.9e}", scale.density * s.material.density)?;
            }
        }
        let name = asm.names[pi].to_ascii_uppercase();
        match s.orientation {
            Some(Orientation::Rectangular { axis_1, axis_2 }) => {
                writeln!(w, "*ORIENTATION, NAME=OR_{name}, SYSTEM=RECTANGULAR")?;
                writeln!(
                    w,
                    "{}, {}, {}, {}, {}, {}",
                    axis_1[0], axis_1[1], axis_1[2], axis_2[0], axis_2[1], axis_2[2]
                )?;
                writeln!(
                    w,
                    "*SOLID SECTION, ELSET={name}, MATERIAL={}, ORIENTATION=OR_{name}",
                    s.material_name.to_ascii_uppercase()
                )?;
            }
            None => writeln!(w, "*SOLID SECTION, ELSET={name}, MATERIAL={}", s.material_name.to_ascii_uppercase())?,
        }
        writeln!(w)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::primitives::block;

    #[test]
    fn written_mesh_reads_back_identically() {
        let p = block([0.0, 0.0, 0.0], [0.02, 0.01, 0.005], [4, 2, 1], ElementKind::C3D8I);
        let asm = Assembly::new(vec![("blk".into(), p.clone())]);
        let mut buf = Vec::new();
        write_assembly(&mut buf, "t", &asm, &[None]).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let m = parse_mesh(&text, Path::new("t.inp")).unwrap();
        let q = m.part(Some("blk"), Path::new("t.inp")).unwrap();
        assert_eq!(q.nodes.len(), p.nodes.len());
        assert_eq!(q.elements.len(), p.elements.len());
        for (a, b) in p.nodes.iter().zip(&q.nodes) {
            assert!((a - b).norm() < 1e-14);
        }
        assert_eq!(q.surfaces["blk__zmax"].len(), p.surfaces["zmax"].len());
        assert_eq!(q.node_sets["blk__xmin"], p.node_sets["xmin"]);
    }

    #[test]
    fn generate_and_continuation_lines() {
        let text = "*NODE\n1,0,0,0\n2,1,0,0\n3,1,1,0\n4,0,1,0\n5,0,0,1\n6,1,0,1\n7,1,1,1\n8,0,1,1\n\
                    *ELEMENT, TYPE=C3D8, ELSET=E\n1, 1,2,3,4,\n5,6,7,8\n*NSET, NSET=BOT, GENERATE\n1, 4\n\
                    *FOO\n";
        let m = parse_mesh(text, Path::new("x.inp")).unwrap();
        assert_eq!(m.elements.len(), 1);
        assert_eq!(m.node_sets["bot"], vec![0, 1, 2, 3]);
        assert_eq!(m.skipped, vec![InpWarning { line: 15, keyword: "FOO".into() }]);
    }

    #[test]
    fn unknown_element_type_names_line() {
        let text = "*NODE\n1,0,0,0\n*ELEMENT, TYPE=C3D20R\n1, 1\n";
        let err = parse_mesh(text, Path::new("x.inp")).unwrap_err();
        assert_eq!(err.line, 3);
        assert!(err.message.contains("C3D20R"));
    }
}

/// A solid section: an element set with its material and optional orientation.
#[derive(Debug, Clone)]
pub struct SolidSection {
    pub elset: String,
    pub material: String,
    pub orientation: Option<String>,
    pub line: usize,
}

/// An Abaqus/CalculiX model: the mesh plus what a frequency analysis needs.
#[derive(Debug, Clone, Default)]
pub struct InpModel {
    pub mesh: InpMesh,
    /// Materials by lower-case name.
    pub materials: BTreeMap<String, Material>,
    pub orientations: BTreeMap<String, Orientation>,
    pub sections: Vec<SolidSection>,
    /// Fixed dofs: (node index, dof 0..2).
    pub fixed: Vec<(usize, usize)>,
    /// Number of modes of a `*FREQUENCY` step, if any.
    pub frequency_count: Option<usize>,
    /// Keywords skipped because they cannot change a frequency analysis.
    pub warnings: Vec<InpWarning>,
}

/// Keywords a frequency analysis can skip: output requests and bookkeeping.
const HARMLESS: [&str; 14] = [
    "HEADING",
    "NODE PRINT",
    "EL PRINT",
    "NODE FILE",
    "EL FILE",
    "NODE OUTPUT",
    "ELEMENT OUTPUT",
    "OUTPUT",
    "PREPRINT",
    "END STEP",
    "STEP",
    "CONTACT FILE",
    "CONTACT PRINT",
    "RESTART",
];

/// Reads an `.inp` file as a model for `groan modes`.
pub fn read_model(path: &Path) -> Result<InpModel, InpError> {
    let text = std::fs::read_to_string(path).map_err(|e| InpError {
        path: path.into(),
        line: 0,
        message: format!("cannot read the file: {e}"),
    })?;
    let bl = blocks(&text, path)?;
    let mesh = parse_mesh_blocks(&bl, path)?;
    let mut m = InpModel { mesh, ..Default::default() };
    let e = |line: usize, message: String| InpError { path: path.into(), line, message };
    let mut current: Option<(String, usize)> = None;
    let mut density: BTreeMap<String, f64> = BTreeMap::new();
    let mut elastic: BTreeMap<String, Elastic> = BTreeMap::new();
    let num = |s: &str, line: usize, what: &str| parse_num::<f64>(s, path, line, what);
    for b in &bl {
        match b.keyword.as_str() {
            "NODE" | "ELEMENT" | "NSET" | "ELSET" | "SURFACE" => {}
            "MATERIAL" => {
                let name =
                    b.param("NAME").ok_or_else(|| e(b.line, "*MATERIAL without NAME=".into()))?.to_ascii_lowercase();
                current = Some((name, b.line));
            }
            "DENSITY" => {
                let (mat, _) = current.clone().ok_or_else(|| e(b.line, "*DENSITY outside a *MATERIAL".into()))?;
                let (line, f) = b.data.first().ok_or_else(|| e(b.line, "*DENSITY needs a data line".into()))?;
                density.insert(mat, num(&f[0], *line, "density")?);
            }
            "ELASTIC" => {
                let (mat, _) = current.clone().ok_or_else(|| e(b.line, "*ELASTIC outside a *MATERIAL".into()))?;
                let ty = b.param("TYPE").unwrap_or("ISO").to_ascii_uppercase();
                let vals: Vec<(usize, f64)> = b
                    .data
                    .iter()
                    .flat_map(|(l, f)| f.iter().map(move |v| (*l, v.clone())))
                    .map(|(l, v)| num(&v, l, "elastic constant").map(|x| (l, x)))
                    .collect::<Result<_, _>>()?;
                let v: Vec<f64> = vals.iter().map(|x| x.1).collect();
                let need = |n: usize| -> Result<(), InpError> {
                    if v.len() < n {
                        Err(e(b.line, format!("*ELASTIC, TYPE={ty} needs {n} constants, found {}", v.len())))
                    } else {
                        Ok(())
                    }
                };
                let el = match ty.as_str() {
                    "ISO" | "ISOTROPIC" => {
                        need(2)?;
                        Elastic::Isotropic { youngs_modulus: v[0], poisson_ratio: v[1] }
                    }
                    "ENGINEERING CONSTANTS" => {
                        need(9)?;
                        Elastic::Orthotropic {
                            e1: v[0],
                            e2: v[1],
                            e3: v[2],
                            nu12: v[3],
                            nu13: v[4],
                            nu23: v[5],
                            g12: v[6],
                            g13: v[7],
                            g23: v[8],
                        }
                    }
                    "ORTHO" | "ORTHOTROPIC" => {
                        need(9)?;
                        // D1111, D1122, D2222, D1133, D2233, D3333, D1212, D1313, D2323
                        let mut c = nalgebra::Matrix6::zeros();
                        c[(0, 0)] = v[0];
                        c[(0, 1)] = v[1];
                        c[(1, 0)] = v[1];
                        c[(1, 1)] = v[2];
                        c[(0, 2)] = v[3];
                        c[(2, 0)] = v[3];
                        c[(1, 2)] = v[4];
                        c[(2, 1)] = v[4];
                        c[(2, 2)] = v[5];
                        c[(3, 3)] = v[6];
                        c[(4, 4)] = v[7];
                        c[(5, 5)] = v[8];
                        let s =
                            c.try_inverse().ok_or_else(|| e(b.line, "the orthotropic stiffness is singular".into()))?;
                        Elastic::Orthotropic {
                            e1: 1.0 / s[(0, 0)],
                            e2: 1.0 / s[(1, 1)],
                            e3: 1.0 / s[(2, 2)],
                            nu12: -s[(0, 1)] / s[(0, 0)],
                            nu13: -s[(0, 2)] / s[(0, 0)],
                            nu23: -s[(1, 2)] / s[(1, 1)],
                            g12: v[6],
                            g13: v[7],
                            g23: v[8],
                        }
                    }
                    other => {
                        return Err(e(
                            b.line,
                            format!("*ELASTIC, TYPE={other} is not supported (ISO, ENGINEERING CONSTANTS, ORTHO)"),
                        ))
                    }
                };
                elastic.insert(mat, el);
            }
            "ORIENTATION" => {
                let name =
                    b.param("NAME").ok_or_else(|| e(b.line, "*ORIENTATION without NAME=".into()))?.to_ascii_lowercase();
                let sys = b.param("SYSTEM").unwrap_or("RECTANGULAR").to_ascii_uppercase();
                if sys != "RECTANGULAR" {
                    return Err(e(b.line, format!("*ORIENTATION, SYSTEM={sys} is not supported: use RECTANGULAR")));
                }
                let (line, f) = b.data.first().ok_or_else(|| e(b.line, "*ORIENTATION needs a data line".into()))?;
                if f.len() < 6 {
                    return Err(e(*line, "*ORIENTATION needs a1, a2, a3, b1, b2, b3".into()));
                }
                let v: Vec<f64> = f[..6].iter().map(|s| num(s, *line, "orientation")).collect::<Result<_, _>>()?;
                m.orientations
                    .insert(name, Orientation::Rectangular { axis_1: [v[0], v[1], v[2]], axis_2: [v[3], v[4], v[5]] });
            }
            "SOLID SECTION" => {
                let elset = b
                    .param("ELSET")
                    .ok_or_else(|| e(b.line, "*SOLID SECTION without ELSET=".into()))?
                    .to_ascii_lowercase();
                let material = b
                    .param("MATERIAL")
                    .ok_or_else(|| e(b.line, "*SOLID SECTION without MATERIAL=".into()))?
                    .to_ascii_lowercase();
                let orientation = b.param("ORIENTATION").map(|s| s.to_ascii_lowercase());
                m.sections.push(SolidSection { elset, material, orientation, line: b.line });
            }
            "BOUNDARY" => {
                for (line, f) in &b.data {
                    if f.len() < 2 {
                        return Err(e(
                            *line,
                            "*BOUNDARY lines read 'node or nset, first dof[, last dof[, value]]'".into(),
                        ));
                    }
                    let first: usize = parse_num(&f[1], path, *line, "first dof")?;
                    let last: usize = if f.len() > 2 { parse_num(&f[2], path, *line, "last dof")? } else { first };
                    if f.len() > 3 && num(&f[3], *line, "value")? != 0.0 {
                        return Err(e(
                            *line,
                            "a non-zero prescribed displacement changes a frequency analysis: not supported".into(),
                        ));
                    }
                    if first == 0 || last > 6 || first > last {
                        return Err(e(*line, format!("dofs {first}..{last} are outside 1..6")));
                    }
                    let nodes: Vec<usize> = if let Ok(id) = f[0].parse::<u64>() {
                        vec![m
                            .mesh
                            .node_ids
                            .iter()
                            .position(|&n| n == id)
                            .ok_or_else(|| e(*line, format!("node {id} is not defined")))?]
                    } else {
                        m.mesh
                            .node_sets
                            .get(&f[0].to_ascii_lowercase())
                            .cloned()
                            .ok_or_else(|| e(*line, format!("unknown node set {}", f[0])))?
                    };
                    for n in nodes {
                        // solids have no rotations: dofs 4-6 are ignored, as CalculiX does
                        for d in first..=last.min(3) {
                            m.fixed.push((n, d - 1));
                        }
                    }
                }
            }
            "FREQUENCY" => {
                let (line, f) = b
                    .data
                    .first()
                    .ok_or_else(|| e(b.line, "*FREQUENCY needs a data line with the number of modes".into()))?;
                m.frequency_count = Some(parse_num(&f[0], path, *line, "number of modes")?);
            }
            k if HARMLESS.contains(&k) => m.warnings.push(InpWarning { line: b.line, keyword: k.to_string() }),
            other => {
                return Err(e(b.line, format!("*{other} is not supported and could change the frequencies: remove it or model it in a case file")));
            }
        }
    }
    for (name, el) in elastic {
        let rho = *density.get(&name).ok_or_else(|| e(0, format!("material {name} has no *DENSITY")))?;
        m.materials.insert(name, Material { density: rho, elastic: el });
    }
    for s in &m.sections {
        if !m.materials.contains_key(&s.material) {
            return Err(e(
                s.line,
                format!(
                    "*SOLID SECTION uses material {}, which no *MATERIAL with *ELASTIC and *DENSITY defines",
                    s.material
                ),
            ));
        }
        if !m.mesh.element_sets.contains_key(&s.elset) {
            return Err(e(s.line, format!("*SOLID SECTION uses element set {}, which is not defined", s.elset)));
        }
        if let Some(o) = &s.orientation {
            if !m.orientations.contains_key(o) {
                return Err(e(s.line, format!("*SOLID SECTION uses orientation {o}, which no *ORIENTATION defines")));
            }
        }
    }
    Ok(m)
}
