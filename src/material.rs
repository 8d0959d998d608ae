//! Linear elastic materials as plain data: isotropic, or orthotropic from engineering
//! constants, with a density; and the material orientation a part's section gives them.
//! Every physical value is required: there are no silent defaults. SI units (Pa, kg/m^3).

use nalgebra::{Matrix6, Vector3};

/// A linear elastic material.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Mass density, kg/m^3.
    pub density: f64,
    /// Elastic constants.
    pub elastic: Elastic,
}

/// Elastic constants, isotropic or orthotropic (engineering constants in the material
/// axes 1, 2, 3, as Abaqus' `*ELASTIC, TYPE=ENGINEERING CONSTANTS`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum Elastic {
    Isotropic {
        /// Young's modulus, Pa.
        youngs_modulus: f64,
        /// Poisson's ratio, in (-1, 0.5).
        poisson_ratio: f64,
    },
    Orthotropic {
        /// Young's moduli along the material axes, Pa.
        e1: f64,
        e2: f64,
        e3: f64,
        /// Poisson's ratios nu_ij: lateral strain in j under stress along i (Abaqus'
        /// convention); nu_ji follows by reciprocity, nu_ji = nu_ij E_j / E_i.
        nu12: f64,
        nu13: f64,
        nu23: f64,
        /// Shear moduli, Pa.
        g12: f64,
        g13: f64,
        g23: f64,
    },
}

/// What is wrong with a material; `key` names the offending field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct MaterialError {
    pub key: &'static str,
    pub message: String,
}

impl Material {
    /// Checks that the constants describe a physical (positive definite) material.
    pub fn validate(&self) -> Result<(), MaterialError> {
        let e = |key: &'static str, message: String| Err(MaterialError { key, message });
        if !(self.density > 0.0) || !self.density.is_finite() {
            return e("density", format!("must be positive (kg/m^3), got {}", self.density));
        }
        match &self.elastic {
            Elastic::Isotropic { youngs_modulus, poisson_ratio } => {
                if !(*youngs_modulus > 0.0) || !youngs_modulus.is_finite() {
                    return e(
                        "elastic.isotropic.youngs_modulus",
                        format!("must be positive (Pa), got {youngs_modulus}"),
                    );
                }
                if !(*poisson_ratio > -1.0 && *poisson_ratio < 0.5) {
                    return e("elastic.isotropic.poisson_ratio", format!("must lie in (-1, 0.5), got {poisson_ratio}"));
                }
            }
            Elastic::Orthotropic { e1, e2, e3, g12, g13, g23, .. } => {
                for (k, v) in [
                    ("elastic.orthotropic.e1", e1),
                    ("elastic.orthotropic.e2", e2),
                    ("elastic.orthotropic.e3", e3),
                    ("elastic.orthotropic.g12", g12),
                    ("elastic.orthotropic.g13", g13),
                    ("elastic.orthotropic.g23", g23),
                ] {
                    if !(*v > 0.0) || !v.is_finite() {
                        return e(k, format!("must be positive (Pa), got {v}"));
                    }
                }
                let c = self.elastic.compliance();
                if c.symmetric_eigenvalues().min() <= 0.0 {
                    return e(
                        "elastic.orthotropic",
                        "the compliance matrix is not positive definite: check nu12, nu13, nu23 \
                         against the moduli (nu_ij^2 < E_i / E_j)"
                            .to_string(),
                    );
                }
            }
        }
        Ok(())
    }
}

impl Elastic {
    /// The 6x6 compliance matrix in Voigt order (11, 22, 33, 12, 13, 23) with engineering
    /// shear strains, 1/Pa.
    pub fn compliance(&self) -> Matrix6<f64> {
        let mut s = Matrix6::zeros();
        match *self {
            Elastic::Isotropic { youngs_modulus: e, poisson_ratio: nu } => {
                for i in 0..3 {
                    for j in 0..3 {
                        s[(i, j)] = if i == j { 1.0 / e } else { -nu / e };
                    }
                }
                let g = e / (2.0 * (1.0 + nu));
                for i in 3..6 {
                    s[(i, i)] = 1.0 / g;
                }
            }
            Elastic::Orthotropic { e1, e2, e3, nu12, nu13, nu23, g12, g13, g23 } => {
                s[(0, 0)] = 1.0 / e1;
                s[(1, 1)] = 1.0 / e2;
                s[(2, 2)] = 1.0 / e3;
                s[(0, 1)] = -nu12 / e1;
                s[(1, 0)] = -nu12 / e1;
                s[(0, 2)] = -nu13 / e1;
                s[(2, 0)] = -nu13 / e1;
                s[(1, 2)] = -nu23 / e2;
                s[(2, 1)] = -nu23 / e2;
                s[(3, 3)] = 1.0 / g12;
                s[(4, 4)] = 1.0 / g13;
                s[(5, 5)] = 1.0 / g23;
            }
        }
        s
    }

    /// The 6x6 stiffness matrix (inverse of the compliance), Pa.
    pub fn stiffness(&self) -> Matrix6<f64> {
        self.compliance().try_inverse().unwrap_or_else(Matrix6::zeros)
    }

    /// True for an isotropic material.
    pub fn is_isotropic(&self) -> bool {
        matches!(self, Elastic::Isotropic { .. })
    }
}

/// A material orientation: the local axes 1, 2, 3 of a part's material.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum Orientation {
    /// Axis 1 along `axis_1`, axis 2 in the plane of `axis_1` and `axis_2`, axis 3 = 1 x 2
    /// (Abaqus `SYSTEM=RECTANGULAR` with points a and b).
    Rectangular { axis_1: [f64; 3], axis_2: [f64; 3] },
}

impl Orientation {
    /// Orthonormal axes (rows are axes 1, 2, 3 in global coordinates), or `None` if the
    /// two vectors are parallel or zero.
    pub fn axes(&self) -> Option<[Vector3<f64>; 3]> {
        match self {
            Orientation::Rectangular { axis_1, axis_2 } => {
                let a = Vector3::from(*axis_1);
                let b = Vector3::from(*axis_2);
                let e1 = a.try_normalize(1e-12)?;
                let e3 = e1.cross(&b).try_normalize(1e-12)?;
                let e2 = e3.cross(&e1);
                Some([e1, e2, e3])
            }
        }
    }
}
