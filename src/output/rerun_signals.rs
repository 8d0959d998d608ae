//! Analysed signals in Rerun, the layout a run's recording shares: under a prefix
//! (`/road_test`, `/run`) each channel's samples at `plots/<channel>` on the `time`
//! timeline, its short-time spectrum at `spectrogram/<channel>` (amplitude in dB below the
//! channel's largest, 0-600 Hz, time to the right, about 400 columns), its phase diagram at
//! `phase/<channel>` (an acceleration integrated; one trajectory a periodic stage, the 0.1 s
//! about its middle, logged at the stage's start, in um and mm/s), the A-weighted level of a sound
//! pressure (unit Pa) at `level/<channel>`, and a text entry at `events` for each stage;
//! the coherence of each pair at `/coherence/<a>_vs_<b>` (frequency in Hz against 100 x the
//! coherence). A channel longer than [`PLOT_SAMPLES`] is plotted by the smallest and
//! largest sample of each of [`PLOT_SAMPLES`] / 2 equal runs of samples, in time order (its
//! envelope: a peak stays where it was, a groan's 300 Hz does not alias away), so that a
//! 10-minute record makes a recording the viewer opens; the analyses read every sample.

use super::{entity_name, OutputError};
use crate::records::{header, Channel};
use crate::signal::analysis::{is_acceleration, ChannelAnalysis, Settings};
use crate::signal::spectrum::{stft, Coherence};
use crate::signal::{phase, weighting};

/// The timeline the signals are logged on, s.
pub const TIMELINE: &str = "time";
/// The highest frequency a spectrogram shows, Hz.
pub const SPECTROGRAM_MAX_HZ: f64 = 600.0;
/// The most samples a channel's plot holds (4 MB of f64 times and values, about 40 s at
/// 5 kHz whole).
pub const PLOT_SAMPLES: usize = 400_000;

/// The samples of a channel's plot: all of them up to [`PLOT_SAMPLES`], else the smallest
/// and largest of each of `PLOT_SAMPLES / 2` runs of equal length, in time order; as
/// (sample index, value).
pub fn plot_samples(values: &[f64]) -> Vec<(usize, f64)> {
    if values.len() <= PLOT_SAMPLES {
        return values.iter().copied().enumerate().collect();
    }
    let run = values.len().div_ceil(PLOT_SAMPLES / 2);
    let mut out = Vec::with_capacity(PLOT_SAMPLES);
    for (k, part) in values.chunks(run).enumerate() {
        let first = k * run;
        let (mut lo, mut hi) = (0, 0);
        for (i, v) in part.iter().enumerate() {
            if *v < part[lo] {
                lo = i;
            }
            if *v > part[hi] {
                hi = i;
            }
        }
        let (a, b) = (lo.min(hi), lo.max(hi));
        out.push((first + a, part[a]));
        if b != a {
            out.push((first + b, part[b]));
        }
    }
    out
}

/// The channels of `sets` whose plots [`plot_samples`] shortens, with their sample counts.
pub fn shortened_plots<'a>(sets: &[SignalSet<'a>]) -> Vec<(&'a str, usize)> {
    sets.iter()
        .flat_map(|s| s.channels.iter().map(|(c, _)| (c.name.as_str(), c.values.len())))
        .filter(|(_, n)| *n > PLOT_SAMPLES)
        .collect()
}

/// Channels of one source, uniformly sampled from `start` (s) at `rate` (Hz).
pub struct SignalSet<'a> {
    /// The entity prefix, without slashes ("road_test", "run").
    pub prefix: &'a str,
    pub start: f64,
    pub rate: f64,
    pub channels: Vec<(&'a Channel, &'a ChannelAnalysis)>,
}

/// A coherence between two named channels.
pub struct CoherencePair<'a> {
    pub a: &'a str,
    pub b: &'a str,
    pub coherence: &'a Coherence,
}

/// A spectrogram as a depth image: `pixels` row by row from the highest frequency down,
/// `width` frames across, `height` bins, coloured by viridis over `0..range` (dB above the
/// image's floor).
pub fn spectrogram_image(pixels: &[f32], width: usize, height: usize, range: f64) -> rerun::DepthImage {
    let bytes: Vec<u8> = pixels.iter().flat_map(|v| v.to_le_bytes()).collect();
    rerun::DepthImage::from_data_type_and_bytes(
        bytes,
        [width as u32, height as u32],
        rerun::datatypes::ChannelDatatype::F32,
    )
    .with_colormap(rerun::components::Colormap::Viridis)
    .with_depth_range([0.0, range])
}

/// A phase diagram's points: displacement (m) in um against velocity (m/s) in mm/s.
pub fn phase_points(d: &[f64], v: &[f64]) -> Vec<[f32; 2]> {
    d.iter().zip(v).map(|(d, v)| [(d * 1e6) as f32, (v * 1e3) as f32]).collect()
}

fn seconds(t: f64) -> f64 {
    t.max(0.0)
}

/// Writes the sets' signals and analyses and the coherences to a recording at `path`,
/// with its properties ([`super::send_properties`]).
pub fn save_signals(
    path: &std::path::Path,
    title: &str,
    sets: &[SignalSet],
    pairs: &[CoherencePair],
    settings: &Settings,
    properties: &[(String, String)],
) -> Result<(), OutputError> {
    let rec = rerun::RecordingStreamBuilder::new("groan")
        .recording_name(title)
        .with_blueprint(blueprint(sets, !pairs.is_empty()))
        .save(path)?;
    rec.set_log_time_enabled(false);
    super::send_properties(&rec, properties)?;
    for set in sets {
        log_set(&rec, set, settings)?;
    }
    for p in pairs {
        let pts: Vec<[f32; 2]> = p
            .coherence
            .frequency_hz
            .iter()
            .zip(&p.coherence.value)
            .filter(|(f, _)| **f <= SPECTROGRAM_MAX_HZ)
            .map(|(f, v)| [*f as f32, 100.0 * *v as f32])
            .collect();
        rec.log_static(
            format!("/coherence/{}_vs_{}", entity_name(p.a), entity_name(p.b)),
            &rerun::LineStrips2D::new([pts]).with_labels([format!("coherence {} / {} (x100)", p.a, p.b)]),
        )?;
    }
    rec.flush_blocking().map_err(OutputError::Flush)?;
    Ok(())
}

/// The default layout: the sets' signals side by side on top; the spectrograms (a tab a
/// channel) and the phase diagrams (a tab an acceleration) below; the stage events, the
/// sound levels and the coherences at the bottom.
fn blueprint(sets: &[SignalSet], coherence: bool) -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{
        Blueprint, ContainerLike, Horizontal, Spatial2DView, Tabs, TextLogView, TimeSeriesView, Vertical,
    };
    let mut top: Vec<ContainerLike> = Vec::new();
    let mut spectra: Vec<ContainerLike> = Vec::new();
    let mut phases: Vec<ContainerLike> = Vec::new();
    let mut bottom: Vec<ContainerLike> = vec![TextLogView::new("stages").with_origin("/").into()];
    for set in sets {
        let pre = set.prefix;
        // a plot a channel when there are few (their units differ), else one for all
        if set.channels.len() <= 4 {
            let plots: Vec<ContainerLike> = set
                .channels
                .iter()
                .map(|(ch, _)| {
                    TimeSeriesView::new(format!("{pre}: {}", header(ch)))
                        .with_origin(format!("/{pre}/plots/{}", entity_name(&ch.name)))
                        .into()
                })
                .collect();
            top.push(Vertical::new(plots).into());
        } else {
            top.push(TimeSeriesView::new(format!("{pre}: signals")).with_origin(format!("/{pre}/plots")).into());
        }
        for (ch, _) in &set.channels {
            let name = entity_name(&ch.name);
            spectra.push(
                Spatial2DView::new(format!(
                    "{pre}: {} spectrogram (0-{SPECTROGRAM_MAX_HZ} Hz up, time across)",
                    ch.name
                ))
                .with_origin(format!("/{pre}/spectrogram/{name}"))
                .into(),
            );
            if is_acceleration(&ch.unit) {
                phases.push(
                    Spatial2DView::new(format!("{pre}: {} phase diagram (um, mm/s)", ch.name))
                        .with_origin(format!("/{pre}/phase/{name}"))
                        .into(),
                );
            }
            if ch.unit == "Pa" {
                bottom.push(
                    TimeSeriesView::new(format!("{pre}: {} A-weighted level", ch.name))
                        .with_origin(format!("/{pre}/level/{name}"))
                        .into(),
                );
            }
        }
    }
    if coherence {
        bottom.push(Spatial2DView::new("coherence (Hz, 100 x coherence)").with_origin("/coherence").into());
    }
    let mut middle: Vec<ContainerLike> = Vec::new();
    if !spectra.is_empty() {
        middle.push(Tabs::new(spectra).into());
    }
    if !phases.is_empty() {
        middle.push(Tabs::new(phases).into());
    }
    let mut rows: Vec<ContainerLike> = vec![Horizontal::new(top).into()];
    if !middle.is_empty() {
        rows.push(Horizontal::new(middle).into());
    }
    rows.push(Horizontal::new(bottom).into());
    Blueprint::new(Vertical::new(rows)).with_auto_views(false)
}

fn log_set(rec: &rerun::RecordingStream, set: &SignalSet, settings: &Settings) -> Result<(), OutputError> {
    let pre = set.prefix;
    for (ch, an) in &set.channels {
        let name = entity_name(&ch.name);
        let plot = format!("/{pre}/plots/{name}");
        rec.log_static(plot.as_str(), &rerun::SeriesLines::new().with_names([header(ch)]))?;
        let shown = plot_samples(&ch.values);
        let times: Vec<f64> = shown.iter().map(|&(i, _)| seconds(set.start + i as f64 / set.rate)).collect();
        let values: Vec<f64> = shown.iter().map(|&(_, v)| v).collect();
        for (t, v) in times.chunks(5000).zip(values.chunks(5000)) {
            rec.send_columns(
                plot.as_str(),
                [rerun::TimeColumn::new_duration_secs(TIMELINE, t.iter().copied())],
                rerun::Scalars::new(v.iter().copied()).columns_of_unit_batches()?,
            )?;
        }
        // the analysis frames at a hop that gives about 400 columns, for a picture that
        // reads across time
        let n = ch.values.len();
        let len = settings.frames.length;
        let hop = (n.saturating_sub(len) / 400).clamp(1, len);
        let display = crate::signal::spectrum::Frames { overlap: 1.0 - hop as f64 / len as f64, ..settings.frames };
        if let Ok(s) = stft(&ch.values, set.rate, set.start, &display) {
            let bins = s.frequencies.iter().take_while(|&&f| f <= SPECTROGRAM_MAX_HZ).count();
            let frames = s.times.len();
            let top = s.amplitude.iter().cloned().fold(0.0, f64::max).max(f64::MIN_POSITIVE);
            // rows from the highest frequency down, so that low frequencies are at the bottom
            let mut pixels = Vec::with_capacity(bins * frames);
            for b in (0..bins).rev() {
                for k in 0..frames {
                    let db = 20.0 * (s.frame(k)[b] / top).max(1e-6).log10();
                    pixels.push((db.max(-60.0) + 60.0) as f32);
                }
            }
            rec.log_static(format!("/{pre}/spectrogram/{name}"), &spectrogram_image(&pixels, frames, bins, 60.0))?;
        }
        if is_acceleration(&ch.unit) {
            if let Ok(p) = phase::from_acceleration(&ch.values, set.rate, settings.phase_high_pass_hz) {
                for st in an.stages.iter().filter(|s| s.fundamental_hz.is_some()) {
                    // 0.1 s about the stage's middle (its start and end are transitions)
                    let mid = ((0.5 * (st.start_s + st.end_s) - set.start) * set.rate) as usize;
                    let half = ((0.05 * set.rate) as usize).min(((st.end_s - st.start_s) * 0.5 * set.rate) as usize);
                    let (i0, i1) = (mid.saturating_sub(half), (mid + half).min(p.velocity.len()));
                    let pts = phase_points(&p.displacement[i0..i1], &p.velocity[i0..i1]);
                    rec.set_duration_secs(TIMELINE, seconds(st.start_s));
                    rec.log(
                        format!("/{pre}/phase/{name}"),
                        &rerun::LineStrips2D::new([pts]).with_labels([format!(
                            "{} {:.2}-{:.2} s",
                            st.kind.name(),
                            st.start_s,
                            st.end_s
                        )]),
                    )?;
                }
            }
        }
        if ch.unit == "Pa" {
            if let Ok(l) = weighting::a_weighted_level(&ch.values, set.rate, set.start, settings.level_frame_s) {
                let path = format!("/{pre}/level/{name}");
                rec.log_static(path.as_str(), &rerun::SeriesLines::new().with_names([format!("{} [dB(A)]", ch.name)]))?;
                rec.send_columns(
                    path.as_str(),
                    [rerun::TimeColumn::new_duration_secs(TIMELINE, l.iter().map(|p| seconds(p.0)))],
                    rerun::Scalars::new(l.iter().map(|p| p.1)).columns_of_unit_batches()?,
                )?;
            }
        }
        for st in &an.stages {
            rec.set_duration_secs(TIMELINE, seconds(st.start_s));
            let f = st.fundamental_hz.map_or(String::new(), |f| format!(", fundamental {f:.1} Hz"));
            rec.log(
                format!("/{pre}/events"),
                &rerun::TextLog::new(format!(
                    "{}: {} stage {:.3}-{:.3} s{f}",
                    ch.name,
                    st.kind.name(),
                    st.start_s,
                    st.end_s
                )),
            )?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_channel_is_plotted_by_its_envelope_with_every_peak_where_it_was() {
        // a 300 Hz tone for 10 minutes at 48 kHz, one spike in it
        let n = 48_000 * 600;
        let mut v: Vec<f64> =
            (0..n).map(|i| (2.0 * std::f64::consts::PI * 300.0 * i as f64 / 48_000.0).sin()).collect();
        v[12_345_678] = 7.0;
        let shown = plot_samples(&v);
        assert!(shown.len() <= PLOT_SAMPLES && shown.len() > PLOT_SAMPLES / 2, "{}", shown.len());
        assert!(shown.windows(2).all(|w| w[0].0 < w[1].0), "in time order");
        assert!(shown.contains(&(12_345_678, 7.0)), "the spike");
        // the tone's envelope: every run's largest near 1, smallest near -1
        let lo = shown.iter().fold(0.0f64, |l, &(_, x)| l.min(x));
        assert!(lo < -0.99);
        assert!(shown.iter().filter(|&&(_, x)| x > 0.99).count() > PLOT_SAMPLES / 5);
        // a short one: as it is
        assert_eq!(plot_samples(&v[..1000]).len(), 1000);
    }
}
