//! Filters. The anti-alias filter of the history outputs: a second-order Butterworth low-pass,
//! discretised by the bilinear transform with pre-warping, run at every solver step, whose
//! output is sampled at the output rate (as Abaqus' output filters do). Its cutoff is 0.4
//! of the output rate (0.8 of the Nyquist frequency), so contact chatter at kHz does not
//! fold into the spectra; below 0.2 of the output rate its gain is within 0.6% of 1. The
//! zero-phase high-pass that takes the drift out of integrated signals. And the Gaussian
//! smoothing under which the stage detector counts stick-slip events and the slip rule
//! reads a lining's speed in the analysis band.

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
    let n = x.len() as f64;
    let tm = 0.5 * (n - 1.0);
    let m = super::mean(x);
    let sxx: f64 = (0..x.len()).map(|i| (i as f64 - tm).powi(2)).sum();
    let slope =
        if sxx > 0.0 { x.iter().enumerate().map(|(i, v)| (i as f64 - tm) * (v - m)).sum::<f64>() / sxx } else { 0.0 };
    let mut y: Vec<f64> = x.iter().enumerate().map(|(i, v)| v - m - slope * (i as f64 - tm)).collect();
    section(y.iter_mut(), b, a);
    section(y.iter_mut().rev(), b, a);
    y
}

/// Runs one second-order section (numerator `b`, recursion `a`), from rest at zero, over
/// the values in the order given, in place.
fn section<'a>(x: impl Iterator<Item = &'a mut f64>, b: [f64; 3], a: [f64; 2]) {
    let (mut x1, mut x2, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0);
    for v in x {
        let y = b[0] * *v + b[1] * x1 + b[2] * x2 - a[0] * y1 - a[1] * y2;
        (x2, x1, y2, y1) = (x1, *v, y1, y);
        *v = y;
    }
}

/// The standard deviation, in samples at `rate` (Hz), of the Gaussian of
/// [`gaussian_smooth`] whose gain is 1/2 at `fc` (Hz): sqrt(ln 2 / 2) / (pi fc) s. Its
/// gain is then 0.84 at fc / 2, 0.06 at 2 fc and 5e-4 at 3.3 fc.
pub fn gaussian_sigma_for_half_gain(fc: f64, rate: f64) -> f64 {
    (std::f64::consts::LN_2 / 2.0).sqrt() / (std::f64::consts::PI * fc) * rate
}

/// `x` smoothed by a Gaussian of standard deviation `sigma` samples, the ends mirrored: the
/// gain at f cycles per sample is exp(-2 pi^2 sigma^2 f^2), without phase shift. In one
/// dimension a widening Gaussian never creates a maximum the signal did not have (the
/// scale-space property: Babaud, Witkin, Baudin and Duda, IEEE PAMI 8, 1986), so smoothing
/// can merge maxima but not invent them. Done by FFT, so a wide kernel costs no more than a
/// narrow one; a `sigma` below 0.1 sample returns `x` as it is.
pub fn gaussian_smooth(x: &[f64], sigma: f64) -> Vec<f64> {
    use rustfft::num_complex::Complex64;
    let n = x.len();
    if !(sigma >= 0.1) || n < 2 {
        return x.to_vec();
    }
    // about the mean (which passes exactly), mirrored ends four standard deviations long
    // (the kernel beyond them weighs 6e-5), then zeros up to a power of two, where the
    // kernel's circular wrap lands
    let m = super::mean(x);
    let pad = ((4.0 * sigma).ceil() as usize).min(n - 1);
    let size = (n + 2 * pad).next_power_of_two();
    let mut buf = vec![Complex64::new(0.0, 0.0); size];
    for (k, b) in buf.iter_mut().take(n + 2 * pad).enumerate() {
        let i = k as isize - pad as isize;
        let j = if i < 0 {
            -i
        } else if i >= n as isize {
            2 * (n as isize - 1) - i
        } else {
            i
        };
        b.re = x[j as usize] - m;
    }
    let mut planner = rustfft::FftPlanner::new();
    planner.plan_fft_forward(size).process(&mut buf);
    let c = -2.0 * (std::f64::consts::PI * sigma / size as f64).powi(2);
    for (k, b) in buf.iter_mut().enumerate() {
        let f = k.min(size - k) as f64;
        *b *= (c * f * f).exp() / size as f64;
    }
    planner.plan_fft_inverse(size).process(&mut buf);
    buf[pad..pad + n].iter().map(|b| b.re + m).collect()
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

    #[test]
    fn the_gaussian_for_half_gain_halves_a_sine_at_its_frequency() {
        let (rate, fc) = (5000.0, 600.0);
        let x: Vec<f64> = (0..5000).map(|i| (2.0 * std::f64::consts::PI * fc * i as f64 / rate).sin()).collect();
        let y = gaussian_smooth(&x, gaussian_sigma_for_half_gain(fc, rate));
        let peak = y[1000..4000].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!((peak - 0.5).abs() < 0.01, "{peak}");
    }

    #[test]
    fn the_gaussian_keeps_a_constant_and_damps_a_sine_by_its_gain() {
        let x = vec![2.5; 300];
        assert!(gaussian_smooth(&x, 7.0).iter().all(|v| (v - 2.5).abs() < 1e-12), "a constant passes");
        // sines of 80 and 320 Hz at 5 kHz under sigma = 0.07 of the 80 Hz period: gains
        // exp(-2 pi^2 0.07^2) = 0.908 and exp(-2 pi^2 0.07^2 16) = 0.212
        let (rate, sigma) = (5000.0, 0.07 * 5000.0 / 80.0);
        for (f, gain) in [(80.0, 0.908), (320.0, 0.212)] {
            let x: Vec<f64> = (0..4000).map(|i| (2.0 * std::f64::consts::PI * f * i as f64 / rate).sin()).collect();
            let y = gaussian_smooth(&x, sigma);
            // away from the mirrored ends
            for i in 500..3500 {
                assert!((y[i] - gain * x[i]).abs() < 2e-3, "{f} Hz at {i}: {} against {}", y[i], gain * x[i]);
            }
        }
        assert_eq!(gaussian_smooth(&[1.0, 3.0, 2.0], 0.05), vec![1.0, 3.0, 2.0]);
    }
}
