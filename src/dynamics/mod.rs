//! Time integration of the discretised model ([`crate::discrete`]): explicit central
//! differences (lumped mass, stable step, selective mass scaling, bulk viscosity) and
//! HHT-alpha implicit integration, on one [`state::State`] and one energy account
//! ([`energy`]), driven over a span by [`run`].

pub mod bulk_viscosity;
pub mod energy;
pub mod error;
pub mod explicit;
pub mod implicit;
pub mod mass_scaling;
pub mod run;
pub mod state;
