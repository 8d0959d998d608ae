//! Contact and friction, one home for every enforcement the integrators use:
//!
//! - [`friction`]: the friction law mu(v) and the one friction rule (stick inside the
//!   static cone, else slide at mu(v) f_n);
//! - [`pairing`]: surface pairs, the face-grid search that pairs slave nodes with master
//!   faces (in the master's own, possibly turning, frame), the pre-run checks, and the
//!   state a pair carries between steps;
//! - [`impulse`]: the explicit integrator's kinematic (exact) enforcement between
//!   surfaces, by impulses on lumped masses solved by projected Gauss-Seidel;
//! - [`penalty`]: penalty enforcement with an elastic sticking spring;
//! - [`rigid_plane`]: the rigid-plane pair, and kinematic contact on a plane with a
//!   prescribed motion;
//! - [`compliance`]: the implicit integrator's contact compliance (Delassus) matrix and
//!   the friction problem of a step solved on it;
//! - [`explicit`] and [`implicit`]: contact in a step of each integrator, pair by pair:
//!   what it applies, what it carries to the next step, the power of its forces;
//! - [`settings`]: the solvers' tolerances and caps, with their defaults.
//!
//! A model's pair is a [`ContactPair`]: between surfaces or on a rigid plane. Every slave
//! node ends each step separated, sticking or slipping ([`NodeContact`]).

pub mod compliance;
pub mod explicit;
pub mod friction;
pub mod implicit;
pub mod impulse;
pub mod newton;
pub mod pairing;
pub mod penalty;
pub mod rigid_plane;
pub mod settings;
pub mod tie;
pub mod velocity;

use crate::mesh::Point;
use pairing::SurfacePair;
use rigid_plane::PlanePair;

/// Moves every surface pair's friction memory to the end of a step `dt` (s) that left
/// its slave nodes in `states` (see [`SurfacePair::remember_all`]).
pub fn remember_friction(contacts: &mut [ContactPair], states: &[Vec<NodeContact>], dt: f64) {
    for (pair, states) in contacts.iter_mut().zip(states) {
        if let ContactPair::Surface(pair) = pair {
            pair.remember_all(dt, states);
        }
    }
}

/// One of the model's contact pairs, in the case's order.
pub enum ContactPair {
    Surface(SurfacePair),
    Plane(PlanePair),
}

impl ContactPair {
    /// The global nodes of the slave surface, in the order of the contact states.
    pub fn slave_nodes(&self) -> Vec<usize> {
        match self {
            ContactPair::Surface(p) => p.slave_nodes(),
            ContactPair::Plane(p) => p.nodes.clone(),
        }
    }

    /// Tributary areas (m^2) of the slave nodes, in the same order.
    pub fn slave_areas(&self) -> Vec<f64> {
        match self {
            ContactPair::Surface(p) => p.slaves.iter().map(|s| s.area).collect(),
            ContactPair::Plane(p) => p.areas.clone(),
        }
    }

    /// The pair, if it is between surfaces.
    pub fn as_surface(&self) -> Option<&SurfacePair> {
        match self {
            ContactPair::Surface(p) => Some(p),
            ContactPair::Plane(_) => None,
        }
    }

    pub fn name(&self) -> &str {
        match self {
            ContactPair::Surface(p) => &p.name,
            ContactPair::Plane(p) => &p.name,
        }
    }
}

/// The contact state of a slave node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum State {
    #[default]
    Separated,
    Stick,
    Slip,
}

/// A slave node's contact at the end of a step: its state and the forces on it.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NodeContact {
    pub state: State,
    /// Normal contact force on the slave, N (>= 0).
    pub normal_force: f64,
    /// Tangential friction force on the slave, N (global vector).
    pub friction_force: Point,
    /// Sliding speed relative to the master, m/s.
    pub slip_speed: f64,
}

impl NodeContact {
    /// Contact pressure, Pa, for a node of tributary area `area` (m^2).
    pub fn pressure(&self, area: f64) -> f64 {
        if area > 0.0 {
            self.normal_force / area
        } else {
            0.0
        }
    }

    /// Mobilised friction ratio |f_t| / f_n (0 when separated).
    pub fn friction_ratio(&self) -> f64 {
        if self.normal_force > 0.0 {
            self.friction_force.norm() / self.normal_force
        } else {
            0.0
        }
    }
}
