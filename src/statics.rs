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

use crate::discrete::{DiscreteError, Discretised};
use crate::model::{node_position, project_on_surface, tributary_areas, ContactMaster, LayerSpring, Model};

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
    #[error("the stuck brake has no static solution: {0}")]
    Singular(DiscreteError),
    #[error("building the stiffness matrix of the stuck brake: {0}")]
    Matrix(DiscreteError),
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

/// One slave node of a pair that may press on the master: the node and the master point
/// under it, with its initial gap and spring.
struct Spring {
    /// Index into [`StuckBrake::pairs`].
    pair: usize,
    at: LayerSpring,
    /// Initial gap, m.
    gap: f64,
    /// Stiffness, N/m (per-area stiffness times tributary area).
    k: f64,
    pressing: bool,
}

impl StuckBrake {
    /// Solves the stuck brake of `model` with the default settings on its discretised
    /// model `disc` (whose stiffness, loads and free dofs it uses; the driven dofs held).
    pub fn solve(model: &Model, disc: &Discretised) -> Result<StuckBrake, StaticError> {
        StuckBrake::solve_with(model, disc, &StaticSettings::default())
    }

    /// [`StuckBrake::solve`] with the given settings.
    pub fn solve_with(model: &Model, disc: &Discretised, settings: &StaticSettings) -> Result<StuckBrake, StaticError> {
        let asm = &model.assembly;
        // every slave node that projects onto its master and lies within reach
        let mut pairs = Vec::new();
        let mut springs = Vec::new();
        for c in &model.contacts {
            let ContactMaster::Surface(master) = &c.master else { continue };
            let per_area = c.penalty_stiffness.unwrap_or(settings.kinematic_stiffness);
            let areas = tributary_areas(asm, &c.slave);
            let mut nodes: Vec<usize> = areas.keys().copied().collect();
            nodes.sort_unstable();
            for &s in &nodes {
                let Some((w, pr)) = project_on_surface(asm, master, node_position(asm, s)) else { continue };
                if pr.gap > settings.reach {
                    continue;
                }
                springs.push(Spring {
                    pair: pairs.len(),
                    at: LayerSpring { slave: s, master: w, normal: pr.normal, area: areas[&s] },
                    gap: pr.gap,
                    k: per_area * areas[&s],
                    pressing: pr.gap <= 1e-9,
                });
            }
            pairs.push(PairLoad {
                name: c.name.clone(),
                pressing_nodes: 0,
                slave_nodes: nodes.len(),
                normal_force_n: 0.0,
            });
        }
        // K's entries and the loads at the peak of their amplitudes, reduced
        let n = disc.dofs();
        let sym = disc.k.symbolic();
        let (cp, ri, vals) = (sym.col_ptr(), sym.row_idx(), disc.k.val());
        let k_entries: Vec<(usize, usize, f64)> =
            (0..n).flat_map(|c| (cp[c]..cp[c + 1]).map(move |p| (ri[p], c, vals[p]))).collect();
        let mut load = vec![0.0; n];
        for l in &disc.loads {
            let peak = l.amplitude.value.iter().copied().fold(0.0f64, |a, v| if v.abs() > a.abs() { v } else { a });
            for (f, v) in load.iter_mut().zip(&l.force) {
                *f += peak * v;
            }
        }
        let t_rows = &disc.sys.t_rows;
        let mut u = vec![0.0; disc.sys.full.ndof];
        let mut settled = false;
        let mut changed = 0;
        for _ in 0..settings.max_iterations {
            // K plus the pressing springs, k n n^T over the relative displacement
            // (frictionless), through T; their initial gaps load them: -k g n on the
            // slave, +k g n w on the master nodes
            let mut full: Vec<faer::sparse::Triplet<usize, usize, f64>> = Vec::new();
            let mut f = load.clone();
            for sp in springs.iter().filter(|s| s.pressing) {
                sp.at.push_stiffness(&(sp.at.normal * sp.at.normal.transpose() * sp.k), &mut full);
                let ends = std::iter::once((sp.at.slave, 1.0)).chain(sp.at.master.iter().map(|&(m, w)| (m, -w)));
                for (a, wa) in ends {
                    for i in 0..3 {
                        for &(q, b) in &t_rows[3 * a + i] {
                            f[q] -= b * wa * sp.k * sp.gap * sp.at.normal[i];
                        }
                    }
                }
            }
            let mut entries = k_entries.clone();
            for e in &full {
                for &(p, a) in &t_rows[e.row] {
                    for &(q, b) in &t_rows[e.col] {
                        entries.push((p, q, a * b * e.val));
                    }
                }
            }
            let k = disc.free_block(entries).map_err(StaticError::Matrix)?;
            let llt = disc
                .factor_free(
                    &k,
                    "the stiffness of the stuck brake",
                    "a part or reference point that no spring, tie or pressing contact holds (a free rigid motion)",
                )
                .map_err(StaticError::Singular)?;
            let uf = disc.solve_free(&llt, &f);
            let mut q = vec![0.0; n];
            for (&d, v) in disc.free.iter().zip(uf) {
                q[d] = v;
            }
            u = disc.sys.expand(&q);
            // release the nodes that pull, close the ones that penetrate
            changed = 0;
            for sp in &mut springs {
                let g = sp.gap + sp.at.relative(&u).dot(&sp.at.normal);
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
        for sp in springs.iter().filter(|s| s.pressing) {
            pairs[sp.pair].pressing_nodes += 1;
            pairs[sp.pair].normal_force_n -= sp.k * (sp.gap + sp.at.relative(&u).dot(&sp.at.normal));
        }
        let layers = model
            .elastic_layers
            .iter()
            .map(|l| {
                let total = l.springs.iter().fold(crate::mesh::Point::zeros(), |t, s| {
                    t - s.stiffness(l.normal_stiffness, l.tangential_stiffness) * s.relative(&u)
                });
                LayerLoad { name: l.name.clone(), force_n: [total.x, total.y, total.z] }
            })
            .collect();
        Ok(StuckBrake { pairs, layers })
    }

    /// The pair named `name`.
    pub fn pair(&self, name: &str) -> Option<&PairLoad> {
        self.pairs.iter().find(|p| p.name == name)
    }
}
