//! The time series of a run: the paper's quantities (Figures 13-23) and the forces an
//! engineer asks for, computed from the solver's state at every step, anti-alias filtered
//! ([`crate::signal::filter`]) and sampled at the output rate. Columns are named `name [unit]`.
//!
//! Conventions: the disc axis is its spin axis (+z for the brake corner); tangential
//! quantities are positive in the sense of a turn about +z at the point (e x r). A lining
//! is the slave of a contact pair whose master part has a spin axis: its tangential
//! velocity and displacement are the means over its friction-face nodes at their own
//! radii; the disc's is its turning rate times the lining's mean radius (the effective
//! friction radius). The friction ratio of a lining is |sum f_t| / sum f_n, its contact
//! area ratio the tributary area of the nodes in contact over the whole face's. The brake
//! torque is sum (r x f_t) . e over the linings' nodes (the friction the disc puts on the
//! linings; the disc gets its opposite). The clamp force of a lining is its sum f_n.
//! Every output probe (`[output.probes]`: the accelerometer, the five lining nodes, the
//! bushing centres) gets its displacement and acceleration in x, y, z; every reference
//! point with a free rz its angle and speed; every spring-damper (SD1-SD3: the tire,
//! driveline and suspension, SD3 the torque at S) its torque or force k (q_a - q_b) +
//! c (q_a' - q_b'), a and b its two ends in the case's order. A probe on a lining's
//! friction face (the five lining nodes) also gets that node's friction ratio
//! |f_t| / f_n, its mobilised friction coefficient (0 while it is not pressed).

use crate::contact::tie::TieCheck;
use crate::contact::State;
use crate::discrete::Discretised;
use crate::dynamics::state;
use crate::mesh::Point;
use crate::model::{ContactMaster, Model, PointRef};
use crate::signal::filter::Butterworth2;

/// The series' energy columns (J), in their order (the energy balance error follows them).
pub const ENERGY_COLUMNS: [&str; 6] = [
    "external work",
    "kinetic energy",
    "strain energy",
    "viscous dissipation",
    "friction dissipation",
    "numerical dissipation",
];

/// One column: its name and unit.
#[derive(Debug, Clone)]
pub struct Column {
    pub name: String,
    pub unit: &'static str,
}

impl Column {
    /// The header cell, `name [unit]`.
    pub fn header(&self) -> String {
        format!("{} [{}]", self.name, self.unit)
    }
}

struct Lining {
    contact: usize,
    nodes: Vec<usize>,
    areas: Vec<f64>,
    centre: Point,
    axis: Point,
    disc_part: usize,
    mean_radius: f64,
}

/// What the recorder carries from step to step, for checkpoints.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct RecorderState {
    pub filters: Vec<Butterworth2>,
    pub raw_max: Vec<f64>,
    pub next: f64,
    pub last_probe_velocity: Option<(f64, Vec<[f64; 3]>)>,
    /// The last step's time (s) and filtered values, to interpolate rows between steps.
    #[serde(default)]
    pub last_filtered: Option<(f64, Vec<f64>)>,
    /// Whether the tied penalty nodes held so far.
    #[serde(default)]
    pub ties: TieCheck,
}

/// Computes, filters and samples the series.
pub struct SeriesRecorder {
    columns: Vec<Column>,
    filters: Vec<Butterworth2>,
    /// Each column's largest unfiltered value over the steps so far.
    raw_max: Vec<f64>,
    interval: f64,
    next: f64,
    /// The last step's time (s) and filtered values.
    last_filtered: Option<(f64, Vec<f64>)>,
    linings: Vec<Lining>,
    /// Other contact pairs (not on a turning master): index.
    others: Vec<usize>,
    probes: Vec<(String, PointRef)>,
    /// Reference points with a free rz: name and full dof.
    rotations: Vec<(String, usize)>,
    /// Spring-dampers: the full dofs of their two ends, stiffness and damping.
    spring_dampers: Vec<([Option<usize>; 2], f64, f64)>,
    /// Probes on a lining's friction face: the lining and the node's place among its
    /// nodes.
    probe_nodes: Vec<(usize, usize)>,
    last_probe_velocity: Option<(f64, Vec<Point>)>,
    /// Whether the tied penalty nodes held, every step so far.
    ties: TieCheck,
}

/// A checkpoint's series whose columns are not this run's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the checkpoint's series has {found} columns, this run's {here}: it was written by another version of groan or for another case")]
pub struct OtherColumns {
    pub found: usize,
    pub here: usize,
}

impl SeriesRecorder {
    /// The series of `model` discretised as `disc` and integrated at step `dt` (s),
    /// sampled every 1 / output rate.
    pub fn new(model: &Model, disc: &Discretised, dt: f64) -> SeriesRecorder {
        let mut columns = vec![Column { name: "time".into(), unit: "s" }];
        let col = |columns: &mut Vec<Column>, name: String, unit: &'static str| columns.push(Column { name, unit });
        let mut linings = Vec::new();
        let mut others = Vec::new();
        for (k, c) in model.contacts.iter().enumerate() {
            let spin = match &c.master {
                ContactMaster::Surface(s) => disc.kinematics.spin_axis(s.part).map(|a| (s.part, a)),
                ContactMaster::RigidPlane { .. } => None,
            };
            let Some((disc_part, (centre, axis))) = spin else {
                others.push(k);
                continue;
            };
            let nodes = disc.contact_nodes(k);
            let areas = disc.contact_areas(k);
            let radius = |n: usize| {
                let r = crate::model::node_position(&model.assembly, n) - centre;
                (r - axis * r.dot(&axis)).norm()
            };
            let total: f64 = areas.iter().sum();
            let mean_radius = nodes.iter().zip(&areas).map(|(&n, &a)| radius(n) * a).sum::<f64>() / total.max(1e-300);
            linings.push(Lining { contact: k, nodes, areas, centre, axis, disc_part, mean_radius });
        }
        for l in &linings {
            let name = &model.contacts[l.contact].name;
            col(&mut columns, format!("{name} disc tangential velocity"), "m/s");
            col(&mut columns, format!("{name} lining tangential velocity"), "m/s");
            col(&mut columns, format!("{name} lining tangential displacement"), "m");
            col(&mut columns, format!("{name} clamp force"), "N");
            col(&mut columns, format!("{name} friction ratio"), "1");
            col(&mut columns, format!("{name} contact area ratio"), "1");
            col(&mut columns, format!("{name} sticking fraction"), "1");
            col(&mut columns, format!("{name} brake torque"), "N m");
        }
        if !linings.is_empty() {
            col(&mut columns, "brake torque".into(), "N m");
        }
        for &k in &others {
            let name = &model.contacts[k].name;
            col(&mut columns, format!("{name} normal force"), "N");
            col(&mut columns, format!("{name} friction force"), "N");
        }
        for name in ENERGY_COLUMNS.iter().chain(&["energy balance error"]) {
            col(&mut columns, (*name).into(), "J");
        }
        for (name, _) in &model.probes {
            for d in ["x", "y", "z"] {
                col(&mut columns, format!("{name} displacement {d}"), "m");
            }
        }
        for (name, _) in &model.probes {
            for d in ["x", "y", "z"] {
                col(&mut columns, format!("{name} acceleration {d}"), "m/s^2");
            }
        }
        let mut rotations = Vec::new();
        for (r, rp) in model.reference_points.iter().enumerate() {
            if rp.free[5] {
                rotations.push((rp.name.clone(), disc.sys.rp_offset + 6 * r + 5));
                col(&mut columns, format!("{} angle", rp.name), "rad");
                col(&mut columns, format!("{} speed", rp.name), "rad/s");
            }
        }
        let mut spring_dampers = Vec::new();
        for sd in &model.spring_dampers {
            let dof = |p: PointRef| match p {
                PointRef::Reference(r) => Some(disc.sys.rp_offset + 6 * r + sd.dof.index()),
                PointRef::Node(n) if !sd.dof.is_rotation() => Some(3 * n + sd.dof.index()),
                PointRef::Node(_) => None,
            };
            spring_dampers.push(([dof(sd.between[0]), dof(sd.between[1])], sd.stiffness, sd.damping));
            let unit = if sd.dof.is_rotation() { "N m" } else { "N" };
            col(&mut columns, format!("{} {}", sd.name, if sd.dof.is_rotation() { "torque" } else { "force" }), unit);
        }
        let mut probe_nodes = Vec::new();
        for (name, p) in &model.probes {
            if let PointRef::Node(n) = *p {
                let on =
                    linings.iter().enumerate().find_map(|(i, l)| l.nodes.iter().position(|&m| m == n).map(|j| (i, j)));
                if let Some(at) = on {
                    probe_nodes.push(at);
                    col(&mut columns, format!("{name} friction ratio"), "1");
                }
            }
        }
        let rate = model.output.history_rate;
        let filters = (1..columns.len()).map(|_| Butterworth2::new(0.4 * rate, dt)).collect();
        SeriesRecorder {
            raw_max: vec![f64::NEG_INFINITY; columns.len() - 1],
            columns,
            filters,
            interval: 1.0 / rate,
            // the first sample one interval in, so that every row lies on the output grid
            next: 1.0 / rate,
            last_filtered: None,
            linings,
            others,
            probes: model.probes.clone(),
            rotations,
            spring_dampers,
            probe_nodes,
            last_probe_velocity: None,
            ties: TieCheck::default(),
        }
    }

    /// The full dofs the series read of every step's state (for an integrator that
    /// forms its vectors only where they are read).
    pub fn observed_dofs(&self, disc: &Discretised) -> Vec<usize> {
        let node = |n: usize| 3 * n..3 * n + 3;
        let mut out: Vec<usize> = self.linings.iter().flat_map(|l| l.nodes.iter().flat_map(|&n| node(n))).collect();
        for (_, p) in &self.probes {
            match *p {
                PointRef::Node(n) => out.extend(node(n)),
                PointRef::Reference(r) => {
                    let d = disc.sys.rp_offset + 6 * r;
                    out.extend(d..d + 3)
                }
            }
        }
        out.extend(self.rotations.iter().map(|r| r.1));
        out.extend(self.spring_dampers.iter().flat_map(|s| s.0.iter().flatten().copied()));
        out.extend(disc.ties.iter().flat_map(|t| t.full_dofs.iter().copied()));
        out
    }

    /// Whether the tied penalty nodes held over the steps so far.
    pub fn ties(&self) -> &TieCheck {
        &self.ties
    }

    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// The largest unfiltered value of each column (time's place included, as -inf) over
    /// every step so far: a maximum the output filter would round off or overshoot.
    pub fn raw_maxima(&self) -> Vec<f64> {
        std::iter::once(f64::NEG_INFINITY).chain(self.raw_max.iter().copied()).collect()
    }

    /// The state to write in a checkpoint.
    pub fn state(&self) -> RecorderState {
        RecorderState {
            filters: self.filters.clone(),
            raw_max: self.raw_max.clone(),
            next: self.next,
            last_probe_velocity: self
                .last_probe_velocity
                .as_ref()
                .map(|(t, v)| (*t, v.iter().map(|p| [p.x, p.y, p.z]).collect())),
            last_filtered: self.last_filtered.clone(),
            ties: self.ties.clone(),
        }
    }

    /// Continues from a checkpoint's state of a recorder of the same case.
    pub fn restore(&mut self, st: &RecorderState) -> Result<(), OtherColumns> {
        if st.filters.len() != self.filters.len() || st.raw_max.len() != self.raw_max.len() {
            return Err(OtherColumns { found: st.filters.len() + 1, here: self.filters.len() + 1 });
        }
        self.filters = st.filters.clone();
        self.raw_max = st.raw_max.clone();
        self.next = st.next;
        self.last_filtered = st.last_filtered.clone();
        self.ties = st.ties.clone();
        self.last_probe_velocity = st
            .last_probe_velocity
            .as_ref()
            .map(|(t, v)| (*t, v.iter().map(|p| Point::new(p[0], p[1], p[2])).collect()));
        Ok(())
    }

    /// For every lining: its contact pair's index and its nodes' places in the disc's
    /// plane, mm (x and y for a disc turning about z; otherwise two directions across the
    /// axis).
    pub fn lining_maps(&self, model: &Model) -> Vec<(usize, Vec<[f32; 2]>)> {
        self.linings
            .iter()
            .map(|l| {
                let probe = if l.axis.x.abs() < 0.9 { Point::x() } else { Point::y() };
                let e1 = (probe - l.axis * probe.dot(&l.axis)).normalize();
                let e2 = l.axis.cross(&e1);
                let pts = l
                    .nodes
                    .iter()
                    .map(|&n| {
                        let r = crate::model::node_position(&model.assembly, n) - l.centre;
                        [(1e3 * r.dot(&e1)) as f32, (1e3 * r.dot(&e2)) as f32]
                    })
                    .collect();
                (l.contact, pts)
            })
            .collect()
    }

    /// The unfiltered values of every column but time at the current step.
    fn values(&mut self, disc: &Discretised, ex: &state::State) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.columns.len());
        let pl = ex.placement(disc);
        let rates = ex.spin_rates(disc);
        let mut total_torque = 0.0;
        for l in &self.linings {
            let states = &ex.contact[l.contact];
            let omega = rates[l.disc_part].unwrap_or(0.0);
            let (mut v_t, mut u_t, mut a_sum) = (0.0, 0.0, 0.0);
            let (mut f_n, mut f_t, mut torque) = (0.0, Point::zeros(), 0.0);
            let (mut touching, mut stuck, mut total) = (0.0, 0usize, 0.0);
            for ((&n, &a), s) in l.nodes.iter().zip(&l.areas).zip(states) {
                let x0 = pl.x0[n];
                let r = x0 - l.centre;
                let r_perp = r - l.axis * r.dot(&l.axis);
                let t = l.axis.cross(&r_perp).normalize();
                v_t += a * pl.velocity(&ex.v, n).dot(&t);
                u_t += a * (pl.position(&ex.q, n) - x0).dot(&t);
                a_sum += a;
                f_n += s.normal_force;
                f_t += s.friction_force;
                torque += r_perp.cross(&s.friction_force).dot(&l.axis);
                total += a;
                if s.state != State::Separated {
                    touching += a;
                }
                if s.state == State::Stick {
                    stuck += 1;
                }
            }
            let a_sum = a_sum.max(1e-300);
            out.push(omega * l.mean_radius);
            out.push(v_t / a_sum);
            out.push(u_t / a_sum);
            out.push(f_n);
            out.push(if f_n > 0.0 { f_t.norm() / f_n } else { 0.0 });
            out.push(touching / total.max(1e-300));
            out.push(stuck as f64 / l.nodes.len().max(1) as f64);
            out.push(torque);
            total_torque += torque;
        }
        if !self.linings.is_empty() {
            out.push(total_torque);
        }
        // the tied nodes' spring forces belong to their pair's totals
        let tied = if disc.ties.is_empty() {
            Vec::new()
        } else {
            self.ties.check(&disc.ties, &ex.q, ex.time, ex.contact.len())
        };
        for &k in &self.others {
            let states = &ex.contact[k];
            let (n, f) = tied.get(k).copied().unwrap_or((0.0, Point::zeros()));
            out.push(states.iter().map(|s| s.normal_force).sum::<f64>() + n);
            out.push((states.iter().map(|s| s.friction_force).sum::<Point>() + f).norm());
        }
        let e = ex.energies;
        out.extend([e.external_work, e.kinetic, e.strain, e.viscous, e.friction, e.numerical, e.balance_error()]);
        for (_, p) in &self.probes {
            let u = match *p {
                PointRef::Node(n) => pl.position(&ex.q, n) - pl.x0[n],
                PointRef::Reference(r) => {
                    let d = disc.sys.rp_offset + 6 * r;
                    Point::new(disc.full_value(&ex.q, d), disc.full_value(&ex.q, d + 1), disc.full_value(&ex.q, d + 2))
                }
            };
            out.extend(u.iter());
        }
        let velocities: Vec<Point> = self
            .probes
            .iter()
            .map(|(_, p)| match *p {
                PointRef::Node(n) => pl.velocity(&ex.v, n),
                PointRef::Reference(r) => {
                    let d = disc.sys.rp_offset + 6 * r;
                    Point::new(disc.full_value(&ex.v, d), disc.full_value(&ex.v, d + 1), disc.full_value(&ex.v, d + 2))
                }
            })
            .collect();
        match &self.last_probe_velocity {
            Some((t, last)) if ex.time > *t => {
                let dt = ex.time - t;
                for (v, w) in velocities.iter().zip(last) {
                    out.extend(((v - w) / dt).iter());
                }
            }
            _ => out.extend(std::iter::repeat_n(0.0, 3 * velocities.len())),
        }
        self.last_probe_velocity = Some((ex.time, velocities));
        for &(_, d) in &self.rotations {
            out.push(disc.full_value(&ex.q, d));
            out.push(disc.full_value(&ex.v, d));
        }
        // k (q_a - q_b) + c (q_a' - q_b'): what the first end feels is its opposite
        for &(ends, k, c) in &self.spring_dampers {
            let q = |d: Option<usize>| d.map_or((0.0, 0.0), |d| (disc.full_value(&ex.q, d), disc.full_value(&ex.v, d)));
            let ((ua, va), (ub, vb)) = (q(ends[0]), q(ends[1]));
            out.push(k * (ua - ub) + c * (va - vb));
        }
        // a single node's mobilised friction |f_t| / f_n (0 when it is not pressed)
        for &(i, j) in &self.probe_nodes {
            let s = &ex.contact[self.linings[i].contact][j];
            out.push(if s.normal_force > 0.0 { s.friction_force.norm() / s.normal_force } else { 0.0 });
        }
        out
    }

    /// Takes the state after a step; returns the rows (time first) that fell due: every
    /// grid time (a multiple of 1 / output rate) up to this step.
    pub fn record(&mut self, disc: &Discretised, ex: &state::State) -> Vec<Vec<f64>> {
        let raw = self.values(disc, ex);
        for (m, &x) in self.raw_max.iter_mut().zip(&raw) {
            *m = m.max(x);
        }
        let filtered: Vec<f64> = self.filters.iter_mut().zip(raw).map(|(f, x)| f.push(x)).collect();
        // the grid times up to this step: a step that lands on one (within a millionth of
        // an interval: the solver's time is a sum of steps) gives its row as it is; a grid
        // time between the last step and this one gets the values interpolated between
        // them, so that every row lies on the output grid whatever the solver's step
        let mut rows = Vec::new();
        let tol = 1e-6 * self.interval;
        while ex.time + tol >= self.next {
            let mut row = Vec::with_capacity(self.columns.len());
            match &self.last_filtered {
                _ if ex.time - self.next <= tol => {
                    row.push(ex.time);
                    row.extend(filtered.iter().copied());
                }
                Some((t0, prev)) if self.next > *t0 => {
                    let w = (self.next - t0) / (ex.time - t0);
                    row.push(self.next);
                    row.extend(prev.iter().zip(&filtered).map(|(a, b)| a + w * (b - a)));
                }
                // a grid time before the first step: nothing to interpolate from
                _ => {}
            }
            if !row.is_empty() {
                rows.push(row);
            }
            // the next grid time from its index, so that the sampling does not drift
            self.next = ((self.next / self.interval).round() + 1.0) * self.interval;
        }
        self.last_filtered = Some((ex.time, filtered));
        rows
    }
}
