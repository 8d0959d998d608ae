//! Filters. The anti-alias filter of the history outputs: a second-order Butterworth low-pass,
//! discretised by the bilinear transform with pre-warping, run at every solver step, whose
//! output is sampled at the output rate (as Abaqus' output filters do). Its cutoff is 0.4
//! of the output rate (0.8 of the Nyquist frequency), so contact chatter at kHz does not
//! fold into the spectra; below 0.2 of the output rate its gain is within 0.6% of 1. And
//! the zero-phase high-pass that takes the drift out of integrated signals.

/// One channel's filter state.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Butterworth2 {
    b: [f64; 3],
    a: [f64; 2],
    x: [f64; 2],
    y: [f64; 2],
    /// The first sample: the filter runs on the deviations from it, which keeps its
    /// precision when the cutoff is far below the step rate (the recursion's coefficients
    /// then nearly cancel).
    offset: f64,
    started: bool,
}

impl Butterworth2 {
    /// A low-pass with cutoff `fc` (Hz) for samples every `dt` (s).
    pub fn new(fc: f64, dt: f64) -> Butterworth2 {
        let k = (std::f64::consts::PI * fc * dt).tan();
        let q = std::f64::consts::SQRT_2;
        let norm = 1.0 / (1.0 + q * k + k * k);
        let b0 = k * k * norm;
        Butterworth2 {
            b: [b0, 2.0 * b0, b0],
            a: [2.0 * (k * k - 1.0) * norm, (1.0 - q * k + k * k) * norm],
            x: [0.0; 2],
            y: [0.0; 2],
            offset: 0.0,
            started: false,
        }
    }

    /// Filters the next sample. The first sample initialises the state at rest at its
    /// value, so a constant passes unchanged.
    pub fn push(&mut self, x: f64) -> f64 {
        if !self.started {
            self.offset = x;
            self.started = true;
            return x;
        }
        let x = x - self.offset;
        let y = self.b[0] * x + self.b[1] * self.x[0] + self.b[2] * self.x[1]
            - self.a[0] * self.y[0]
            - self.a[1] * self.y[1];
        self.x = [x, self.x[0]];
        self.y = [y, self.y[0]];
        y + self.offset
    }
}

/// A zero-phase second-order Butterworth high-pass at `fc` (Hz) for samples at `rate`
/// (Hz): the bilinear-transform section run forwards and then backwards (fourth order in
/// amplitude, no phase shift), after the least-squares line is taken out (so that the
/// ends start at rest). Removes an integrated signal's drift without moving its cycles in
/// time.
pub fn zero_phase_high_pass(x: &[f64], fc: f64, rate: f64) -> Vec<f64> {
    let k = (std::f64::consts::PI * fc / rate).tan();
    let q = std::f64::consts::SQRT_2;
    let norm = 1.0 / (1.0 + q * k + k * k);
    let b = [norm, -2.0 * norm, norm];
    let a = [2.0 * (k * k - 1.0) * norm, (1.0 - q * k + k * k) * norm];
    let pass = |x: &mut Vec<f64>| {
        let (mut x1, mut x2, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0);
        for v in x.iter_mut() {
            let y = b[0] * *v + b[1] * x1 + b[2] * x2 - a[0] * y1 - a[1] * y2;
            (x2, x1, y2, y1) = (x1, *v, y1, y);
            *v = y;
        }
    };
    let n = x.len() as f64;
    let tm = 0.5 * (n - 1.0);
    let m = super::mean(x);
    let sxx: f64 = (0..x.len()).map(|i| (i as f64 - tm).powi(2)).sum();
    let slope =
        if sxx > 0.0 { x.iter().enumerate().map(|(i, v)| (i as f64 - tm) * (v - m)).sum::<f64>() / sxx } else { 0.0 };
    let mut y: Vec<f64> = x.iter().enumerate().map(|(i, v)| v - m - slope * (i as f64 - tm)).collect();
    pass(&mut y);
    y.reverse();
    pass(&mut y);
    y.reverse();
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gain(f: f64, fc: f64, dt: f64) -> f64 {
        let mut bw = Butterworth2::new(fc, dt);
        let n = (20.0 / (f * dt)) as usize;
        let mut peak: f64 = 0.0;
        for i in 0..n {
            let y = bw.push((2.0 * std::f64::consts::PI * f * i as f64 * dt).sin());
            if i > n / 2 {
                peak = peak.max(y.abs());
            }
        }
        peak
    }

    #[test]
    fn passes_the_band_and_stops_the_chatter() {
        // solver step 1e-6 s, output at 5 kHz: cutoff 2 kHz
        let (fc, dt) = (2000.0, 1e-6);
        assert!((gain(500.0, fc, dt) - 1.0).abs() < 0.01, "500 Hz: {}", gain(500.0, fc, dt));
        assert!((gain(2000.0, fc, dt) - std::f64::consts::FRAC_1_SQRT_2).abs() < 0.01);
        // 1 / sqrt(1 + 10^4) = 0.0100 at ten times the cutoff; the peak over a finite
        // window reads a little above it
        assert!(gain(20000.0, fc, dt) < 0.0125, "20 kHz: {}", gain(20000.0, fc, dt));
        let mut bw = Butterworth2::new(fc, dt);
        assert!((0..1000).all(|_| (bw.push(3.0) - 3.0).abs() < 1e-12), "a constant passes");
    }

    #[test]
    fn the_high_pass_keeps_the_band_in_phase_and_takes_out_a_ramp() {
        let rate = 5000.0;
        let x: Vec<f64> = (0..10000)
            .map(|i| {
                let t = i as f64 / rate;
                (2.0 * std::f64::consts::PI * 80.0 * t).sin() + 0.3 * t
            })
            .collect();
        let y = zero_phase_high_pass(&x, 2.0, rate);
        // away from the ends: the 80 Hz sine alone, unshifted
        for i in 2000..8000 {
            let t = i as f64 / rate;
            assert!((y[i] - (2.0 * std::f64::consts::PI * 80.0 * t).sin()).abs() < 2e-3, "{i}: {}", y[i]);
        }
    }
}
