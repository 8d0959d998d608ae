//! What a run records, independent of any viewer: the time series of the paper's
//! quantities, anti-alias filtered and sampled at the case's output rate, and what is read
//! from it afterwards (a run's analyses, two runs compared), and the paper's published
//! values to set beside them.

pub mod comparison;
pub mod contact_fields;
pub mod frames;
pub mod paper;
pub mod run_analysis;
pub mod series;
pub mod slip;
