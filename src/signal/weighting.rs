//! A-weighting (IEC 61672-1) and the A-weighted sound pressure level over time (the
//! paper's Fig. 5a, interior noise in dB(A) re 20 uPa).

use super::spectrum::{stft, Frames, Window};
use super::SignalError;

/// The reference sound pressure, Pa.
pub const REFERENCE_PRESSURE: f64 = 20e-6;

/// The A-weighting at `f` (Hz), dB: IEC 61672-1's analytical form (poles at 20.6, 107.7,
/// 737.9 and 12194 Hz), 0 dB at 1 kHz.
pub fn a_weighting_db(f: f64) -> f64 {
    let f2 = f * f;
    let (p1, p2, p3, p4) = (20.598997f64, 107.65265f64, 737.86223f64, 12194.217f64);
    let ra = p4 * p4 * f2 * f2 / ((f2 + p1 * p1) * ((f2 + p2 * p2) * (f2 + p3 * p3)).sqrt() * (f2 + p4 * p4));
    20.0 * ra.log10() + 2.0
}

/// The A-weighted level of a sound pressure `p` (Pa) sampled at `rate` (Hz), frame by
/// frame (Hann frames of `frame_s` seconds, half overlapping; 0.125 s is the sound level
/// meter's "fast"): (frame centre, s, from `start`; level, dB(A) re 20 uPa).
pub fn a_weighted_level(p: &[f64], rate: f64, start: f64, frame_s: f64) -> Result<Vec<(f64, f64)>, SignalError> {
    super::check("the level frame", frame_s, frame_s > 0.0, "positive")?;
    let length = ((frame_s * rate).round() as usize).max(4);
    let s = stft(p, rate, start, &Frames { window: Window::Hann, length, overlap: 0.5 })?;
    // mean square from the one-sided peak amplitudes: A^2 / 2 a line; the Hann window's
    // noise bandwidth (1.5 bins) turns the amplitude scaling into a power one
    let w = Window::Hann.coefficients(length);
    let enbw = length as f64 * w.iter().map(|v| v * v).sum::<f64>() / w.iter().sum::<f64>().powi(2);
    let gains: Vec<f64> =
        s.frequencies.iter().map(|&f| if f > 0.0 { 10f64.powf(a_weighting_db(f) / 10.0) } else { 0.0 }).collect();
    Ok(s.times
        .iter()
        .enumerate()
        .map(|(k, &t)| {
            let ms: f64 = s.frame(k).iter().zip(&gains).map(|(a, g)| 0.5 * a * a * g).sum::<f64>() / enbw;
            (t, 10.0 * (ms.max(1e-30) / (REFERENCE_PRESSURE * REFERENCE_PRESSURE)).log10())
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_1_khz_tone_of_1_pa_rms_reads_94_db_a_and_100_hz_19_db_less() {
        let rate = 20000.0;
        let tone = |f: f64| -> Vec<f64> {
            (0..40000).map(|i| 2f64.sqrt() * (2.0 * std::f64::consts::PI * f * i as f64 / rate).sin()).collect()
        };
        for (f, expect) in [(1000.0, 93.98), (100.0, 93.98 - 19.15)] {
            let l = a_weighted_level(&tone(f), rate, 0.0, 0.125).unwrap();
            for (_, db) in &l {
                assert!((db - expect).abs() < 0.1, "{f} Hz: {db}");
            }
        }
    }
}
