//! Kinematic (exact) enforcement between two deformable surfaces in the explicit
//! integrator (the paper's disc-lining pairs, Abaqus' kinematic contact): after the
//! predictor, every slave node whose end-of-step position would penetrate its master face
//! gets a contact impulse P on it and -N_j P on the face's nodes (shape weights N_j), with
//! the lumped masses m_s, m_j: the relative velocity changes by P w, w = 1/m_s +
//! sum N_j^2 / m_j. The impulses close every gap exactly at the end of the step and remove
//! the tangential relative velocity exactly while |P_t| <= mu_s P_n (stick); otherwise
//! |P_t| = mu(v) P_n against the sliding (slip). Nodes that share master nodes are solved
//! together by projected Gauss-Seidel sweeps until no impulse changes a relative velocity
//! by more than [`ContactSettings::impulse_tolerance`] (at most [`ContactSettings::impulse_max_sweeps`] sweeps), so sticking is
//! exact to that tolerance, not a regularised creep. Slave nodes must be free nodes with a
//! diagonal mass; a master node that is tied, coupled, fixed or driven is held by its
//! constraint and takes no share of the impulse (its share's work is counted as the
//! constraint's, external work: exact for fixed and driven nodes, an approximation for
//! tied and coupled ones, which the energy balance then shows).
//!

use super::friction::{rule, Friction};
use super::pairing::SurfacePair;
use super::settings::ContactSettings;
use super::{NodeContact, State};
use crate::kinematics::Placement;
use crate::mesh::Point;

/// What a kinematic correction did to one slave node, for the energy account.
pub struct Impulse {
    pub slave: usize,
    /// The master face's nodes with their weights, and whether each took its share
    /// (false: held by a constraint, whose reaction then does the work).
    pub masters: Vec<(usize, f64, bool)>,
    /// Contact force on the slave (global), N.
    pub force: Point,
}

impl SurfacePair {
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
        settings: &ContactSettings,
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
            law: Option<super::friction::StepLaw>,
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
                law: self.step_law(k, dt),
            });
        }
        let mut sweeps = 0;
        let mut worst = 0.0;
        while sweeps < settings.impulse_max_sweeps {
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
                let (pt, state) = if pn == 0.0 {
                    (Point::zeros(), State::Separated)
                } else {
                    let tn = trial.norm();
                    match rule(a.law.as_ref(), tn, pn, || rel_t.norm()) {
                        Friction::Frictionless => (Point::zeros(), State::Slip),
                        Friction::Stick => (trial, State::Stick),
                        Friction::Slip { mu } => (trial * (mu * pn / tn), State::Slip),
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
            if worst <= settings.impulse_tolerance {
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
        self.remember_all(dt, states);
        out
    }
}
