//! Time integration of the assembled model: explicit central differences (lumped mass,
//! stable step, selective mass scaling, frictional contact, energy account), HHT-alpha
//! implicit integration, the loads both share, the spin frames of parts that turn through
//! large angles, and contact between deformable surfaces.

pub mod bulk_viscosity;
pub mod explicit;
pub mod implicit;
pub mod implicit_contact;
pub mod loads;
pub mod mass_scaling;
pub mod placement;
pub mod run;
pub mod surface_contact;
pub mod transient;
