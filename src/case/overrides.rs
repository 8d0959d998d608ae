//! Values given instead of a case file's (a command line's `--time-step` or `--set KEY=VALUE`,
//! a resumed run's checkpoint): applied before the case is validated, so that the
//! validation checks them by its own rules, and its errors say where such a value came
//! from. A `--set` value goes into the file's TOML document where the key would stand and
//! is read with the rest, so a wrong type fails as it would in the file.

use super::{Case, CaseError, Locator, Method};
use crate::mesh::brake::{Refinement, RefinementLevel};

/// A case value that can be given instead of the file's.
#[derive(Debug, Clone, PartialEq)]
pub enum Setting {
    /// `solver.end_time`, s.
    EndTime(f64),
    /// `solver.time_step`, s.
    TimeStep(f64),
    /// `solver.method`.
    Method(Method),
    /// `brake_corner.refinement`, as a named level.
    Refinement(RefinementLevel),
    /// `output.mesh_rate`, Hz.
    MeshRate(f64),
    /// Any value of the case by its dotted key (`pressures[0].magnitude`, as errors name
    /// keys), as TOML text (`6e5`, `"reduced"`; a word that is not TOML is a string).
    Value { key: String, value: String },
}

impl Setting {
    /// The dotted key of the case the value stands for.
    pub fn key(&self) -> &str {
        match self {
            Setting::Value { key, .. } => key,
            Setting::EndTime(_) => "solver.end_time",
            Setting::TimeStep(_) => "solver.time_step",
            Setting::Method(_) => "solver.method",
            Setting::Refinement(_) => "brake_corner.refinement",
            Setting::MeshRate(_) => "output.mesh_rate",
        }
    }
}

/// A value given instead of the case file's, and where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    pub setting: Setting,
    /// What gave it, as an error names it: `--time-step -1`, `the checkpoint's time step`.
    pub origin: String,
}

impl Override {
    pub fn new(setting: Setting, origin: impl Into<String>) -> Override {
        Override { setting, origin: origin.into() }
    }
}

/// Puts the overrides into the case (not yet validated); an error only when one has no
/// place in it (a refinement for a case without a brake corner).
pub(super) fn apply(case: &mut Case, overrides: &[Override], loc: &Locator) -> Result<(), CaseError> {
    for o in overrides {
        match o.setting {
            // already in the document the case was read from
            Setting::Value { .. } => {}
            Setting::EndTime(t) => case.solver.end_time = t,
            Setting::TimeStep(dt) => case.solver.time_step = Some(dt),
            Setting::Method(m) => case.solver.method = m,
            Setting::MeshRate(r) => case.output.mesh_rate = r,
            Setting::Refinement(r) => match case.brake_corner.as_mut() {
                Some(g) => g.refinement = Refinement::Level(r),
                None => return Err(loc.error("brake_corner", "the case has no [brake_corner] table to refine")),
            },
        }
    }
    Ok(())
}

/// A `--set KEY=VALUE` argument as the key, in the form errors name keys
/// (`pressures.0.magnitude` and `pressures[0].magnitude` are the same key), and the
/// value's text ([`Setting::Value`]).
pub fn parse_set(arg: &str) -> Result<(String, String), String> {
    let Some((key, value)) = arg.split_once('=') else {
        return Err(format!("--set {arg}: give KEY=VALUE, e.g. --set pressures.0.magnitude=6e5"));
    };
    let mut out = String::new();
    for part in key.trim().split('.') {
        if part.is_empty() {
            return Err(format!("--set {arg}: the key has an empty part"));
        }
        if part.bytes().all(|b| b.is_ascii_digit()) && !out.is_empty() {
            out.push_str(&format!("[{part}]"));
        } else {
            if !out.is_empty() {
                out.push('.');
            }
            out.push_str(part);
        }
    }
    Ok((out, value.trim().to_string()))
}

/// A `--set` value as TOML: itself when it reads as a TOML value, else a string.
fn toml_value(text: &str) -> toml_edit::Value {
    text.parse::<toml_edit::Value>().unwrap_or_else(|_| toml_edit::Value::from(text))
}

/// One step of a dotted key path (`pressures[0].magnitude`: pressures, [0], magnitude), as
/// `--set` places a value and errors locate a key's line.
pub(super) enum Step<'a> {
    Key(&'a str),
    Index(usize),
}

/// `pressures[0].magnitude` as its steps; None if a bracket is malformed.
pub(super) fn steps(key: &str) -> Option<Vec<Step<'_>>> {
    let mut out = Vec::new();
    for part in key.split('.') {
        let (name, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        out.push(Step::Key(name));
        while let Some(r) = rest.strip_prefix('[') {
            let end = r.find(']')?;
            out.push(Step::Index(r[..end].parse().ok()?));
            rest = &r[end + 1..];
        }
        if !rest.is_empty() {
            return None;
        }
    }
    Some(out)
}

/// Where a `--set` key went into the document.
#[derive(Debug)]
pub(super) struct Placed {
    /// The dotted key of the first table the key needed and the file lacked, with the
    /// keys the file has beside it (an error in it is most likely a misspelt key).
    pub created: Option<(String, Vec<String>)>,
}

/// Puts `value` at `key` in the case document `doc`: an existing value is replaced (its
/// comment kept), a missing key added with the tables it needs. An error names what is
/// not there.
pub(super) fn place(doc: &mut toml_edit::DocumentMut, key: &str, value: &str) -> Result<Placed, String> {
    let steps = steps(key).ok_or_else(|| format!("the key {key} is malformed"))?;
    let mut placed = Placed { created: None };
    put_in(doc.as_table_mut(), false, &steps, "", &toml_value(value), &mut placed)?;
    Ok(placed)
}

/// `at` joined with a step.
fn join(at: &str, step: &Step) -> String {
    match step {
        Step::Key(k) if at.is_empty() => k.to_string(),
        Step::Key(k) => format!("{at}.{k}"),
        Step::Index(i) => format!("{at}[{i}]"),
    }
}

/// The value at `steps` below a table (`inline`: an inline one), at key `at`.
fn put_in(
    table: &mut dyn toml_edit::TableLike,
    inline: bool,
    steps: &[Step],
    at: &str,
    value: &toml_edit::Value,
    placed: &mut Placed,
) -> Result<(), String> {
    let (name, rest) = match steps {
        [Step::Key(name), rest @ ..] => (*name, rest),
        [Step::Index(i), ..] => return Err(format!("{at} is a table, not a list: it has no entry [{i}]")),
        [] => return Err(format!("{at} is a table: set one of its keys")),
    };
    let here = join(at, &steps[0]);
    if table.get(name).is_none() {
        if rest.is_empty() {
            table.insert(name, toml_edit::Item::Value(value.clone()));
            return Ok(());
        }
        if placed.created.is_none() {
            placed.created = Some((here.clone(), table.iter().map(|(k, _)| k.to_string()).collect()));
        }
        let new = if inline {
            toml_edit::Item::Value(toml_edit::Value::InlineTable(toml_edit::InlineTable::new()))
        } else {
            let mut t = toml_edit::Table::new();
            t.set_implicit(true);
            toml_edit::Item::Table(t)
        };
        table.insert(name, new);
    }
    let Some(item) = table.get_mut(name) else { unreachable!("there or inserted above") };
    put_item(item, rest, &here, value, placed)
}

/// The value at `steps` below an item, at key `at`.
fn put_item(
    item: &mut toml_edit::Item,
    steps: &[Step],
    at: &str,
    value: &toml_edit::Value,
    placed: &mut Placed,
) -> Result<(), String> {
    use toml_edit::Item;
    match (item, steps.first()) {
        (Item::Value(v), _) => put_value(v, steps, at, value, placed),
        (Item::Table(t), _) => put_in(t, false, steps, at, value, placed),
        (Item::ArrayOfTables(a), Some(Step::Index(i))) => {
            let len = a.len();
            let t = a.get_mut(*i).ok_or_else(|| no_entry(at, len, *i))?;
            put_in(t, false, &steps[1..], &join(at, &steps[0]), value, placed)
        }
        (Item::ArrayOfTables(_), _) => Err(format!("{at} is a list of tables: give an entry, {at}[0]")),
        (Item::None, _) => Err(format!("{at} has no value")),
    }
}

/// The value at `steps` below a value, at key `at`.
fn put_value(
    v: &mut toml_edit::Value,
    steps: &[Step],
    at: &str,
    value: &toml_edit::Value,
    placed: &mut Placed,
) -> Result<(), String> {
    use toml_edit::Value;
    match (v, steps.first()) {
        (v, None) => {
            let decor = v.decor().clone();
            *v = value.clone();
            *v.decor_mut() = decor;
            Ok(())
        }
        (Value::InlineTable(t), _) => put_in(t, true, steps, at, value, placed),
        (Value::Array(a), Some(Step::Index(i))) => {
            let len = a.len();
            let e = a.get_mut(*i).ok_or_else(|| no_entry(at, len, *i))?;
            put_value(e, &steps[1..], &join(at, &steps[0]), value, placed)
        }
        (Value::Array(_), Some(Step::Key(k))) => Err(format!("{at} is a list: it has no key {k}")),
        (_, Some(step)) => Err(format!("{at} is a value, not a table: it has no key {}", join("", step))),
    }
}

/// An index past a list's end.
fn no_entry(at: &str, len: usize, i: usize) -> String {
    match len {
        0 => format!("{at} is empty: there is no [{i}]"),
        1 => format!("{at} has 1 entry ([0]): there is no [{i}]"),
        n => format!("{at} has {n} entries ([0] to [{}]): there is no [{i}]", n - 1),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_keys_take_dots_or_brackets_for_list_entries() {
        let s = parse_set("pressures.0.magnitude=6e5").unwrap();
        assert_eq!(s, ("pressures[0].magnitude".to_string(), "6e5".to_string()));
        assert_eq!(parse_set("pressures[0].magnitude = 6e5").unwrap(), s);
        assert!(parse_set("solver.end_time").unwrap_err().contains("KEY=VALUE"));
        assert!(parse_set("solver..end_time=1").unwrap_err().contains("empty"));
    }

    #[test]
    fn a_set_value_replaces_the_files_and_keeps_its_place() {
        let text = "[solver]\nend_time = 2.2 # s\nmethod = \"reduced\"\n\n[[pressures]]\nmagnitude = 8e5\n\n[[pressures]]\nmagnitude = 1e5\n";
        let mut doc: toml_edit::DocumentMut = text.parse().unwrap();
        place(&mut doc, "pressures[1].magnitude", "6e5").unwrap();
        place(&mut doc, "solver.method", "explicit").unwrap();
        place(&mut doc, "solver.contact.impulse_tolerance", "1e-8").unwrap();
        let out = doc.to_string();
        assert!(out.contains("magnitude = 8e5\n"), "{out}");
        assert!(out.contains("magnitude = 6e5\n"), "{out}");
        assert!(out.contains("method = \"explicit\""), "{out}");
        assert!(out.contains("end_time = 2.2 # s"), "{out}");
        let v: toml::Value = toml::from_str(&out).unwrap();
        assert_eq!(v["solver"]["contact"]["impulse_tolerance"].as_float(), Some(1e-8));
        // the lines of the file's keys do not move
        assert_eq!(out.lines().position(|l| l.starts_with("end_time")), Some(1));
        let e = place(&mut doc, "pressures[2].magnitude", "1").unwrap_err();
        assert!(e.contains("pressures has 2 entries ([0] to [1])"), "{e}");
        let e = place(&mut doc, "solver.end_time.x", "1").unwrap_err();
        assert!(e.contains("solver.end_time is a value"), "{e}");
    }
}
