//! Where the nodes of the linear constrained model really are: the map from reduced
//! displacements and velocities to true positions and velocities, with the spin frames of
//! parts that turn through large angles.
//!
//! The elements are small-strain: a displacement field `phi e x r` is zero strain for any
//! angle `phi`, so the linear model turns the disc through any angle without spurious
//! strain, but its nodes then sit on the tangents of their circles. A spin frame reads
//! such a part's displacement as its mean translation `t` (mass-weighted), a turn by its
//! mean angle `phi` about the spin axis `e` (the mass-weighted mean of
//! `(r x u) . e / |r_perp|^2`, the Tisserand frame) and a small remainder `w` carried in
//! the turning frame: x = c + t + R(phi) (r + w), w = u - t - phi e x r. True velocities
//! are R v + (I - R) v_mean, and a true force f on a node acts on the linear model as
//! R^T f on the node plus (I - R^T) f spread over the part by mass. The true velocity
//! also carries the remainder's own turn, R (phi' e x w): micrometres per second, but the
//! contact's sticking must see it. Left out: that term's dual, the moment of contact forces
//! about the axis through the remainder (w, micrometres, times the force), and the frame's
//! centrifugal and Coriolis forces, rho omega^2 r (4.4 mm/s^2 at the paper's 0.2 rad/s and
//! 0.11 m) and 2 omega v.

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
    /// The mean translation, likewise, by direction (m).
    translation: [Vec<(usize, f64)>; 3],
    /// The part's global nodes with their shares m_i / M of its mass.
    pub shares: Vec<(usize, f64)>,
    /// The part's lumped mass M, kg, and its moment of inertia about the axis, kg m^2.
    pub mass: f64,
    pub inertia: f64,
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
        let reduce = |full: &[(usize, f64)], scale: f64| -> Vec<(usize, f64)> {
            let mut acc = std::collections::BTreeMap::new();
            if scale.is_finite() {
                for &(d, w) in full {
                    for &(p, a) in &sys.t_rows[d] {
                        *acc.entry(p).or_insert(0.0) += a * w * scale;
                    }
                }
            }
            acc.into_iter().collect()
        };
        let weights = if j > 0.0 { reduce(&full, 1.0 / j) } else { Vec::new() };
        let shares: Vec<(usize, f64)> = (0..nodes.len())
            .map(|i| (off + i, if mass > 0.0 { ml[3 * (off + i)] / mass } else { 1.0 / nodes.len() as f64 }))
            .collect();
        let translation = [0, 1, 2].map(|k| {
            let f: Vec<(usize, f64)> = shares.iter().map(|&(g, s)| (3 * g + k, s)).collect();
            reduce(&f, 1.0)
        });
        SpinFrame { part, centre, axis, weights, translation, shares, mass, inertia: j }
    }

    /// The mean angle as weights on reduced dofs (rad per m or rad).
    pub fn angle_weights(&self) -> &[(usize, f64)] {
        &self.weights
    }

    /// The part's mean translation (or mean velocity) for reduced `q`, m (m/s).
    pub fn mean(&self, q: &[f64]) -> Point {
        let m = |k: usize| self.translation[k].iter().map(|&(p, w)| w * q[p]).sum::<f64>();
        Point::new(m(0), m(1), m(2))
    }

    /// The mean translation along global axis `k` as weights on reduced dofs.
    pub fn translation_weights(&self, k: usize) -> &[(usize, f64)] {
        &self.translation[k]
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

/// The spin frames of a model's parts that have a spin axis, and each part's frame (an
/// index into them), from the lumped mass `ml` of every full dof.
pub fn spin_frames(model: &crate::model::Model, sys: &System, ml: &[f64]) -> (Vec<SpinFrame>, Vec<Option<usize>>) {
    let asm = &model.assembly;
    let mut frames = Vec::new();
    let mut part_frame = vec![None; asm.parts.len()];
    for (pi, axis) in model.spin_axes.iter().enumerate() {
        if let Some(axis) = axis {
            part_frame[pi] = Some(frames.len());
            frames.push(SpinFrame::new(asm, sys, ml, pi, *axis));
        }
    }
    (frames, part_frame)
}

/// Where the nodes of a model start and how they move: the undeformed positions, each
/// node's part, and the spin frames of the parts that turn through large angles.
pub struct Kinematics {
    /// Undeformed position of every global node, m.
    pub x0: Vec<Point>,
    /// Part of every global node.
    pub node_part: Vec<usize>,
    /// The spin frames, and each part's frame (an index into them), if it has one.
    pub frames: Vec<SpinFrame>,
    pub part_frame: Vec<Option<usize>>,
}

impl Kinematics {
    /// The kinematics of `model`'s system `sys`, from the lumped mass `ml` of every full
    /// dof (the spin frames' mass weights).
    pub fn new(model: &crate::model::Model, sys: &System, ml: &[f64]) -> Kinematics {
        let (frames, part_frame) = spin_frames(model, sys, ml);
        Kinematics { x0: model.assembly.node_positions(), node_part: model.assembly.node_parts(), frames, part_frame }
    }

    /// The placement for reduced displacements `q` of system `sys`.
    pub fn placement<'a>(&'a self, sys: &'a System, q: &'a [f64]) -> Placement<'a> {
        Placement::new(sys, &self.x0, &self.node_part, &self.part_frame, &self.frames, q)
    }

    /// The centre (m) and unit axis of part `part`'s spin frame, if it has one.
    pub fn spin_axis(&self, part: usize) -> Option<(Point, Point)> {
        self.part_frame.get(part).copied().flatten().map(|f| (self.frames[f].centre, self.frames[f].axis))
    }

    /// The mean angle (rad) of each part with a spin axis for reduced displacements `q`
    /// or, for reduced velocities, its turning rate (rad/s), by part.
    pub fn spin_angles(&self, q: &[f64]) -> Vec<Option<f64>> {
        self.part_frame.iter().map(|f| f.map(|f| self.frames[f].angle(q))).collect()
    }
}

/// Every spin frame's mean angle (rad) and translation (m) and their rates (rad/s, m/s)
/// at one instant, as an integrator that keeps the reduced vectors only where it observes
/// them gives them (the frames' weights reach over whole parts).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrameValues {
    pub angles: Vec<f64>,
    pub means: Vec<Point>,
    pub rates: Vec<f64>,
    pub mean_velocities: Vec<Point>,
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
    /// Rotation, angle and mean translation of every frame at this instant.
    pub rotations: Vec<Rotation3<f64>>,
    pub angles: Vec<f64>,
    pub means: Vec<Point>,
    /// Mean velocity and turning rate of every frame's part, for
    /// [`Placement::velocity`] (set by [`Placement::set_velocity`]), m/s and rad/s.
    pub mean_velocities: Vec<Point>,
    pub angle_rates: Vec<f64>,
    /// The reduced displacements this placement is for.
    pub q: &'a [f64],
    /// Impulses on a turning part: the velocity that their shares (I - R^T) P, not yet
    /// applied to the linear model, give the whole part (m/s), and those shares (N s).
    pub uniform: Vec<Point>,
    pub shares: Vec<Point>,
}

impl<'a> Placement<'a> {
    /// The placement for reduced displacements `q`.
    pub fn new(
        sys: &'a System,
        x0: &'a [Point],
        node_part: &'a [usize],
        part_frame: &'a [Option<usize>],
        frames: &'a [SpinFrame],
        q: &'a [f64],
    ) -> Placement<'a> {
        let angles: Vec<f64> = frames.iter().map(|f| f.angle(q)).collect();
        let rotations = frames.iter().zip(&angles).map(|(f, &a)| f.rotation(a)).collect();
        let means = frames.iter().map(|f| f.mean(q)).collect();
        let zeros = vec![Point::zeros(); frames.len()];
        Placement {
            sys,
            x0,
            node_part,
            part_frame,
            frames,
            rotations,
            angles,
            means,
            mean_velocities: zeros.clone(),
            angle_rates: vec![0.0; frames.len()],
            q,
            uniform: zeros.clone(),
            shares: zeros,
        }
    }

    /// Takes the parts' mean velocities from the reduced velocities `v`.
    pub fn set_velocity(&mut self, v: &[f64]) {
        self.mean_velocities = self.frames.iter().map(|f| f.mean(v)).collect();
        self.angle_rates = self.frames.iter().map(|f| f.angle(v)).collect();
    }

    /// Takes every frame's angle, translation and rates from `f` instead of the reduced
    /// vectors.
    pub fn set_frames(&mut self, f: &FrameValues) {
        self.rotations = self.frames.iter().zip(&f.angles).map(|(fr, &a)| fr.rotation(a)).collect();
        self.angles.clone_from(&f.angles);
        self.means.clone_from(&f.means);
        self.angle_rates.clone_from(&f.rates);
        self.mean_velocities.clone_from(&f.mean_velocities);
    }

    /// The placement with the mean velocities of `v` set.
    pub fn with_velocity(mut self, v: &[f64]) -> Placement<'a> {
        self.set_velocity(v);
        self
    }

    fn full(&self, q: &[f64], n: usize) -> Point {
        let v = |d: usize| self.sys.t_rows[d].iter().map(|&(p, a)| a * q[p]).sum::<f64>();
        Point::new(v(3 * n), v(3 * n + 1), v(3 * n + 2))
    }

    /// What is left of node `n`'s displacement `u` in its part's spin frame `f` once the
    /// frame's mean translation and turn are taken out (the `w` of the module's docs), m.
    fn remainder(&self, u: Point, n: usize, f: usize) -> Point {
        let fr = &self.frames[f];
        u - self.means[f] - fr.axis.cross(&(self.x0[n] - fr.centre)) * self.angles[f]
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
                let t = self.means[f];
                fr.centre + t + self.rotations[f] * (r + u - t - fr.axis.cross(&r) * self.angles[f])
            }
        }
    }

    /// Where every global node is drawn with its elastic displacement magnified by
    /// `scale`, m, and the size of that elastic displacement (unmagnified), m. A part's
    /// elastic displacement is what is left of its displacement (for a part with a spin
    /// frame, of the remainder carried in the frame) once the part's rigid motion is taken
    /// out: the translation and small rotation that fit its nodes' displacements best
    /// ([`rigid_fit`]). The rigid motion is drawn as it is, the elastic part magnified: a
    /// caliper floating on its bushings is not drawn flying off, nor coloured as strained.
    pub fn magnified(&self, q: &[f64], scale: f64) -> Vec<(Point, f64)> {
        let n = self.x0.len();
        // the displacement (or remainder) of every node
        let d: Vec<Point> = (0..n)
            .map(|i| {
                let u = self.full(q, i);
                match self.frame_of(i) {
                    None => u,
                    Some(f) => self.remainder(u, i, f),
                }
            })
            .collect();
        let parts = self.node_part.iter().copied().max().map_or(0, |p| p + 1);
        let mut members: Vec<Vec<usize>> = vec![Vec::new(); parts];
        for (i, &p) in self.node_part.iter().enumerate() {
            members[p].push(i);
        }
        let mut out = vec![(Point::zeros(), 0.0); n];
        for nodes in members.iter().filter(|m| !m.is_empty()) {
            let x: Vec<Point> = nodes.iter().map(|&i| self.x0[i]).collect();
            let u: Vec<Point> = nodes.iter().map(|&i| d[i]).collect();
            let fit = rigid_fit(&x, &u);
            for (k, &i) in nodes.iter().enumerate() {
                let rigid = fit.at(&x[k]);
                let e = u[k] - rigid;
                let x0 = self.x0[i];
                let drawn = match self.frame_of(i) {
                    None => x0 + rigid + e * scale,
                    Some(f) => {
                        let fr = &self.frames[f];
                        let r = x0 - fr.centre;
                        fr.centre + self.means[f] + self.rotations[f] * (r + rigid + e * scale)
                    }
                };
                out[i] = (drawn, e.norm());
            }
        }
        out
    }

    /// True velocity of global node `n` for reduced velocities `v` (whose mean
    /// velocities [`Placement::set_velocity`] took), m/s.
    pub fn velocity(&self, v: &[f64], n: usize) -> Point {
        let a = self.full(v, n);
        match self.frame_of(n) {
            None => a,
            Some(f) => {
                let fr = &self.frames[f];
                let vm = self.mean_velocities[f];
                // the remainder w turns with the frame too
                let w = self.remainder(self.full(self.q, n), n, f);
                vm + self.rotations[f] * (a - vm + fr.axis.cross(&w) * self.angle_rates[f]) + self.uniform[f]
            }
        }
    }

    /// A direction at node `n` (a face normal in its part's turning frame) turned to the
    /// global axes.
    pub fn to_global(&self, n: usize, a: Point) -> Point {
        match self.frame_of(n) {
            None => a,
            Some(f) => self.rotations[f] * a,
        }
    }

    /// A true force (or impulse) `f` on node `n` as the linear model takes it: returns
    /// R^T f for the node's own dofs and adds the part's share, (I - R^T) f, to
    /// `spread[frame]` (to be spread over the part by [`Placement::spread`]).
    pub fn force_to_local(&self, n: usize, f: Point, spread: &mut [Point]) -> Point {
        match self.frame_of(n) {
            None => f,
            Some(fr) => {
                let local = self.rotations[fr].inverse() * f;
                spread[fr] += f - local;
                local
            }
        }
    }

    /// Forces `spread[frame]` (N, global) spread over each frame's part by mass, as (full
    /// dof, force) pairs.
    pub fn spread(&self, spread: &[Point], out: &mut Vec<(usize, f64)>) {
        for (fr, s) in self.frames.iter().zip(spread) {
            if *s == Point::zeros() {
                continue;
            }
            for &(g, share) in &fr.shares {
                for k in 0..3 {
                    out.push((3 * g + k, share * s[k]));
                }
            }
        }
    }

    /// A true impulse `dp` (N s) on a plain node `n`, as the linear model takes it:
    /// returns R^T dp for the node's dofs, and books the part's share (I - R^T) dp (its
    /// velocity now, in [`Placement::uniform`]; the impulse, in [`Placement::shares`], for
    /// the caller to apply to the whole part).
    pub fn impulse_to_local(&mut self, n: usize, dp: Point) -> Point {
        match self.frame_of(n) {
            None => dp,
            Some(f) => {
                let local = self.rotations[f].inverse() * dp;
                let fr = &self.frames[f];
                let m = fr.mass;
                self.mean_velocities[f] += local / m;
                if fr.inertia > 0.0 {
                    self.angle_rates[f] += fr.axis.cross(&(self.x0[n] - fr.centre)).dot(&local) / fr.inertia;
                }
                self.uniform[f] += (dp - local) / m;
                self.shares[f] += dp - local;
                local
            }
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
                x0 + u - self.means[f] - fr.axis.cross(&(x0 - fr.centre)) * self.angles[f]
            }
        }
    }

    /// A global point seen in the turning frame of part `part` (identity without one), m.
    pub fn into_part_frame(&self, part: usize, x: Point) -> Point {
        match self.part_frame[part] {
            None => x,
            Some(f) => {
                let fr = &self.frames[f];
                fr.centre + self.rotations[f].inverse() * (x - fr.centre - self.means[f])
            }
        }
    }
}

/// A small rigid motion: a translation of the centroid and a rotation vector (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidMotion {
    pub centroid: Point,
    pub translation: Point,
    pub rotation: Point,
}

impl RigidMotion {
    /// The motion's displacement at `x`, m.
    pub fn at(&self, x: &Point) -> Point {
        self.translation + self.rotation.cross(&(x - self.centroid))
    }
}

/// The small rigid motion that fits displacements `u` of points `x` best in least squares:
/// the mean displacement, and the rotation `theta` solving
/// `sum (|r|^2 I - r r^T) theta = sum r x (u - mean)` with `r` from the centroid. Points on
/// one line leave the turn about it undetermined: the fit then keeps only the translation.
pub fn rigid_fit(x: &[Point], u: &[Point]) -> RigidMotion {
    let n = x.len().max(1) as f64;
    let centroid = x.iter().sum::<Point>() / n;
    let translation = u.iter().sum::<Point>() / n;
    let mut a = nalgebra::Matrix3::<f64>::zeros();
    let mut b = Point::zeros();
    for (xi, ui) in x.iter().zip(u) {
        let r = xi - centroid;
        a += nalgebra::Matrix3::identity() * r.norm_squared() - r * r.transpose();
        b += r.cross(&(ui - translation));
    }
    // a singular (collinear) or tiny set: no rotation
    let scale = a.trace().max(f64::MIN_POSITIVE);
    let rotation = match (a / scale).try_inverse() {
        Some(inv) if (a / scale).determinant().abs() > 1e-12 => inv * b / scale,
        _ => Point::zeros(),
    };
    RigidMotion { centroid, translation, rotation }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud() -> Vec<Point> {
        (0..27).map(|i| Point::new((i % 3) as f64 * 0.02, ((i / 3) % 3) as f64 * 0.03, (i / 9) as f64 * 0.01)).collect()
    }

    #[test]
    fn a_small_rigid_motion_is_fitted_exactly_and_leaves_no_elastic_part() {
        let x = cloud();
        let (t, th) = (Point::new(3e-5, -1e-5, 2e-5), Point::new(1e-4, -2e-4, 5e-5));
        let c = x.iter().sum::<Point>() / x.len() as f64;
        let u: Vec<Point> = x.iter().map(|p| t + th.cross(&(p - c))).collect();
        let fit = rigid_fit(&x, &u);
        assert!((fit.translation - t).norm() < 1e-15);
        assert!((fit.rotation - th).norm() < 1e-12);
        for (p, ui) in x.iter().zip(&u) {
            assert!((ui - fit.at(p)).norm() < 1e-15);
        }
    }

    #[test]
    fn a_strain_added_to_a_rigid_motion_is_what_the_fit_leaves() {
        let x = cloud();
        let c = x.iter().sum::<Point>() / x.len() as f64;
        // a symmetric stretch: no net translation or rotation about the centroid
        let strain = |p: &Point| {
            let r = p - c;
            Point::new(1e-3 * r.x, 0.0, -5e-4 * r.z)
        };
        let th = Point::new(0.0, 0.0, 3e-4);
        let u: Vec<Point> = x.iter().map(|p| Point::new(1e-5, 0.0, 0.0) + th.cross(&(p - c)) + strain(p)).collect();
        let fit = rigid_fit(&x, &u);
        for (p, ui) in x.iter().zip(&u) {
            assert!((ui - fit.at(p) - strain(p)).norm() < 1e-14);
        }
    }

    #[test]
    fn collinear_points_keep_only_the_translation() {
        let x: Vec<Point> = (0..5).map(|i| Point::new(i as f64 * 0.01, 0.0, 0.0)).collect();
        let u = vec![Point::new(1e-5, 2e-5, 0.0); 5];
        let fit = rigid_fit(&x, &u);
        assert!((fit.translation - u[0]).norm() < 1e-18);
        assert!(fit.rotation.norm().is_finite());
    }
}
