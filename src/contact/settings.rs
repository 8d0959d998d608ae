//! The contact solvers' settings: tolerances, sweep caps and the switches of the fast
//! paths, each with its default and what it means.

/// Settings of the contact solvers, shared by the integrators. The defaults are what the
/// shipped cases and the verification rigs were checked with (README "Reference check").
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ContactSettings {
    /// Explicit kinematic contact: the projected Gauss-Seidel sweeps over a pair's
    /// impulses stop once no impulse changes a relative velocity by more than this, m/s
    /// (default: 1e-10).
    pub impulse_tolerance: f64,
    /// Explicit kinematic contact: at most this many sweeps a step (default: 200).
    pub impulse_max_sweeps: usize,
    /// Implicit contact: the block Gauss-Seidel sweeps on the compliance matrix stop once
    /// no node's relative motion over the step changes by more than this, m (default:
    /// 1e-12). A lining sliding at 1 mm/s moves 5e-8 m in a 5e-5 s step, so this is 2e-5
    /// of it, and a node held stuck for 0.1 s creeps by at most 2 nm. On the default
    /// brake's first 10 ms it changes no contact state against 1e-14 m and the friction
    /// ratios by 2e-4 at most, with 50 sweeps a step instead of 86.
    pub compliance_tolerance: f64,
    /// Implicit and reduced paths: when given, the step's tolerance is this times the
    /// step, m/s, in place of [`ContactSettings::compliance_tolerance`] (default: none,
    /// the fixed tolerance). The tolerance is a relative motion over the step, so a fixed
    /// one errs on velocities by tolerance / step and adds up over a span to (span /
    /// step) times itself: halving the step doubles both. With this, both stay as the
    /// step shrinks, and a step study compares steps, not tolerances (BENCHMARKS.md "How
    /// long two runs stay together": at 6.25e-6 s the fixed 1e-12 m moves a creeping
    /// lining's slip speed by 8%). 2e-8 m/s gives the default 1e-12 m at 5e-5 s.
    pub velocity_tolerance: Option<f64>,
    /// Implicit contact: at most this many sweeps a step (default: 1000).
    pub compliance_max_sweeps: usize,
    /// Implicit contact: how many past sweeps Anderson mixing combines; 0 gives the plain
    /// sweeps of the reference path (default: 6).
    pub anderson_depth: usize,
    /// Implicit contact: from this many paired nodes on, a sweep runs on two threads (the
    /// same bits; default: 1000). `cargo bench --bench contact_sweeps`, machine otherwise
    /// idle: 2,916 nodes (H 612 MB, the fine mesh pairs 2,844) 84.7 ms a sweep on one
    /// thread, 54.2 ms on two; 1,444 nodes 19.7 and 12.3 ms; 484 nodes (the default mesh's
    /// size) 0.63 ms on either.
    pub split_sweep_nodes: usize,
    /// Implicit contact: the compliance matrix of a step is used again while the same
    /// nodes are paired and no coefficient of their maps G (shape weights times the turn
    /// of a spin frame, of order 1) has changed by more than this (default: 1e-3). The
    /// last step's forces are applied in the free solve and the relative motions are
    /// measured on the true positions, so a matrix that old errs only on the change of the
    /// forces over the step, by about this fraction.
    pub compliance_reuse_tolerance: f64,
    /// Reduced path: its velocity-level compliance matrix is used again while the same
    /// nodes are paired and no coefficient of their maps has changed by more than this
    /// (default: 1e-3), with the sweeps on it corrected to the step's own maps: they are
    /// repeated from the motions of the exact product (R and the modes over the same
    /// entries, with the new maps) until those and the sweeps' own agree to
    /// [`ContactSettings::compliance_tolerance`]. Uncorrected, a stale matrix would err on
    /// the end-of-step velocities by about this fraction of the velocity the contact
    /// forces cause (2e-5 m/s for a micrometre of lining compression at 5e-5 s and 1e-3),
    /// which nothing takes back (sticking nodes creep apart and load their neighbours
    /// unevenly).
    pub velocity_compliance_reuse_tolerance: f64,
    /// Implicit contact, a diagnostic of the position-level sticking (issue 18): after
    /// the position solve of a step, an impulse on the same compliance matrix sets every
    /// sticking node's end-of-step relative velocity (all three components) to zero, on
    /// the velocities only; the accelerations stay the step's, and the kinetic energy the
    /// jump takes out is booked as numerical dissipation (default: false).
    pub stick_velocity_correction: bool,
    /// Implicit contact, a diagnostic (issue 18): a sliding node's friction coefficient at
    /// its end-of-step sliding speed (HHT's v1 from the step's relative displacement and
    /// the relative velocity and acceleration at its start) instead of the step's mean,
    /// relative displacement / dt (default: false).
    pub mu_at_end_velocity: bool,
    /// Reduced path: the friction problem's solver, `"newton"` (a semismooth Newton
    /// method on the velocity-level compliance, with the block Gauss-Seidel sweeps as
    /// its fallback; [`super::newton`]) or `"gauss_seidel"` (the sweeps alone, the
    /// reference; default: newton).
    pub velocity_solver: VelocitySolver,
    /// The sweeps' update of a sliding node's friction coefficient where mu is taken at
    /// the iterate's sliding speed (the reduced path): `"iterate"` (mu at the speed the
    /// iterate gives the node, a fixed point; the reference) or `"descent"` (the root of
    /// mu = mu(v(mu)) that the node's own equation reaches by descent from the iterate's
    /// mu, a sliding node inside the static cone kept on its sliding branch until that
    /// branch reaches mu_s, and no Anderson mixing: on a law that weakens with speed the
    /// sweeps then seek a stable root at every node; BENCHMARKS.md "The weakening
    /// bound"). Default: iterate.
    pub node_update: NodeUpdate,
    /// Reduced path, Newton solver: a Newton step solves with a factor of the stuck
    /// nodes' compliance blocks (H + C over the nodes in contact) kept across steps while
    /// the matrix stays, corrected by the Woodbury identity for the rows of the nodes that
    /// slide or separate (while they are at most half its rows), instead of factoring the
    /// step's Jacobian anew (the reference: `false`). Default: true. The same solution to
    /// the solver's tolerance; a dense factor costs about (3 n)^3 / 1.5 flops for n nodes
    /// in contact, against two triangular solves and (r^2 3 n) for r changed rows.
    pub stick_factor: bool,
    /// Reduced path: a paired node takes part in a step's friction problem only while its
    /// gap at the end of the step's free motion (the start gap plus its normal relative
    /// velocity times the step, no contact force) is at most this, m; once in, it stays
    /// while that gap is at most twice this. A node left out is open for the step (no
    /// force, state separated), as in Moreau-Jean's activation of a constraint by its
    /// predicted gap; one that the other nodes' forces close within the step is taken in
    /// at the next, its gap measured on the true positions (the profile's "deepest gap of
    /// a node taken in", a penetration if negative). `inf` takes in every paired node
    /// (the reference). Default: 1e-5 m, a fifth of the piston's running clearance in its
    /// bore, against a relative motion of about 1e-8 m a step (1e-4 m/s at 5e-5 s).
    pub activation_gap: f64,
}

/// The sweeps' update of a sliding node's coefficient ([`ContactSettings::node_update`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NodeUpdate {
    #[default]
    Iterate,
    Descent,
}

/// The reduced path's friction solver ([`ContactSettings::velocity_solver`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocitySolver {
    #[default]
    Newton,
    GaussSeidel,
}

impl ContactSettings {
    /// The settings a run at step `dt` (s) uses: the compliance tolerance that
    /// [`ContactSettings::velocity_tolerance`] gives at that step, when given.
    pub fn at_step(self, dt: f64) -> ContactSettings {
        match self.velocity_tolerance {
            Some(v) => ContactSettings { compliance_tolerance: v * dt, ..self },
            None => self,
        }
    }
}

impl Default for ContactSettings {
    fn default() -> ContactSettings {
        ContactSettings {
            impulse_tolerance: 1e-10,
            impulse_max_sweeps: 200,
            compliance_tolerance: 1e-12,
            velocity_tolerance: None,
            compliance_max_sweeps: 1000,
            anderson_depth: 6,
            split_sweep_nodes: 1000,
            compliance_reuse_tolerance: 1e-3,
            velocity_compliance_reuse_tolerance: 1e-3,
            stick_velocity_correction: false,
            mu_at_end_velocity: false,
            velocity_solver: VelocitySolver::Newton,
            node_update: NodeUpdate::Iterate,
            stick_factor: true,
            activation_gap: 1e-5,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_velocity_tolerance_gives_the_steps_tolerance_and_none_keeps_the_fixed_one() {
        let fixed = ContactSettings { compliance_tolerance: 3e-13, ..ContactSettings::default() };
        assert_eq!(fixed.at_step(1e-6), fixed);
        let rate = ContactSettings { velocity_tolerance: Some(2e-8), ..ContactSettings::default() };
        let at = |dt: f64| rate.at_step(dt).compliance_tolerance;
        assert!((at(5e-5) - 1e-12).abs() < 1e-27, "{}", at(5e-5));
        assert!((at(6.25e-6) - 1.25e-13).abs() < 1e-28, "{}", at(6.25e-6));
        // everything else stays as given
        assert_eq!(ContactSettings { compliance_tolerance: 1e-12, ..rate.at_step(6.25e-6) }, rate);
    }
}
