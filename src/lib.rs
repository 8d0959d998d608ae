// `!(x > 0.0)` is used on purpose throughout: it rejects NaN as well as non-positive values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Index loops over dofs, nodes and Voigt components read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

//! groan: transient simulation of brake creep groan.
//!
//! Data flows one way: a case file becomes a validated [`case::Case`], which builds a
//! [`model::Model`] (meshes, materials, connections, contact pairs, subsystems, loads);
//! solvers and analyses sit above the model and sinks (Rerun, files) at the edge.
//! Everything inside is SI: m, kg, s, N, Pa.

pub mod case;
pub mod contact;
pub mod discrete;
pub mod dynamics;
pub mod fem;
pub mod kinematics;
pub mod material;
pub mod mesh;
pub mod modal;
pub mod model;
pub mod output;
pub mod records;
pub mod reduced;
pub mod results;
pub mod signal;
pub mod statics;
