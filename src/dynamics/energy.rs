//! The energy account of a transient run (J), its one balance, and what a step of each
//! scheme adds to it: central differences by the rectangle rule at the integer steps,
//! HHT-alpha by trapezoids with its numerical dissipation from the scheme's own energy
//! identity ([`numerical_dissipation`]).

use crate::contact::explicit::ContactPower;
use crate::discrete::Driven;

/// The energy account, J.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Energies {
    /// Work of pressures and of the reactions of prescribed motions.
    pub external_work: f64,
    pub kinetic: f64,
    /// Elastic energy of the structure and of the penalty contact springs.
    pub strain: f64,
    /// Dissipated by Rayleigh and discrete dampers.
    pub viscous: f64,
    /// Dissipated at the contact interfaces: friction while sliding, plus the normal
    /// velocity that exact enforcement removes on impact.
    pub friction: f64,
    /// Taken out by the time-stepping scheme itself, from its discrete energy identity
    /// (HHT-alpha's; zero for central differences, whose account has no such term).
    pub numerical: f64,
    /// Of `numerical`: the kinetic energy the stick velocity correction took out
    /// ([`crate::contact::settings::ContactSettings::stick_velocity_correction`]; zero
    /// without it).
    #[serde(default)]
    pub stick_correction: f64,
    /// Of `friction`: what the normal contact forces took (impacts and the penalty
    /// springs' normal losses), where the scheme tells the two apart (the reduced path;
    /// zero on the others, which book both as friction).
    #[serde(default)]
    pub impact: f64,
}

impl Energies {
    /// external work - (kinetic + strain + viscous + friction + numerical): zero but for
    /// the account's own approximations (the explicit rectangle rule) and round-off.
    pub fn balance_error(&self) -> f64 {
        self.external_work - (self.kinetic + self.strain + self.viscous + self.friction + self.numerical)
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The trapezoid of a force over a step's displacement `du`: its values at the start and
/// end of the step, J.
fn trapezoid(f: [&[f64]; 2], du: &[f64]) -> f64 {
    (0..du.len()).map(|i| 0.5 * (f[0][i] + f[1][i]) * du[i]).sum()
}

/// One central-difference step as the account takes it: reduced vectors at the step's
/// integer time (m, m/s, N).
pub struct CentralDifferenceStep<'a> {
    pub dt: f64,
    /// Displacements and velocities.
    pub q: &'a [f64],
    pub v: &'a [f64],
    /// K q and M v.
    pub ku: &'a [f64],
    pub mv: &'a [f64],
    /// The force the outside applies (pressures on every dof, and the reaction that keeps
    /// each driven dof on its prescribed motion), the damping force the step applied, and
    /// the penalty contact force.
    pub outside: &'a [f64],
    pub damping: &'a [f64],
    pub penalty: &'a [f64],
    /// The power of the other contact forces.
    pub contact: ContactPower,
    /// The energy the penalty springs held before the step and hold after it, J.
    pub penalty_energy: [f64; 2],
}

/// One HHT-alpha step as the account takes it: the scheme's parameters and step (s), the
/// step's displacement, and each reduced quantity at the start and the end of the step
/// (`[start, end]`): F = K u + C v the internal forces, f the loads, fc the contact force
/// applied, R the reactions of the driven dofs.
pub struct HhtStep<'a> {
    pub alpha: f64,
    pub gamma: f64,
    pub beta: f64,
    pub dt: f64,
    pub du: &'a [f64],
    /// The displacements at the end of the step, and M v there.
    pub u1: &'a [f64],
    pub mv1: &'a [f64],
    pub v: [&'a [f64]; 2],
    pub a: [&'a [f64]; 2],
    pub ku: [&'a [f64]; 2],
    pub cv: [&'a [f64]; 2],
    pub ma: [&'a [f64]; 2],
    pub f: [&'a [f64]; 2],
    pub fc: [&'a [f64]; 2],
    pub r: [&'a [f64]; 2],
    /// The driven dofs (where R acts).
    pub driven: &'a [Driven],
    /// The work of the rigid planes' drivers on the slave nodes over the step, J.
    pub plane_work: f64,
    /// The energy the penalty springs held before the step and hold after it, J.
    pub penalty_energy: [f64; 2],
}

impl Energies {
    /// Adds a central-difference step. The rectangle rule at the integer steps: for
    /// inertia forces it telescopes exactly (sum of M a_k v_k dt = M/2 v^2 at the half
    /// step), so once accelerations stop the work matches the kinetic energy; while a
    /// prescribed motion accelerates, the account lags by about M v a dt / 2.
    pub fn add_central_difference_step(&mut self, s: &CentralDifferenceStep) {
        let dt = s.dt;
        self.external_work += dt * (dot(s.outside, s.v) + s.contact.external);
        // the work of the damping force the step applied
        self.viscous += dt * dot(s.damping, s.v);
        self.friction += dt * s.contact.dissipated;
        // penalty contact: its forces' work on the bodies, less the energy its springs
        // hold, is what friction dissipated
        let [before, after] = s.penalty_energy;
        self.friction += -dt * dot(s.penalty, s.v) - (after - before);
        self.kinetic = 0.5 * dot(s.mv, s.v);
        self.strain = 0.5 * dot(s.ku, s.q) + after;
    }

    /// Adds an HHT-alpha step: every work a trapezoid over the step's displacement, and
    /// the scheme's own dissipation from its energy identity ([`numerical_dissipation`]).
    pub fn add_hht_step(&mut self, s: &HhtStep) {
        let du = s.du;
        // pressures, and a driven dof's reaction (what the step's equation needs on it
        // besides the loads and the contact force)
        let mut work = trapezoid(s.f, du);
        for d in s.driven {
            let i = d.dof;
            work += 0.5 * (s.r[0][i] + s.r[1][i]) * du[i];
        }
        self.external_work += work;
        // the contact forces' work on the bodies is what the contact dissipated
        self.friction -= trapezoid(s.fc, du);
        if s.plane_work != 0.0 {
            // a moving plane's driver does work on the slaves; what the slaves did not take
            // up is dissipated
            self.external_work += s.plane_work;
            self.friction += s.plane_work;
        }
        self.viscous += trapezoid(s.cv, du);
        self.numerical += numerical_dissipation(s);
        self.kinetic = 0.5 * dot(s.mv1, s.v[1]);
        let [before, after] = s.penalty_energy;
        self.strain = 0.5 * dot(s.ku[1], s.u1) + after;
        self.friction -= after - before;
    }
}

/// The numerical dissipation of one HHT-alpha step (J), from the scheme's own energy
/// identity. The step's equation holds exactly on every dof. Taken with the step's
/// displacement and the Newmark relations (jumps `[x] = x1 - x0`, means
/// `<x> = (x0 + x1) / 2`), it becomes the energy identity below: dT and dV the changes of
/// kinetic and strain energy, D this function's value.
///
/// ```text
/// M a1 + (1 + alpha) F1 - alpha F0 = (1 + alpha) f1 - alpha f0 + fc1 + R1
/// du = dt <v> + dt^2 (beta - gamma / 2) [a],   dv = dt (a1 - (1 - gamma) [a])
///
/// dT + dV + du . <C v> + D = du . <f> + du . <fc> + du . <R>
///
/// D = (1/2 + alpha) du . ([K u] + [C v] - [f]) + dt (1 - gamma) <v> . M [a]
///   + dt^2 (beta - gamma / 2) [a] . M a1 - du . ([fc] + [R]) / 2
/// ```
///
/// D is the energy the scheme itself takes out (or puts in) in the step. For the
/// trapezoidal rule (alpha = 0) it is half the step's change of its equation, which holds
/// at both ends of the step: zero. The other terms are the account's external work
/// (pressures and reactions), contact work and viscous dissipation, each a trapezoid
/// computed on its own, so the balance checks the step.
pub fn numerical_dissipation(s: &HhtStep) -> f64 {
    let (du, v, a, ku, cv, ma, f, fc, r) = (s.du, s.v, s.a, s.ku, s.cv, s.ma, s.f, s.fc, s.r);
    let mut d = 0.0;
    for i in 0..du.len() {
        let jump = ku[1][i] - ku[0][i] + cv[1][i] - cv[0][i] - (f[1][i] - f[0][i]);
        let applied = fc[1][i] - fc[0][i] + r[1][i] - r[0][i];
        d += (0.5 + s.alpha) * du[i] * jump - 0.5 * du[i] * applied
            + s.dt * (1.0 - s.gamma) * 0.5 * (v[0][i] + v[1][i]) * (ma[1][i] - ma[0][i])
            + s.dt * s.dt * (s.beta - 0.5 * s.gamma) * (a[1][i] - a[0][i]) * ma[1][i];
    }
    d
}
