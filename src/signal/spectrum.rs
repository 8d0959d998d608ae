//! Spectra: windows, the short-time Fourier transform (the paper's Figs. 2b, 23b, 27c),
//! the amplitude at one frequency, and Welch's averaged cross spectra for coherence
//! (Fig. 5b). Amplitudes are peak amplitudes in the signal's unit: a sine of amplitude A
//! on a bin reads A, whatever the window.

use super::{check, SignalError};
use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;

/// A tapering window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Window {
    Hann,
    Hamming,
    Blackman,
    Rectangular,
}

impl Window {
    /// The window's `n` coefficients (periodic form, as spectral analysis uses).
    pub fn coefficients(self, n: usize) -> Vec<f64> {
        let tau = 2.0 * std::f64::consts::PI;
        (0..n)
            .map(|i| {
                let p = tau * i as f64 / n as f64;
                match self {
                    Window::Hann => 0.5 - 0.5 * p.cos(),
                    Window::Hamming => 0.54 - 0.46 * p.cos(),
                    Window::Blackman => 0.42 - 0.5 * p.cos() + 0.08 * (2.0 * p).cos(),
                    Window::Rectangular => 1.0,
                }
            })
            .collect()
    }
}

/// How a signal is cut into frames: the window, its length in samples and the overlap
/// of neighbouring frames as a fraction of the length.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Frames {
    pub window: Window,
    /// Samples a frame.
    pub length: usize,
    /// Overlap of neighbouring frames, in [0, 1).
    pub overlap: f64,
}

impl Frames {
    /// Samples between the starts of neighbouring frames.
    pub fn hop(&self) -> usize {
        ((self.length as f64 * (1.0 - self.overlap)).round() as usize).max(1)
    }

    fn check(&self, n: usize, what: &'static str) -> Result<(), SignalError> {
        check("the frame overlap", self.overlap, (0.0..1.0).contains(&self.overlap), "in [0, 1)")?;
        if self.length < 4 || self.length > n {
            return Err(SignalError::TooShort {
                what,
                needed: self.length.max(4),
                got: n,
                hint: " (shorten the frame)".into(),
            });
        }
        Ok(())
    }

    /// The start of every whole frame in `n` samples.
    fn starts(&self, n: usize) -> impl Iterator<Item = usize> {
        let (len, hop) = (self.length, self.hop());
        (0..).map(move |k| k * hop).take_while(move |s| s + len <= n)
    }
}

/// A short-time Fourier transform: amplitude (the signal's unit) of each frame and bin.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrogram {
    /// Frame centres, s (from the signal's first sample at `start`).
    pub times: Vec<f64>,
    /// Bin frequencies, Hz, from 0 to the Nyquist frequency.
    pub frequencies: Vec<f64>,
    /// Peak amplitude, frame after frame, `frequencies.len()` values a frame.
    pub amplitude: Vec<f64>,
}

impl Spectrogram {
    /// The amplitudes of frame `k`.
    pub fn frame(&self, k: usize) -> &[f64] {
        let n = self.frequencies.len();
        &self.amplitude[k * n..(k + 1) * n]
    }

    /// The mean of the frames' amplitudes, bin by bin (zeros when there are no frames).
    pub fn mean(&self) -> Vec<f64> {
        let frames = self.times.len().max(1) as f64;
        (0..self.frequencies.len())
            .map(|b| (0..self.times.len()).map(|k| self.frame(k)[b]).sum::<f64>() / frames)
            .collect()
    }
}

/// The one-sided spectrum of a frame with its mean taken out, scaled to peak amplitude.
fn frame_spectrum(planner: &mut FftPlanner<f64>, x: &[f64], w: &[f64]) -> Vec<Complex64> {
    let m = super::mean(x);
    let mut buf: Vec<Complex64> = x.iter().zip(w).map(|(v, w)| Complex64::new((v - m) * w, 0.0)).collect();
    planner.plan_fft_forward(buf.len()).process(&mut buf);
    let scale = 2.0 / w.iter().sum::<f64>();
    buf.truncate(x.len() / 2 + 1);
    for c in &mut buf {
        *c *= scale;
    }
    buf
}

/// The short-time Fourier transform of `x` sampled at `rate` (Hz), its first sample at
/// `start` (s).
pub fn stft(x: &[f64], rate: f64, start: f64, frames: &Frames) -> Result<Spectrogram, SignalError> {
    check("the sample rate", rate, rate > 0.0, "positive")?;
    frames.check(x.len(), "a short-time Fourier transform")?;
    let w = frames.window.coefficients(frames.length);
    let mut planner = FftPlanner::new();
    let bins = frames.length / 2 + 1;
    let frequencies = (0..bins).map(|k| k as f64 * rate / frames.length as f64).collect();
    let mut times = Vec::new();
    let mut amplitude = Vec::new();
    for s in frames.starts(x.len()) {
        times.push(start + (s as f64 + 0.5 * frames.length as f64) / rate);
        amplitude.extend(frame_spectrum(&mut planner, &x[s..s + frames.length], &w).iter().map(|c| c.norm()));
    }
    Ok(Spectrogram { times, frequencies, amplitude })
}

/// The peak amplitude of `x` at frequency `f` (Hz), through a Hann window: the Fourier
/// sum at exactly that frequency, not the nearest bin.
pub fn amplitude_at(x: &[f64], rate: f64, f: f64) -> f64 {
    let w = Window::Hann.coefficients(x.len());
    let m = super::mean(x);
    let dphi = 2.0 * std::f64::consts::PI * f / rate;
    let (mut re, mut im) = (0.0, 0.0);
    for (i, (v, w)) in x.iter().zip(&w).enumerate() {
        let (s, c) = (dphi * i as f64).sin_cos();
        re += (v - m) * w * c;
        im -= (v - m) * w * s;
    }
    2.0 * (re * re + im * im).sqrt() / w.iter().sum::<f64>()
}

/// Magnitude-squared coherence of two channels by Welch's method.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Coherence {
    pub frequency_hz: Vec<f64>,
    /// |Sab|^2 / (Saa Sbb), in [0, 1].
    pub value: Vec<f64>,
    /// Frames averaged (the bias of an estimate of zero coherence is about 1 / frames).
    #[serde(skip)]
    pub frames: usize,
}

/// The coherence of `a` and `b` (same length, same `rate`), averaged over `frames`.
pub fn coherence(a: &[f64], b: &[f64], rate: f64, frames: &Frames) -> Result<Coherence, SignalError> {
    check("the sample rate", rate, rate > 0.0, "positive")?;
    if a.len() != b.len() {
        return Err(SignalError::Lengths { a: a.len(), b: b.len() });
    }
    frames.check(a.len(), "a coherence estimate")?;
    let w = frames.window.coefficients(frames.length);
    let mut planner = FftPlanner::new();
    let bins = frames.length / 2 + 1;
    let (mut saa, mut sbb) = (vec![0.0; bins], vec![0.0; bins]);
    let mut sab = vec![Complex64::new(0.0, 0.0); bins];
    let mut count = 0;
    for s in frames.starts(a.len()) {
        let fa = frame_spectrum(&mut planner, &a[s..s + frames.length], &w);
        let fb = frame_spectrum(&mut planner, &b[s..s + frames.length], &w);
        for k in 0..bins {
            saa[k] += fa[k].norm_sqr();
            sbb[k] += fb[k].norm_sqr();
            sab[k] += fa[k].conj() * fb[k];
        }
        count += 1;
    }
    if count < 2 {
        return Err(SignalError::TooShort {
            what: "a coherence estimate (two frames at least)",
            needed: frames.length + frames.hop(),
            got: a.len(),
            hint: " (shorten the frame or raise the overlap)".into(),
        });
    }
    let value = (0..bins)
        .map(|k| {
            let d = saa[k] * sbb[k];
            if d > 0.0 {
                (sab[k].norm_sqr() / d).min(1.0)
            } else {
                0.0
            }
        })
        .collect();
    Ok(Coherence {
        frequency_hz: (0..bins).map(|k| k as f64 * rate / frames.length as f64).collect(),
        value,
        frames: count,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(f: f64, a: f64, rate: f64, n: usize) -> Vec<f64> {
        (0..n).map(|i| a * (2.0 * std::f64::consts::PI * f * i as f64 / rate).sin()).collect()
    }

    #[test]
    fn a_sine_on_a_bin_reads_its_amplitude_in_every_window() {
        let (rate, len) = (1000.0, 200);
        let x = sine(50.0, 3.0, rate, 1000);
        for window in [Window::Hann, Window::Hamming, Window::Blackman, Window::Rectangular] {
            let s = stft(&x, rate, 0.0, &Frames { window, length: len, overlap: 0.5 }).unwrap();
            assert_eq!(s.times.len(), 9);
            let k = s.frequencies.iter().position(|&f| (f - 50.0).abs() < 1e-9).unwrap();
            for j in 0..s.times.len() {
                assert!((s.frame(j)[k] - 3.0).abs() < 1e-9, "{window:?}: {}", s.frame(j)[k]);
            }
        }
        assert!((amplitude_at(&x, rate, 50.0) - 3.0).abs() < 1e-9);
        assert!((s_time_of_first_frame() - 0.1).abs() < 1e-12);
    }

    fn s_time_of_first_frame() -> f64 {
        let x = vec![0.0; 400];
        stft(&x, 1000.0, 0.0, &Frames { window: Window::Hann, length: 200, overlap: 0.75 }).unwrap().times[0]
    }

    #[test]
    fn bad_frames_are_errors() {
        let x = vec![0.0; 100];
        let f = Frames { window: Window::Hann, length: 200, overlap: 0.5 };
        assert!(matches!(stft(&x, 1000.0, 0.0, &f), Err(SignalError::TooShort { .. })));
        let f = Frames { window: Window::Hann, length: 50, overlap: 1.0 };
        assert!(matches!(stft(&x, 1000.0, 0.0, &f), Err(SignalError::Setting { .. })));
        assert!(matches!(coherence(&x, &x[..50], 1000.0, &f), Err(SignalError::Lengths { .. })));
    }
}
