//! Where the nodes of the linear constrained model really are: the map from reduced
//! displacements and velocities to true positions and velocities, with the spin frames of
//! parts that turn through large angles.
//!
//! The elements are small-strain: a displacement field `phi e x r` is zero strain for any
//! angle `phi`, so the linear model turns the disc through any angle without spurious
//! strain, but its nodes then sit on the tangents of their circles. A spin frame reads
//! such a part's displacement as a turn by its mean angle about the spin axis (the
//! mass-weighted mean of `(r x u) . e / |r_perp|^2`, the Tisserand frame) plus a small
//! remainder carried in the turning frame: x = c + R(phi) (r + u - phi e x r). Velocities
//! and forces turn with R(phi). Left out: the frame's centrifugal and Coriolis terms,
//! rho omega^2 r (4.4 mm/s^2 at the paper's 0.2 rad/s and 0.11 m) and 2 omega v.

use crate::fem::system::System;
use crate::mesh::{Assembly, Point};
use nalgebra::{Rotation3, Unit};

/// The spin frame of one part.
#[derive(Debug, Clone)]
pub struct SpinFrame {
    pub part: usize,
    /// Mass centre of the part, on the spin axis, m.
    pub centre: Point,
    /// Unit spin axis.
    pub axis: Point,
    /// The mean angle as a combination of reduced dofs: phi = sum w_p q_p (rad).
    weights: Vec<(usize, f64)>,
}

impl SpinFrame {
    /// The frame of part `part` turning about `axis`, from the lumped mass `ml` of every
    /// full dof.
    pub fn new(asm: &Assembly, sys: &System, ml: &[f64], part: usize, axis: Point) -> SpinFrame {
        let off = asm.node_offsets[part];
        let nodes = &asm.parts[part].nodes;
        let mass: f64 = (0..nodes.len()).map(|i| ml[3 * (off + i)]).sum();
        let centre = if mass > 0.0 {
            nodes.iter().enumerate().map(|(i, x)| x * ml[3 * (off + i)]).sum::<Point>() / mass
        } else {
            nodes.iter().sum::<Point>() / nodes.len().max(1) as f64
        };
        let mut j = 0.0;
        let mut full = Vec::new();
        for (i, x) in nodes.iter().enumerate() {
            let m = ml[3 * (off + i)];
            let r = x - centre;
            let r_perp = r - axis * r.dot(&axis);
            j += m * r_perp.norm_squared();
            let lever = axis.cross(&r);
            for k in 0..3 {
                full.push((3 * (off + i) + k, m * lever[k]));
            }
        }
        let mut acc = std::collections::BTreeMap::new();
        if j > 0.0 {
            for (d, w) in full {
                for &(p, a) in &sys.t_rows[d] {
                    *acc.entry(p).or_insert(0.0) += a * w / j;
                }
            }
        }
        SpinFrame { part, centre, axis, weights: acc.into_iter().collect() }
    }

    /// The part's mean angle about its axis for reduced displacements `q`, rad.
    pub fn angle(&self, q: &[f64]) -> f64 {
        self.weights.iter().map(|&(p, w)| w * q[p]).sum()
    }

    /// The rotation by `angle` about the axis.
    pub fn rotation(&self, angle: f64) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Unit::new_unchecked(self.axis), angle)
    }
}

/// The map from reduced vectors to node positions and velocities at one instant.
pub struct Placement<'a> {
    pub sys: &'a System,
    /// Undeformed position of every global node, m.
    pub x0: &'a [Point],
    /// Part of every global node.
    pub node_part: &'a [usize],
    /// Spin frame (index into `frames`) of every part.
    pub part_frame: &'a [Option<usize>],
    pub frames: &'a [SpinFrame],
    /// Rotation of every frame at this instant.
    pub rotations: Vec<Rotation3<f64>>,
    pub angles: Vec<f64>,
}

impl<'a> Placement<'a> {
    /// The placement for reduced displacements `q`.
    pub fn new(
        sys: &'a System,
        x0: &'a [Point],
        node_part: &'a [usize],
        part_frame: &'a [Option<usize>],
        frames: &'a [SpinFrame],
        q: &[f64],
    ) -> Placement<'a> {
        let angles: Vec<f64> = frames.iter().map(|f| f.angle(q)).collect();
        let rotations = frames.iter().zip(&angles).map(|(f, &a)| f.rotation(a)).collect();
        Placement { sys, x0, node_part, part_frame, frames, rotations, angles }
    }

    fn full(&self, q: &[f64], n: usize) -> Point {
        let v = |d: usize| self.sys.t_rows[d].iter().map(|&(p, a)| a * q[p]).sum::<f64>();
        Point::new(v(3 * n), v(3 * n + 1), v(3 * n + 2))
    }

    /// The spin frame of node `n`, if its part has one.
    pub fn frame_of(&self, n: usize) -> Option<usize> {
        self.part_frame[self.node_part[n]]
    }

    /// True position of global node `n` for the displacements `q` this placement was
    /// made with, m.
    pub fn position(&self, q: &[f64], n: usize) -> Point {
        let u = self.full(q, n);
        let x0 = self.x0[n];
        match self.frame_of(n) {
            None => x0 + u,
            Some(f) => {
                let fr = &self.frames[f];
                let r = x0 - fr.centre;
                fr.centre + self.rotations[f] * (r + u - fr.axis.cross(&r) * self.angles[f])
            }
        }
    }

    /// True velocity of global node `n` for reduced velocities `v`, m/s.
    pub fn velocity(&self, v: &[f64], n: usize) -> Point {
        self.to_global(n, self.full(v, n))
    }

    /// A vector of node `n`'s dofs (velocity, force) turned to the global axes.
    pub fn to_global(&self, n: usize, a: Point) -> Point {
        match self.frame_of(n) {
            None => a,
            Some(f) => self.rotations[f] * a,
        }
    }

    /// A global vector at node `n` turned to the axes of its dofs.
    pub fn to_local(&self, n: usize, a: Point) -> Point {
        match self.frame_of(n) {
            None => a,
            Some(f) => self.rotations[f].inverse() * a,
        }
    }

    /// Position of node `n` in its part's turning frame (the undeformed position plus the
    /// small remainder of its displacement), m: where to look it up in the undeformed mesh.
    pub fn material_position(&self, q: &[f64], n: usize) -> Point {
        let u = self.full(q, n);
        let x0 = self.x0[n];
        match self.frame_of(n) {
            None => x0 + u,
            Some(f) => {
                let fr = &self.frames[f];
                x0 + u - fr.axis.cross(&(x0 - fr.centre)) * self.angles[f]
            }
        }
    }

    /// A global point seen in the turning frame of part `part` (identity without one), m.
    pub fn into_part_frame(&self, part: usize, x: Point) -> Point {
        match self.part_frame[part] {
            None => x,
            Some(f) => {
                let fr = &self.frames[f];
                fr.centre + self.rotations[f].inverse() * (x - fr.centre)
            }
        }
    }
}
