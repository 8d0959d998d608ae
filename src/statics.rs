//! The static solution of the stuck brake: the disc held still (the prescribed motions
//! held), every pressure at the peak of its amplitude, and every contact pair unilateral
//! (a slave node presses on its master or leaves it). From it come the normal force each
//! contact pair carries and the force each elastic layer carries, N: the clamp force of
//! each lining, which a transient run reaches when it settles with the disc still.
//!
//! Contact is enforced by springs across the pair: a penalty pair's own stiffness, a
//! kinematic pair's [`StaticSettings::kinematic_stiffness`]; the pressing set is found by
//! active-set iterations (release the nodes that pull, close the ones that penetrate).
//! Friction is left out: what stuck friction carries depends on the path the load took
//! (the transient's ramp), and it moves the clamp force only through the in-plane loads
//! it takes. `tests/static_clamp.rs` measures that against a transient run.

use crate::discrete::free::factor_llt;
use crate::discrete::{DiscreteError, Discretised};
use crate::fem::assembly::Sparse;
use crate::fem::element::Formulation;
use crate::fem::system::{ContactState, Location, System, SystemError};
use crate::mesh::Point;
use crate::model::{node_position, project_on_surface, tributary_areas, ContactMaster, Model};
use faer::linalg::solvers::Solve;
use faer::sparse::Triplet;

/// Settings of the static solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticSettings {
    /// Contact stiffness per area standing in for exact (kinematic) contact, Pa/m
    /// (default: 1e14, about 700 times the lining's through-thickness stiffness per area,
    /// so the clamp force moves by well under 1e-3 between it and exact contact).
    pub kinematic_stiffness: f64,
    /// Largest initial gap of a slave node that may close, m (default: 1e-3).
    pub reach: f64,
    /// Most active-set iterations (default: 40).
    pub max_iterations: usize,
}

impl Default for StaticSettings {
    fn default() -> StaticSettings {
        StaticSettings { kinematic_stiffness: 1e14, reach: 1e-3, max_iterations: 40 }
    }
}

/// Why the stuck brake has no static solution.
#[derive(Debug, thiserror::Error)]
pub enum StaticError {
    #[error(transparent)]
    System(#[from] SystemError),
    #[error("the stuck brake has no static solution: {0}")]
    Singular(DiscreteError),
    #[error("building the stiffness matrix of the stuck brake: {0}")]
    Sparse(#[from] faer::sparse::CreationError),
    #[error("the contact set of the stuck brake did not settle in {iterations} iterations ({changed} slave nodes still change between pressing and open)")]
    NotSettled { iterations: usize, changed: usize },
}

/// What one contact pair carries in the static solution.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PairLoad {
    pub name: String,
    /// Slave nodes that press on the master, of all slave nodes.
    pub pressing_nodes: usize,
    pub slave_nodes: usize,
    /// Sum of the normal forces the master exerts on the slave, N (positive: pressing).
    pub normal_force_n: f64,
}

/// What one elastic layer carries in the static solution.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LayerLoad {
    pub name: String,
    /// The summed force the layer exerts on its slave side, N (global x, y, z).
    pub force_n: [f64; 3],
}

/// The static solution of the stuck brake.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StuckBrake {
    pub pairs: Vec<PairLoad>,
    pub layers: Vec<LayerLoad>,
}

/// One slave node of a pair that may press on the master.
struct Spring {
    pair: usize,
    slave: usize,
    master: Vec<(usize, f64)>,
    normal: Point,
    /// Initial gap, m.
    gap: f64,
    /// Stiffness, N/m (per-area stiffness times tributary area).
    k: f64,
    pressing: bool,
}

impl Spring {
    /// Relative displacement (slave minus master point) of the full displacement `u`.
    fn relative(&self, u: &[f64]) -> Point {
        let mut d = Point::new(u[3 * self.slave], u[3 * self.slave + 1], u[3 * self.slave + 2]);
        for &(m, w) in &self.master {
            d -= Point::new(u[3 * m], u[3 * m + 1], u[3 * m + 2]) * w;
        }
        d
    }
}

impl StuckBrake {
    /// Solves the stuck brake of `model` with the default settings; `disc` (the model
    /// discretised) names the place of a free rigid motion if there is one.
    pub fn solve(model: &Model, disc: &Discretised) -> Result<StuckBrake, StaticError> {
        StuckBrake::solve_with(model, disc, &StaticSettings::default())
    }

    /// [`StuckBrake::solve`] with the given settings.
    pub fn solve_with(model: &Model, disc: &Discretised, settings: &StaticSettings) -> Result<StuckBrake, StaticError> {
        let sys = System::build(model, Formulation::Condensed, ContactState::Open)?;
        let red = sys.reduced()?;
        let n = red.ndof;
        let asm = &model.assembly;
        // every slave node that projects onto its master and lies within reach
        let mut springs = Vec::new();
        for (pi, c) in model.contacts.iter().enumerate() {
            let ContactMaster::Surface(master) = &c.master else { continue };
            let per_area = c.penalty_stiffness.unwrap_or(settings.kinematic_stiffness);
            let areas = tributary_areas(asm, &c.slave);
            let mut nodes: Vec<usize> = areas.keys().copied().collect();
            nodes.sort_unstable();
            for s in nodes {
                let Some((w, pr)) = project_on_surface(asm, master, node_position(asm, s)) else { continue };
                if pr.gap > settings.reach {
                    continue;
                }
                springs.push(Spring {
                    pair: pi,
                    slave: s,
                    master: w,
                    normal: pr.normal,
                    gap: pr.gap,
                    k: per_area * areas[&s],
                    pressing: pr.gap <= 1e-9,
                });
            }
        }
        // where a reduced dof lives: a full dof that is that dof alone
        let mut owner = vec![usize::MAX; n];
        for (d, row) in sys.t_rows.iter().enumerate() {
            if let [(q, a)] = row.as_slice() {
                if *a == 1.0 && owner[*q] == usize::MAX {
                    owner[*q] = d;
                }
            }
        }
        // loads at the peak of their amplitudes
        let mut f_full = vec![0.0; sys.full.ndof];
        for p in &model.pressures {
            let peak = p.amplitude.value.iter().copied().fold(0.0f64, |a, v| if v.abs() > a.abs() { v } else { a });
            let unit = crate::discrete::loads::unit_pressure_forces(asm, &p.surface, sys.full.ndof);
            for (f, u) in f_full.iter_mut().zip(unit) {
                *f += u * p.magnitude * peak;
            }
        }
        let mut u = vec![0.0; sys.full.ndof];
        let mut settled = false;
        let mut changed = 0;
        for _ in 0..settings.max_iterations {
            // K plus the pressing springs (k over the relative displacement, stuck), in the
            // full dofs, then through T; the initial gaps load the pressing springs
            let mut k_full: Vec<Triplet<usize, usize, f64>> = Vec::new();
            let mut f = f_full.clone();
            for sp in springs.iter().filter(|s| s.pressing) {
                let ends: Vec<(usize, f64)> =
                    std::iter::once((sp.slave, 1.0)).chain(sp.master.iter().map(|&(m, w)| (m, -w))).collect();
                // k n n^T over the relative displacement (frictionless)
                let s3 = sp.normal * sp.normal.transpose() * sp.k;
                for &(a, wa) in &ends {
                    for i in 0..3 {
                        // -k g n on the slave, +k g n w on the master nodes
                        f[3 * a + i] -= wa * sp.k * sp.gap * sp.normal[i];
                        for &(b, wb) in &ends {
                            for j in 0..3 {
                                if s3[(i, j)] != 0.0 {
                                    k_full.push(Triplet::new(3 * a + i, 3 * b + j, wa * wb * s3[(i, j)]));
                                }
                            }
                        }
                    }
                }
            }
            let mut trips = red.k.clone();
            for e in &k_full {
                for &(p, a) in &sys.t_rows[e.row] {
                    for &(q, b) in &sys.t_rows[e.col] {
                        trips.push(Triplet::new(p, q, a * b * e.val));
                    }
                }
            }
            let k = Sparse::try_new_from_triplets(n, n, &trips)?;
            let locate = |i: usize| -> Option<Location> {
                owner.get(i).filter(|&&d| d != usize::MAX).map(|&d| disc.locate_full(d))
            };
            let llt = factor_llt(
                &k,
                "the stiffness of the stuck brake",
                "a part or reference point that no spring, tie or pressing contact holds (a free rigid motion)",
                locate,
            )
            .map_err(StaticError::Singular)?;
            let mut rhs = faer::Mat::<f64>::zeros(n, 1);
            for (d, &v) in f.iter().enumerate() {
                if v != 0.0 {
                    for &(q, a) in &sys.t_rows[d] {
                        rhs[(q, 0)] += a * v;
                    }
                }
            }
            llt.solve_in_place(rhs.as_mut());
            let q: Vec<f64> = (0..n).map(|i| rhs[(i, 0)]).collect();
            u = sys.expand(&q);
            // release the nodes that pull, close the ones that penetrate
            changed = 0;
            for sp in &mut springs {
                let g = sp.gap + sp.relative(&u).dot(&sp.normal);
                let pressing = g < 0.0 || (sp.pressing && g <= 0.0);
                if pressing != sp.pressing {
                    sp.pressing = pressing;
                    changed += 1;
                }
            }
            if changed == 0 {
                settled = true;
                break;
            }
        }
        if !settled {
            return Err(StaticError::NotSettled { iterations: settings.max_iterations, changed });
        }
        let mut pairs: Vec<PairLoad> = Vec::new();
        for c in &model.contacts {
            if !matches!(c.master, ContactMaster::Surface(_)) {
                continue;
            }
            pairs.push(PairLoad {
                name: c.name.clone(),
                pressing_nodes: 0,
                slave_nodes: tributary_areas(asm, &c.slave).len(),
                normal_force_n: 0.0,
            });
        }
        let index: Vec<Option<usize>> = {
            let mut k = 0;
            model
                .contacts
                .iter()
                .map(|c| {
                    matches!(c.master, ContactMaster::Surface(_)).then(|| {
                        k += 1;
                        k - 1
                    })
                })
                .collect()
        };
        for sp in springs.iter().filter(|s| s.pressing) {
            let Some(i) = index[sp.pair] else { continue };
            let d = sp.relative(&u);
            let fn_ = -sp.k * (sp.gap + d.dot(&sp.normal));
            pairs[i].pressing_nodes += 1;
            pairs[i].normal_force_n += fn_;
        }
        let mut layers = Vec::new();
        for l in &model.elastic_layers {
            let mut total = Point::zeros();
            for s in &l.springs {
                let mut rel = Point::new(u[3 * s.slave], u[3 * s.slave + 1], u[3 * s.slave + 2]);
                for &(m, w) in &s.master {
                    rel -= Point::new(u[3 * m], u[3 * m + 1], u[3 * m + 2]) * w;
                }
                total -= s.stiffness(l.normal_stiffness, l.tangential_stiffness) * rel;
            }
            layers.push(LayerLoad { name: l.name.clone(), force_n: [total.x, total.y, total.z] });
        }
        Ok(StuckBrake { pairs, layers })
    }

    /// The pair named `name`.
    pub fn pair(&self, name: &str) -> Option<&PairLoad> {
        self.pairs.iter().find(|p| p.name == name)
    }
}
