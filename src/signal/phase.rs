//! Phase diagrams (the paper's Figs. 4, 14, 24b, 25b): velocity against displacement. A
//! measured caliper gives only its acceleration: it is integrated twice (trapezoidal rule)
//! and each integral's drift, from the offset and the noise, is taken out by a zero-phase
//! high-pass well below the groan's band.

use super::filter::zero_phase_high_pass;
use super::{check, SignalError};

/// A trajectory in the phase plane.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PhaseDiagram {
    /// Displacement, the signal's unit times s^2 (m for an acceleration in m/s^2).
    pub displacement: Vec<f64>,
    /// Velocity, the signal's unit times s (m/s).
    pub velocity: Vec<f64>,
}

/// The cumulative trapezoidal integral of `x` sampled at `rate` (Hz), starting at 0.
pub fn integrate(x: &[f64], rate: f64) -> Vec<f64> {
    let h = 0.5 / rate;
    let mut out = Vec::with_capacity(x.len());
    let mut s = 0.0;
    for (i, v) in x.iter().enumerate() {
        if i > 0 {
            s += h * (x[i - 1] + v);
        }
        out.push(s);
    }
    out
}

/// The phase diagram of an acceleration `a` sampled at `rate` (Hz), with drift removed
/// below `high_pass_hz` (a fifth to a tenth of the lowest frequency of interest).
pub fn from_acceleration(a: &[f64], rate: f64, high_pass_hz: f64) -> Result<PhaseDiagram, SignalError> {
    check("the sample rate", rate, rate > 0.0, "positive")?;
    check("the drift high-pass", high_pass_hz, high_pass_hz > 0.0 && high_pass_hz < 0.5 * rate, "in (0, rate/2)")?;
    let a = zero_phase_high_pass(a, high_pass_hz, rate);
    let velocity = zero_phase_high_pass(&integrate(&a, rate), high_pass_hz, rate);
    let displacement = zero_phase_high_pass(&integrate(&velocity, rate), high_pass_hz, rate);
    Ok(PhaseDiagram { displacement, velocity })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sinusoidal_acceleration_with_an_offset_gives_the_ellipse() {
        // x = X sin(w t): a = -w^2 X sin(w t), plus an accelerometer offset of 0.5 m/s^2
        let (rate, f, amp) = (5000.0, 78.0, 1e-5);
        let w = 2.0 * std::f64::consts::PI * f;
        let a: Vec<f64> = (0..10000).map(|i| -w * w * amp * (w * i as f64 / rate).sin() + 0.5).collect();
        let p = from_acceleration(&a, rate, 5.0).unwrap();
        for i in 3000..7000 {
            let t = i as f64 / rate;
            assert!((p.displacement[i] - amp * (w * t).sin()).abs() < 0.01 * amp, "x at {t}");
            assert!((p.velocity[i] - w * amp * (w * t).cos()).abs() < 0.01 * w * amp, "v at {t}");
        }
    }
}
