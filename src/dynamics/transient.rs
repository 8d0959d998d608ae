//! What results and analyses read from an integrator's state, whichever integrator
//! (explicit or implicit) made it: time, energies, the reduced displacements and
//! velocities, contact states, and the placement of the nodes.

use super::explicit::Energies;
use super::placement::Placement;
use crate::contact::NodeContact;
use crate::fem::system::System;
use crate::mesh::Point;

/// A transient state, as the results read it.
pub trait Transient {
    /// Simulated time of the state, s.
    fn time(&self) -> f64;
    /// The integrator's step, s.
    fn step_size(&self) -> f64;
    fn energies(&self) -> Energies;
    fn system(&self) -> &System;
    /// Reduced displacements and velocities.
    fn displacements(&self) -> &[f64];
    fn velocities(&self) -> &[f64];
    /// The state of every slave node of every contact pair (the case's order).
    fn contact_states(&self) -> &[Vec<NodeContact>];
    /// The global nodes and tributary areas (m^2) of contact `k`'s slave nodes.
    fn contact_nodes(&self, k: usize) -> Vec<usize>;
    fn contact_areas(&self, k: usize) -> Vec<f64>;
    /// The placement (true node positions) for reduced displacements `q`.
    fn placement<'a>(&'a self, q: &'a [f64]) -> Placement<'a>;
    /// The centre (m) and unit axis of part `part`'s spin frame, if it has one.
    fn spin_axis(&self, part: usize) -> Option<(Point, Point)>;
    /// The mean turning rate of each part with a spin axis (rad/s), by part.
    fn spin_rates(&self) -> Vec<Option<f64>>;
    /// Displacement and velocity of a full dof (m or rad, m/s or rad/s).
    fn full_displacement(&self, dof: usize) -> f64 {
        self.system().t_rows[dof].iter().map(|&(p, a)| a * self.displacements()[p]).sum()
    }
    fn full_velocity(&self, dof: usize) -> f64 {
        self.system().t_rows[dof].iter().map(|&(p, a)| a * self.velocities()[p]).sum()
    }
}

/// Both integrators keep the same state under the same names: one implementation.
macro_rules! transient_from_fields {
    ($integrator:ty) => {
        impl Transient for $integrator {
            fn time(&self) -> f64 {
                self.time
            }
            fn step_size(&self) -> f64 {
                self.dt
            }
            fn energies(&self) -> Energies {
                self.energies
            }
            fn system(&self) -> &System {
                &self.sys
            }
            fn displacements(&self) -> &[f64] {
                &self.u
            }
            fn velocities(&self) -> &[f64] {
                &self.v
            }
            fn contact_states(&self) -> &[Vec<NodeContact>] {
                &self.contact_states
            }
            fn contact_nodes(&self, k: usize) -> Vec<usize> {
                self.contact_nodes(k)
            }
            fn contact_areas(&self, k: usize) -> Vec<f64> {
                self.contact_areas(k)
            }
            fn placement<'a>(&'a self, q: &'a [f64]) -> Placement<'a> {
                self.placement(q)
            }
            fn spin_axis(&self, part: usize) -> Option<(Point, Point)> {
                self.spin_axis(part)
            }
            fn spin_rates(&self) -> Vec<Option<f64>> {
                self.spin_rates()
            }
        }
    };
}

transient_from_fields!(super::explicit::Explicit);
transient_from_fields!(super::implicit::Implicit);
