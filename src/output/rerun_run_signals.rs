//! The signal views of a run, logged by its logger as the series arrives and once the
//! analysis has run (entity paths below the run's prefix):
//!
//! - `spectrogram/caliper_accel_x`: the short-time spectrum of the caliper acceleration in
//!   X (the paper's Fig. 23b), a `DepthImage` on a canvas that spans the whole run (about
//!   400 columns, 0-600 Hz up), filled in from the left and logged again every 0.05 s of
//!   simulated time; colour from -60 to +30 dB re 1 m/s^2 (the pixel value is that plus 60).
//! - `phase/lining`: the inner lining's phase diagram (Fig. 14), tangential displacement
//!   (um) against tangential velocity (mm/s) over the last 50 ms, every 2 ms.
//! - `stages/A`, `stages/B`: the paper's stage A (the first double-period stage of the
//!   caliper acceleration in X) and stage B (the last single-period one): the caliper
//!   acceleration over the stage and its phase diagram (integrated, um against mm/s, the
//!   last 50 ms every 2 ms) on both `sim_time` and the stage-relative `stage_time`
//!   timeline, the stage's mean amplitude spectrum (a bar chart, Hz) and a note saying what
//!   the stage is, or that the run has none.

use super::rerun_signals::{phase_points, spectrogram_image};
use super::OutputError;
use crate::signal::spectrum::{stft, Frames, Window};
use crate::signal::stages::Stage;

/// The stage-relative timeline of the stage excerpts, s from the stage's start.
pub const STAGE_TIMELINE: &str = "stage_time";
/// The highest frequency shown, Hz.
pub const MAX_HZ: f64 = 600.0;
/// Simulated time between spectrogram updates, s.
const SPECTROGRAM_EVERY: f64 = 0.05;
/// The phase diagrams' window and the time between them, s.
const PHASE_WINDOW: f64 = 0.05;
const PHASE_EVERY: f64 = 0.002;
/// The spectrogram's colour range, dB re 1 unit (pixel value = dB + 60).
const DB_FLOOR: f64 = -60.0;
const DB_RANGE: f64 = 90.0;

/// The columns of a run's series the signal views use (indices into a row, time at 0).
#[derive(Debug, Clone, Copy, Default)]
pub struct SignalColumns {
    pub caliper_accel_x: Option<usize>,
    pub lining_displacement: Option<usize>,
    pub lining_velocity: Option<usize>,
}

impl SignalColumns {
    /// Finds the columns by name among a series' (name, unit) columns.
    pub fn find(columns: &[(String, String)]) -> SignalColumns {
        let find = |f: &dyn Fn(&str) -> bool| columns.iter().position(|(n, _)| f(n));
        let accel = crate::results::run_analysis::CALIPER_ACCELERATION[0];
        SignalColumns {
            caliper_accel_x: find(&|n| n == accel),
            lining_displacement: find(&|n| n.ends_with("inner_lining lining tangential displacement")),
            lining_velocity: find(&|n| n.ends_with("inner_lining lining tangential velocity")),
        }
    }
}

/// A spectrogram that grows as samples arrive: fixed frames on a canvas spanning the run.
struct Growing {
    frames: Frames,
    hop: usize,
    width: usize,
    bins: usize,
    /// Pixel values, rows from the highest frequency down.
    pixels: Vec<f32>,
    filled: usize,
}

impl Growing {
    fn new(rate: f64, span: f64) -> Growing {
        let length = ((0.2 * rate).round() as usize).max(8);
        let samples = (span * rate).max(0.0) as usize;
        let hop = (samples.saturating_sub(length) / 400).clamp(1, length);
        let width = (samples.saturating_sub(length) / hop + 1).max(1);
        let bins = ((MAX_HZ * length as f64 / rate).floor() as usize + 1).min(length / 2 + 1);
        Growing {
            frames: Frames { window: Window::Hann, length, overlap: 0.0 },
            hop,
            width,
            bins,
            pixels: vec![0.0; width * bins],
            filled: 0,
        }
    }

    /// Computes the frames that `x` now covers; true if any were new.
    fn update(&mut self, x: &[f64], rate: f64) -> bool {
        let before = self.filled;
        while self.filled < self.width && self.filled * self.hop + self.frames.length <= x.len() {
            let s = self.filled * self.hop;
            if let Ok(sp) = stft(&x[s..s + self.frames.length], rate, 0.0, &self.frames) {
                for b in 0..self.bins {
                    let db = 20.0 * sp.frame(0)[b].max(1e-12).log10();
                    let row = self.bins - 1 - b;
                    self.pixels[row * self.width + self.filled] = (db - DB_FLOOR).clamp(0.0, DB_RANGE) as f32;
                }
            }
            self.filled += 1;
        }
        self.filled > before
    }

    fn image(&self) -> rerun::DepthImage {
        spectrogram_image(&self.pixels, self.width, self.bins, DB_RANGE)
    }
}

/// The signal views' state inside a run's logger.
pub struct RunSignals {
    prefix: String,
    rate: f64,
    columns: SignalColumns,
    /// The time of the first row kept, s.
    start: Option<f64>,
    accel: Vec<f64>,
    displacement: Vec<f64>,
    velocity: Vec<f64>,
    spectrogram: Option<Growing>,
    span: f64,
    next_spectrogram: f64,
    next_phase: f64,
}

impl RunSignals {
    /// The views of a run under `prefix` whose rows arrive at `rate` (Hz) until `end` (s).
    pub fn new(prefix: &str, rate: f64, end: f64, columns: SignalColumns) -> RunSignals {
        RunSignals {
            prefix: prefix.to_string(),
            rate,
            columns,
            start: None,
            accel: Vec::new(),
            displacement: Vec::new(),
            velocity: Vec::new(),
            spectrogram: None,
            span: end,
            next_spectrogram: f64::NEG_INFINITY,
            next_phase: f64::NEG_INFINITY,
        }
    }

    /// Takes a series row (time first) and logs what it completes, at the row's time.
    pub fn push(&mut self, rec: &rerun::RecordingStream, row: &[f64]) -> Result<(), OutputError> {
        let t = row[0];
        let start = *self.start.get_or_insert(t);
        if self.spectrogram.is_none() {
            self.spectrogram = Some(Growing::new(self.rate, self.span - start + 1.0 / self.rate));
            self.next_spectrogram = start + SPECTROGRAM_EVERY;
            self.next_phase = start + PHASE_WINDOW;
        }
        let take = |c: Option<usize>, to: &mut Vec<f64>| {
            if let Some(v) = c.and_then(|c| row.get(c)) {
                to.push(*v);
            }
        };
        take(self.columns.caliper_accel_x, &mut self.accel);
        take(self.columns.lining_displacement, &mut self.displacement);
        take(self.columns.lining_velocity, &mut self.velocity);
        let pre = &self.prefix;
        if t >= self.next_phase - 0.25 / self.rate && !self.velocity.is_empty() {
            self.next_phase += PHASE_EVERY;
            let n = (PHASE_WINDOW * self.rate) as usize;
            let (d, v) = (&self.displacement, &self.velocity);
            let from = d.len().min(v.len()).saturating_sub(n);
            rec.set_duration_secs(super::SIM_TIME, t.max(0.0));
            rec.log(
                format!("{pre}/phase/lining"),
                &rerun::LineStrips2D::new([phase_points(&d[from..], &v[from..v.len().min(d.len())])])
                    .with_labels(["inner lining, last 50 ms"]),
            )?;
        }
        if t >= self.next_spectrogram - 0.25 / self.rate {
            self.next_spectrogram += SPECTROGRAM_EVERY;
            self.log_spectrogram(rec, t)?;
        }
        Ok(())
    }

    /// Logs the spectrogram so far (at the end of the run, the last frames).
    pub fn log_spectrogram(&mut self, rec: &rerun::RecordingStream, t: f64) -> Result<(), OutputError> {
        let Some(g) = self.spectrogram.as_mut() else { return Ok(()) };
        if g.update(&self.accel, self.rate) {
            rec.set_duration_secs(super::SIM_TIME, t.max(0.0));
            rec.log(format!("{}/spectrogram/caliper_accel_x", self.prefix), &g.image())?;
        }
        Ok(())
    }

    /// Logs the excerpts of stage A and stage B (see the module's docs).
    pub fn log_stages(
        &self,
        rec: &rerun::RecordingStream,
        a: Option<&Stage>,
        b: Option<&Stage>,
    ) -> Result<(), OutputError> {
        let Some(start) = self.start else { return Ok(()) };
        let phase = crate::signal::phase::from_acceleration(&self.accel, self.rate, 5.0).ok();
        for (label, stage, wanted) in
            [("A", a, "double-period (the paper's stage A)"), ("B", b, "single-period (the paper's stage B)")]
        {
            let path = format!("{}/stages/{label}", self.prefix);
            let Some(st) = stage else {
                rec.log_static(
                    format!("{path}/about"),
                    &rerun::TextDocument::new(format!(
                        "stage {label}: the caliper acceleration in X has no {wanted} stage in this run"
                    )),
                )?;
                continue;
            };
            let f = st.fundamental_hz.map_or(String::new(), |f| format!(", fundamental {f:.1} Hz"));
            rec.log_static(
                format!("{path}/about"),
                &rerun::TextDocument::new(format!(
                    "stage {label}: {} {:.3}-{:.3} s{f} (caliper acceleration in X)",
                    st.kind.name(),
                    st.start_s,
                    st.end_s
                )),
            )?;
            let idx = |t: f64| (((t - start) * self.rate).round().max(0.0) as usize).min(self.accel.len());
            let (i0, i1) = (idx(st.start_s), idx(st.end_s));
            if i1 <= i0 + 1 {
                continue;
            }
            let time = |i: usize| start + i as f64 / self.rate;
            let accel_path = format!("{path}/caliper_accel_x");
            rec.log_static(
                accel_path.as_str(),
                &rerun::SeriesLines::new().with_names([format!("stage {label} caliper acceleration x [m/s^2]")]),
            )?;
            for chunk in (i0..i1).collect::<Vec<_>>().chunks(2000) {
                rec.send_columns(
                    accel_path.as_str(),
                    [
                        rerun::TimeColumn::new_duration_secs(super::SIM_TIME, chunk.iter().map(|&i| time(i))),
                        rerun::TimeColumn::new_duration_secs(
                            STAGE_TIMELINE,
                            chunk.iter().map(|&i| time(i) - st.start_s),
                        ),
                    ],
                    rerun::Scalars::new(chunk.iter().map(|&i| self.accel[i])).columns_of_unit_batches()?,
                )?;
            }
            if let Some(p) = &phase {
                let n = (PHASE_WINDOW * self.rate) as usize;
                let every = ((PHASE_EVERY * self.rate) as usize).max(1);
                let mut i = i0 + n.min(i1 - i0);
                while i <= i1 {
                    rec.set_duration_secs(super::SIM_TIME, time(i).max(0.0));
                    rec.set_duration_secs(STAGE_TIMELINE, time(i) - st.start_s);
                    rec.log(
                        format!("{path}/phase"),
                        &rerun::LineStrips2D::new([phase_points(
                            &p.displacement[i.saturating_sub(n).max(i0)..i],
                            &p.velocity[i.saturating_sub(n).max(i0)..i],
                        )])
                        .with_labels([format!("stage {label}, caliper x, last 50 ms")]),
                    )?;
                    i += every;
                }
                rec.reset_time();
            }
            // the stage's mean amplitude spectrum
            let len = ((0.2 * self.rate).round() as usize).min(i1 - i0).max(8);
            let frames = Frames { window: Window::Hann, length: len, overlap: 0.5 };
            if let Ok(s) = stft(&self.accel[i0..i1], self.rate, 0.0, &frames) {
                let bins = s.frequencies.iter().take_while(|&&f| f <= MAX_HZ).count();
                let mean = &s.mean()[..bins];
                rec.log_static(
                    format!("{path}/spectrum"),
                    &rerun::BarChart::new(mean).with_abscissa(&s.frequencies[..bins]).with_color(if label == "A" {
                        rerun::Color::from_rgb(230, 120, 40)
                    } else {
                        rerun::Color::from_rgb(60, 120, 220)
                    }),
                )?;
            }
        }
        Ok(())
    }
}
