//! Time integration of the assembled model. This first part holds the explicit central
//! difference integrator for the linear constrained system (lumped mass, Rayleigh and
//! discrete damping, pressures and prescribed motions on amplitude tables) with its
//! stable step and energy account. Frictional contact and large rotations come next.

pub mod explicit;
pub mod implicit;
pub mod loads;
pub mod mass_scaling;
