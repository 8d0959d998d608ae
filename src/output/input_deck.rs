//! The whole model as an input deck (issue 19): the mesh, materials and sections of
//! [`crate::mesh::inp::write_assembly_in`], and beside them the reference points with
//! their inertia, the ties, couplings, springs, spring-dampers, bushings, elastic layers,
//! boundaries, contact pairs with their friction, amplitudes, pressures, prescribed
//! motions and a step, in SI or in millimetre-tonne-second units.
//!
//! Two dialects of one writer:
//! - [`Dialect::Abaqus`]: the transient as Abaqus/Explicit runs it, a `*DYNAMIC,
//!   EXPLICIT` step of the case's `solver.end_time`, ties as `*TIE`, couplings as
//!   `*COUPLING` with `*KINEMATIC` or `*DISTRIBUTING`, springs and spring-dampers as
//!   `SPRING2` and `DASHPOT2` elements, bushings as `CONN3D2` connectors (`*CONNECTOR
//!   SECTION`, `*CONNECTOR ELASTICITY`, `*CONNECTOR DAMPING`), contact pairs with
//!   `*FRICTION` (the paper's law as `EXPONENTIAL DECAY`, which is the same law:
//!   mu = mu_k + (mu_s - mu_k) exp(-d_c v), mu_s = `static_coefficient`, mu_k =
//!   `dynamic_coefficient`, d_c = `decay`, s per length unit), pressures as `*DSLOAD`
//!   and prescribed motions as `*BOUNDARY, TYPE=VELOCITY`, each with its `*AMPLITUDE`.
//! - [`Dialect::Calculix`]: groan's static solution of the stuck brake
//!   ([`crate::statics`]) as CalculiX 2.20 solves it: a `*STATIC` step with every
//!   pressure at the peak of its amplitude and every prescribed motion held; ties and
//!   couplings as the `*EQUATION`s groan eliminates (the tie's projection weights, the
//!   coupling's linearised rigid motion); each reference point as two nodes, one
//!   carrying its translations and one its rotations (as translations); every
//!   connector as `SPRING2` elements between those dofs; dampers, masses and friction
//!   left out (a static solution has no use for them, and groan's is frictionless);
//!   contact node to surface with the linear pressure-overclosure law of the same
//!   stiffness per area as groan's static (a penalty pair's own, a kinematic pair's
//!   [`crate::statics::StaticSettings::kinematic_stiffness`]).
//!
//! In both, an elastic layer is one auxiliary node per slave node, carried by the master
//! point under it (`*EQUATION`), with `SPRING2` elements of the tangential stiffness
//! along x, y, z and a `SPRINGA` of the normal less the tangential along the normal:
//! together the layer's 3 x 3 stiffness [`crate::model::LayerSpring::stiffness`].

use crate::case::{Amplitude, CouplingKind, Enforcement, FrictionLaw};
use crate::mesh::inp::{self, Scale};
use crate::model::{node_position, project_on_surface, ContactMaster, Model, PointRef, SurfaceRef, Target};
use std::collections::{HashMap, HashSet};
use std::io::{self, Write};

/// Which solver the deck is written for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dialect {
    /// Abaqus/Explicit: the case's transient.
    Abaqus,
    /// CalculiX 2.20: the static solution of the stuck brake.
    Calculix,
}

/// The units a deck is written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnitSystem {
    /// Metre, kilogram, second (newton, pascal).
    Si,
    /// Millimetre, tonne, second (newton, megapascal), as Abaqus decks usually are.
    MmTonneSecond,
}

/// Factors from SI to a deck's units: every quantity is converted once, through these.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Units {
    /// Length unit per metre (1e3 for millimetres).
    pub length: f64,
    /// Mass unit per kilogram (1e-3 for tonnes).
    pub mass: f64,
    /// Time unit per second.
    pub time: f64,
    /// The units' names, for the deck's comment block.
    pub label: &'static str,
}

impl From<UnitSystem> for Units {
    fn from(u: UnitSystem) -> Units {
        match u {
            UnitSystem::Si => Units { length: 1.0, mass: 1.0, time: 1.0, label: "m, kg, s, N, Pa" },
            UnitSystem::MmTonneSecond => {
                Units { length: 1e3, mass: 1e-3, time: 1.0, label: "mm, tonne, s, N, MPa (N/mm^2), t/mm^3" }
            }
        }
    }
}

impl Units {
    /// Force unit per newton.
    pub fn force(&self) -> f64 {
        self.mass * self.length / (self.time * self.time)
    }
    /// Stress unit per pascal.
    pub fn stress(&self) -> f64 {
        self.force() / (self.length * self.length)
    }
    /// Density unit per kg/m^3.
    pub fn density(&self) -> f64 {
        self.mass / self.length.powi(3)
    }
    /// Stiffness unit per N/m.
    pub fn stiffness(&self) -> f64 {
        self.force() / self.length
    }
    /// Stiffness per area unit per Pa/m.
    pub fn stiffness_per_area(&self) -> f64 {
        self.stress() / self.length
    }
    /// Damping unit per N s/m.
    pub fn damping(&self) -> f64 {
        self.force() * self.time / self.length
    }
    /// Rotational stiffness unit per N m/rad.
    pub fn rotational_stiffness(&self) -> f64 {
        self.force() * self.length
    }
    /// Rotational damping unit per N m s/rad.
    pub fn rotational_damping(&self) -> f64 {
        self.force() * self.length * self.time
    }
    /// Rotary inertia unit per kg m^2.
    pub fn inertia(&self) -> f64 {
        self.mass * self.length * self.length
    }
    /// Velocity unit per m/s.
    pub fn velocity(&self) -> f64 {
        self.length / self.time
    }
    /// Angular velocity unit per rad/s.
    pub fn angular_velocity(&self) -> f64 {
        1.0 / self.time
    }
    /// Friction decay (time per length) unit per s/m.
    pub fn decay(&self) -> f64 {
        self.time / self.length
    }
    /// The factors the mesh writer needs.
    fn scale(&self) -> Scale<'static> {
        Scale { label: self.label, length: self.length, stress: self.stress(), density: self.density() }
    }
}

/// What a deck is written for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeckSettings {
    pub dialect: Dialect,
    pub units: UnitSystem,
    /// The CalculiX dialect's stiffness per area of kinematic contact pairs, Pa/m
    /// (default: [`crate::statics::StaticSettings::kinematic_stiffness`], what groan's
    /// static solution uses).
    pub kinematic_stiffness: f64,
}

impl DeckSettings {
    /// `dialect` in `units`, with the static solution's contact stiffness.
    pub fn new(dialect: Dialect, units: UnitSystem) -> DeckSettings {
        DeckSettings {
            dialect,
            units,
            kinematic_stiffness: crate::statics::StaticSettings::default().kinematic_stiffness,
        }
    }
}

/// Why a deck could not be written.
#[derive(Debug, thiserror::Error)]
pub enum DeckError {
    #[error("{0}")]
    Io(#[from] io::Error),
    #[error("{what} '{name}': {why}")]
    Model { what: &'static str, name: String, why: String },
}

/// What [`write_deck`] wrote: the remarks on what the deck leaves out or approximates
/// (also written as comments in the deck).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DeckReport {
    pub notes: Vec<String>,
}

/// An `.inp` name from a case name: upper case, letters, digits and `_` only, starting
/// with a letter, at most 64 characters.
pub fn deck_name(prefix: &str, name: &str) -> String {
    let body: String =
        name.chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_uppercase() } else { '_' }).take(56).collect();
    format!("{prefix}_{body}")
}

fn dof_name(d: usize) -> &'static str {
    ["x", "y", "z", "rx", "ry", "rz"][d.min(5)]
}

/// The numbering of the deck's extra nodes and elements, and the dialect's dof mapping.
struct Numbers {
    dialect: Dialect,
    nodes: usize,
    refs: usize,
    next_element: usize,
}

impl Numbers {
    /// The deck node id of a reference point's translations.
    fn reference(&self, r: usize) -> usize {
        self.nodes + 1 + r
    }
    /// The CalculiX node id that carries reference point `r`'s rotations.
    fn rotation(&self, r: usize) -> usize {
        self.nodes + self.refs + 1 + r
    }
    /// The first id after the reference points' nodes.
    fn after_references(&self) -> usize {
        match self.dialect {
            Dialect::Abaqus => self.nodes + self.refs + 1,
            Dialect::Calculix => self.nodes + 2 * self.refs + 1,
        }
    }
    /// The node id and the 1-based dof of dof `d` (0..6) of a point.
    fn slot(&self, p: PointRef, d: usize) -> (usize, usize) {
        match p {
            PointRef::Node(n) => (n + 1, d + 1),
            PointRef::Reference(r) => match self.dialect {
                Dialect::Calculix if d >= 3 => (self.rotation(r), d - 2),
                _ => (self.reference(r), d + 1),
            },
        }
    }
    fn element(&mut self) -> usize {
        self.next_element += 1;
        self.next_element
    }
}

fn write_ids(w: &mut impl Write, ids: &[usize]) -> io::Result<()> {
    for chunk in ids.chunks(8) {
        let s: Vec<String> = chunk.iter().map(|i| i.to_string()).collect();
        writeln!(w, "{},", s.join(", "))?;
    }
    Ok(())
}

fn write_surface(w: &mut impl Write, model: &Model, name: &str, s: &SurfaceRef) -> io::Result<()> {
    writeln!(w, "*SURFACE, NAME={name}, TYPE=ELEMENT")?;
    for f in &s.faces {
        writeln!(w, "{}, S{}", model.assembly.element_offsets[s.part] + f.element + 1, f.face + 1)?;
    }
    Ok(())
}

/// One `*EQUATION` with the dependent term first; zero terms dropped.
fn write_equation(w: &mut impl Write, terms: &[(usize, usize, f64)]) -> io::Result<()> {
    let terms: Vec<&(usize, usize, f64)> = terms.iter().filter(|t| t.2 != 0.0).collect();
    writeln!(w, "*EQUATION")?;
    writeln!(w, "{}", terms.len())?;
    for chunk in terms.chunks(4) {
        let s: Vec<String> = chunk.iter().map(|(n, d, c)| format!("{n}, {d}, {c:.12e}")).collect();
        writeln!(w, "{}", s.join(", "))?;
    }
    Ok(())
}

/// A one-element set of a two-node spring or dashpot on dofs `da` and `db`.
fn write_two_node(
    w: &mut impl Write,
    kind: &str,
    elset: &str,
    id: usize,
    a: (usize, usize),
    b: (usize, usize),
    value: f64,
) -> io::Result<()> {
    let (keyword, element) = match kind {
        "DASHPOT" => ("*DASHPOT", "DASHPOT2"),
        _ => ("*SPRING", "SPRING2"),
    };
    writeln!(w, "*ELEMENT, TYPE={element}, ELSET={elset}")?;
    writeln!(w, "{id}, {}, {}", a.0, b.0)?;
    writeln!(w, "{keyword}, ELSET={elset}")?;
    writeln!(w, "{}, {}", a.1, b.1)?;
    writeln!(w, "{value:.9e}")
}

fn amplitude(w: &mut impl Write, name: &str, a: &Amplitude, time: f64) -> io::Result<()> {
    writeln!(w, "*AMPLITUDE, NAME={name}")?;
    let pairs: Vec<String> = a.time.iter().zip(&a.value).map(|(t, v)| format!("{:.9e}, {v:.9e}", t * time)).collect();
    for chunk in pairs.chunks(4) {
        writeln!(w, "{}", chunk.join(", "))?;
    }
    Ok(())
}

/// The largest multiplier of an amplitude by magnitude (the static solution's load).
fn peak(a: &Amplitude) -> f64 {
    a.value.iter().copied().fold(0.0f64, |p, v| if v.abs() > p.abs() { v } else { p })
}

/// Writes `model` as a whole input deck to `w` (see the module's documentation).
pub fn write_deck(w: &mut impl Write, model: &Model, settings: &DeckSettings) -> Result<DeckReport, DeckError> {
    let u = Units::from(settings.units);
    let dialect = settings.dialect;
    let asm = &model.assembly;
    let mut report = DeckReport::default();
    let mut note = |s: String| report.notes.push(s);
    let mut num = Numbers {
        dialect,
        nodes: asm.node_count(),
        refs: model.reference_points.len(),
        next_element: asm.element_count(),
    };

    let mut header = vec![
        "------------------------------------------------------------------".to_string(),
        format!("the whole model of case '{}'", model.name),
        format!("units: {}", u.label),
    ];
    header.push(match settings.units {
        UnitSystem::Si => "lengths m, masses kg, times s, forces N, stresses Pa, densities kg/m^3".into(),
        UnitSystem::MmTonneSecond => {
            "lengths mm, masses t, times s, forces N, stresses MPa, densities t/mm^3 (from SI: x1e3, x1e-3, x1, x1, x1e-6, x1e-12)".into()
        }
    });
    header.push(match dialect {
        Dialect::Abaqus => {
            format!("dialect: Abaqus/Explicit, a *DYNAMIC, EXPLICIT step of the case's {} s", model.solver.end_time)
        }
        Dialect::Calculix => "dialect: CalculiX 2.20, the static solution of the stuck brake (groan's `StuckBrake`): \
             pressures at their peak, prescribed motions held, frictionless contact, no dampers or masses"
            .into(),
    });
    header.push("reference points: deck nodes after the mesh's, in the case's order".into());
    if dialect == Dialect::Calculix {
        header.push(
            "  CalculiX: each reference point is two nodes, the second carrying its rotations as translations".into(),
        );
    }
    header.push("------------------------------------------------------------------".into());
    inp::write_assembly_in(
        w,
        &format!("groan case {} (the whole model)", model.name),
        asm,
        &model.sections(),
        &u.scale(),
        &header,
    )?;

    // reference points
    let l = u.length;
    if !model.reference_points.is_empty() {
        writeln!(w, "** reference points (rigid subsystems and connector ends)")?;
        writeln!(w, "*NODE, NSET=REFERENCE_POINTS")?;
        for (r, rp) in model.reference_points.iter().enumerate() {
            let x = rp.position * l;
            writeln!(w, "{}, {:.13e}, {:.13e}, {:.13e}", num.reference(r), x.x, x.y, x.z)?;
        }
        if dialect == Dialect::Calculix {
            writeln!(w, "*NODE, NSET=REFERENCE_ROTATIONS")?;
            for (r, rp) in model.reference_points.iter().enumerate() {
                let x = rp.position * l;
                writeln!(w, "{}, {:.13e}, {:.13e}, {:.13e}", num.rotation(r), x.x, x.y, x.z)?;
            }
        }
        for (r, rp) in model.reference_points.iter().enumerate() {
            writeln!(w, "** {}: node {}, free dofs {:?}", rp.name, num.reference(r), rp.free)?;
            writeln!(w, "*NSET, NSET={}", deck_name("RP", &rp.name))?;
            writeln!(w, "{},", num.reference(r))?;
        }
    }

    // the CalculiX dialect's held dofs: the reference points' fixed ones, the boundaries
    // and the prescribed motions (what groan's System holds)
    let mut held: Vec<(usize, usize)> = Vec::new();
    let mut held_set: HashSet<(usize, usize)> = HashSet::new();
    let mut hold = |slot: (usize, usize), held: &mut Vec<(usize, usize)>| {
        if held_set.insert(slot) {
            held.push(slot);
        }
    };
    for (r, rp) in model.reference_points.iter().enumerate() {
        for (d, &free) in rp.free.iter().enumerate() {
            if !free {
                hold(num.slot(PointRef::Reference(r), d), &mut held);
            }
        }
    }
    for b in &model.boundaries {
        for d in &b.dofs {
            match &b.target {
                Target::Nodes(nodes) => {
                    for &n in nodes {
                        hold(num.slot(PointRef::Node(n), d.index()), &mut held);
                    }
                }
                Target::Reference(r) => hold(num.slot(PointRef::Reference(*r), d.index()), &mut held),
            }
        }
    }
    if dialect == Dialect::Calculix {
        for m in &model.motions {
            match &m.target {
                Target::Nodes(nodes) => {
                    for &n in nodes {
                        hold(num.slot(PointRef::Node(n), m.dof.index()), &mut held);
                    }
                }
                Target::Reference(r) => hold(num.slot(PointRef::Reference(*r), m.dof.index()), &mut held),
            }
        }
    }
    let is_held = |slot: (usize, usize), held: &[(usize, usize)]| held.contains(&slot);
    let mut dependent: HashMap<(usize, usize), String> = HashMap::new();
    let mut depend = |slot: (usize, usize), by: String| -> Result<(), DeckError> {
        if let Some(other) = dependent.insert(slot, by.clone()) {
            return Err(DeckError::Model {
                what: "constraint",
                name: by,
                why: format!("node {} dof {} is already constrained by {other}", slot.0, slot.1),
            });
        }
        Ok(())
    };

    // masses and inertias
    if dialect == Dialect::Abaqus {
        for (r, rp) in model.reference_points.iter().enumerate() {
            if rp.mass > 0.0 {
                let set = deck_name("MASS", &rp.name);
                writeln!(w, "*ELEMENT, TYPE=MASS, ELSET={set}")?;
                writeln!(w, "{}, {}", num.element(), num.reference(r))?;
                writeln!(w, "*MASS, ELSET={set}")?;
                writeln!(w, "{:.9e}", rp.mass * u.mass)?;
            }
            if rp.inertia.iter().any(|&i| i > 0.0) {
                let set = deck_name("INERTIA", &rp.name);
                let i = rp.inertia.map(|i| i * u.inertia());
                writeln!(w, "*ELEMENT, TYPE=ROTARYI, ELSET={set}")?;
                writeln!(w, "{}, {}", num.element(), num.reference(r))?;
                writeln!(w, "*ROTARY INERTIA, ELSET={set}")?;
                writeln!(w, "{:.9e}, {:.9e}, {:.9e}, 0., 0., 0.", i[0], i[1], i[2])?;
            }
        }
    } else if model.reference_points.iter().any(|r| r.mass > 0.0 || r.inertia.iter().any(|&i| i > 0.0)) {
        writeln!(w, "** the reference points' masses and inertias are left out of the static step")?;
    }

    // ties
    for (ti, t) in model.ties.iter().enumerate() {
        let name = deck_name(&format!("TIE{}", ti + 1), &t.name);
        writeln!(w, "** tie '{}': {} slave nodes", t.name, t.slave_nodes.len())?;
        match dialect {
            Dialect::Abaqus => {
                writeln!(w, "*NSET, NSET={name}_S")?;
                write_ids(w, &t.slave_nodes.iter().map(|n| n + 1).collect::<Vec<_>>())?;
                writeln!(w, "*SURFACE, NAME={name}_SLAVE, TYPE=NODE")?;
                writeln!(w, "{name}_S, 1.")?;
                write_surface(w, model, &format!("{name}_MASTER"), &t.master)?;
                writeln!(w, "*TIE, NAME={name}, ADJUST=NO, POSITION TOLERANCE={:.6e}", 1e-3 * l)?;
                writeln!(w, "{name}_SLAVE, {name}_MASTER")?;
            }
            Dialect::Calculix => {
                for &s in &t.slave_nodes {
                    let p = node_position(asm, s);
                    let Some((wts, _)) = project_on_surface(asm, &t.master, p).filter(|(_, pr)| pr.distance <= 1e-3)
                    else {
                        return Err(DeckError::Model {
                            what: "tie",
                            name: t.name.clone(),
                            why: format!("slave node {} does not lie on the master surface", s + 1),
                        });
                    };
                    for i in 1..=3 {
                        if is_held((s + 1, i), &held) {
                            // the slave is held, so the master point under it is: hold the
                            // master node nearest to it, as groan does
                            let (m0, _) = wts.iter().copied().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap_or((0, 1.0));
                            hold((m0 + 1, i), &mut held);
                            continue;
                        }
                        depend((s + 1, i), format!("tie '{}'", t.name))?;
                        let mut terms = vec![(s + 1, i, 1.0)];
                        terms.extend(wts.iter().map(|&(m, a)| (m + 1, i, -a)));
                        write_equation(w, &terms)?;
                    }
                }
            }
        }
    }

    // couplings
    for (ci, c) in model.couplings.iter().enumerate() {
        let name = deck_name(&format!("CPL{}", ci + 1), &c.name);
        let rp = &model.reference_points[c.reference_point];
        writeln!(w, "** coupling '{}' ({:?}): {} nodes to reference point {}", c.name, c.kind, c.nodes.len(), rp.name)?;
        let calculix_equations = dialect == Dialect::Calculix && c.kind == CouplingKind::Kinematic;
        if calculix_equations {
            let rots: Vec<usize> = c.dofs.iter().filter(|d| d.is_rotation()).map(|d| d.index() - 3).collect();
            for &n in &c.nodes {
                let r = node_position(asm, n) - rp.position;
                for d in c.dofs.iter().filter(|d| !d.is_rotation()) {
                    let i = d.index();
                    if is_held((n + 1, i + 1), &held) {
                        continue; // already fixed: stays fixed
                    }
                    depend((n + 1, i + 1), format!("coupling '{}'", c.name))?;
                    let (rn, rd) = num.slot(PointRef::Reference(c.reference_point), i);
                    let mut terms = vec![(n + 1, i + 1, 1.0), (rn, rd, -1.0)];
                    for &k in &rots {
                        let mut e = crate::mesh::Point::zeros();
                        e[k] = 1.0;
                        let v = e.cross(&r)[i] * l;
                        let (qn, qd) = num.slot(PointRef::Reference(c.reference_point), 3 + k);
                        terms.push((qn, qd, -v));
                    }
                    write_equation(w, &terms)?;
                }
            }
        } else {
            writeln!(w, "*NSET, NSET={name}_N")?;
            write_ids(w, &c.nodes.iter().map(|n| n + 1).collect::<Vec<_>>())?;
            writeln!(w, "*SURFACE, NAME={name}_SURFACE, TYPE=NODE")?;
            writeln!(w, "{name}_N, 1.")?;
            writeln!(
                w,
                "*COUPLING, CONSTRAINT NAME={name}, REF NODE={}, SURFACE={name}_SURFACE",
                num.reference(c.reference_point)
            )?;
            writeln!(
                w,
                "{}",
                match c.kind {
                    CouplingKind::Kinematic => "*KINEMATIC",
                    CouplingKind::Distributing => "*DISTRIBUTING",
                }
            )?;
            for d in &c.dofs {
                writeln!(w, "{}, {}", d.index() + 1, d.index() + 1)?;
            }
        }
    }

    // springs, spring-dampers
    let abaqus = dialect == Dialect::Abaqus;
    let stiffness_unit = |d: usize| if d >= 3 { u.rotational_stiffness() } else { u.stiffness() };
    let damping_unit = |d: usize| if d >= 3 { u.rotational_damping() } else { u.damping() };
    let mut dashpots = 0usize;
    for (si, s) in model.springs.iter().enumerate() {
        writeln!(w, "** spring '{}'", s.name)?;
        for (d, (&k, &c)) in s.stiffness.iter().zip(&s.damping).enumerate() {
            let (a, b) = (num.slot(s.between[0], d), num.slot(s.between[1], d));
            if k != 0.0 {
                let set = deck_name(&format!("SPR{}", si + 1), &format!("{}_{}", s.name, dof_name(d)));
                let id = num.element();
                write_two_node(w, "SPRING", &set, id, a, b, k * stiffness_unit(d))?;
            }
            if abaqus && c != 0.0 {
                let set = deck_name(&format!("DSH{}", si + 1), &format!("{}_{}", s.name, dof_name(d)));
                let id = num.element();
                write_two_node(w, "DASHPOT", &set, id, a, b, c * damping_unit(d))?;
                dashpots += 1;
            }
        }
    }
    for (si, s) in model.spring_dampers.iter().enumerate() {
        writeln!(w, "** spring-damper '{}' on {}", s.name, dof_name(s.dof.index()))?;
        let d = s.dof.index();
        let (a, b) = (num.slot(s.between[0], d), num.slot(s.between[1], d));
        if s.stiffness != 0.0 {
            let set = deck_name(&format!("SD{}", si + 1), &s.name);
            let id = num.element();
            write_two_node(w, "SPRING", &set, id, a, b, s.stiffness * stiffness_unit(d))?;
        }
        if abaqus && s.damping != 0.0 {
            let set = deck_name(&format!("SDD{}", si + 1), &s.name);
            let id = num.element();
            write_two_node(w, "DASHPOT", &set, id, a, b, s.damping * damping_unit(d))?;
            dashpots += 1;
        }
    }

    // bushings
    for (bi, b) in model.bushings.iter().enumerate() {
        let name = deck_name(&format!("BSH{}", bi + 1), &b.name);
        let k: Vec<f64> = b.translational_stiffness.iter().chain(&b.rotational_stiffness).copied().collect();
        let c: Vec<f64> = b.translational_damping.iter().chain(&b.rotational_damping).copied().collect();
        writeln!(w, "** bushing '{}'", b.name)?;
        if abaqus {
            let on_nodes = b.between.iter().any(|p| matches!(p, PointRef::Node(_)));
            let (a, e) = (num.slot(b.between[0], 0).0, num.slot(b.between[1], 0).0);
            writeln!(w, "*ELEMENT, TYPE=CONN3D2, ELSET={name}")?;
            writeln!(w, "{}, {a}, {e}", num.element())?;
            writeln!(w, "*CONNECTOR SECTION, ELSET={name}, BEHAVIOR={name}_B")?;
            // a solid node has no rotations: translations only
            writeln!(w, "{}", if on_nodes { "CARTESIAN" } else { "BUSHING" })?;
            writeln!(w, "*CONNECTOR BEHAVIOR, NAME={name}_B")?;
            let comps = if on_nodes { 3 } else { 6 };
            for (d, (&kd, &cd)) in k.iter().zip(&c).enumerate().take(comps) {
                if kd != 0.0 {
                    writeln!(w, "*CONNECTOR ELASTICITY, COMPONENT={}", d + 1)?;
                    writeln!(w, "{:.9e}", kd * stiffness_unit(d))?;
                }
                if cd != 0.0 {
                    writeln!(w, "*CONNECTOR DAMPING, COMPONENT={}", d + 1)?;
                    writeln!(w, "{:.9e}", cd * damping_unit(d))?;
                }
            }
        } else {
            for (d, &kd) in k.iter().enumerate() {
                if kd != 0.0 {
                    let (a, e) = (num.slot(b.between[0], d), num.slot(b.between[1], d));
                    let id = num.element();
                    write_two_node(w, "SPRING", &format!("{name}_{}", d + 1), id, a, e, kd * stiffness_unit(d))?;
                }
            }
        }
    }
    if !abaqus && (dashpots > 0 || model.bushings.iter().any(|b| b.translational_damping.iter().any(|&c| c != 0.0))) {
        writeln!(w, "** the dampers are left out of the static step")?;
    }

    // elastic layers: an auxiliary node per slave node on the master point under it
    let mut aux = num.after_references();
    for (li, layer) in model.elastic_layers.iter().enumerate() {
        let name = deck_name(&format!("LAYER{}", li + 1), &layer.name);
        let (kn, kt) =
            (layer.normal_stiffness * u.stiffness_per_area(), layer.tangential_stiffness * u.stiffness_per_area());
        writeln!(
            w,
            "** elastic layer '{}': {} springs, {:.6e} across and {:.6e} along per area",
            layer.name,
            layer.springs.len(),
            kn,
            kt
        )?;
        let first = aux;
        writeln!(w, "*NODE, NSET={name}_AUX")?;
        for s in &layer.springs {
            // the auxiliary node lies one length unit along the normal: the SPRINGA's axis
            let x = node_position(asm, s.slave) * l + s.normal;
            writeln!(w, "{aux}, {:.13e}, {:.13e}, {:.13e}", x.x, x.y, x.z)?;
            aux += 1;
        }
        for (k, s) in layer.springs.iter().enumerate() {
            let a = first + k;
            for i in 1..=3 {
                let mut terms = vec![(a, i, 1.0)];
                terms.extend(s.master.iter().map(|&(m, wt)| (m + 1, i, -wt)));
                depend((a, i), format!("elastic layer '{}'", layer.name))?;
                write_equation(w, &terms)?;
            }
            let area = s.area * l * l;
            if kt != 0.0 {
                for i in 1..=3 {
                    let id = num.element();
                    write_two_node(
                        w,
                        "SPRING",
                        &format!("{name}_{}_{i}", k + 1),
                        id,
                        (s.slave + 1, i),
                        (a, i),
                        kt * area,
                    )?;
                }
            }
            if kn != kt {
                let set = format!("{name}_{}_N", k + 1);
                writeln!(w, "*ELEMENT, TYPE=SPRINGA, ELSET={set}")?;
                writeln!(w, "{}, {}, {a}", num.element(), s.slave + 1)?;
                writeln!(w, "*SPRING, ELSET={set}")?;
                writeln!(w)?;
                writeln!(w, "{:.9e}", (kn - kt) * area)?;
            }
        }
    }

    // contact pairs: surfaces and interactions (model data)
    struct Pair {
        name: String,
        slave: String,
        master: String,
        constraint: &'static str,
    }
    let mut pairs = Vec::new();
    for (ci, c) in model.contacts.iter().enumerate() {
        let name = deck_name(&format!("CP{}", ci + 1), &c.name);
        let ContactMaster::Surface(master) = &c.master else {
            let n = format!(
                "contact pair '{}' has a rigid plane for master, which the deck does not write (left out)",
                c.name
            );
            writeln!(w, "** {n}")?;
            note(n);
            continue;
        };
        writeln!(w, "** contact pair '{}' ({})", c.name, c.enforcement)?;
        write_surface(w, model, &format!("{name}_SLAVE"), &c.slave)?;
        write_surface(w, model, &format!("{name}_MASTER"), master)?;
        writeln!(w, "*SURFACE INTERACTION, NAME={name}_I")?;
        let per_area = c.penalty_stiffness.unwrap_or(settings.kinematic_stiffness) * u.stiffness_per_area();
        match dialect {
            Dialect::Abaqus => {
                if c.enforcement == Enforcement::Penalty {
                    if let Some(k) = c.penalty_stiffness {
                        writeln!(w, "*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=LINEAR")?;
                        writeln!(w, "{:.9e}", k * u.stiffness_per_area())?;
                    }
                }
                match &c.friction {
                    Some(FrictionLaw::Exponential { static_coefficient, dynamic_coefficient, decay }) => {
                        writeln!(w, "** mu(v) = mu_k + (mu_s - mu_k) exp(-d_c v): mu_s, mu_k, d_c (time per length)")?;
                        writeln!(w, "*FRICTION, EXPONENTIAL DECAY")?;
                        writeln!(w, "{static_coefficient}, {dynamic_coefficient}, {:.9e}", decay * u.decay())?;
                    }
                    Some(FrictionLaw::Coulomb { coefficient }) => {
                        writeln!(w, "*FRICTION")?;
                        writeln!(w, "{coefficient}")?;
                    }
                    Some(FrictionLaw::StaticDynamic { static_coefficient, dynamic_coefficient }) => {
                        // mu_s at rest, mu_d once sliding: the exponential decay over
                        // 1 um/s (d_c = 1e6 s/m), the nearest Abaqus law
                        let n = format!(
                            "contact pair '{}': the static-dynamic law is written as EXPONENTIAL DECAY with d_c = 1e6 s/m",
                            c.name
                        );
                        writeln!(w, "** {n}")?;
                        note(n);
                        writeln!(w, "*FRICTION, EXPONENTIAL DECAY")?;
                        writeln!(w, "{static_coefficient}, {dynamic_coefficient}, {:.9e}", 1e6 * u.decay())?;
                    }
                    None => {}
                }
                if c.friction_memory > 0.0 {
                    let n = format!(
                        "contact pair '{}': the friction memory tau = {} s has no Abaqus keyword (left out)",
                        c.name, c.friction_memory
                    );
                    writeln!(w, "** {n}")?;
                    note(n);
                }
            }
            Dialect::Calculix => {
                // groan's static: a spring of per_area x tributary area on the closing
                // of the gap, frictionless; a vanishing tension where open
                writeln!(w, "*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=LINEAR")?;
                writeln!(w, "{per_area:.9e}, {:.3e}", 1e-6 * u.stress())?;
            }
        }
        pairs.push(Pair {
            name,
            slave: format!("{}_SLAVE", deck_name(&format!("CP{}", ci + 1), &c.name)),
            master: format!("{}_MASTER", deck_name(&format!("CP{}", ci + 1), &c.name)),
            constraint: match c.enforcement {
                Enforcement::Kinematic => "KINEMATIC",
                Enforcement::Penalty => "PENALTY",
            },
        });
    }
    if dialect == Dialect::Calculix {
        for p in &pairs {
            writeln!(w, "*CONTACT PAIR, INTERACTION={}_I, TYPE=NODE TO SURFACE", p.name)?;
            writeln!(w, "{}, {}", p.slave, p.master)?;
        }
    }

    // pressures' surfaces
    let mut loads = Vec::new();
    for (pi, p) in model.pressures.iter().enumerate() {
        let name = deck_name(&format!("P{}", pi + 1), &p.name);
        write_surface(w, model, &format!("{name}_SURFACE"), &p.surface)?;
        loads.push(name);
    }

    // the fixed dofs
    if !held.is_empty() {
        writeln!(w, "** fixed: the reference points' dofs that are not free and the boundaries")?;
        if dialect == Dialect::Calculix {
            writeln!(w, "** (and, in the static step, the prescribed motions held)")?;
        }
        writeln!(w, "*BOUNDARY")?;
        for (n, d) in &held {
            writeln!(w, "{n}, {d}, {d}")?;
        }
    }

    // amplitudes and the step
    match dialect {
        Dialect::Abaqus => {
            for (p, name) in model.pressures.iter().zip(&loads) {
                amplitude(w, &format!("{name}_A"), &p.amplitude, u.time)?;
            }
            for (mi, m) in model.motions.iter().enumerate() {
                amplitude(w, &deck_name(&format!("M{}", mi + 1), &format!("{}_A", m.name)), &m.amplitude, u.time)?;
            }
            let mut probes: Vec<usize> = model.probes.iter().map(|(_, p)| num.slot(*p, 0).0).collect();
            probes.sort_unstable();
            probes.dedup();
            if !probes.is_empty() {
                writeln!(w, "*NSET, NSET=PROBES")?;
                write_ids(w, &probes)?;
            }
            writeln!(w, "*STEP, NAME=TRANSIENT, NLGEOM=YES")?;
            writeln!(w, "*DYNAMIC, EXPLICIT")?;
            writeln!(w, ", {:.9e}", model.solver.end_time * u.time)?;
            let d = &model.solver.damping;
            writeln!(w, "** groan's linear bulk viscosity (no quadratic term)")?;
            writeln!(w, "*BULK VISCOSITY")?;
            writeln!(w, "{}, 0.", d.bulk_viscosity)?;
            if d.rayleigh_alpha != 0.0 || d.rayleigh_beta != 0.0 {
                let n = format!(
                    "Rayleigh damping alpha = {} 1/s, beta = {} s is not written (it belongs in each *MATERIAL as *DAMPING)",
                    d.rayleigh_alpha, d.rayleigh_beta
                );
                writeln!(w, "** {n}")?;
                note(n);
            }
            for (p, name) in model.pressures.iter().zip(&loads) {
                writeln!(w, "*DSLOAD, AMPLITUDE={name}_A")?;
                writeln!(w, "{name}_SURFACE, P, {:.9e}", p.magnitude * u.stress())?;
            }
            for (mi, m) in model.motions.iter().enumerate() {
                let d = m.dof.index();
                let v = m.velocity * if d >= 3 { u.angular_velocity() } else { u.velocity() };
                writeln!(
                    w,
                    "*BOUNDARY, TYPE=VELOCITY, AMPLITUDE={}",
                    deck_name(&format!("M{}", mi + 1), &format!("{}_A", m.name))
                )?;
                match &m.target {
                    Target::Nodes(nodes) => {
                        for &n in nodes {
                            writeln!(w, "{}, {}, {}, {v:.9e}", n + 1, d + 1, d + 1)?;
                        }
                    }
                    Target::Reference(r) => {
                        let (n, k) = num.slot(PointRef::Reference(*r), d);
                        writeln!(w, "{n}, {k}, {k}, {v:.9e}")?;
                    }
                }
            }
            for p in &pairs {
                writeln!(w, "*CONTACT PAIR, INTERACTION={}_I, MECHANICAL CONSTRAINT={}", p.name, p.constraint)?;
                writeln!(w, "{}, {}", p.slave, p.master)?;
            }
            let rate = model.output.history_rate;
            writeln!(w, "*OUTPUT, FIELD, TIME INTERVAL={:.9e}", u.time / model.output.mesh_rate.max(1e-9))?;
            writeln!(w, "*NODE OUTPUT")?;
            writeln!(w, "U, V")?;
            if !probes.is_empty() {
                writeln!(w, "*OUTPUT, HISTORY, TIME INTERVAL={:.9e}", u.time / rate.max(1e-9))?;
                writeln!(w, "*NODE OUTPUT, NSET=PROBES")?;
                writeln!(w, "U, V, A")?;
            }
            writeln!(w, "*END STEP")?;
        }
        Dialect::Calculix => {
            writeln!(w, "*STEP")?;
            writeln!(w, "*STATIC")?;
            for (p, name) in model.pressures.iter().zip(&loads) {
                writeln!(w, "*DSLOAD")?;
                writeln!(w, "{name}_SURFACE, P, {:.9e}", peak(&p.amplitude) * p.magnitude * u.stress())?;
            }
            for p in &pairs {
                writeln!(w, "*CONTACT PRINT, SLAVE={}, MASTER={}", p.slave, p.master)?;
                writeln!(w, "CSTR")?;
            }
            writeln!(w, "*END STEP")?;
        }
    }
    Ok(report)
}
