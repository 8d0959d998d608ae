//! Mass scaling for the explicit integrator: the density of every element whose own
//! stable step (shortest edge over the dilatational wave speed) is below a target step is
//! raised by (target / dt_e)^2, which adds diagonal (lumped) mass to its nodes. The plan
//! reports the mass it adds per part and in all; `modal_shift` measures what it does to
//! the modes below a frequency.

use crate::fem::assembly::material_stiffness;
use crate::fem::element::Formulation;
use crate::fem::system::ContactState;
use crate::mesh::quality;
use crate::modal::problem::{model_modes_scaled, ModesError};
use crate::model::Model;

/// A mass-scaling plan.
#[derive(Debug, Clone)]
pub struct MassScaling {
    /// Target stable step, s.
    pub target_dt: f64,
    /// Density factor (>= 1) of every element, per part.
    pub factors: Vec<Vec<f64>>,
    /// Mass added to each part, kg.
    pub added_mass: Vec<f64>,
    /// Mass of the flexible parts before scaling, kg.
    pub total_mass: f64,
    /// Elements scaled.
    pub scaled_elements: usize,
}

impl MassScaling {
    /// Added mass over the flexible parts' mass.
    pub fn added_fraction(&self) -> f64 {
        self.added_mass.iter().sum::<f64>() / self.total_mass
    }
}

/// The element's own stable step estimate: shortest edge / sqrt(max C_ii / rho), s.
pub fn element_dt(model: &Model, part: usize, e: usize) -> f64 {
    let mesh = &model.assembly.parts[part];
    let mat = &model.materials[&model.part_materials[part]];
    let c = material_stiffness(mat, model.orientations[part].as_ref());
    let cmax = (0..3).map(|i| c[(i, i)]).fold(0.0, f64::max);
    let el = &mesh.elements[e];
    let s = el.node_slice();
    let mut lmin = f64::INFINITY;
    for i in 0..s.len() {
        for j in i + 1..s.len() {
            lmin = lmin.min((mesh.nodes[s[i]] - mesh.nodes[s[j]]).norm());
        }
    }
    lmin / (cmax / mat.density).sqrt()
}

/// Plans the scaling to `target_dt` (s).
pub fn plan(model: &Model, target_dt: f64) -> MassScaling {
    let asm = &model.assembly;
    let mut factors = Vec::new();
    let mut added = Vec::new();
    let mut total = 0.0;
    let mut scaled = 0;
    for (pi, mesh) in asm.parts.iter().enumerate() {
        let rho = model.materials[&model.part_materials[pi]].density;
        let mut f = Vec::with_capacity(mesh.elements.len());
        let mut add = 0.0;
        for e in 0..mesh.elements.len() {
            let dt = element_dt(model, pi, e);
            let m_e = rho * quality::element_volume(mesh, e);
            total += m_e;
            let k = if dt < target_dt { (target_dt / dt).powi(2) } else { 1.0 };
            if k > 1.0 {
                scaled += 1;
                add += m_e * (k - 1.0);
            }
            f.push(k);
        }
        factors.push(f);
        added.push(add);
    }
    MassScaling { target_dt, factors, added_mass: added, total_mass: total, scaled_elements: scaled }
}

/// The modes below `below_hz` of the model with contact stuck, unscaled and scaled:
/// (frequency unscaled, frequency scaled) pairs, Hz.
pub fn modal_shift(model: &Model, s: &MassScaling, count: usize, below_hz: f64) -> Result<Vec<(f64, f64)>, ModesError> {
    let a = model_modes_scaled(model, count, Formulation::Condensed, ContactState::Stuck, None)?;
    let b = model_modes_scaled(model, count, Formulation::Condensed, ContactState::Stuck, Some(&s.factors))?;
    Ok(a.iter()
        .zip(&b)
        .filter(|(x, _)| x.frequency_hz < below_hz)
        .map(|(x, y)| (x.frequency_hz, y.frequency_hz))
        .collect())
}
