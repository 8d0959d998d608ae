//! The case file: a whole model described as an assembly in TOML, parsed into plain data
//! and validated before anything is built from it.
//!
//! A case names its parts (each meshed by the brake-corner generator, a primitive or an
//! `.inp` file), materials, node sets and surfaces, connections (ties, couplings, springs,
//! spring-dampers, bushings, fixed boundaries), rigid reference points, contact pairs with
//! their friction laws, loads and prescribed motions driven by amplitude tables, and solver
//! and output settings. Units are SI throughout; `cases/README.md` is the reference of
//! every key. Physical values (density, moduli, Poisson ratios, friction coefficients,
//! pressures, speeds) are always required.

mod load;
pub mod overrides;

pub use load::{load, load_with, parse, parse_with, validate, CaseError, Locator, ROW_LIMIT};
pub use overrides::{Override, Setting};

use crate::material::{Material, Orientation};
use crate::mesh::brake::BrakeGeometry;
use crate::mesh::ElementKind;
use indexmap::IndexMap;
use std::path::PathBuf;

/// A parsed and validated case.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Name and description.
    pub case: CaseInfo,
    /// Dimensions for parts meshed by the brake-corner generator.
    #[serde(default)]
    pub brake_corner: Option<BrakeGeometry>,
    #[serde(default)]
    pub materials: IndexMap<String, Material>,
    #[serde(default)]
    pub parts: IndexMap<String, Part>,
    /// Extra node sets, named by the user (referred to by that name alone).
    #[serde(default)]
    pub node_sets: IndexMap<String, NodeSetDef>,
    /// Extra surfaces, named by the user.
    #[serde(default)]
    pub surfaces: IndexMap<String, SurfaceDef>,
    #[serde(default)]
    pub reference_points: IndexMap<String, ReferencePoint>,
    #[serde(default)]
    pub ties: Vec<Tie>,
    #[serde(default)]
    pub couplings: Vec<Coupling>,
    #[serde(default)]
    pub springs: Vec<Spring>,
    #[serde(default)]
    pub spring_dampers: Vec<SpringDamper>,
    #[serde(default)]
    pub bushings: Vec<Bushing>,
    #[serde(default)]
    pub boundaries: Vec<Boundary>,
    #[serde(default)]
    pub elastic_layers: Vec<ElasticLayer>,
    #[serde(default)]
    pub friction_laws: IndexMap<String, FrictionLaw>,
    #[serde(default)]
    pub contacts: Vec<Contact>,
    #[serde(default)]
    pub amplitudes: IndexMap<String, Amplitude>,
    #[serde(default)]
    pub pressures: Vec<Pressure>,
    #[serde(default)]
    pub prescribed_motions: Vec<PrescribedMotion>,
    pub solver: Solver,
    pub output: Output,

    /// Where the case was read from (set by the loader, not a key).
    #[serde(skip)]
    pub source: Option<CaseSource>,
}

/// The file a case came from, kept for error messages and recordings.
#[derive(Debug, Clone)]
pub struct CaseSource {
    pub path: PathBuf,
    pub text: String,
    /// The values given instead of the file's.
    pub overrides: Vec<Override>,
}

/// `[case]`: identification.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseInfo {
    /// Short name, used for output folders and recordings.
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Sense of the disc's rotation: "forward" (about +z; at the caliper the disc surface
    /// moves in -X, as in the paper) or "reverse" (about -z). Prescribed rotations about
    /// z are applied in this sense. Default "forward".
    #[serde(default)]
    pub disc_rotation: DiscRotation,
}

/// Sense of the disc's rotation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DiscRotation {
    #[default]
    Forward,
    Reverse,
}

impl DiscRotation {
    /// +1 for forward, -1 for reverse.
    pub fn sign(self) -> f64 {
        match self {
            DiscRotation::Forward => 1.0,
            DiscRotation::Reverse => -1.0,
        }
    }
}

/// `[parts.NAME]`: one flexible part.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Part {
    /// Where the mesh comes from.
    pub mesh: MeshSource,
    /// Name of a `[materials]` entry.
    pub material: String,
    /// Material orientation (needed for orthotropic materials; default global axes).
    #[serde(default)]
    pub orientation: Option<Orientation>,
    /// The part turns through large angles about this axis (through its mass centre):
    /// the transient solver carries its small deformation in a frame that turns with it.
    #[serde(default)]
    pub spin_axis: Option<[f64; 3]>,
}

/// The source of a part's mesh.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum MeshSource {
    /// A part of the brake-corner generator, by its name (disc, inner_lining, ...).
    BrakeCorner(String),
    /// An axis-aligned box.
    Box(BoxMesh),
    /// A cylinder about an axis parallel to z.
    Cylinder(CylinderMesh),
    /// An annular sector about the z axis.
    AnnularSector(SectorMesh),
    /// A mesh from an Abaqus/CalculiX input file.
    Inp(InpSource),
}

/// `mesh.box`.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxMesh {
    /// Corner with the smallest coordinates, m.
    pub origin: [f64; 3],
    /// Edge lengths along x, y, z, m.
    pub size: [f64; 3],
    /// Elements along x, y, z.
    pub divisions: [usize; 3],
    /// Element formulation; default C3D8I.
    #[serde(default = "default_hex")]
    pub element: ElementKind,
}

/// `mesh.cylinder`.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderMesh {
    /// Axis position (x, y), m.
    pub centre: [f64; 2],
    /// Axial extent [z0, z1], m.
    pub z: [f64; 2],
    /// Outer radius, m.
    pub radius: f64,
    /// Inner radius for a hollow cylinder, m; default 0 (solid).
    #[serde(default)]
    pub inner_radius: f64,
    /// Elements on each quarter of the circumference; default 4.
    #[serde(default = "default_four")]
    pub quarter_divisions: usize,
    /// Elements across the radius (or the wall); default 2.
    #[serde(default = "default_two")]
    pub radial_divisions: usize,
    /// Elements along the axis; default 4.
    #[serde(default = "default_four")]
    pub axial_divisions: usize,
    #[serde(default = "default_hex")]
    pub element: ElementKind,
}

/// `mesh.annular_sector`.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SectorMesh {
    /// Radii [inner, outer], m.
    pub radius: [f64; 2],
    /// Angles [start, end] counter-clockwise from +x, rad.
    pub angle: [f64; 2],
    /// Axial extent [z0, z1], m.
    pub z: [f64; 2],
    /// Elements [radial, angular, axial].
    pub divisions: [usize; 3],
    #[serde(default = "default_hex")]
    pub element: ElementKind,
}

/// `mesh.inp`.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InpSource {
    /// Path of the `.inp` file, relative to the case file.
    pub file: PathBuf,
    /// Element set to take (default: every element of the file).
    #[serde(default)]
    pub elset: Option<String>,
    /// Factor from the file's length unit to metres; default 1 (a millimetre mesh
    /// takes 0.001).
    #[serde(default = "default_one")]
    pub length_scale: f64,
}

fn default_hex() -> ElementKind {
    ElementKind::C3D8I
}
fn default_two() -> usize {
    2
}
fn default_four() -> usize {
    4
}
fn default_one() -> f64 {
    1.0
}

/// An axis-aligned box, m.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxRegion {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

/// `[node_sets.NAME]`: nodes of a part picked by position or by index.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeSetDef {
    pub part: String,
    /// Nodes inside this box (boundary included).
    #[serde(default)]
    pub within: Option<BoxRegion>,
    /// Part-local node numbers (1-based, as in an exported `.inp` of the part alone).
    #[serde(default)]
    pub nodes: Option<Vec<usize>>,
    /// The single node nearest to this point, m.
    #[serde(default)]
    pub nearest: Option<[f64; 3]>,
}

/// `[surfaces.NAME]`: outer faces of a part picked by position and direction.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceDef {
    pub part: String,
    /// Faces whose nodes all lie in this box.
    pub within: BoxRegion,
    /// Keep only faces whose outward normal is within 25 degrees of this direction.
    #[serde(default)]
    pub normal: Option<[f64; 3]>,
}

/// Degrees of freedom by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Dof {
    X,
    Y,
    Z,
    Rx,
    Ry,
    Rz,
}

impl Dof {
    /// 0..6 in the order x, y, z, rx, ry, rz.
    pub fn index(self) -> usize {
        self as usize
    }
    pub fn is_rotation(self) -> bool {
        self.index() >= 3
    }
    pub const ALL: [Dof; 6] = [Dof::X, Dof::Y, Dof::Z, Dof::Rx, Dof::Ry, Dof::Rz];
}

/// `[reference_points.NAME]`: a rigid point with the chosen degrees of freedom.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferencePoint {
    /// Position, m.
    pub position: [f64; 3],
    /// Degrees of freedom left free; every other one is fixed. `[]` fixes the point.
    pub free_dofs: Vec<Dof>,
    /// Mass for the free translations, kg. Omitted: massless (the point must then be
    /// coupled to nodes or carry no free translation).
    #[serde(default)]
    pub mass: f64,
    /// Rotary inertia about x, y, z, kg m^2, for the free rotations. Omitted: none.
    #[serde(default)]
    pub inertia: [f64; 3],
}

/// `[[ties]]`: bonds the slave surface's nodes to the master surface.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tie {
    pub name: String,
    /// Slave surface or node set ("part.set" or a user set name).
    pub slave: String,
    /// Master surface.
    pub master: String,
    /// Largest distance of a slave node from the master surface that is still tied, m.
    /// Default 1e-4.
    #[serde(default = "default_tie_tol")]
    pub position_tolerance: f64,
}

fn default_tie_tol() -> f64 {
    1e-4
}

/// Coupling kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CouplingKind {
    /// The nodes follow the reference point rigidly.
    Kinematic,
    /// The reference point's load is spread over the nodes (RBE3-like).
    Distributing,
}

/// `[[couplings]]`: couples a node set to a reference point.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Coupling {
    pub name: String,
    pub reference_point: String,
    /// Node set or surface.
    pub nodes: String,
    pub kind: CouplingKind,
    /// Coupled degrees of freedom; default all six.
    #[serde(default = "all_dofs")]
    pub dofs: Vec<Dof>,
}

fn all_dofs() -> Vec<Dof> {
    Dof::ALL.to_vec()
}

/// `[[springs]]`: a translational spring (and optional damper) between two points, along
/// the global axes.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spring {
    pub name: String,
    /// Two points: reference point names or one-node sets.
    pub between: [String; 2],
    /// Stiffness along x, y, z, N/m.
    pub stiffness: [f64; 3],
    /// Damping along x, y, z, N s/m; default none.
    #[serde(default)]
    pub damping: [f64; 3],
}

/// `[[spring_dampers]]`: a spring and damper on one degree of freedom between two points
/// (rotational ones: N m/rad and N m s/rad).
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpringDamper {
    pub name: String,
    pub between: [String; 2],
    pub dof: Dof,
    /// N/m or N m/rad.
    pub stiffness: f64,
    /// N s/m or N m s/rad.
    pub damping: f64,
}

/// `[[bushings]]`: a six-component connector between two points.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bushing {
    pub name: String,
    pub between: [String; 2],
    /// Along x, y, z, N/m.
    pub translational_stiffness: [f64; 3],
    /// About x, y, z, N m/rad.
    pub rotational_stiffness: [f64; 3],
    /// N s/m.
    #[serde(default)]
    pub translational_damping: [f64; 3],
    /// N m s/rad.
    #[serde(default)]
    pub rotational_damping: [f64; 3],
}

/// `[[elastic_layers]]`: a thin elastic layer bonded between two surfaces (a piston seal,
/// a shim, an insulator): each slave node is joined to its projection on the master by a
/// spring across the layer (along the master's normal) and one along it, each of the
/// given stiffness per unit area times the node's tributary area on the slave surface.
/// The layer is linear: it carries tension as well as compression and never slides.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElasticLayer {
    pub name: String,
    /// Slave surface: the side whose nodes carry the springs.
    pub slave: String,
    /// Master surface: the side the slave nodes project onto.
    pub master: String,
    /// Stiffness across the layer per unit area, Pa/m (for a layer of modulus E and
    /// thickness t, about E / t).
    pub normal_stiffness: f64,
    /// Stiffness along the layer per unit area, Pa/m (shear modulus G over thickness t).
    pub tangential_stiffness: f64,
    /// Largest distance of a slave node from the master surface, m. Default 1e-3.
    #[serde(default = "default_layer_tol")]
    pub position_tolerance: f64,
}

fn default_layer_tol() -> f64 {
    1e-3
}

/// `[[boundaries]]`: fixes degrees of freedom of a node set or reference point.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Boundary {
    pub name: String,
    /// Node set, surface or reference point.
    pub target: String,
    /// Fixed degrees of freedom (nodes of solids have x, y, z only).
    pub dofs: Vec<Dof>,
}

/// `[friction_laws.NAME]`: the case file's form of a friction law (the contact kernels
/// evaluate [`crate::contact::friction::FrictionLaw`], converted from it).
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum FrictionLaw {
    /// mu(v) = mu_d + (mu_s - mu_d) exp(-decay v).
    Exponential {
        /// mu_s.
        static_coefficient: f64,
        /// mu_d.
        dynamic_coefficient: f64,
        /// d, s/m.
        decay: f64,
    },
    /// Constant mu.
    Coulomb { coefficient: f64 },
    /// mu_s while sticking, mu_d while sliding (the classic stick-slip law).
    StaticDynamic { static_coefficient: f64, dynamic_coefficient: f64 },
}

impl std::fmt::Display for FrictionLaw {
    /// As the case file writes it: `exponential = { static_coefficient = 0.3283, ... }`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FrictionLaw::Exponential { static_coefficient, dynamic_coefficient, decay } => write!(
                f,
                "exponential = {{ static_coefficient = {static_coefficient}, dynamic_coefficient = {dynamic_coefficient}, decay = {decay} }}"
            ),
            FrictionLaw::Coulomb { coefficient } => write!(f, "coulomb = {{ coefficient = {coefficient} }}"),
            FrictionLaw::StaticDynamic { static_coefficient, dynamic_coefficient } => write!(
                f,
                "static_dynamic = {{ static_coefficient = {static_coefficient}, dynamic_coefficient = {dynamic_coefficient} }}"
            ),
        }
    }
}

/// How a contact pair is enforced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Enforcement {
    /// Exact: no penetration, exact sticking (Abaqus' kinematic contact).
    Kinematic,
    /// Penalty springs on penetration and on the tangential slip while sticking.
    Penalty,
}

impl std::fmt::Display for Enforcement {
    /// As the case file writes it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Enforcement::Kinematic => "kinematic",
            Enforcement::Penalty => "penalty",
        })
    }
}

/// `[[contacts]]`: a contact pair.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Contact {
    pub name: String,
    /// Slave surface (its nodes are checked against the master).
    pub slave: String,
    /// Master: a surface, or a rigid plane.
    pub master: Master,
    pub enforcement: Enforcement,
    /// Name of a `[friction_laws]` entry; omitted means frictionless.
    #[serde(default)]
    pub friction: Option<String>,
    /// The friction memory tau, s: each node's friction coefficient relaxes towards the
    /// law's mu(v) with this time constant instead of following it at once (the friction
    /// lag of real interfaces; it makes the velocity-weakening law well posed on contact
    /// nodes that carry little or no mass: README, "The friction memory"). 0 (the
    /// default): the law acts instantaneously, as the paper's.
    #[serde(default)]
    pub friction_memory: f64,
    /// Penalty only: the slave nodes that touch the master at the start are tied to it by
    /// the pair's own springs (k A along the normal, and along the face when the pair has
    /// friction), made part of the linear model instead of the contact problem; the rest
    /// stay in contact. Exact while the tied nodes stay pressed and stuck, which the run
    /// checks and reports (README, "Closed penalty pairs tied"). Default false.
    #[serde(default)]
    pub tie_touching: bool,
    /// Penalty stiffness per unit area, Pa/m (penalty only).
    #[serde(default)]
    pub penalty_stiffness: Option<f64>,
}

/// The master side of a contact.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(untagged)]
pub enum Master {
    Surface(String),
    Rigid(RigidMaster),
}

/// A rigid analytic master surface.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigidMaster {
    pub rigid_plane: RigidPlane,
}

/// A rigid plane with a prescribed in-plane velocity.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigidPlane {
    /// A point on the plane, m.
    pub point: [f64; 3],
    /// Outward normal (towards the slave side).
    pub normal: [f64; 3],
    /// Velocity of the plane's surface, m/s (times the amplitude).
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Amplitude on the velocity; default constant 1.
    #[serde(default)]
    pub amplitude: Option<String>,
}

/// `[amplitudes.NAME]`: a piecewise-linear table of multipliers over time, held constant
/// after its last point.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Amplitude {
    /// Times, s, increasing.
    pub time: Vec<f64>,
    /// Multipliers at those times.
    pub value: Vec<f64>,
}

impl Amplitude {
    /// The multiplier at time `t`.
    pub fn at(&self, t: f64) -> f64 {
        let (ts, vs) = (&self.time, &self.value);
        if ts.is_empty() {
            return 0.0;
        }
        if t <= ts[0] {
            return vs[0];
        }
        for k in 1..ts.len() {
            if t <= ts[k] {
                let s = (t - ts[k - 1]) / (ts[k] - ts[k - 1]);
                return vs[k - 1] + s * (vs[k] - vs[k - 1]);
            }
        }
        vs[vs.len() - 1]
    }

    /// The integral of the multiplier from 0 to `t`, s (exact for the piecewise-linear
    /// table; the first value held before its first time, the last after its last).
    pub fn integral(&self, t: f64) -> f64 {
        let ts = &self.time;
        if ts.is_empty() || !(t > 0.0) {
            return 0.0;
        }
        // the table's knots inside (0, t), with the ends
        let mut knots: Vec<f64> =
            std::iter::once(0.0).chain(ts.iter().copied().filter(|&k| k > 0.0 && k < t)).collect();
        knots.push(t);
        knots.windows(2).map(|w| 0.5 * (w[1] - w[0]) * (self.at(w[0]) + self.at(w[1]))).sum()
    }
}

/// `[[pressures]]`: a pressure on a surface (positive pushes into the surface).
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pressure {
    pub name: String,
    pub surface: String,
    /// Pa.
    pub magnitude: f64,
    pub amplitude: String,
}

/// `[[prescribed_motions]]`: a prescribed velocity on one degree of freedom of a
/// reference point or of every node of a set.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PrescribedMotion {
    pub name: String,
    pub target: String,
    pub dof: Dof,
    /// m/s or rad/s (times the amplitude; rotations about z in the disc's sense).
    pub velocity: f64,
    pub amplitude: String,
}

/// Time integration method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    Explicit,
    Implicit,
    /// The reduced-order path: kept modes propagated exactly, residual flexibility,
    /// velocity-level frictional contact (`reduced::transient`).
    Reduced,
}

/// `[solver]`.
#[derive(Debug, Clone, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Solver {
    pub method: Method,
    /// End of the simulated span, s.
    pub end_time: f64,
    /// Time step, s: required for implicit; for explicit, a cap on the stable step.
    #[serde(default)]
    pub time_step: Option<f64>,
    /// The longest step at which this case's results were checked converged, s (the
    /// README's step study): an implicit or reduced run at a longer step runs with a
    /// warning that names it. None: no step was checked.
    #[serde(default)]
    pub converged_time_step: Option<f64>,
    /// Explicit only: a target step for selective mass scaling, s.
    #[serde(default)]
    pub mass_scaling_time_step: Option<f64>,
    /// Implicit only: HHT-alpha's alpha in [-1/3, 0] (default -1/3, the most numerical
    /// damping of the frequencies near the step's Nyquist frequency, which the
    /// position-level contact needs).
    #[serde(default)]
    pub alpha: Option<f64>,
    /// Material damping: the paper gives none, so the case states it.
    pub damping: Damping,
    /// `[solver.contact]`: the contact solvers' tolerances, sweep caps and switches
    /// (default: [`crate::contact::settings::ContactSettings::default`], what the shipped cases were checked with).
    #[serde(default)]
    pub contact: crate::contact::settings::ContactSettings,
    /// `[solver.reduction]`: the reduced path's cutoff and mass matrix (default:
    /// [`crate::reduced::settings::ReductionSettings::default`]).
    #[serde(default)]
    pub reduction: crate::reduced::settings::ReductionSettings,
}

impl Solver {
    /// HHT-alpha's alpha for the implicit method.
    pub fn hht_alpha(&self) -> f64 {
        self.alpha.unwrap_or(-1.0 / 3.0)
    }
}

/// Material damping of the flexible parts.
#[derive(Debug, Clone, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Damping {
    /// Rayleigh mass-proportional coefficient, 1/s.
    pub rayleigh_alpha: f64,
    /// Rayleigh stiffness-proportional coefficient, s.
    pub rayleigh_beta: f64,
    /// Explicit only: linear bulk viscosity coefficient (Abaqus default 0.06).
    #[serde(default)]
    pub bulk_viscosity: f64,
}

/// `[output]`.
#[derive(Debug, Clone, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Rate of the history outputs (time series), Hz.
    pub history_rate: f64,
    /// Rate of mesh frames in recordings, Hz.
    pub mesh_rate: f64,
    /// Magnification of the elastic deformation in recordings.
    #[serde(default = "default_one")]
    pub deformation_scale: f64,
    /// Named probes: output name -> node set or reference point (e.g. accelerometer).
    #[serde(default)]
    pub probes: IndexMap<String, String>,
}

#[cfg(test)]
mod tests {
    use super::Amplitude;

    #[test]
    fn an_amplitudes_integral_is_exact_for_its_table() {
        // the paper's speed ramp: 0 to 1 over 2.2 s, so 0.2 rad/s turns the disc 0.22 rad
        let ramp = Amplitude { time: vec![0.0, 2.2], value: vec![0.0, 1.0] };
        assert!((0.2 * ramp.integral(2.2) - 0.22).abs() < 1e-15);
        assert!((ramp.integral(1.1) - 0.5 * 1.1 * 0.5).abs() < 1e-15);
        // held before its first time and after its last
        let step = Amplitude { time: vec![1.0, 2.0], value: vec![2.0, 4.0] };
        assert!((step.integral(3.0) - (2.0 + 3.0 + 4.0)).abs() < 1e-12, "{}", step.integral(3.0));
        assert_eq!(step.integral(0.0), 0.0);
        assert_eq!(step.integral(-1.0), 0.0);
        assert_eq!(Amplitude { time: vec![], value: vec![] }.integral(1.0), 0.0);
    }
}
