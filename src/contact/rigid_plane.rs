//! Kinematic (exact) contact of a slave node against a rigid plane with a prescribed
//! in-plane motion.
//!
//! Kinematic enforcement, as Abaqus/Explicit's: after the explicit predictor, each slave
//! node that would penetrate is given the normal velocity that closes its gap exactly at
//! the end of the step; the tangential velocity relative to the plane is then removed
//! exactly (sticking) if the force that takes, m |v_t| / dt, is within mu_s times the
//! normal force m |dv_n| / dt; otherwise the node slides and the friction force is
//! mu(v) times the normal force, opposing the relative velocity ([`super::friction::rule`]).
//! Sticking is therefore exact to round-off, not a regularised creep. The slave nodes must
//! be plain nodal dofs (not tied or coupled), so that their mass rows are diagonal.

use super::friction::{rule, Friction, FrictionLaw, StepLaw};
use super::{NodeContact, State};
use crate::case::Amplitude;
use crate::mesh::Point;

/// A contact pair against a rigid plane with a prescribed motion.
pub struct PlanePair {
    pub name: String,
    /// The slave surface's global nodes, sorted as the surface lists them.
    pub nodes: Vec<usize>,
    /// Tributary area of each slave node, m^2.
    pub areas: Vec<f64>,
    /// A point of the plane at the start (m), its unit normal towards the slave side,
    /// and its in-plane velocity (m/s, times the amplitude).
    pub point: Point,
    pub normal: Point,
    pub velocity: Point,
    pub amplitude: Option<Amplitude>,
    pub law: Option<FrictionLaw>,
}

/// A rigid plane at one instant: a point on it (m), its unit normal towards the slave
/// side, and its in-plane velocity (m/s).
#[derive(Debug, Clone, Copy)]
pub struct Plane {
    pub point: Point,
    pub normal: Point,
    pub velocity: Point,
}

/// Corrects the end-of-step velocity `v` (m/s) of a slave node of mass `m` (kg) against
/// a rigid plane, given the node's position `x_next` at the end of the step if `v` were
/// kept.
pub fn rigid_plane_correction(
    law: Option<&FrictionLaw>,
    m: f64,
    dt: f64,
    x_next: Point,
    v: &mut Point,
    plane: &Plane,
) -> NodeContact {
    let (p0, n, v_plane) = (plane.point, plane.normal, plane.velocity);
    let gap = (x_next - p0).dot(&n);
    if gap >= 0.0 {
        return NodeContact::default();
    }
    // normal: close the gap exactly at the end of the step
    let dvn = -gap / dt;
    *v += n * dvn;
    let fn_ = m * dvn / dt;
    let rel = *v - v_plane;
    let vt = rel - n * rel.dot(&n);
    let speed = vt.norm();
    let stick_force = m * speed / dt;
    let mu = match rule(law.map(|&l| StepLaw::from(l)).as_ref(), stick_force, fn_, || speed) {
        Friction::Frictionless => {
            return NodeContact {
                state: State::Slip,
                normal_force: fn_,
                friction_force: Point::zeros(),
                slip_speed: speed,
            }
        }
        Friction::Stick => {
            *v -= vt;
            return NodeContact {
                state: State::Stick,
                normal_force: fn_,
                friction_force: -vt * (m / dt),
                slip_speed: 0.0,
            };
        }
        Friction::Slip { mu } => mu,
    };
    // sliding: the friction impulse cannot reverse the relative motion within the step
    let dv = (mu * fn_ * dt / m).min(speed);
    let t = vt / speed;
    *v -= t * dv;
    NodeContact { state: State::Slip, normal_force: fn_, friction_force: -t * (m * dv / dt), slip_speed: speed - dv }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(velocity: Point) -> Plane {
        Plane { point: Point::zeros(), normal: Point::z(), velocity }
    }

    #[test]
    fn below_the_static_limit_the_node_sticks_exactly() {
        let law = FrictionLaw::StaticDynamic { static_coefficient: 0.4, dynamic_coefficient: 0.3 };
        let mut v = Point::new(0.01, 0.0, -0.1);
        let x_next = Point::new(0.0, 0.0, -1e-4);
        let c = rigid_plane_correction(Some(&law), 1.0, 1e-3, x_next, &mut v, &plane(Point::new(0.02, 0.0, 0.0)));
        assert_eq!(c.state, State::Stick);
        assert!((v.x - 0.02).abs() < 1e-15 && v.y.abs() < 1e-15, "moves with the plane: {v:?}");
    }

    #[test]
    fn beyond_it_the_node_slides_at_mu_d() {
        let law = FrictionLaw::StaticDynamic { static_coefficient: 0.4, dynamic_coefficient: 0.3 };
        let mut v = Point::new(1.0, 0.0, -0.001);
        let x_next = Point::new(0.0, 0.0, -1e-6);
        let c = rigid_plane_correction(Some(&law), 1.0, 1e-3, x_next, &mut v, &plane(Point::zeros()));
        assert_eq!(c.state, State::Slip);
        assert!((c.friction_force.norm() / c.normal_force - 0.3).abs() < 1e-12);
        assert!(c.friction_force.x < 0.0);
    }

    #[test]
    fn an_open_gap_is_separation() {
        let mut v = Point::new(1.0, 0.0, 0.0);
        let c = rigid_plane_correction(None, 1.0, 1e-3, Point::new(0.0, 0.0, 1e-6), &mut v, &plane(Point::zeros()));
        assert_eq!(c.state, State::Separated);
        assert_eq!(v, Point::new(1.0, 0.0, 0.0));
    }
}
