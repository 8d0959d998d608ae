//! A whole record resampled to another rate, band-limited: the record mirrored at both
//! ends (so the FFT's period has no jump, only a kink), its spectrum zero-padded (up) or
//! cut at the lower Nyquist frequency (down), and transformed back. A record of seconds
//! at a few kHz is one FFT of some 10^5 points, so there is nothing to stream: this is the
//! exact band-limited interpolation of the mirrored record, which a polyphase or sinc
//! resampler (rubato's) approximates, and it needs only rustfft.

use rustfft::num_complex::Complex64;

/// `x` (at `rate_in` Hz) at `rate_out` Hz, from the same first sample to the last sample
/// time the new rate reaches (floor((n - 1) rate_out / rate_in) + 1 samples). Where the
/// rates are in an integer ratio the samples at common times are the record's (to
/// rounding).
pub fn resample(x: &[f64], rate_in: f64, rate_out: f64) -> Vec<f64> {
    let n = x.len();
    if n < 2 || rate_in == rate_out || !(rate_in > 0.0 && rate_out > 0.0) {
        return x.to_vec();
    }
    // the even extension x0 .. x_{n-1}, x_{n-2} .. x1: periodic and continuous
    let m = 2 * n - 2;
    let mut buf: Vec<Complex64> = x.iter().chain(x[1..n - 1].iter().rev()).map(|&v| Complex64::new(v, 0.0)).collect();
    let ratio = rate_out / rate_in;
    let m_out = ((m as f64 * ratio).round() as usize).max(2);
    let mut planner = rustfft::FftPlanner::new();
    planner.plan_fft_forward(m).process(&mut buf);
    let mut out = vec![Complex64::new(0.0, 0.0); m_out];
    let small = m.min(m_out);
    // the bins below the lower Nyquist frequency, both signs
    let half = small.div_ceil(2);
    out[0] = buf[0];
    for k in 1..half {
        out[k] = buf[k];
        out[m_out - k] = buf[m - k];
    }
    if small.is_multiple_of(2) {
        // the lower of the two Nyquist bins: shared between its two images when the
        // spectrum grows, folded together when it shrinks
        let k = small / 2;
        if m_out > m {
            out[k] = buf[k] * 0.5;
            out[m_out - k] = buf[k] * 0.5;
        } else {
            out[k] = if m == m_out { buf[k] } else { buf[k] + buf[m - k] };
        }
    }
    planner.plan_fft_inverse(m_out).process(&mut out);
    let count = (((n - 1) as f64 * ratio + 1e-9).floor() as usize + 1).min(m_out);
    out.iter().take(count).map(|c| c.re / m as f64).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(rate: f64, n: usize, f: f64) -> Vec<f64> {
        (0..n).map(|i| (2.0 * std::f64::consts::PI * f * i as f64 / rate).sin() + 0.25).collect()
    }

    #[test]
    fn an_integer_ratio_keeps_the_records_samples_and_fills_between_them() {
        let x = sine(2000.0, 401, 37.0);
        let y = resample(&x, 2000.0, 8000.0);
        assert_eq!(y.len(), 1601);
        for (i, &v) in x.iter().enumerate() {
            assert!((y[4 * i] - v).abs() < 1e-12, "sample {i}: {} vs {v}", y[4 * i]);
        }
        // between them: the sine itself, away from the mirrored ends
        let exact = sine(8000.0, 1601, 37.0);
        let worst = (200..1400).map(|i| (y[i] - exact[i]).abs()).fold(0.0, f64::max);
        assert!(worst < 2e-3, "{worst}");
    }

    #[test]
    fn a_rate_to_an_audio_rate_and_back_down_is_the_band_limited_signal() {
        // 5 kHz to 44.1 kHz (a ratio of 8.82), a tone of 120 Hz and its mean
        let x = sine(5000.0, 5001, 120.0);
        let y = resample(&x, 5000.0, 44_100.0);
        assert_eq!(y.len(), 44_101);
        let exact = sine(44_100.0, 44_101, 120.0);
        let worst = (4000..40_000).map(|i| (y[i] - exact[i]).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-3, "{worst}");
        let mean = y.iter().sum::<f64>() / y.len() as f64;
        assert!((mean - 0.25).abs() < 2e-3, "{mean}");
        // down to 1 kHz: the tone stays; a 700 Hz tone above the new Nyquist would go
        let down = resample(&x, 5000.0, 1000.0);
        let exact = sine(1000.0, down.len(), 120.0);
        let worst = (100..900).map(|i| (down[i] - exact[i]).abs()).fold(0.0, f64::max);
        assert!(worst < 2e-3, "{worst}");
        let high: Vec<f64> =
            (0..5001).map(|i| (2.0 * std::f64::consts::PI * 700.0 * i as f64 / 5000.0).sin()).collect();
        let gone = resample(&high, 5000.0, 1000.0);
        let rms = (gone[100..900].iter().map(|v| v * v).sum::<f64>() / 800.0).sqrt();
        assert!(rms < 0.05, "{rms}");
    }
}
