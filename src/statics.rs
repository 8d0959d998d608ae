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

use crate::contact::compliance::SparseVector;
use crate::discrete::{DiscreteError, Discretised};
use crate::mesh::Point;
use crate::modal::RIGID_THRESHOLD_HZ;
use crate::model::{node_position, project_on_surface, tributary_areas, ContactMaster, LayerSpring, Model};
use crate::reduced::Reduced;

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
    /// The angle every part with a spin axis (the disc) has turned from where it was
    /// meshed, rad (default: 0): the pads press on the material that has come under
    /// them, as at that moment of a run (the run's final disc angle checks the
    /// reduction's compliance over the band the pads sweep).
    pub spin_angle: f64,
}

impl Default for StaticSettings {
    fn default() -> StaticSettings {
        StaticSettings { kinematic_stiffness: 1e14, reach: 1e-3, max_iterations: 40, spin_angle: 0.0 }
    }
}

/// Why the stuck brake has no static solution.
#[derive(Debug, thiserror::Error)]
pub enum StaticError {
    #[error("the stuck brake has no static solution: {0}")]
    Singular(DiscreteError),
    #[error("building the stiffness matrix of the stuck brake: {0}")]
    Matrix(DiscreteError),
    #[error("the reduced stuck brake's contact system is singular: a rigid motion that no pressing contact holds")]
    ReducedSingular,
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
    /// Each pressing slave node (global node) with its normal force, N, and its
    /// tributary area, m^2 (not in `groan check --json`).
    #[serde(skip)]
    pub node_forces: Vec<(usize, f64, f64)>,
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
    /// The slave node, the master point under it and the master's normal there, in space
    /// (where the master has turned, its normal as turned).
    at: LayerSpring,
    /// The master's normal in the master's own frame (where its displacements are
    /// carried): `at.normal` turned back by the master's spin angle.
    master_normal: Point,
    /// Initial gap, m.
    gap: f64,
    /// Stiffness, N/m (per-area stiffness times tributary area).
    k: f64,
    pressing: bool,
}

impl Spring {
    /// The closing of the gap as a row over full nodal dofs: the slave's displacement
    /// along the normal less the master point's (in the master's frame, along its own
    /// normal), m per m.
    fn row(&self) -> Vec<(usize, f64)> {
        let mut row: Vec<(usize, f64)> = (0..3).map(|i| (3 * self.at.slave + i, self.at.normal[i])).collect();
        for &(m, w) in &self.at.master {
            row.extend((0..3).map(|i| (3 * m + i, -w * self.master_normal[i])));
        }
        row
    }

    /// The gap under the full displacement `u`, m (negative: penetrating).
    fn gap_at(&self, u: &[f64]) -> f64 {
        self.gap + self.row().iter().map(|&(d, c)| c * u[d]).sum::<f64>()
    }
}

impl StuckBrake {
    /// Solves the stuck brake of `model` with the default settings on its discretised
    /// model `disc` (whose stiffness, loads and free dofs it uses; the driven dofs held).
    pub fn solve(model: &Model, disc: &Discretised) -> Result<StuckBrake, StaticError> {
        StuckBrake::solve_with(model, disc, &StaticSettings::default())
    }

    /// [`StuckBrake::solve`] with the given settings.
    pub fn solve_with(model: &Model, disc: &Discretised, settings: &StaticSettings) -> Result<StuckBrake, StaticError> {
        let (pairs, mut springs) = candidate_springs(model, disc, settings);
        let n = disc.dofs();
        let k_entries: Vec<(usize, usize, f64)> = crate::fem::assembly::entries(&disc.k).collect();
        let load = peak_load(disc);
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
                let row = sp.row();
                for &(a, ca) in &row {
                    for &(b, cb) in &row {
                        full.push(faer::sparse::Triplet::new(a, b, sp.k * ca * cb));
                    }
                    for &(q, t) in &t_rows[a] {
                        f[q] -= t * ca * sp.k * sp.gap;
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
                let g = sp.gap_at(&u);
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
        let forces: Vec<f64> = springs.iter().map(|sp| -sp.k * sp.gap_at(&u)).collect();
        Ok(tally(model, pairs, &springs, &forces, &u))
    }

    /// [`StuckBrake::solve_with`] on the reduced model `red` of `disc` (its modes and
    /// residual flexibility, issue 18): the same springs, loads and active-set rule, with
    /// the displacement u = Phi_r a + F (f + G^T l), F the static flexibility of the
    /// elastic modes (1 / omega^2) and of the residual, Phi_r the rigid modes (the pads
    /// and caliper float with the contact open), whose amplitudes a the pressing springs'
    /// forces l must hold in equilibrium: a dense saddle-point system over the springs.
    pub fn solve_reduced(
        model: &Model,
        disc: &Discretised,
        red: &Reduced,
        settings: &StaticSettings,
    ) -> Result<StuckBrake, StaticError> {
        let (pairs, mut springs) = candidate_springs(model, disc, settings);
        let load = peak_load(disc);
        let t_rows = &disc.sys.t_rows;
        // each spring's normal relative displacement as a sparse row over reduced dofs
        let rows: Vec<SparseVector> = springs
            .iter()
            .map(|sp| {
                let mut row: std::collections::BTreeMap<usize, f64> = Default::default();
                for (a, ca) in sp.row() {
                    for &(q, b) in &t_rows[a] {
                        *row.entry(q).or_default() += ca * b;
                    }
                }
                row.into_iter().filter(|&(q, v)| v != 0.0 && disc.free_position[q] != usize::MAX).collect()
            })
            .collect();
        let load_sparse: SparseVector = load
            .iter()
            .enumerate()
            .filter(|&(q, &v)| v != 0.0 && disc.free_position[q] != usize::MAX)
            .map(|(q, &v)| (q, v))
            .collect();
        // F b for the springs' rows and the load: full reduced vectors
        let flexible = |batch: &[SparseVector]| -> Vec<Vec<f64>> {
            let mut cols = red.residual_batch(disc, batch);
            for (b, col) in batch.iter().zip(cols.iter_mut()) {
                for ((phi, &l), g) in red.shapes.iter().zip(&red.eigenvalues).zip(red.modal_force(disc, b)) {
                    if l.sqrt() / (2.0 * std::f64::consts::PI) >= RIGID_THRESHOLD_HZ {
                        for (i, &d) in disc.free.iter().enumerate() {
                            col[d] += g / l * phi[i];
                        }
                    }
                }
            }
            cols
        };
        let mut cols: Vec<Vec<f64>> = Vec::with_capacity(rows.len());
        for batch in rows.chunks(64) {
            cols.extend(flexible(batch));
        }
        let ff = flexible(std::slice::from_ref(&load_sparse)).pop().unwrap_or_default();
        let apply = |row: &SparseVector, x: &[f64]| row.iter().map(|&(q, c)| c * x[q]).sum::<f64>();
        let p = rows.len();
        let a = nalgebra::DMatrix::<f64>::from_fn(p, p, |i, j| {
            0.5 * (apply(&rows[i], &cols[j]) + apply(&rows[j], &cols[i]))
        });
        let gff: Vec<f64> = rows.iter().map(|r| apply(r, &ff)).collect();
        // the rigid modes: their weights on each row, and on the load
        let rigid: Vec<usize> = (0..red.modes())
            .filter(|&k| red.eigenvalues[k].max(0.0).sqrt() / (2.0 * std::f64::consts::PI) < RIGID_THRESHOLD_HZ)
            .collect();
        let at_free = |k: usize, row: &SparseVector| {
            row.iter().map(|&(q, c)| c * red.shapes[k][disc.free_position[q]]).sum::<f64>()
        };
        let b = nalgebra::DMatrix::<f64>::from_fn(rigid.len(), p, |r, j| at_free(rigid[r], &rows[j]));
        let bf: Vec<f64> = rigid.iter().map(|&k| at_free(k, &load_sparse)).collect();
        let mut forces = vec![0.0; p];
        let mut alpha = vec![0.0; rigid.len()];
        let mut settled = false;
        let mut changed = 0;
        for _ in 0..settings.max_iterations {
            let on: Vec<usize> = (0..p).filter(|&s| springs[s].pressing).collect();
            let (m, r) = (on.len(), rigid.len());
            let mut sys = nalgebra::DMatrix::<f64>::zeros(m + r, m + r);
            let mut rhs = nalgebra::DVector::<f64>::zeros(m + r);
            for (i, &si) in on.iter().enumerate() {
                for (j, &sj) in on.iter().enumerate() {
                    sys[(i, j)] = a[(si, sj)];
                }
                sys[(i, i)] += 1.0 / springs[si].k;
                for k in 0..r {
                    sys[(i, m + k)] = b[(k, si)];
                    sys[(m + k, i)] = b[(k, si)];
                }
                rhs[i] = -springs[si].gap - gff[si];
            }
            for k in 0..r {
                rhs[m + k] = -bf[k];
            }
            let x = sys.lu().solve(&rhs).ok_or(StaticError::ReducedSingular)?;
            forces.iter_mut().for_each(|f| *f = 0.0);
            for (i, &si) in on.iter().enumerate() {
                forces[si] = x[i];
            }
            alpha = (0..r).map(|k| x[m + k]).collect();
            changed = 0;
            for sp in 0..p {
                let g = springs[sp].gap
                    + gff[sp]
                    + (0..r).map(|k| b[(k, sp)] * alpha[k]).sum::<f64>()
                    + on.iter().map(|&t| a[(sp, t)] * forces[t]).sum::<f64>();
                let pressing = g < 0.0 || (springs[sp].pressing && g <= 0.0);
                if pressing != springs[sp].pressing {
                    springs[sp].pressing = pressing;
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
        // the displacement, for the elastic layers
        let mut q = ff;
        for (col, &f) in cols.iter().zip(&forces) {
            if f != 0.0 {
                q.iter_mut().zip(col).for_each(|(x, c)| *x += f * c);
            }
        }
        for (&k, &al) in rigid.iter().zip(&alpha) {
            for (i, &d) in disc.free.iter().enumerate() {
                q[d] += al * red.shapes[k][i];
            }
        }
        Ok(tally(model, pairs, &springs, &forces, &disc.sys.expand(&q)))
    }

    /// The pair named `name`.
    pub fn pair(&self, name: &str) -> Option<&PairLoad> {
        self.pairs.iter().find(|p| p.name == name)
    }
}

/// Every slave node that projects onto its master and lies within reach, as a spring
/// across the pair, and the pairs' (empty) loads.
fn candidate_springs(model: &Model, disc: &Discretised, settings: &StaticSettings) -> (Vec<PairLoad>, Vec<Spring>) {
    let asm = &model.assembly;

    // every slave node that projects onto its master and lies within reach: on a master
    // that has turned by the spin angle, the master point under the node is the one that
    // lay at the node turned back by that angle
    let mut pairs = Vec::new();
    let mut springs = Vec::new();
    for c in &model.contacts {
        let ContactMaster::Surface(master) = &c.master else { continue };
        let turn = disc.kinematics.spin_axis(master.part).map(|(centre, axis)| {
            (centre, nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), settings.spin_angle))
        });
        let per_area = c.penalty_stiffness.unwrap_or(settings.kinematic_stiffness);
        let areas = tributary_areas(asm, &c.slave);
        let mut nodes: Vec<usize> = areas.keys().copied().collect();
        nodes.sort_unstable();
        for &s in &nodes {
            let x = node_position(asm, s);
            let in_master = turn.map_or(x, |(c, r)| c + r.inverse() * (x - c));
            let Some((w, pr)) = project_on_surface(asm, master, in_master) else { continue };
            if pr.gap > settings.reach {
                continue;
            }
            let normal = turn.map_or(pr.normal, |(_, r)| r * pr.normal);
            springs.push(Spring {
                pair: pairs.len(),
                at: LayerSpring { slave: s, master: w, normal, area: areas[&s] },
                master_normal: pr.normal,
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
            node_forces: Vec::new(),
        });
    }
    (pairs, springs)
}

/// The loads at the peak of their amplitudes (reduced), N.
fn peak_load(disc: &Discretised) -> Vec<f64> {
    let mut load = vec![0.0; disc.dofs()];
    for l in &disc.loads {
        let peak = l.amplitude.value.iter().copied().fold(0.0f64, |a, v| if v.abs() > a.abs() { v } else { a });
        for (f, v) in load.iter_mut().zip(&l.force) {
            *f += peak * v;
        }
    }
    load
}

/// The pairs' and layers' loads from the springs' normal forces `forces` (N, pressing
/// positive) and the full displacement `u`.
fn tally(model: &Model, mut pairs: Vec<PairLoad>, springs: &[Spring], forces: &[f64], u: &[f64]) -> StuckBrake {
    for (sp, &f) in springs.iter().zip(forces).filter(|(sp, _)| sp.pressing) {
        let pair = &mut pairs[sp.pair];
        pair.pressing_nodes += 1;
        pair.normal_force_n += f;
        pair.node_forces.push((sp.at.slave, f, sp.at.area));
    }
    let layers = model
        .elastic_layers
        .iter()
        .map(|l| {
            let total = l.springs.iter().fold(crate::mesh::Point::zeros(), |t, s| {
                t - s.stiffness(l.normal_stiffness, l.tangential_stiffness) * s.relative(u)
            });
            LayerLoad { name: l.name.clone(), force_n: [total.x, total.y, total.z] }
        })
        .collect();
    StuckBrake { pairs, layers }
}
