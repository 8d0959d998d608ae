//! Contact between two deformable surfaces: the pairing of slave nodes with master faces
//! (a bucket grid over the master's faces in its own, possibly turning, frame, so that
//! pads may slide any distance over a turning disc), the pre-run checks, tributary areas,
//! and what a pair carries from step to step.
//!
//! Kinematic enforcement is in [`super::impulse`] (explicit) and
//! [`super::compliance`] (implicit), penalty enforcement in [`super::penalty`].

use super::friction::{FrictionLaw, StepLaw};
use crate::mesh::projection::{project, Projection};
use crate::mesh::{Assembly, Point};
use crate::model::{Contact, SurfaceRef};
use std::collections::HashMap;

use crate::kinematics::Placement;

/// A node's three reduced dofs and its inverse lumped mass (0 when driven), 1/kg.
#[derive(Debug, Clone, Copy)]
pub struct NodeDofs {
    pub node: usize,
    pub cols: [usize; 3],
    pub inv_mass: f64,
}

impl NodeDofs {
    pub(super) fn add(&self, v: &mut [f64], a: Point) {
        for i in 0..3 {
            v[self.cols[i]] += a[i];
        }
    }
}

/// Master faces bucketed by the undeformed centres (in the master's own frame).
struct FaceGrid {
    h: f64,
    cells: HashMap<(i64, i64, i64), Vec<usize>>,
}

impl FaceGrid {
    fn new(centres: &[Point], h: f64) -> FaceGrid {
        let mut cells: HashMap<(i64, i64, i64), Vec<usize>> = HashMap::new();
        for (i, c) in centres.iter().enumerate() {
            cells.entry(Self::key(h, *c)).or_default().push(i);
        }
        FaceGrid { h, cells }
    }
    fn key(h: f64, p: Point) -> (i64, i64, i64) {
        ((p.x / h).floor() as i64, (p.y / h).floor() as i64, (p.z / h).floor() as i64)
    }
    fn near(&self, p: Point) -> impl Iterator<Item = usize> + '_ {
        let (i, j, k) = Self::key(self.h, p);
        (-1..=1).flat_map(move |a| {
            (-1..=1).flat_map(move |b| {
                (-1..=1).flat_map(move |c| self.cells.get(&(i + a, j + b, k + c)).into_iter().flatten().copied())
            })
        })
    }
}

/// What a surface pair carries from step to step, for checkpoints: each slave node's
/// last master face and sticking-spring slip (m), and the face grid with the master
/// positions it was built from.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct PairState {
    pub faces: Vec<Option<usize>>,
    pub elastic_slips: Vec<[f64; 3]>,
    pub grid_cells: Vec<([i64; 3], Vec<usize>)>,
    pub grid_positions: Vec<[f64; 3]>,
    /// Each slave node's friction memory (its coefficient at the end of the step; empty in
    /// checkpoints written before the memory existed, whose cases had none).
    #[serde(default)]
    pub memory: Vec<f64>,
}

/// One slave node of a surface pair.
pub struct SlaveNode {
    pub dofs: NodeDofs,
    /// Tributary area, m^2.
    pub area: f64,
    /// The master face it was last paired with.
    pub(super) face: Option<usize>,
    /// Penalty: elastic tangential slip of the sticking spring, m.
    pub(super) elastic_slip: Point,
}

/// How close a slave node must lie to its master to count as touching it at the
/// undeformed placement, m: the stuck ties of `groan modes` and of the reduction's checks,
/// and the penalty ties of `tie_touching`, take it.
pub const TOUCHING: f64 = 1e-6;

/// The displacement of slave node `slave` less that of its master point on the face of
/// global nodes `face` (shape-function `weights`), along x, y and z, as sparse rows over
/// the reduced dofs of `sys` (through its constraint map).
pub fn master_point_rows(
    sys: &crate::fem::system::System,
    slave: usize,
    face: &[usize],
    weights: &[f64],
) -> [Vec<(usize, f64)>; 3] {
    std::array::from_fn(|i| {
        let mut row: std::collections::BTreeMap<usize, f64> = Default::default();
        for &(d, a) in &sys.t_rows[3 * slave + i] {
            *row.entry(d).or_default() += a;
        }
        for (&mn, &w) in face.iter().zip(weights) {
            for &(d, a) in &sys.t_rows[3 * mn + i] {
                *row.entry(d).or_default() -= w * a;
            }
        }
        row.into_iter().filter(|&(_, v)| v != 0.0).collect()
    })
}

/// The pairing of a slave node with a point of a master face.
pub struct Pairing {
    pub face: usize,
    pub projection: Projection,
}

/// How a surface pair is enforced.
pub enum Enforcement {
    Kinematic,
    /// Penalty stiffness per area, Pa/m.
    Penalty(f64),
}

/// A contact pair between a slave surface's nodes and a deformable master surface.
pub struct SurfacePair {
    pub name: String,
    pub enforcement: Enforcement,
    pub law: Option<FrictionLaw>,
    /// The friction memory tau, s (0: the law acts instantaneously; see [`StepLaw`]).
    pub friction_memory: f64,
    /// Each slave node's friction coefficient at the end of the last step (the memory's
    /// state; mu_s at the start).
    pub memory: Vec<f64>,
    pub slaves: Vec<SlaveNode>,
    pub master_part: usize,
    /// Global nodes of each master face.
    pub(super) faces: Vec<Vec<usize>>,
    /// Dofs of the master faces' nodes.
    pub(super) master_dofs: HashMap<usize, NodeDofs>,
    grid: FaceGrid,
    /// The master nodes and their positions (in the master's frame) when the grid was
    /// built: it is rebuilt once any has moved a quarter of a face from there.
    grid_nodes: Vec<usize>,
    grid_positions: Vec<Point>,
    /// Largest distance from a face at which a node is still paired with it, m.
    capture: f64,
    /// Penalty: energy held by the springs now, J.
    pub energy: f64,
    /// Kinematic: Gauss-Seidel sweeps of the last step and their worst last change, m/s.
    pub last_sweeps: usize,
    pub last_residual: f64,
}

/// Why a node cannot take part in contact by impulses on lumped masses.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NodeError {
    #[error("it is tied, coupled or fixed; kinematic contact needs free nodes")]
    Constrained,
    #[error("its mass is coupled to other dofs (a tie or coupling uses it as a master); kinematic contact needs a diagonal mass")]
    CoupledMass,
    #[error("it has no mass")]
    NoMass,
}

/// Why a surface pair cannot be set up, checked or restored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PairError {
    /// A slave node (1-based in its part) that cannot take part.
    #[error("slave node {node}: {why}")]
    SlaveNode { node: usize, why: NodeError },
    #[error("no slave node lies over the master surface (within half a master face): check the surfaces' names and the parts' positions")]
    NotOver,
    #[error("the surfaces do not face each other: of the {paired} slave nodes over the master, {facing} have outward normals against the master's (check which side of the parts the surfaces select)")]
    NotFacing { paired: usize, facing: usize },
    #[error("the checkpoint's pair has other nodes")]
    OtherNodes,
    #[error("tie_touching ties nodes by linear springs, which a part turning through large angles (a spin frame) cannot carry: tie only pairs between parts that do not spin")]
    TieSpinning,
}

impl SurfacePair {
    /// Moves every slave node's memory to the end of a step `dt` (s) that left them in
    /// `states` (in the slaves' order).
    pub fn remember_all(&mut self, dt: f64, states: &[super::NodeContact]) {
        for (k, state) in states.iter().enumerate() {
            self.remember(k, dt, state);
        }
    }

    /// Slave node `k`'s friction law over a step `dt` (s), from its memory.
    pub fn step_law(&self, k: usize, dt: f64) -> Option<StepLaw> {
        self.law.map(|law| StepLaw::over_step(law, self.friction_memory, dt, self.memory[k]))
    }

    /// Moves slave node `k`'s memory to the end of a step `dt` (s) that left it in `state`
    /// (a sliding node at its sliding speed, a stuck or separated one at rest).
    /// Without a memory there is nothing to keep.
    fn remember(&mut self, k: usize, dt: f64, state: &super::NodeContact) {
        if self.friction_memory <= 0.0 {
            return;
        }
        if let Some(law) = self.step_law(k, dt) {
            self.memory[k] = match state.state {
                super::State::Slip => law.mu(state.slip_speed),
                super::State::Stick | super::State::Separated => law.static_mu(),
            };
        }
    }

    /// Sets up a pair. `dofs(node)` gives a node's plain dofs and inverse mass, or why the
    /// node cannot take part (tied, coupled, fixed).
    pub fn new(
        asm: &Assembly,
        c: &Contact,
        master: &SurfaceRef,
        enforcement: Enforcement,
        dofs: &dyn Fn(usize) -> Result<NodeDofs, NodeError>,
    ) -> Result<SurfacePair, PairError> {
        let areas = crate::model::tributary_areas(asm, &c.slave);
        let mut keys: Vec<usize> = areas.keys().copied().collect();
        keys.sort_unstable();
        let mut slaves = Vec::new();
        for g in keys {
            let d =
                dofs(g).map_err(|why| PairError::SlaveNode { node: g - asm.node_offsets[c.slave.part] + 1, why })?;
            slaves.push(SlaveNode { dofs: d, area: areas[&g], face: None, elastic_slip: Point::zeros() });
        }
        let mpart = &asm.parts[master.part];
        let off = asm.node_offsets[master.part];
        let faces: Vec<Vec<usize>> = master
            .faces
            .iter()
            .map(|f| mpart.elements[f.element].face_nodes(f.face).into_iter().map(|n| n + off).collect())
            .collect();
        let mut master_dofs = HashMap::new();
        for f in &faces {
            for &g in f {
                if let std::collections::hash_map::Entry::Vacant(e) = master_dofs.entry(g) {
                    // a tied, coupled or fixed master node is held by its constraint: it
                    // takes no share of the impulse
                    let d = dofs(g).unwrap_or(NodeDofs { node: g, cols: [usize::MAX; 3], inv_mass: 0.0 });
                    e.insert(d);
                }
            }
        }
        let centres: Vec<Point> = master.faces.iter().map(|&f| mpart.face_centre_normal(f).0).collect();
        let mut grid_nodes: Vec<usize> = master_dofs.keys().copied().collect();
        grid_nodes.sort_unstable();
        let grid_positions = grid_nodes.iter().map(|&g| mpart.nodes[g - off]).collect();
        let h = faces
            .iter()
            .map(|f| {
                let x: Vec<Point> = f.iter().map(|&g| mpart.nodes[g - off]).collect();
                x.iter().flat_map(|a| x.iter().map(move |b| (a - b).norm())).fold(0.0, f64::max)
            })
            .fold(0.0, f64::max)
            .max(1e-12);
        Ok(SurfacePair {
            name: c.name.clone(),
            enforcement,
            law: c.friction.as_ref().map(FrictionLaw::from),
            friction_memory: c.friction_memory,
            memory: vec![c.friction.as_ref().map_or(0.0, |l| FrictionLaw::from(l).static_mu()); slaves.len()],
            slaves,
            master_part: master.part,
            faces,
            master_dofs,
            grid: FaceGrid::new(&centres, h),
            grid_nodes,
            grid_positions,
            capture: 0.5 * h,
            energy: 0.0,
            last_sweeps: 0,
            last_residual: 0.0,
        })
    }

    /// The state it carries between steps.
    pub fn state(&self) -> PairState {
        let mut grid_cells: Vec<([i64; 3], Vec<usize>)> =
            self.grid.cells.iter().map(|(k, v)| ([k.0, k.1, k.2], v.clone())).collect();
        grid_cells.sort_by_key(|c| c.0);
        PairState {
            faces: self.slaves.iter().map(|s| s.face).collect(),
            elastic_slips: self.slaves.iter().map(|s| [s.elastic_slip.x, s.elastic_slip.y, s.elastic_slip.z]).collect(),
            grid_cells,
            grid_positions: self.grid_positions.iter().map(|p| [p.x, p.y, p.z]).collect(),
            memory: self.memory.clone(),
        }
    }

    /// Takes back a state from [`SurfacePair::state`] of the same pair.
    pub fn restore(&mut self, st: &PairState) -> Result<(), PairError> {
        if st.faces.len() != self.slaves.len()
            || st.elastic_slips.len() != self.slaves.len()
            || st.grid_positions.len() != self.grid_positions.len()
            || !(st.memory.is_empty() || st.memory.len() == self.slaves.len())
        {
            return Err(PairError::OtherNodes);
        }
        for ((sl, f), e) in self.slaves.iter_mut().zip(&st.faces).zip(&st.elastic_slips) {
            sl.face = *f;
            sl.elastic_slip = Point::new(e[0], e[1], e[2]);
        }
        self.grid.cells = st.grid_cells.iter().map(|(k, v)| ((k[0], k[1], k[2]), v.clone())).collect();
        self.grid_positions = st.grid_positions.iter().map(|p| Point::new(p[0], p[1], p[2])).collect();
        if !st.memory.is_empty() {
            self.memory.clone_from(&st.memory);
        }
        Ok(())
    }

    /// Keeps the slave nodes whose `keep` is true (in the slaves' order), leaving the
    /// others out of the pair (tied: [`super::tie`]).
    pub fn keep_slaves(&mut self, keep: &[bool]) {
        let mut it = keep.iter();
        self.slaves.retain(|_| *it.next().unwrap_or(&true));
        let mut it = keep.iter();
        self.memory.retain(|_| *it.next().unwrap_or(&true));
    }

    /// The global nodes of the slave surface, in the order of the states.
    pub fn slave_nodes(&self) -> Vec<usize> {
        self.slaves.iter().map(|s| s.dofs.node).collect()
    }

    /// The global nodes of the master surface, sorted.
    pub fn master_nodes(&self) -> &[usize] {
        &self.grid_nodes
    }

    /// The global nodes of master face `face`.
    pub fn face_nodes(&self, face: usize) -> &[usize] {
        &self.faces[face]
    }

    /// Rebuilds the face grid from the master's present positions if any master node
    /// has moved more than a quarter of a face since it was built.
    pub fn refresh_grid(&mut self, pl: &Placement, q: &[f64]) {
        let now: Vec<Point> = self.grid_nodes.iter().map(|&g| pl.material_position(q, g)).collect();
        let drift = now.iter().zip(&self.grid_positions).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
        if drift <= 0.25 * self.grid.h {
            return;
        }
        let index: HashMap<usize, usize> = self.grid_nodes.iter().enumerate().map(|(i, &g)| (g, i)).collect();
        let centres: Vec<Point> =
            self.faces.iter().map(|f| f.iter().map(|g| now[index[g]]).sum::<Point>() / f.len() as f64).collect();
        self.grid = FaceGrid::new(&centres, self.grid.h);
        self.grid_positions = now;
    }

    /// Pairs slave node `k` with the closest master face it projects into, for the
    /// displacements `q` of placement `pl`; tries the last face first.
    pub fn pair(&mut self, pl: &Placement, q: &[f64], k: usize) -> Option<Pairing> {
        let best = self.find(pl, q, &self.slaves[k]);
        self.slaves[k].face = best.as_ref().map(|b| b.face);
        best
    }

    /// [`SurfacePair::pair`] for every slave node, the searches shared out over the cores
    /// (each node's search is independent; the result does not depend on the threads).
    pub fn pair_all(&mut self, pl: &Placement, q: &[f64]) -> Vec<Option<Pairing>> {
        let threads = if self.slaves.len() < 64 { 1 } else { crate::fem::assembly::threads() };
        let chunk = self.slaves.len().div_ceil(threads.max(1)).max(1);
        let this = &*self;
        let found: Vec<Option<Pairing>> = std::thread::scope(|s| {
            let handles: Vec<_> = this
                .slaves
                .chunks(chunk)
                .skip(1)
                .map(|c| s.spawn(move || c.iter().map(|sl| this.find(pl, q, sl)).collect::<Vec<_>>()))
                .collect();
            let mut out: Vec<Option<Pairing>> =
                this.slaves.chunks(chunk).next().unwrap_or(&[]).iter().map(|sl| this.find(pl, q, sl)).collect();
            for h in handles {
                out.extend(h.join().expect("a contact search thread panicked"));
            }
            out
        });
        for (sl, p) in self.slaves.iter_mut().zip(&found) {
            sl.face = p.as_ref().map(|p| p.face);
        }
        found
    }

    /// The closest master face slave node `sl` projects into (its last face first).
    fn find(&self, pl: &Placement, q: &[f64], sl: &SlaveNode) -> Option<Pairing> {
        let xs = pl.into_part_frame(self.master_part, pl.position(q, sl.dofs.node));
        let face_x = |f: usize| -> Vec<Point> { self.faces[f].iter().map(|&g| pl.material_position(q, g)).collect() };
        if let Some(f) = sl.face {
            let pr = project(&face_x(f), xs);
            if pr.inside && pr.distance < self.capture {
                return Some(Pairing { face: f, projection: pr });
            }
        }
        let mut best: Option<Pairing> = None;
        for f in self.grid.near(xs) {
            let pr = project(&face_x(f), xs);
            if pr.inside
                && pr.distance < self.capture
                && best.as_ref().is_none_or(|b| pr.distance < b.projection.distance)
            {
                best = Some(Pairing { face: f, projection: pr });
            }
        }
        best
    }

    /// The pre-run check of contact `c`, set up as this pair: its slave surface lies over
    /// the master and the two face each other.
    pub fn check(&mut self, asm: &Assembly, c: &Contact, pl: &Placement, q: &[f64]) -> Result<usize, PairError> {
        self.check_facing(pl, q, &c.slave_normals(asm))
    }

    /// The pre-run check: the slave lies over the master and faces it. `normals` gives
    /// the outward normal of every slave node (by global node). Returns how many slave
    /// nodes pair with a master face.
    pub fn check_facing(
        &mut self,
        pl: &Placement,
        q: &[f64],
        normals: &HashMap<usize, Point>,
    ) -> Result<usize, PairError> {
        self.refresh_grid(pl, q);
        let (mut paired, mut facing) = (0, 0);
        for k in 0..self.slaves.len() {
            if let Some(p) = self.pair(pl, q, k) {
                paired += 1;
                let n = pl.to_global(self.faces[p.face][0], p.projection.normal);
                if normals.get(&self.slaves[k].dofs.node).is_some_and(|s| s.dot(&n) < -0.5) {
                    facing += 1;
                }
            }
        }
        if paired == 0 {
            return Err(PairError::NotOver);
        }
        if 2 * facing < paired {
            return Err(PairError::NotFacing { paired, facing });
        }
        Ok(paired)
    }

    /// Velocity of the master face point of a pairing (global), m/s.
    pub(super) fn master_velocity(&self, pl: &Placement, v: &[f64], face: usize, weights: &[f64]) -> Point {
        self.faces[face].iter().zip(weights).map(|(&g, &w)| pl.velocity(v, g) * w).sum()
    }
}
