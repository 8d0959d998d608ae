//! The energy account of a transient run, J.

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
}

impl Energies {
    /// external work - (kinetic + strain + viscous + friction + numerical): zero but for
    /// the account's own approximations (the explicit rectangle rule) and round-off.
    pub fn balance_error(&self) -> f64 {
        self.external_work - (self.kinetic + self.strain + self.viscous + self.friction + self.numerical)
    }
}
