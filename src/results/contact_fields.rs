//! The contact output of the slave surfaces as Abaqus names and codes it, for the fields
//! written for ParaView: CSTATUS (0 open, 1 slipping, 2 sticking), CPRESS (Pa), CSHEAR1
//! and CSHEAR2 (the frictional shear stress on the slave in the local surface directions
//! 1 and 2, Pa) and CSLIP1 and CSLIP2 (the slave's accumulated slip relative to the
//! master in those directions, m).
//!
//! The local directions follow Abaqus' convention for a surface of normal n: direction 1
//! is the projection of the global X axis onto the surface (of the global Z axis when X is
//! within 0.1 degree of n), direction 2 is n x t1. Here n is the slave surface's outward
//! normal at the node in the undeformed mesh (the area-weighted mean of its faces'), so
//! the directions are fixed in space: the linings hardly turn. The slip is integrated
//! step by step from the node's sliding speed, directed against its friction force (the
//! friction on a sliding node opposes its slip); a separated node does not accumulate.

use crate::contact::{NodeContact, State as ContactState};
use crate::mesh::Point;
use crate::model::Model;

/// Abaqus' CSTATUS code of a contact state: 0 open, 1 slip, 2 stick.
pub fn cstatus(s: ContactState) -> u8 {
    match s {
        ContactState::Separated => 0,
        ContactState::Slip => 1,
        ContactState::Stick => 2,
    }
}

/// Abaqus' local surface directions 1 and 2 for the unit normal `n`.
pub fn local_directions(n: Point) -> [Point; 2] {
    let x = Point::x();
    // within 0.1 degree of the normal: the projection of Z instead
    let axis = if n.cross(&x).norm() < (0.1f64).to_radians().sin() { Point::z() } else { x };
    let t1 = (axis - n * n.dot(&axis)).normalize();
    [t1, n.cross(&t1)]
}

/// The local directions of every contact pair's slave nodes (in the order of
/// `Discretised::contact_nodes`).
pub fn slave_directions(m: &Model, nodes: &[Vec<usize>]) -> Vec<Vec<[Point; 2]>> {
    m.contacts
        .iter()
        .zip(nodes)
        .map(|(c, nodes)| {
            let normals = c.slave_normals(&m.assembly);
            nodes.iter().map(|n| local_directions(normals.get(n).copied().unwrap_or_else(Point::z))).collect()
        })
        .collect()
}

/// The accumulated slip of every slave node in its local directions, m, integrated as the
/// run goes.
#[derive(Debug, Clone, PartialEq)]
pub struct SlipAccumulator {
    directions: Vec<Vec<[Point; 2]>>,
    /// CSLIP1 and CSLIP2 of every pair's nodes, m.
    pub slip: Vec<Vec<[f64; 2]>>,
    last_time: f64,
}

impl SlipAccumulator {
    /// No slip yet at `time` (s), or a checkpoint's `slip` (empty: none kept).
    pub fn new(directions: Vec<Vec<[Point; 2]>>, time: f64, slip: Vec<Vec<[f64; 2]>>) -> SlipAccumulator {
        let fits = slip.len() == directions.len() && slip.iter().zip(&directions).all(|(s, d)| s.len() == d.len());
        let slip = if fits { slip } else { directions.iter().map(|d| vec![[0.0; 2]; d.len()]).collect() };
        SlipAccumulator { directions, slip, last_time: time }
    }

    /// Adds the slip of the step that ended at `time` (s) with the contact states
    /// `contact` (every pair's slave nodes).
    pub fn step(&mut self, time: f64, contact: &[Vec<NodeContact>]) {
        let dt = time - self.last_time;
        self.last_time = time;
        if dt <= 0.0 {
            return;
        }
        for ((slip, dirs), nodes) in self.slip.iter_mut().zip(&self.directions).zip(contact) {
            for ((s, d), c) in slip.iter_mut().zip(dirs).zip(nodes) {
                let f = c.friction_force.norm();
                if c.state == ContactState::Separated || f <= 0.0 || c.slip_speed == 0.0 {
                    continue;
                }
                let increment = -c.friction_force * (c.slip_speed * dt / f);
                s[0] += increment.dot(&d[0]);
                s[1] += increment.dot(&d[1]);
            }
        }
    }

    /// One pair's contact fields at the current state: `contact` its nodes' states,
    /// `areas` their tributary areas (m^2).
    pub fn pair_fields(&self, k: usize, contact: &[NodeContact], areas: &[f64]) -> PairFields {
        let dirs = &self.directions[k];
        let mut out = PairFields::default();
        for (i, c) in contact.iter().enumerate() {
            let a = areas.get(i).copied().unwrap_or(0.0);
            out.cstatus.push(cstatus(c.state));
            out.cpress.push(c.pressure(a) as f32);
            let shear = |d: &Point| if a > 0.0 { (c.friction_force.dot(d) / a) as f32 } else { 0.0 };
            out.cshear.push([shear(&dirs[i][0]), shear(&dirs[i][1])]);
            let s = self.slip[k][i];
            out.cslip.push([s[0] as f32, s[1] as f32]);
        }
        out
    }
}

/// One contact pair's slave nodes' fields, in the order of its nodes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PairFields {
    /// 0 open, 1 slip, 2 stick.
    pub cstatus: Vec<u8>,
    /// Pa.
    pub cpress: Vec<f32>,
    /// CSHEAR1, CSHEAR2, Pa.
    pub cshear: Vec<[f32; 2]>,
    /// CSLIP1, CSLIP2, m.
    pub cslip: Vec<[f32; 2]>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_directions_follow_abaqus() {
        // a surface facing +Y: direction 1 is X, direction 2 is n x X = -Z
        let [t1, t2] = local_directions(Point::y());
        assert!((t1 - Point::x()).norm() < 1e-15 && (t2 + Point::z()).norm() < 1e-15, "{t1:?} {t2:?}");
        // facing X: Z is projected instead, direction 2 = X x Z = -Y
        let [t1, t2] = local_directions(Point::x());
        assert!((t1 - Point::z()).norm() < 1e-15 && (t2 + Point::y()).norm() < 1e-15, "{t1:?} {t2:?}");
        // a tilted normal: orthonormal and right-handed
        let n = Point::new(0.3, -0.5, 0.8).normalize();
        let [t1, t2] = local_directions(n);
        assert!(t1.dot(&n).abs() < 1e-15 && t2.dot(&n).abs() < 1e-15 && t1.dot(&t2).abs() < 1e-15);
        assert!((t1.cross(&t2) - n).norm() < 1e-15);
    }

    #[test]
    fn slip_is_integrated_against_the_friction_force() {
        let dirs = vec![vec![local_directions(Point::z()); 2]];
        let mut acc = SlipAccumulator::new(dirs, 0.0, Vec::new());
        let sliding = NodeContact {
            state: ContactState::Slip,
            normal_force: 10.0,
            friction_force: Point::new(-4.0, 0.0, 0.0),
            slip_speed: 0.5,
        };
        let open = NodeContact {
            state: ContactState::Separated,
            normal_force: 0.0,
            friction_force: Point::new(1.0, 0.0, 0.0),
            slip_speed: 3.0,
        };
        for i in 1..=4 {
            acc.step(i as f64 * 0.01, &[vec![sliding, open]]);
        }
        // 0.5 m/s along +X (against the force) for 0.04 s
        assert!((acc.slip[0][0][0] - 0.02).abs() < 1e-15 && acc.slip[0][0][1] == 0.0, "{:?}", acc.slip);
        assert_eq!(acc.slip[0][1], [0.0, 0.0]);
        let f = acc.pair_fields(0, &[sliding, open], &[2.0, 2.0]);
        assert_eq!(f.cstatus, vec![1, 0]);
        assert_eq!(f.cpress, vec![5.0, 0.0]);
        assert_eq!(f.cshear[0], [-2.0, 0.0]);
    }
}
