//! Contact between two deformable surfaces in the explicit integrator: the pairing of
//! slave nodes with master faces (a bucket grid over the master's faces in its own,
//! possibly turning, frame, so that pads may slide any distance over a turning disc),
//! and the two enforcements.
//!
//! Kinematic (the paper's disc-lining pairs, Abaqus' kinematic contact): after the
//! predictor, every slave node whose end-of-step position would penetrate its master face
//! gets a contact impulse P on it and -N_j P on the face's nodes (shape weights N_j), with
//! the lumped masses m_s, m_j: the relative velocity changes by P w, w = 1/m_s +
//! sum N_j^2 / m_j. The impulses close every gap exactly at the end of the step and remove
//! the tangential relative velocity exactly while |P_t| <= mu_s P_n (stick); otherwise
//! |P_t| = mu(v) P_n against the sliding (slip). Nodes that share master nodes are solved
//! together by projected Gauss-Seidel sweeps until no impulse changes a relative velocity
//! by more than [`KINEMATIC_TOLERANCE`] (at most [`MAX_SWEEPS`] sweeps), so sticking is
//! exact to that tolerance, not a regularised creep. Slave nodes must be free nodes with a
//! diagonal mass; a master node that is tied, coupled, fixed or driven is held by its
//! constraint and takes no share of the impulse (its share's work is counted as the
//! constraint's, external work: exact for fixed and driven nodes, an approximation for
//! tied and coupled ones, which the energy balance then shows).
//!
//! Penalty: a normal spring of stiffness k A per slave node (k in Pa/m, A its tributary
//! area) and a tangential sticking spring of the same stiffness whose anchor slides when
//! its force would exceed mu_s times the normal force (then the force is mu(v) times the
//! normal force): sticking is elastic, never a drift.

use crate::case::FrictionLaw;
use crate::contact::geometry::{project, Projection};
use crate::contact::{NodeContact, State};
use crate::mesh::{Assembly, Point};
use crate::model::{Contact, SurfaceRef};
use std::collections::HashMap;

use super::placement::Placement;

/// A kinematic contact's Gauss-Seidel sweeps stop once no impulse changes a relative
/// velocity by more than this, m/s.
pub const KINEMATIC_TOLERANCE: f64 = 1e-10;
/// At most this many Gauss-Seidel sweeps per step.
pub const MAX_SWEEPS: usize = 200;

/// A node's three reduced dofs and its inverse lumped mass (0 when driven), 1/kg.
#[derive(Debug, Clone, Copy)]
pub struct NodeDofs {
    pub node: usize,
    pub cols: [usize; 3],
    pub inv_mass: f64,
}

impl NodeDofs {
    fn add(&self, v: &mut [f64], a: Point) {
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
}

/// One slave node of a surface pair.
pub struct SlaveNode {
    pub dofs: NodeDofs,
    /// Tributary area, m^2.
    pub area: f64,
    /// The master face it was last paired with.
    face: Option<usize>,
    /// Penalty: elastic tangential slip of the sticking spring, m.
    elastic_slip: Point,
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
    pub slaves: Vec<SlaveNode>,
    pub master_part: usize,
    /// Global nodes of each master face.
    faces: Vec<Vec<usize>>,
    /// Dofs of the master faces' nodes.
    master_dofs: HashMap<usize, NodeDofs>,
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

/// What a kinematic correction did to one slave node, for the energy account.
pub struct Impulse {
    pub slave: usize,
    /// The master face's nodes with their weights, and whether each took its share
    /// (false: held by a constraint, whose reaction then does the work).
    pub masters: Vec<(usize, f64, bool)>,
    /// Contact force on the slave (global), N.
    pub force: Point,
}

/// Tributary area of every node of a surface, by global node.
pub fn tributary_areas(asm: &Assembly, s: &SurfaceRef) -> HashMap<usize, f64> {
    let part = &asm.parts[s.part];
    let mut area_of: HashMap<usize, f64> = HashMap::new();
    for &f in &s.faces {
        let fnodes = part.elements[f.element].face_nodes(f.face);
        let a = part.face_area(f) / fnodes.len() as f64;
        for ln in fnodes {
            *area_of.entry(asm.node_offsets[s.part] + ln).or_insert(0.0) += a;
        }
    }
    area_of
}

/// Why a surface pair cannot be set up.
pub type PairError = String;

impl SurfacePair {
    /// Sets up a pair. `dofs(node)` gives a node's plain dofs and inverse mass, or why the
    /// node cannot take part (tied, coupled, fixed).
    pub fn new(
        asm: &Assembly,
        c: &Contact,
        master: &SurfaceRef,
        enforcement: Enforcement,
        dofs: &dyn Fn(usize) -> Result<NodeDofs, PairError>,
    ) -> Result<SurfacePair, PairError> {
        let areas = tributary_areas(asm, &c.slave);
        let mut keys: Vec<usize> = areas.keys().copied().collect();
        keys.sort_unstable();
        let mut slaves = Vec::new();
        for g in keys {
            let d = dofs(g).map_err(|e| format!("slave node {}: {e}", g - asm.node_offsets[c.slave.part] + 1))?;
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
            law: c.friction.clone(),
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
        }
    }

    /// Takes back a state from [`SurfacePair::state`] of the same pair.
    pub fn restore(&mut self, st: &PairState) -> Result<(), String> {
        if st.faces.len() != self.slaves.len()
            || st.elastic_slips.len() != self.slaves.len()
            || st.grid_positions.len() != self.grid_positions.len()
        {
            return Err(format!("contact {}: the checkpoint's pair has other nodes", self.name));
        }
        for ((sl, f), e) in self.slaves.iter_mut().zip(&st.faces).zip(&st.elastic_slips) {
            sl.face = *f;
            sl.elastic_slip = Point::new(e[0], e[1], e[2]);
        }
        self.grid.cells = st.grid_cells.iter().map(|(k, v)| ((k[0], k[1], k[2]), v.clone())).collect();
        self.grid_positions = st.grid_positions.iter().map(|p| Point::new(p[0], p[1], p[2])).collect();
        Ok(())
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
        let part = &asm.parts[c.slave.part];
        let off = asm.node_offsets[c.slave.part];
        let mut normals: HashMap<usize, Point> = HashMap::new();
        for &f in &c.slave.faces {
            let n = part.face_centre_normal(f).1 * part.face_area(f);
            for ln in part.elements[f.element].face_nodes(f.face) {
                *normals.entry(off + ln).or_insert_with(Point::zeros) += n;
            }
        }
        normals.values_mut().for_each(|n| *n = n.normalize());
        self.check_facing(pl, q, &normals)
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
            return Err("no slave node lies over the master surface (within half a master face): check the surfaces' names and the parts' positions".into());
        }
        if 2 * facing < paired {
            return Err(format!(
                "the surfaces do not face each other: of the {paired} slave nodes over the master, {facing} have outward normals against the master's (check which side of the parts the surfaces select)"
            ));
        }
        Ok(paired)
    }

    /// Velocity of the master face point of a pairing (global), m/s.
    fn master_velocity(&self, pl: &Placement, v: &[f64], face: usize, weights: &[f64]) -> Point {
        self.faces[face].iter().zip(weights).map(|(&g, &w)| pl.velocity(v, g) * w).sum()
    }

    /// Kinematic enforcement on the end-of-step velocities `v` (reduced, changed in
    /// place), given the placement `pl` of the predicted displacements `q_next`. Fills the
    /// states and returns the impulses as forces.
    /// The turning parts' shares of the impulses are booked in `pl` (see
    /// [`Placement::impulse_to_local`]) for the caller to apply.
    pub fn correct(
        &mut self,
        pl: &mut Placement,
        q_next: &[f64],
        v: &mut [f64],
        dt: f64,
        states: &mut [NodeContact],
    ) -> Vec<Impulse> {
        struct Active {
            k: usize,
            face: usize,
            weights: Vec<f64>,
            normal: Point,
            gap: f64,
            w: f64,
            vn0: f64,
            p: Point,
            state: State,
        }
        self.refresh_grid(pl, q_next);
        let pairings = self.pair_all(pl, q_next);
        let mut active = Vec::new();
        for (k, pairing) in pairings.into_iter().enumerate() {
            states[k] = NodeContact::default();
            let Some(pairing) = pairing else { continue };
            let pr = pairing.projection;
            if pr.gap >= 0.0 {
                continue;
            }
            let n = pl.to_global(self.faces[pairing.face][0], pr.normal);
            let s = self.slaves[k].dofs;
            let mut w = s.inv_mass;
            for (&g, &wt) in self.faces[pairing.face].iter().zip(&pr.weights) {
                w += wt * wt * self.master_dofs[&g].inv_mass;
            }
            if w <= 0.0 {
                continue;
            }
            let rel = pl.velocity(v, s.node) - self.master_velocity(pl, v, pairing.face, &pr.weights);
            active.push(Active {
                k,
                face: pairing.face,
                weights: pr.weights,
                normal: n,
                gap: pr.gap,
                w,
                vn0: rel.dot(&n),
                p: Point::zeros(),
                state: State::Separated,
            });
        }
        let mut sweeps = 0;
        let mut worst = 0.0;
        while sweeps < MAX_SWEEPS {
            sweeps += 1;
            worst = 0.0f64;
            for a in active.iter_mut() {
                let s = self.slaves[a.k].dofs;
                let n = a.normal;
                let rel = pl.velocity(v, s.node) - self.master_velocity(pl, v, a.face, &a.weights);
                let vn = rel.dot(&n);
                let pn = (a.p.dot(&n) + (-a.gap / dt - (vn - a.vn0)) / a.w).max(0.0);
                let rel_t = rel - n * vn;
                let pt_old = a.p - n * a.p.dot(&n);
                let trial = pt_old - rel_t / a.w;
                let (pt, state) = match &self.law {
                    _ if pn == 0.0 => (Point::zeros(), State::Separated),
                    None => (Point::zeros(), State::Slip),
                    Some(law) => {
                        let tn = trial.norm();
                        if tn <= law.static_mu() * pn {
                            (trial, State::Stick)
                        } else {
                            (trial * (law.mu(rel_t.norm()) * pn / tn), State::Slip)
                        }
                    }
                };
                let p_new = n * pn + pt;
                let dp = p_new - a.p;
                if dp != Point::zeros() {
                    let local = pl.impulse_to_local(s.node, dp);
                    s.add(v, local * s.inv_mass);
                    for (&g, &wt) in self.faces[a.face].iter().zip(&a.weights) {
                        let m = self.master_dofs[&g];
                        if m.inv_mass > 0.0 {
                            let local = pl.impulse_to_local(g, -dp * wt);
                            m.add(v, local * m.inv_mass);
                        }
                    }
                }
                worst = worst.max(dp.norm() * a.w);
                a.p = p_new;
                a.state = state;
            }
            if worst <= KINEMATIC_TOLERANCE {
                break;
            }
        }
        self.last_sweeps = sweeps;
        self.last_residual = worst;
        let mut out = Vec::with_capacity(active.len());
        for a in active {
            let s = self.slaves[a.k].dofs;
            let rel = pl.velocity(v, s.node) - self.master_velocity(pl, v, a.face, &a.weights);
            let rel_t = rel - a.normal * rel.dot(&a.normal);
            let pn = a.p.dot(&a.normal);
            states[a.k] = NodeContact {
                state: a.state,
                normal_force: pn / dt,
                friction_force: (a.p - a.normal * pn) / dt,
                slip_speed: if a.state == State::Slip { rel_t.norm() } else { 0.0 },
            };
            out.push(Impulse {
                slave: s.node,
                masters: self.faces[a.face]
                    .iter()
                    .zip(a.weights)
                    .map(|(&g, w)| (g, w, self.master_dofs[&g].inv_mass > 0.0))
                    .collect(),
                force: a.p / dt,
            });
        }
        out
    }

    /// Penalty forces of the current state `q` (velocities `v` at the last half step) as
    /// (full dof, force) pairs; updates the sticking springs, the states and the energy.
    /// The parts' shares of the forces (by spin frame) are added to `spread`.
    #[allow(clippy::too_many_arguments)]
    pub fn penalty_forces(
        &mut self,
        pl: &Placement,
        q: &[f64],
        v: &[f64],
        dt: f64,
        stiffness: f64,
        states: &mut [NodeContact],
        out: &mut Vec<(usize, f64)>,
        spread: &mut [Point],
    ) {
        self.energy = 0.0;
        self.refresh_grid(pl, q);
        let pairings = self.pair_all(pl, q);
        for (k, pairing) in pairings.into_iter().enumerate() {
            let Some(pairing) = pairing.filter(|p| p.projection.gap < 0.0) else {
                self.slaves[k].elastic_slip = Point::zeros();
                states[k] = NodeContact::default();
                continue;
            };
            let pr = pairing.projection;
            let s = self.slaves[k].dofs;
            let ka = stiffness * self.slaves[k].area;
            let fn_ = -ka * pr.gap;
            let n = pl.to_global(self.faces[pairing.face][0], pr.normal);
            let rel = pl.velocity(v, s.node) - self.master_velocity(pl, v, pairing.face, &pr.weights);
            let rel_t = rel - n * rel.dot(&n);
            let mut s_e = self.slaves[k].elastic_slip + rel_t * dt;
            s_e -= n * s_e.dot(&n);
            let mut ft = -s_e * ka;
            let mut state = State::Stick;
            match &self.law {
                Some(law) => {
                    if ft.norm() > law.static_mu() * fn_ {
                        let cap = law.mu(rel_t.norm()) * fn_;
                        ft *= cap / ft.norm();
                        s_e = -ft / ka;
                        state = State::Slip;
                    }
                }
                None => {
                    ft = Point::zeros();
                    s_e = Point::zeros();
                    state = State::Slip;
                }
            }
            self.slaves[k].elastic_slip = s_e;
            self.energy += 0.5 * ka * (pr.gap * pr.gap + s_e.norm_squared());
            let f = n * fn_ + ft;
            let fl = pl.force_to_local(s.node, f, spread);
            for i in 0..3 {
                out.push((3 * s.node + i, fl[i]));
            }
            for (&g, &w) in self.faces[pairing.face].iter().zip(&pr.weights) {
                let fm = pl.force_to_local(g, -f * w, spread);
                for i in 0..3 {
                    out.push((3 * g + i, fm[i]));
                }
            }
            states[k] = NodeContact {
                state,
                normal_force: fn_,
                friction_force: ft,
                slip_speed: if state == State::Slip { rel_t.norm() } else { 0.0 },
            };
        }
    }
}
