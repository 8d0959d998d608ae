//! Reading a case file: TOML parsing, locating keys by line for error messages, and the
//! validation of every value that can be checked without building the model (values
//! given instead of the file's, [`super::overrides`], included).

use super::overrides::{self, steps, Override, Step};
use super::{Case, CaseSource, FrictionLaw, Master, MeshSource, Method};
use crate::mesh::{count_text, primitives, too_many_nodes, NODE_LIMIT};
use std::path::{Path, PathBuf};

/// The most series rows a run may write (end time times output rate): a run's analysis
/// reads its whole series back. The paper's 2.2 s at 5 kHz are 11,000.
pub const ROW_LIMIT: f64 = 1e7;

/// A problem with a case: the file, the line (when known), the key and what to do.
#[derive(Debug, Clone, thiserror::Error)]
#[error(
    "{}{}: {key}{}: {message}",
    file.display(),
    line.map(|l| format!(":{l}")).unwrap_or_default(),
    origin.as_ref().map(|o| format!(" ({o})")).unwrap_or_default()
)]
pub struct CaseError {
    pub file: PathBuf,
    /// The line of the key in the file (none for a value given instead of the file's).
    pub line: Option<usize>,
    /// Dotted key path, e.g. `materials.disc.density` or `contacts[0].friction`.
    pub key: String,
    pub message: String,
    /// For a case read with overrides: `from --time-step -1` when the key's value is one,
    /// else `with --method implicit` (all of them).
    pub origin: Option<String>,
}

/// Finds the line of a key path in a case file's text.
pub struct Locator {
    path: PathBuf,
    text: String,
    doc: Option<toml_edit::ImDocument<String>>,
    /// The values given instead of the file's.
    overrides: Vec<Override>,
}

impl Locator {
    pub fn new(path: &Path, text: &str) -> Self {
        Locator {
            path: path.to_path_buf(),
            text: text.to_string(),
            doc: toml_edit::ImDocument::parse(text.to_string()).ok(),
            overrides: Vec::new(),
        }
    }

    /// The same, for a case read with these values instead of the file's.
    pub fn with_overrides(mut self, overrides: &[Override]) -> Self {
        self.overrides = overrides.to_vec();
        self
    }

    /// A locator for a case (falls back to no line if the case has no source).
    pub fn for_case(case: &Case) -> Self {
        match &case.source {
            Some(s) => Locator::new(&s.path, &s.text).with_overrides(&s.overrides),
            None => Locator { path: PathBuf::from("<case>"), text: String::new(), doc: None, overrides: Vec::new() },
        }
    }

    /// The file this locator reads.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn line_of(&self, offset: usize) -> usize {
        self.text[..offset.min(self.text.len())].bytes().filter(|&b| b == b'\n').count() + 1
    }

    /// The line of the deepest existing item along `key`.
    pub fn line(&self, key: &str) -> Option<usize> {
        let doc = self.doc.as_ref()?;
        let mut item: &toml_edit::Item = doc.as_item();
        let mut best: Option<usize> = None;
        for seg in steps(key)? {
            let next = match seg {
                Step::Key(k) => {
                    if let Some(t) = item.as_table() {
                        if let Some(kk) = t.key(k) {
                            if let Some(sp) = kk.span() {
                                best = Some(sp.start);
                            }
                        }
                    }
                    item.get(k)
                }
                Step::Index(i) => item.get(i),
            };
            match next {
                Some(n) => {
                    if let Some(sp) = n.span() {
                        best = Some(sp.start);
                    }
                    item = n;
                }
                None => break,
            }
        }
        best.map(|o| self.line_of(o))
    }

    /// Whether the file itself gives `key` (a dotted path, tables or inline tables).
    pub fn given(&self, key: &str) -> bool {
        let Some(doc) = self.doc.as_ref() else { return false };
        let mut item: &toml_edit::Item = doc.as_item();
        let Some(path) = steps(key) else { return false };
        for seg in path {
            let next = match seg {
                Step::Key(k) => item.get(k),
                Step::Index(i) => item.get(i),
            };
            match next {
                Some(n) => item = n,
                None => return false,
            }
        }
        true
    }

    /// Whether `key`'s value is given instead of the file's.
    pub fn overridden(&self, key: &str) -> bool {
        self.overrides.iter().any(|o| o.setting.key() == key)
    }

    /// An error at `key`: at its line in the file, or at the override that gave it.
    pub fn error(&self, key: impl Into<String>, message: impl Into<String>) -> CaseError {
        let key = key.into();
        let (line, origin) = match self.overrides.iter().rfind(|o| o.setting.key() == key) {
            Some(o) => (None, Some(format!("from {}", o.origin))),
            None if self.overrides.is_empty() => (self.line(&key), None),
            None => {
                let all: Vec<&str> = self.overrides.iter().map(|o| o.origin.as_str()).collect();
                (self.line(&key), Some(format!("with {}", all.join(", "))))
            }
        };
        CaseError { file: self.path.clone(), line, key, message: message.into(), origin }
    }

    /// The dotted key path of the deepest item whose span contains byte `offset`.
    fn key_at(&self, offset: usize) -> String {
        fn walk(item: &toml_edit::Item, offset: usize, path: &mut Vec<String>) {
            match item {
                toml_edit::Item::Table(t) => {
                    for (k, v) in t.iter() {
                        let key_hit = t.key(k).and_then(|kk| kk.span()).is_some_and(|s| s.contains(&offset));
                        let val_hit = v.span().is_some_and(|s| s.start <= offset && offset <= s.end);
                        if key_hit || val_hit || contains(v, offset) {
                            path.push(k.to_string());
                            walk(v, offset, path);
                            return;
                        }
                    }
                }
                toml_edit::Item::ArrayOfTables(a) => {
                    for (i, t) in a.iter().enumerate() {
                        if t.span().is_some_and(|s| s.contains(&offset)) || contains_table(t, offset) {
                            if let Some(last) = path.last_mut() {
                                last.push_str(&format!("[{i}]"));
                            }
                            walk(&toml_edit::Item::Table(t.clone()), offset, path);
                            return;
                        }
                    }
                }
                toml_edit::Item::Value(toml_edit::Value::InlineTable(t)) => {
                    for (k, v) in t.iter() {
                        if v.span().is_some_and(|s| s.start <= offset && offset <= s.end) {
                            path.push(k.to_string());
                            walk(&toml_edit::Item::Value(v.clone()), offset, path);
                            return;
                        }
                    }
                }
                _ => {}
            }
        }
        fn contains_table(t: &toml_edit::Table, offset: usize) -> bool {
            t.iter().any(|(_, v)| v.span().is_some_and(|s| s.start <= offset && offset <= s.end) || contains(v, offset))
        }
        fn contains(item: &toml_edit::Item, offset: usize) -> bool {
            match item {
                toml_edit::Item::Table(t) => contains_table(t, offset),
                toml_edit::Item::ArrayOfTables(a) => a.iter().any(|t| contains_table(t, offset)),
                _ => false,
            }
        }
        let mut path = Vec::new();
        if let Some(doc) = &self.doc {
            walk(doc.as_item(), offset, &mut path);
        }
        path.join(".")
    }
}

/// Reads, parses and validates a case file.
pub fn load(path: &Path) -> Result<Case, CaseError> {
    load_with(path, &[])
}

/// Reads and parses a case file, puts `overrides` in place of the file's values, and
/// validates the result.
pub fn load_with(path: &Path, overrides: &[Override]) -> Result<Case, CaseError> {
    let text = std::fs::read_to_string(path).map_err(|e| CaseError {
        file: path.to_path_buf(),
        line: None,
        key: "(file)".into(),
        message: format!("cannot read the case file: {e}"),
        origin: None,
    })?;
    parse_with(&text, path, overrides)
}

/// Parses and validates case text; `path` labels errors and anchors relative paths.
pub fn parse(text: &str, path: &Path) -> Result<Case, CaseError> {
    parse_with(text, path, &[])
}

/// Parses case text, puts `overrides` in place of its values, and validates the result.
pub fn parse_with(text: &str, path: &Path, overrides: &[Override]) -> Result<Case, CaseError> {
    let loc = Locator::new(path, text).with_overrides(overrides);
    let mut case: Case = toml::from_str(text).map_err(|e| {
        let offset = e.span().map(|s| s.start);
        let key = offset.map(|o| loc.key_at(o)).filter(|k| !k.is_empty()).unwrap_or_else(|| "(syntax)".into());
        let message =
            e.message().trim().split('\n').map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join("; ");
        let hint = if message.contains("missing field") {
            " (physical values have no defaults: see cases/README.md for every key)"
        } else if message.contains("unknown field") || message.contains("unknown variant") {
            " (see cases/README.md for the keys this table takes)"
        } else {
            ""
        };
        CaseError {
            file: path.to_path_buf(),
            line: offset.map(|o| loc.line_of(o)),
            key,
            message: format!("{message}{hint}"),
            origin: None,
        }
    })?;
    if overrides.iter().any(|o| matches!(o.setting, super::Setting::Value { .. })) {
        case = with_values_set(text, path, overrides)?;
    }
    overrides::apply(&mut case, overrides, &loc)?;
    case.source = Some(CaseSource { path: path.to_path_buf(), text: text.to_string(), overrides: overrides.to_vec() });
    validate(&case, &loc)?;
    Ok(case)
}

/// The case read again with the `--set` values of `overrides` put into the file's
/// document where their keys stand (the file itself read cleanly): an error names the
/// flag, and for a key the case does not have, the nearest it does.
fn with_values_set(text: &str, path: &Path, overrides: &[Override]) -> Result<Case, CaseError> {
    let error = |key: &str, message: String, origin: &str| CaseError {
        file: path.to_path_buf(),
        line: None,
        key: key.to_string(),
        message,
        origin: Some(format!("from {origin}")),
    };
    let mut doc: toml_edit::DocumentMut =
        text.parse().map_err(|e: toml_edit::TomlError| error("(syntax)", e.to_string(), "the case file"))?;
    let mut placed = Vec::new();
    for o in overrides {
        if let super::Setting::Value { key, value } = &o.setting {
            let p = overrides::place(&mut doc, key, value).map_err(|m| error(key, m, &o.origin))?;
            placed.push((key.as_str(), o.origin.as_str(), p));
        }
    }
    let edited = doc.to_string();
    toml::from_str(&edited).map_err(|e| {
        // the set whose key the error lies under (in the edited text), else the last
        let at = e.span().map(|s| Locator::new(path, &edited).key_at(s.start)).unwrap_or_default();
        let under = |k: &str| at == k || at.starts_with(&format!("{k}.")) || at.starts_with(&format!("{k}["));
        let (key, origin, p) = placed
            .iter()
            .rev()
            .find(|(k, _, p)| under(k) || p.created.as_ref().is_some_and(|(c, _)| under(c)) || k.starts_with(&at))
            .or(placed.last())
            .unwrap_or_else(|| unreachable!("called with a set value"));
        let message = e.message().trim().split('\n').map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join("; ");
        let hint = match (&p.created, unknown_field(&message)) {
            (_, Some((field, expected))) => {
                let near = nearest(field, &expected);
                if near.is_empty() {
                    String::new()
                } else {
                    format!(" (nearest keys: {})", near.join(", "))
                }
            }
            (Some((created, beside)), None) => {
                let last = created.rsplit('.').next().unwrap_or(created);
                let near = nearest(last, beside);
                format!(
                    " ({created} is not in the file, so the key is likely misspelt{}; --set changes a value the case has \
                     or an optional one, see cases/README.md)",
                    if near.is_empty() { String::new() } else { format!(": nearest {}", near.join(", ")) }
                )
            }
            (None, None) => String::new(),
        };
        error(key, format!("{message}{hint}"), origin)
    })
}

/// serde's "unknown field `x`, expected one of `a`, `b`" as `x` and its list.
fn unknown_field(message: &str) -> Option<(&str, Vec<String>)> {
    let rest = message.split("unknown field `").nth(1)?;
    let (field, rest) = rest.split_once('`')?;
    let expected = rest.split('`').skip(1).step_by(2).map(str::to_string).collect();
    Some((field, expected))
}

/// Up to three of `names` nearest to `name` by edit distance: within a third of its length
/// (at least 2 edits) and at most one edit further than the nearest.
fn nearest(name: &str, names: &[String]) -> Vec<String> {
    let mut scored: Vec<(usize, &String)> = names.iter().map(|n| (strsim::levenshtein(name, n), n)).collect();
    scored.sort();
    let reach = scored.first().map_or(0, |b| (name.len() / 3).max(2).min(b.0 + 1));
    scored.into_iter().filter(|(d, _)| *d <= reach).take(3).map(|(_, n)| n.clone()).collect()
}

fn finite_positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

fn finite_non_negative(v: f64) -> bool {
    v.is_finite() && v >= 0.0
}

fn finite_point(p: &[f64; 3], loc: &Locator, key: &str) -> Result<(), CaseError> {
    if p.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(loc.error(key, format!("every component must be finite, got {p:?}")))
    }
}

fn finite_box(b: &super::BoxRegion, loc: &Locator, key: &str) -> Result<(), CaseError> {
    finite_point(&b.min, loc, &format!("{key}.min"))?;
    finite_point(&b.max, loc, &format!("{key}.max"))
}

/// Refuses meshes that would exceed [`NODE_LIMIT`] nodes, from the division counts alone,
/// before anything is built: each primitive part, then all generated parts together (the
/// brake-corner generator checks its own dimensions in [`BrakeGeometry::validate`]).
///
/// [`BrakeGeometry::validate`]: crate::mesh::brake::BrakeGeometry::validate
fn check_mesh_sizes(case: &Case, loc: &Locator) -> Result<(), CaseError> {
    let hint = "lower the division counts";
    let mut sizes: Vec<(String, f64)> = Vec::new();
    if let Some(g) = case.brake_corner.as_ref().filter(|_| uses_generator(case)) {
        sizes.push(("brake_corner.refinement".into(), g.node_estimate()));
    }
    for (name, p) in &case.parts {
        let key = format!("parts.{name}.mesh");
        let (key, nodes) = match &p.mesh {
            MeshSource::Box(b) => (format!("{key}.box.divisions"), primitives::block_nodes(b.divisions)),
            MeshSource::AnnularSector(s) => {
                (format!("{key}.annular_sector.divisions"), primitives::block_nodes(s.divisions))
            }
            MeshSource::Cylinder(c) => {
                let counts = [
                    ("quarter_divisions", c.quarter_divisions),
                    ("radial_divisions", c.radial_divisions),
                    ("axial_divisions", c.axial_divisions),
                ];
                let largest = counts.iter().max_by_key(|c| c.1).map_or("quarter_divisions", |c| c.0);
                let nodes = primitives::cylinder_nodes(
                    c.inner_radius > 0.0,
                    c.quarter_divisions,
                    c.radial_divisions,
                    c.axial_divisions,
                );
                (format!("{key}.cylinder.{largest}"), nodes)
            }
            MeshSource::BrakeCorner(_) | MeshSource::Inp(_) => continue,
        };
        if nodes > NODE_LIMIT as f64 {
            return Err(loc.error(key, format!("{}: {hint}", too_many_nodes(&format!("part {name}"), nodes))));
        }
        sizes.push((key, nodes));
    }
    let total: f64 = sizes.iter().map(|s| s.1).sum();
    match sizes.iter().max_by(|a, b| a.1.total_cmp(&b.1)) {
        Some((key, nodes)) if total > NODE_LIMIT as f64 => Err(loc.error(
            key,
            format!(
                "{}; this mesh has {} of them: {hint} or the refinement",
                too_many_nodes("the case's generated meshes together", total),
                count_text(*nodes)
            ),
        )),
        _ => Ok(()),
    }
}

fn uses_generator(case: &Case) -> bool {
    case.parts.values().any(|p| matches!(p.mesh, MeshSource::BrakeCorner(_)))
}

/// Checks every value that does not need the meshes.
pub fn validate(case: &Case, loc: &Locator) -> Result<(), CaseError> {
    if case.case.name.trim().is_empty() || case.case.name.contains(['/', '\\']) {
        return Err(loc.error("case.name", "give a non-empty name without path separators"));
    }
    if case.materials.is_empty() && !case.parts.is_empty() {
        return Err(loc.error("materials", "the case defines no material"));
    }
    for (name, m) in &case.materials {
        m.validate().map_err(|e| loc.error(format!("materials.{name}.{}", e.key), e.message))?;
    }
    if case.parts.is_empty() && case.reference_points.is_empty() {
        return Err(loc.error("parts", "the case defines neither a part nor a reference point"));
    }
    if uses_generator(case) {
        match &case.brake_corner {
            None => {
                return Err(loc.error(
                    "brake_corner",
                    "parts use the brake-corner generator but there is no [brake_corner] table",
                ))
            }
            Some(g) => g.validate().map_err(|e| loc.error(format!("brake_corner.{}", e.key), e.message))?,
        }
    }
    for (name, p) in &case.parts {
        let key = format!("parts.{name}");
        if !case.materials.contains_key(&p.material) {
            return Err(loc.error(
                format!("{key}.material"),
                format!(
                    "no material '{}' (defined: {})",
                    p.material,
                    case.materials.keys().cloned().collect::<Vec<_>>().join(", ")
                ),
            ));
        }
        if let Some(o) = &p.orientation {
            if o.axes().is_none() {
                return Err(
                    loc.error(format!("{key}.orientation"), "axis_1 and axis_2 must be non-zero and not parallel")
                );
            }
        }
        if let Some(a) = p.spin_axis {
            let n = a.iter().map(|v| v * v).sum::<f64>().sqrt();
            if !(n.is_finite() && n > 0.0) {
                return Err(loc.error(format!("{key}.spin_axis"), "the spin axis must be a non-zero vector"));
            }
        }
        match &p.mesh {
            MeshSource::BrakeCorner(part) => {
                if !crate::mesh::brake::PART_NAMES.contains(&part.as_str()) {
                    return Err(loc.error(
                        format!("{key}.mesh.brake_corner"),
                        format!(
                            "the generator has no part '{part}' (it builds: {})",
                            crate::mesh::brake::PART_NAMES.join(", ")
                        ),
                    ));
                }
            }
            MeshSource::Box(b) => {
                if !b.origin.iter().all(|v| v.is_finite()) {
                    return Err(loc.error(format!("{key}.mesh.box.origin"), "every coordinate must be finite (m)"));
                }
                if !b.size.iter().all(|&s| finite_positive(s)) {
                    return Err(loc.error(format!("{key}.mesh.box.size"), "every edge length must be positive (m)"));
                }
                if b.divisions.contains(&0) {
                    return Err(
                        loc.error(format!("{key}.mesh.box.divisions"), "every division count must be at least 1")
                    );
                }
                if b.element == crate::mesh::ElementKind::C3D6 {
                    return Err(
                        loc.error(format!("{key}.mesh.box.element"), "a box is meshed with hexahedra: C3D8I or C3D8")
                    );
                }
            }
            MeshSource::Cylinder(c) => {
                if !c.centre.iter().all(|v| v.is_finite()) {
                    return Err(loc.error(format!("{key}.mesh.cylinder.centre"), "every coordinate must be finite (m)"));
                }
                if !finite_positive(c.radius) {
                    return Err(loc.error(format!("{key}.mesh.cylinder.radius"), "must be positive (m)"));
                }
                if !(finite_non_negative(c.inner_radius) && c.inner_radius < c.radius) {
                    return Err(loc.error(format!("{key}.mesh.cylinder.inner_radius"), "must lie in [0, radius)"));
                }
                if !(c.z[1] > c.z[0] && c.z.iter().all(|v| v.is_finite())) {
                    return Err(loc.error(
                        format!("{key}.mesh.cylinder.z"),
                        "needs finite z0 < z1 (m; a length of zero inverts the elements)",
                    ));
                }
                if c.quarter_divisions == 0 || c.radial_divisions == 0 || c.axial_divisions == 0 {
                    return Err(loc.error(format!("{key}.mesh.cylinder"), "division counts must be at least 1"));
                }
            }
            MeshSource::AnnularSector(s) => {
                if !(finite_positive(s.radius[0]) && s.radius[1] > s.radius[0] && s.radius[1].is_finite()) {
                    return Err(
                        loc.error(format!("{key}.mesh.annular_sector.radius"), "needs 0 < inner < outer, finite (m)")
                    );
                }
                if !(s.angle[1] > s.angle[0] && s.angle[1] - s.angle[0] < 2.0 * std::f64::consts::PI) {
                    return Err(loc.error(
                        format!("{key}.mesh.annular_sector.angle"),
                        "needs start < end, less than a full turn (rad)",
                    ));
                }
                if !(s.z[1] > s.z[0] && s.z.iter().all(|v| v.is_finite())) {
                    return Err(loc.error(
                        format!("{key}.mesh.annular_sector.z"),
                        "needs finite z0 < z1 (m; a thickness of zero inverts the elements)",
                    ));
                }
                if s.divisions.contains(&0) {
                    return Err(loc.error(
                        format!("{key}.mesh.annular_sector.divisions"),
                        "every division count must be at least 1",
                    ));
                }
            }
            MeshSource::Inp(i) => {
                if !finite_positive(i.length_scale) {
                    return Err(loc.error(format!("{key}.mesh.inp.length_scale"), "must be positive"));
                }
            }
        }
    }
    check_mesh_sizes(case, loc)?;
    for (name, set) in &case.node_sets {
        let key = format!("node_sets.{name}");
        if let Some(w) = &set.within {
            finite_box(w, loc, &format!("{key}.within"))?;
        }
        if let Some(p) = &set.nearest {
            finite_point(p, loc, &format!("{key}.nearest"))?;
        }
    }
    for (name, s) in &case.surfaces {
        let key = format!("surfaces.{name}");
        finite_box(&s.within, loc, &format!("{key}.within"))?;
        if let Some(n) = &s.normal {
            finite_point(n, loc, &format!("{key}.normal"))?;
        }
    }
    for (name, r) in &case.reference_points {
        let key = format!("reference_points.{name}");
        finite_point(&r.position, loc, &format!("{key}.position"))?;
        if !finite_non_negative(r.mass) {
            return Err(loc.error(format!("{key}.mass"), format!("must be zero or positive (kg), got {}", r.mass)));
        }
        if !r.inertia.iter().all(|&v| finite_non_negative(v)) {
            return Err(loc.error(format!("{key}.inertia"), "rotary inertias must be zero or positive (kg m^2)"));
        }
        if case.parts.contains_key(name) {
            return Err(loc.error(key, "a reference point cannot share its name with a part"));
        }
    }
    for (i, s) in case.springs.iter().enumerate() {
        if !s.stiffness.iter().chain(&s.damping).all(|&v| finite_non_negative(v)) {
            return Err(loc.error(format!("springs[{i}].stiffness"), "stiffness and damping must be zero or positive"));
        }
    }
    for (i, s) in case.spring_dampers.iter().enumerate() {
        if !finite_non_negative(s.stiffness) {
            return Err(loc.error(
                format!("spring_dampers[{i}].stiffness"),
                format!("must be zero or positive, got {}", s.stiffness),
            ));
        }
        if !finite_non_negative(s.damping) {
            return Err(loc.error(
                format!("spring_dampers[{i}].damping"),
                format!("must be zero or positive, got {}", s.damping),
            ));
        }
    }
    for (i, b) in case.bushings.iter().enumerate() {
        let all = b
            .translational_stiffness
            .iter()
            .chain(&b.rotational_stiffness)
            .chain(&b.translational_damping)
            .chain(&b.rotational_damping);
        if !all.copied().all(finite_non_negative) {
            return Err(loc.error(format!("bushings[{i}]"), "stiffnesses and dampings must be zero or positive"));
        }
    }
    for (i, t) in case.ties.iter().enumerate() {
        if !finite_positive(t.position_tolerance) {
            return Err(loc.error(format!("ties[{i}].position_tolerance"), "must be positive (m)"));
        }
    }
    for (i, c) in case.couplings.iter().enumerate() {
        if !case.reference_points.contains_key(&c.reference_point) {
            return Err(loc.error(
                format!("couplings[{i}].reference_point"),
                format!("no reference point '{}'", c.reference_point),
            ));
        }
    }
    for (name, f) in &case.friction_laws {
        let key = format!("friction_laws.{name}");
        match *f {
            FrictionLaw::Exponential { static_coefficient: s, dynamic_coefficient: d, decay } => {
                if !finite_non_negative(s) {
                    return Err(loc.error(format!("{key}.exponential.static_coefficient"), "must be zero or positive"));
                }
                if !finite_non_negative(d) {
                    return Err(loc.error(format!("{key}.exponential.dynamic_coefficient"), "must be zero or positive"));
                }
                if d > s {
                    return Err(loc.error(
                        format!("{key}.exponential.dynamic_coefficient"),
                        format!(
                            "mu_d = {d} exceeds mu_s = {s}: the dynamic coefficient must not exceed the static one"
                        ),
                    ));
                }
                if !finite_non_negative(decay) {
                    return Err(loc.error(format!("{key}.exponential.decay"), "must be zero or positive (s/m)"));
                }
            }
            FrictionLaw::StaticDynamic { static_coefficient: s, dynamic_coefficient: d } => {
                if !finite_non_negative(s) || !finite_non_negative(d) {
                    return Err(loc.error(format!("{key}.static_dynamic"), "coefficients must be zero or positive"));
                }
                if d > s {
                    return Err(loc.error(
                        format!("{key}.static_dynamic.dynamic_coefficient"),
                        format!(
                            "mu_d = {d} exceeds mu_s = {s}: the dynamic coefficient must not exceed the static one"
                        ),
                    ));
                }
            }
            FrictionLaw::Coulomb { coefficient } => {
                if !finite_non_negative(coefficient) {
                    return Err(loc.error(format!("{key}.coulomb.coefficient"), "must be zero or positive"));
                }
            }
        }
    }
    for (name, a) in &case.amplitudes {
        let key = format!("amplitudes.{name}");
        if a.time.is_empty() || a.time.len() != a.value.len() {
            return Err(loc.error(
                key,
                format!("time and value need the same, non-zero length (have {} and {})", a.time.len(), a.value.len()),
            ));
        }
        if a.time.windows(2).any(|w| !(w[1] > w[0])) || a.time.iter().chain(&a.value).any(|v| !v.is_finite()) {
            return Err(loc.error(format!("{key}.time"), "times must increase strictly and all values be finite"));
        }
    }
    let amp_exists = |name: &str, key: String| -> Result<(), CaseError> {
        if case.amplitudes.contains_key(name) {
            Ok(())
        } else {
            Err(loc.error(
                key,
                format!(
                    "no amplitude '{name}' (defined: {})",
                    case.amplitudes.keys().cloned().collect::<Vec<_>>().join(", ")
                ),
            ))
        }
    };
    for (i, c) in case.contacts.iter().enumerate() {
        if let Some(f) = &c.friction {
            if !case.friction_laws.contains_key(f) {
                return Err(loc.error(format!("contacts[{i}].friction"), format!("no friction law '{f}'")));
            }
        }
        if !finite_non_negative(c.friction_memory) || c.friction_memory > 1.0 {
            return Err(loc.error(
                format!("contacts[{i}].friction_memory"),
                "must be between 0 (instantaneous) and 1 s; friction lags of real interfaces are 1e-5 to 1e-2 s",
            ));
        }
        if c.friction_memory > 0.0 && matches!(c.master, Master::Rigid(_)) {
            return Err(loc.error(
                format!("contacts[{i}].friction_memory"),
                "a rigid-plane master takes no friction memory; drop the key or make the master a surface",
            ));
        }
        match c.enforcement {
            super::Enforcement::Penalty => match c.penalty_stiffness {
                Some(k) if finite_positive(k) => {}
                _ => {
                    return Err(loc.error(
                        format!("contacts[{i}].penalty_stiffness"),
                        "penalty contact needs a positive penalty_stiffness (Pa/m)",
                    ))
                }
            },
            super::Enforcement::Kinematic => {
                if c.tie_touching {
                    return Err(loc.error(
                        format!("contacts[{i}].tie_touching"),
                        "only penalty contact can tie its touching nodes (a kinematic pair has no springs to tie them with); drop the key or make the pair penalty",
                    ));
                }
                if c.penalty_stiffness.is_some() {
                    return Err(loc.error(
                        format!("contacts[{i}].penalty_stiffness"),
                        "only penalty contact takes a penalty_stiffness",
                    ));
                }
            }
        }
        if let Master::Rigid(r) = &c.master {
            let key = format!("contacts[{i}].master.rigid_plane");
            finite_point(&r.rigid_plane.point, loc, &format!("{key}.point"))?;
            finite_point(&r.rigid_plane.normal, loc, &format!("{key}.normal"))?;
            finite_point(&r.rigid_plane.velocity, loc, &format!("{key}.velocity"))?;
            let n = nalgebra::Vector3::from(r.rigid_plane.normal);
            if !(n.norm() > 0.0) {
                return Err(loc.error(format!("contacts[{i}].master.rigid_plane.normal"), "must be a non-zero vector"));
            }
            if let Some(a) = &r.rigid_plane.amplitude {
                amp_exists(a, format!("contacts[{i}].master.rigid_plane.amplitude"))?;
            }
        }
    }
    for (i, l) in case.elastic_layers.iter().enumerate() {
        let key = format!("elastic_layers[{i}]");
        for (k, v) in [("normal_stiffness", l.normal_stiffness), ("tangential_stiffness", l.tangential_stiffness)] {
            if !finite_non_negative(v) {
                return Err(loc.error(format!("{key}.{k}"), "must be zero or a positive stiffness per area (Pa/m)"));
            }
        }
        if l.normal_stiffness == 0.0 && l.tangential_stiffness == 0.0 {
            return Err(loc.error(
                format!("{key}.normal_stiffness"),
                "a layer with no stiffness joins nothing: give normal_stiffness or tangential_stiffness, or remove it",
            ));
        }
        if !finite_positive(l.position_tolerance) {
            return Err(loc.error(format!("{key}.position_tolerance"), "must be a positive distance (m)"));
        }
    }
    for (i, p) in case.pressures.iter().enumerate() {
        if !finite_non_negative(p.magnitude) {
            return Err(loc.error(
                format!("pressures[{i}].magnitude"),
                format!("must be zero or positive (Pa), got {}", p.magnitude),
            ));
        }
        amp_exists(&p.amplitude, format!("pressures[{i}].amplitude"))?;
    }
    for (i, m) in case.prescribed_motions.iter().enumerate() {
        if !m.velocity.is_finite() {
            return Err(loc.error(format!("prescribed_motions[{i}].velocity"), "must be finite (m/s or rad/s)"));
        }
        amp_exists(&m.amplitude, format!("prescribed_motions[{i}].amplitude"))?;
    }
    let s = &case.solver;
    if !finite_positive(s.end_time) {
        return Err(loc.error("solver.end_time", format!("must be positive (s), got {}", s.end_time)));
    }
    if let Some(dt) = s.time_step {
        if !finite_positive(dt) || dt > s.end_time {
            return Err(loc.error("solver.time_step", "must be positive and below end_time (s)"));
        }
    } else if s.method != Method::Explicit {
        let name = if s.method == Method::Implicit { "implicit" } else { "reduced" };
        return Err(loc.error("solver.time_step", format!("the {name} method needs a time_step (s)")));
    }
    if let Some(dt) = s.converged_time_step {
        if !finite_positive(dt) {
            return Err(loc.error(
                "solver.converged_time_step",
                format!("must be positive (s: the longest step the case was checked converged at), got {dt}"),
            ));
        }
    }
    // a method given instead of the file's (`--method`) leaves the file's settings of the
    // other method unused, not wrong: the case was written for that one
    let own_method = !loc.overridden("solver.method");
    if let Some(dt) = s.mass_scaling_time_step {
        if !finite_positive(dt) || (s.method != Method::Explicit && own_method) {
            return Err(
                loc.error("solver.mass_scaling_time_step", "must be positive, and only the explicit method takes it")
            );
        }
    }
    if let Some(a) = s.alpha {
        if !(-1.0 / 3.0 - 1e-12..=0.0).contains(&a) || (s.method != Method::Implicit && own_method) {
            return Err(loc.error("solver.alpha", "must be in [-1/3, 0], and only the implicit method takes it"));
        }
    }
    let tol = s.contact.compliance_tolerance;
    if !finite_positive(tol) {
        return Err(loc.error(
            "solver.contact.compliance_tolerance",
            format!("must be positive (m: a relative motion over the step), got {tol}"),
        ));
    }
    if let Some(v) = s.contact.velocity_tolerance {
        if !finite_positive(v) {
            return Err(loc.error(
                "solver.contact.velocity_tolerance",
                format!("must be positive (m/s: the tolerance is this times the step), got {v}"),
            ));
        }
        if loc.given("solver.contact.compliance_tolerance") {
            return Err(loc.error(
                "solver.contact.velocity_tolerance",
                "gives the step's tolerance, which compliance_tolerance gives too: keep one of the two",
            ));
        }
    }
    if !finite_positive(s.contact.impulse_tolerance) {
        return Err(loc.error("solver.contact.impulse_tolerance", "must be positive (m/s)"));
    }
    let gap = s.contact.activation_gap;
    if !(gap >= 0.0) {
        return Err(loc.error(
            "solver.contact.activation_gap",
            format!(
                "must be zero or positive (m), or inf to take every paired node into each step's problem; got {gap}"
            ),
        ));
    }
    let d = &s.damping;
    if !finite_non_negative(d.rayleigh_alpha)
        || !finite_non_negative(d.rayleigh_beta)
        || !finite_non_negative(d.bulk_viscosity)
    {
        return Err(loc.error("solver.damping", "damping coefficients must be zero or positive"));
    }
    let o = &case.output;
    if !finite_positive(o.history_rate) {
        return Err(loc.error("output.history_rate", "must be positive (Hz)"));
    }
    if !finite_positive(o.mesh_rate) {
        return Err(loc.error("output.mesh_rate", "must be positive (Hz)"));
    }
    if !finite_positive(o.deformation_scale) {
        return Err(loc.error("output.deformation_scale", "must be positive"));
    }
    let rows = s.end_time * o.history_rate;
    if rows > ROW_LIMIT {
        return Err(loc.error(
            "solver.end_time",
            format!(
                "{:?} s at output.history_rate = {:?} Hz would be {} series rows, more than the {} a run may write: shorten the run or lower the output rate",
                s.end_time,
                o.history_rate,
                count_text(rows),
                count_text(ROW_LIMIT)
            ),
        ));
    }
    Ok(())
}
