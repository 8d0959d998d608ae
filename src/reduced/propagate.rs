//! The exact one-step map of the reduced model's modal equations,
//!
//! eta'' + C_m eta' + Omega^2 eta = g(t)   (unit modal masses),
//!
//! with the modal force g linear over the step (first-order hold: g_n at its start, g_n+1
//! at its end). The damping C_m (the projected dampers of the bushings and SD1-SD3, bulk
//! viscosity, Rayleigh) couples the modes, so the map is the state-space exponential of
//! the whole modal system, not a product of single-mode ones: with z = [eta; eta'] and
//! A = [0, I; -Omega^2, -C_m],
//!
//! z_n+1 = E z_n + G_0 g_n + G_1 g_n+1,   E = exp(A h),
//!
//! G_1 = (1/h) int_0^h exp(A s) B (h - s) ds and G_0 = int_0^h exp(A s) B ds - G_1,
//! B = [0; I], all from one exponential of an augmented matrix (Van Loan's method). The map
//! has no period error and no numerical damping at any step: a mode at any frequency is
//! propagated as the linear system moves it between the ends of the step.

use nalgebra::{DMatrix, DVector};

/// The exact step of a modal system.
pub struct ModalStep {
    /// Modes.
    pub modes: usize,
    /// Step, s.
    pub h: f64,
    /// exp(A h), 2m x 2m.
    pub e: DMatrix<f64>,
    /// The response of z at the end of the step to the modal force at its start and at
    /// its end, 2m x m each (s^2 and s per unit modal force).
    pub g0: DMatrix<f64>,
    pub g1: DMatrix<f64>,
}

impl ModalStep {
    /// The step `h` (s) of modes with eigenvalues `omega2` ((rad/s)^2) and modal damping
    /// `damping` (m x m, 1/s).
    pub fn new(omega2: &[f64], damping: &DMatrix<f64>, h: f64) -> ModalStep {
        let m = omega2.len();
        // the augmented matrix [A, B, 0; 0, 0, I; 0, 0, 0] h
        let n = 4 * m;
        let mut aug = DMatrix::<f64>::zeros(n, n);
        for i in 0..m {
            aug[(i, m + i)] = h;
            aug[(m + i, i)] = -omega2[i] * h;
            for j in 0..m {
                aug[(m + i, m + j)] = -damping[(i, j)] * h;
            }
            aug[(m + i, 2 * m + i)] = h;
            aug[(2 * m + i, 3 * m + i)] = 1.0;
        }
        let x = aug.exp();
        // blocks: E = x[0..2m, 0..2m]; int_0^h e^{As} B ds = x[0..2m, 2m..3m];
        // int_0^h e^{As} B (h - s)/h ds = x[0..2m, 3m..4m] (the last column block carries
        // the 1/h through its identity times h in the second row block)
        let e = x.view((0, 0), (2 * m, 2 * m)).into_owned();
        let whole = x.view((0, 2 * m), (2 * m, m)).into_owned();
        let g1 = x.view((0, 3 * m), (2 * m, m)).into_owned();
        let g0 = whole - &g1;
        ModalStep { modes: m, h, e, g0, g1 }
    }

    /// The state [eta; eta'] at the end of the step from `z` at its start, under modal
    /// forces `g_start` and `g_end` (N per unit modal mass).
    pub fn advance(&self, z: &[f64], g_start: &[f64], g_end: &[f64]) -> Vec<f64> {
        let z = DVector::from_column_slice(z);
        let (a, b) = (DVector::from_column_slice(g_start), DVector::from_column_slice(g_end));
        (&self.e * z + &self.g0 * a + &self.g1 * b).as_slice().to_vec()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_undamped_mode_under_a_ramp_is_exact_at_any_step() {
        // x'' + w^2 x = g t / T from rest: x = g/w^2 (t/T - sin(w t)/(w T))
        let (w, g, steps) = (2.0 * std::f64::consts::PI * 500.0, 3.0, 40);
        for h in [1e-5, 2e-4, 1e-3] {
            let total = h * steps as f64;
            let st = ModalStep::new(&[w * w], &DMatrix::zeros(1, 1), h);
            let mut z = vec![0.0, 0.0];
            for k in 0..steps {
                let (t0, t1) = (k as f64 * h, (k + 1) as f64 * h);
                z = st.advance(&z, &[g * t0 / total], &[g * t1 / total]);
            }
            let t = total;
            let exact = g / (w * w) * (t / total - (w * t).sin() / (w * total));
            let exact_v = g / (w * w) * (1.0 / total - (w * t).cos() / total);
            assert!((z[0] - exact).abs() < 1e-10 * (g / (w * w)), "h {h}: {} vs {exact}", z[0]);
            assert!((z[1] - exact_v).abs() < 1e-9 * (g / (w * w * total)), "h {h}: {} vs {exact_v}", z[1]);
        }
    }

    #[test]
    fn coupled_damped_modes_follow_a_fine_reference_integration() {
        // two modes coupled by a non-proportional damping matrix, a ramped force on one
        let om2 = [(2.0 * std::f64::consts::PI * 80.0f64).powi(2), (2.0 * std::f64::consts::PI * 310.0f64).powi(2)];
        let c = DMatrix::from_row_slice(2, 2, &[12.0, 30.0, 30.0, 95.0]);
        let force = |t: f64| [2.0 * t / 0.02, 0.0];
        let h = 5e-4;
        let st = ModalStep::new(&om2, &c, h);
        let mut z = vec![0.0; 4];
        let steps = 40;
        for k in 0..steps {
            let (t0, t1) = (k as f64 * h, (k + 1) as f64 * h);
            z = st.advance(&z, &force(t0), &force(t1));
        }
        // classic RK4 at a step 500 times shorter
        let rhs = |t: f64, y: &[f64; 4]| -> [f64; 4] {
            let f = force(t);
            let acc = |i: usize| f[i] - om2[i] * y[i] - c[(i, 0)] * y[2] - c[(i, 1)] * y[3];
            [y[2], y[3], acc(0), acc(1)]
        };
        let mut y = [0.0; 4];
        let dt = h / 500.0;
        for k in 0..steps * 500 {
            let t = k as f64 * dt;
            let k1 = rhs(t, &y);
            let k2 = rhs(t + dt / 2.0, &std::array::from_fn(|i| y[i] + dt / 2.0 * k1[i]));
            let k3 = rhs(t + dt / 2.0, &std::array::from_fn(|i| y[i] + dt / 2.0 * k2[i]));
            let k4 = rhs(t + dt, &std::array::from_fn(|i| y[i] + dt * k3[i]));
            y = std::array::from_fn(|i| y[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        }
        for i in 0..4 {
            let scale = y.iter().take(2).chain(y.iter().skip(2)).map(|v| v.abs()).fold(0.0, f64::max);
            let s = if i < 2 { y[0].abs().max(y[1].abs()) } else { scale };
            assert!((z[i] - y[i]).abs() < 1e-8 * s, "component {i}: {} vs {}", z[i], y[i]);
        }
    }
}
