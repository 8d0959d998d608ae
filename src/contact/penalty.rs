//! Penalty enforcement between two deformable surfaces (the paper's piston, finger and
//! bore pairs): a normal spring of stiffness k A per slave node (k in Pa/m, A its tributary
//! area) and a tangential sticking spring of the same stiffness whose anchor slides when
//! its force would exceed mu_s times the normal force (then the force is mu(v) times the
//! normal force): sticking is elastic, never a drift.

use super::friction::{rule, Friction};
use super::pairing::SurfacePair;
use super::{NodeContact, State};
use crate::kinematics::Placement;
use crate::mesh::Point;

impl SurfacePair {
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
            match rule(self.step_law(k, dt).as_ref(), ft.norm(), fn_, || rel_t.norm()) {
                Friction::Stick => {}
                Friction::Slip { mu } => {
                    let cap = mu * fn_;
                    ft *= cap / ft.norm();
                    s_e = -ft / ka;
                    state = State::Slip;
                }
                Friction::Frictionless => {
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
        self.remember_all(dt, states);
    }
}
