//! Contact in an explicit (central-difference) step, pair by pair in the case's order:
//! the penalty forces at the start of the step ([`super::penalty`]), the kinematic
//! impulses between surfaces ([`super::impulse`]) and the rigid planes' corrections
//! ([`super::rigid_plane`]) on the predicted end-of-step velocities, and the power of
//! those forces, split into what the contact dissipates and what its drivers (a moving
//! plane, the constraint that holds a master node) put in. Before the first step: every
//! node the impulses act on must be a plain node, and the penalty springs bound the
//! stable step.

use super::impulse::Impulse;
use super::pairing::{Enforcement, NodeDofs, NodeError};
use super::rigid_plane::{rigid_plane_correction, Plane};
use super::settings::ContactSettings;
use super::{ContactPair, NodeContact, State};
use crate::fem::system::System;
use crate::kinematics::Kinematics;
use crate::mesh::Point;

/// A rigid plane's slave node: its reduced dofs (x, y, z) and lumped mass, kg.
type PlaneNode = ([usize; 3], f64);

/// What the rigid planes did in a step, dof by dof: (reduced dof, contact force on it in
/// N, the plane's velocity along it in m/s).
pub type PlaneForces = Vec<(usize, f64, f64)>;

/// A node that kinematic contact by impulses cannot act on.
#[derive(Debug, Clone, PartialEq)]
pub struct NotPlain {
    /// The contact (its index in the case's order) and the node (global).
    pub contact: usize,
    pub node: usize,
    pub why: NodeError,
}

/// The power of the contact forces other than the penalty springs', W.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPower {
    /// Put in from outside: by a moving rigid plane, or by the constraint that holds a
    /// master node (its share of an impulse).
    pub external: f64,
    /// Dissipated at the interfaces (friction, and the normal velocity an impact loses).
    pub dissipated: f64,
}

/// The contact of the explicit integrator.
pub struct ExplicitContact {
    /// Per contact: for a rigid plane, each slave node's reduced dofs and lumped mass.
    plane_nodes: Vec<Option<Vec<PlaneNode>>>,
    /// The contact solvers' settings.
    pub settings: ContactSettings,
}

fn is_kinematic(c: &ContactPair) -> bool {
    c.as_surface().is_some_and(|p| matches!(p.enforcement, Enforcement::Kinematic))
}

/// The largest relative-velocity change the kinematic pairs' impulse sweeps left in their
/// last step, m/s (above [`ContactSettings::impulse_tolerance`]: stopped at their cap).
pub fn unsettled(contacts: &[ContactPair]) -> f64 {
    contacts
        .iter()
        .filter(|c| is_kinematic(c))
        .filter_map(|c| c.as_surface())
        .map(|p| p.last_residual)
        .fold(0.0, f64::max)
}

fn is_penalty(c: &ContactPair) -> bool {
    c.as_surface().is_some_and(|p| matches!(p.enforcement, Enforcement::Penalty(_)))
}

impl ExplicitContact {
    /// The contact of `contacts`, once every node the impulses act on (the slaves of
    /// kinematic surface pairs and of rigid planes) is a plain node: `plain(node)` gives
    /// a global node's plain dofs or why it has none, `mass(dof)` a reduced dof's lumped
    /// diagonal mass.
    pub fn new(
        contacts: &[ContactPair],
        plain: impl Fn(usize) -> Result<NodeDofs, NodeError>,
        mass: impl Fn(usize) -> f64,
    ) -> Result<ExplicitContact, NotPlain> {
        let mut plane_nodes = Vec::new();
        for (contact, pair) in contacts.iter().enumerate() {
            let slave = |node: usize| plain(node).map_err(|why| NotPlain { contact, node, why });
            match pair {
                ContactPair::Surface(p) => {
                    if matches!(p.enforcement, Enforcement::Kinematic) {
                        for g in p.slave_nodes() {
                            slave(g)?;
                        }
                    }
                    plane_nodes.push(None);
                }
                ContactPair::Plane(p) => {
                    let mut nodes = Vec::new();
                    for &g in &p.nodes {
                        let d = slave(g)?;
                        nodes.push((d.cols, mass(d.cols[0])));
                    }
                    plane_nodes.push(Some(nodes));
                }
            }
        }
        Ok(ExplicitContact { plane_nodes, settings: ContactSettings::default() })
    }

    /// Applies the kinematic surface pairs to the end-of-step velocities `v_new`
    /// (reduced, changed in place) predicted from the displacements `q` over `dt`, and
    /// fills their slave nodes' `states`. Returns the impulses, and the turning parts'
    /// shares of them as impulses on full dofs (N s), if any, for the caller to apply to
    /// the whole parts through the mass (so that sticking holds in true space).
    #[allow(clippy::too_many_arguments)]
    pub fn kinematic(
        &self,
        contacts: &mut [ContactPair],
        kinematics: &Kinematics,
        sys: &System,
        q: &[f64],
        v_new: &mut [f64],
        dt: f64,
        states: &mut [Vec<NodeContact>],
    ) -> (Vec<Impulse>, Option<Vec<(usize, f64)>>) {
        let mut out = Vec::new();
        if !contacts.iter().any(is_kinematic) {
            return (out, None);
        }
        let q_next: Vec<f64> = q.iter().zip(v_new.iter()).map(|(u, v)| u + dt * v).collect();
        let mut pl = kinematics.placement(sys, &q_next).with_velocity(v_new);
        for (pair, states) in contacts.iter_mut().zip(states.iter_mut()) {
            let ContactPair::Surface(pair) = pair else { continue };
            if matches!(pair.enforcement, Enforcement::Kinematic) {
                out.extend(pair.correct(&mut pl, &q_next, v_new, dt, states, &self.settings));
            }
        }
        if !pl.shares.iter().any(|s| *s != Point::zeros()) {
            return (out, None);
        }
        let mut full = Vec::new();
        pl.spread(&pl.shares, &mut full);
        (out, Some(full))
    }

    /// Corrects the end-of-step velocities `v_new` (reduced, in place) of the rigid
    /// planes' slave nodes, predicted from the displacements `q` over the step from `t`
    /// to `t + dt` from the undeformed positions `x0`, and fills their `states`.
    #[allow(clippy::too_many_arguments)]
    pub fn planes(
        &self,
        contacts: &[ContactPair],
        x0: &[Point],
        q: &[f64],
        v_new: &mut [f64],
        t: f64,
        dt: f64,
        states: &mut [Vec<NodeContact>],
    ) -> PlaneForces {
        let mut out = Vec::new();
        for ((pair, nodes), states) in contacts.iter().zip(&self.plane_nodes).zip(states.iter_mut()) {
            let (ContactPair::Plane(pc), Some(nodes)) = (pair, nodes) else { continue };
            let amp = pc.amplitude.as_ref().map_or(1.0, |a| a.at(t + 0.5 * dt));
            let vp = pc.velocity * amp;
            for (k, (&(cols, mass), &g)) in nodes.iter().zip(&pc.nodes).enumerate() {
                let mut v = Point::new(v_new[cols[0]], v_new[cols[1]], v_new[cols[2]]);
                let v_before = v;
                let x_next = x0[g] + Point::new(q[cols[0]], q[cols[1]], q[cols[2]]) + v * dt;
                let plane = Plane { point: pc.point, normal: pc.normal, velocity: vp };
                let nc = rigid_plane_correction(pc.law.as_ref(), mass, dt, x_next, &mut v, &plane);
                states[k] = nc;
                if nc.state != State::Separated {
                    for i in 0..3 {
                        v_new[cols[i]] = v[i];
                        let f = mass * (v[i] - v_before[i]) / dt;
                        out.push((cols[i], f, vp[i]));
                    }
                }
            }
        }
        out
    }
}

/// The penalty springs' bound on the stable step, s: omega^2 = 2 k A / m_slave for every
/// slave node of a penalty pair (`lumped_full`: the lumped mass of every full dof).
pub fn penalty_stable_step(contacts: &[ContactPair], lumped_full: &[f64]) -> f64 {
    contacts
        .iter()
        .filter_map(ContactPair::as_surface)
        .filter_map(|p| match p.enforcement {
            Enforcement::Penalty(k) => Some((k, p)),
            _ => None,
        })
        .flat_map(|(k, p)| p.slaves.iter().map(move |sl| (k, sl)))
        .map(|(k, sl)| 2.0 / (2.0 * k * sl.area / lumped_full[3 * sl.dofs.node].max(1e-300)).sqrt())
        .fold(f64::INFINITY, f64::min)
}

/// The penalty pairs' forces at displacements `q` (velocities `v` at the last half step,
/// step `dt`) as (full dof, force) pairs; updates the sticking springs, the slave nodes'
/// `states` and the pairs' stored energy.
pub fn penalty_forces(
    contacts: &mut [ContactPair],
    kinematics: &Kinematics,
    sys: &System,
    q: &[f64],
    v: &[f64],
    dt: f64,
    states: &mut [Vec<NodeContact>],
) -> Vec<(usize, f64)> {
    let mut out = Vec::new();
    if !contacts.iter().any(is_penalty) {
        return out;
    }
    let pl = kinematics.placement(sys, q).with_velocity(v);
    let mut spread = vec![Point::zeros(); kinematics.frames.len()];
    for (pair, states) in contacts.iter_mut().zip(states.iter_mut()) {
        let ContactPair::Surface(pair) = pair else { continue };
        if let Enforcement::Penalty(k) = pair.enforcement {
            pair.penalty_forces(&pl, q, v, dt, k, states, &mut out, &mut spread);
        }
    }
    pl.spread(&spread, &mut out);
    out
}

/// The energy the penalty pairs' springs hold, J.
pub fn penalty_energy(contacts: &[ContactPair]) -> f64 {
    contacts.iter().filter_map(ContactPair::as_surface).map(|p| p.energy).sum()
}

/// The power of the rigid planes' forces `planes` and of the `impulses` at the
/// velocities `v` (reduced; displacements `q`).
pub fn power(
    kinematics: &Kinematics,
    sys: &System,
    q: &[f64],
    v: &[f64],
    planes: &PlaneForces,
    impulses: &[Impulse],
) -> ContactPower {
    let mut external = 0.0;
    for &(_, f, vp) in planes {
        external += f * vp;
    }
    let mut dissipated: f64 = planes.iter().map(|&(d, f, vp)| -f * (v[d] - vp)).sum();
    if !impulses.is_empty() {
        let pl = kinematics.placement(sys, q).with_velocity(v);
        for im in impulses {
            let vm: Point = im.masters.iter().map(|&(g, w, _)| pl.velocity(v, g) * w).sum();
            dissipated -= im.force.dot(&(pl.velocity(v, im.slave) - vm));
            // the share of constrained master nodes is the constraint's work
            for &(g, w, _) in im.masters.iter().filter(|m| !m.2) {
                external += w * im.force.dot(&pl.velocity(v, g));
            }
        }
    }
    ContactPower { external, dissipated }
}
