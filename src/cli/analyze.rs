//! `groan analyze`: a measured record (CSV or WAV) or a run's series through the signal
//! analyses, printed, as JSON, or logged to Rerun beside a saved run.

use anyhow::{bail, Context, Result};
use groan::output::rerun_signals::{save_signals, CoherencePair, SignalSet};
use groan::records::{read_csv, read_wav, Record};
use groan::results::run_analysis::CALIPER_ACCELERATION;
use groan::signal::analysis::{analyze_channel, ChannelAnalysis, Settings};
use groan::signal::spectrum::{coherence, Coherence, Frames, Window};
use std::path::PathBuf;

/// What `groan analyze` was asked.
pub struct AnalyzeOptions {
    pub file: PathBuf,
    pub channels: Vec<String>,
    pub names: Vec<String>,
    pub calibration: Vec<f64>,
    pub coherence: Vec<String>,
    pub save: Option<PathBuf>,
    pub with_run: Option<PathBuf>,
    pub run_channels: Vec<String>,
    pub json: bool,
    pub window: Window,
    pub frame_s: f64,
    pub overlap: f64,
    /// The band searched for a fundamental, Hz.
    pub band_hz: (f64, f64),
    /// The folder the channels' figures go into.
    pub figures: Option<PathBuf>,
}

fn read(opts: &AnalyzeOptions) -> Result<Record> {
    let ext = |e: &str| opts.file.extension().is_some_and(|x| x.eq_ignore_ascii_case(e));
    if ext("uff") || ext("unv") || ext("uf") {
        if !opts.names.is_empty() || !opts.calibration.is_empty() {
            bail!("--names and --calibration are for WAV files; a universal file's datasets name their channels and units");
        }
        let channels = groan::records::uff58::read(&opts.file)?;
        let (record, note) = groan::records::uff58::to_record(channels, &opts.file);
        if let Some(n) = note {
            println!("{n}");
        }
        return Ok(record);
    }
    if ext("wav") {
        Ok(read_wav(&opts.file, &opts.names, &opts.calibration)?)
    } else {
        if !opts.names.is_empty() || !opts.calibration.is_empty() {
            bail!("--names and --calibration are for WAV files; a CSV's header names its channels and units");
        }
        Ok(read_csv(&opts.file)?)
    }
}

/// The selected channels of a record, each analysed.
fn analyse<'a>(
    record: &'a Record,
    names: &[String],
    settings: &Settings,
) -> Result<Vec<(&'a groan::records::Channel, ChannelAnalysis)>> {
    let chosen: Vec<&groan::records::Channel> = if names.is_empty() {
        record.channels.iter().collect()
    } else {
        names.iter().map(|n| record.channel(n)).collect::<Result<_, _>>()?
    };
    Ok(chosen
        .into_iter()
        .map(|c| (c, analyze_channel(&c.name, &c.unit, &c.values, record.rate, record.start, settings)))
        .collect())
}

pub fn analyze(opts: AnalyzeOptions) -> Result<()> {
    let record = read(&opts)?;
    if !(opts.frame_s > 0.0 && opts.frame_s.is_finite()) {
        bail!("--frame must be a positive time in s (got {})", opts.frame_s);
    }
    let mut settings = Settings::for_rate(record.rate);
    settings.frames =
        Frames { window: opts.window, length: (opts.frame_s * record.rate).round() as usize, overlap: opts.overlap };
    let (lo, hi) = opts.band_hz;
    if !(lo > 0.0 && hi > lo && hi < 0.5 * record.rate) {
        bail!(
            "--min-hz and --max-hz must satisfy 0 < min < max < half the sample rate ({} Hz); got {lo} and {hi}",
            0.5 * record.rate
        );
    }
    settings.segmentation.search.min_hz = lo;
    settings.segmentation.search.max_hz = hi;
    // two of the longest periods in a window at least
    settings.segmentation.window_s = settings.segmentation.window_s.max(2.2 / lo);
    let analysed = analyse(&record, &opts.channels, &settings)?;
    // coherence: the pairs asked for; else the pair when two channels are analysed, or
    // every pair of the channels named (up to six). A pair asked for that cannot be
    // estimated is an error; one chosen here is reported as such and the rest goes on.
    let mut pairs: Vec<(String, String)> = Vec::new();
    for p in &opts.coherence {
        let Some((a, b)) = p.split_once(',') else { bail!("--coherence takes two channel names, `A,B` (got `{p}`)") };
        pairs.push((record.channel(a.trim())?.name.clone(), record.channel(b.trim())?.name.clone()));
    }
    let asked = !opts.coherence.is_empty();
    if !asked && automatic_pairs(analysed.len(), opts.channels.len()) {
        for (i, (a, _)) in analysed.iter().enumerate() {
            for (b, _) in &analysed[i + 1..] {
                pairs.push((a.name.clone(), b.name.clone()));
            }
        }
    }
    let mut coherences: Vec<(String, String, Coherence)> = Vec::new();
    let mut not_estimated: Vec<(String, String, String)> = Vec::new();
    for (a, b) in pairs {
        match coherence(&record.channel(&a)?.values, &record.channel(&b)?.values, record.rate, &settings.frames) {
            Ok(c) => coherences.push((a, b, c)),
            Err(e) if !asked => not_estimated.push((a, b, e.to_string())),
            Err(e) => return Err(e).with_context(|| format!("coherence of `{a}` and `{b}`")),
        }
    }
    if opts.json {
        let channels: Vec<serde_json::Value> =
            analysed.iter().map(|(_, a)| serde_json::to_value(a)).collect::<Result<_, _>>()?;
        let coh: Vec<serde_json::Value> = coherences
            .iter()
            .map(|(a, b, c)| serde_json::json!({ "a": a, "b": b, "frequency_hz": c.frequency_hz, "value": c.value }))
            .collect();
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({ "channels": channels, "coherence": coh }))?);
        for (a, b, e) in &not_estimated {
            eprintln!("no coherence of `{a}` and `{b}`: {e}");
        }
    } else {
        print_text(&record, &analysed, &coherences, &not_estimated);
    }
    if let Some(dir) = &opts.figures {
        write_figures(&record, &analysed, &settings, dir)?;
    }
    if let Some(path) = &opts.save {
        let run = match &opts.with_run {
            Some(dir) => {
                let p = dir.join("series.csv");
                Some(read_csv(&p).with_context(|| format!("reading the run in {}", dir.display()))?)
            }
            None => None,
        };
        let run_settings = run.as_ref().map(|r| Settings::for_rate(r.rate));
        let run_analysed = match (&run, &run_settings) {
            (Some(r), Some(s)) => {
                let names: Vec<String> = if opts.run_channels.is_empty() {
                    CALIPER_ACCELERATION.iter().map(|s| s.to_string()).collect()
                } else {
                    opts.run_channels.clone()
                };
                analyse(r, &names, s)?
            }
            _ => Vec::new(),
        };
        let mut sets = vec![SignalSet {
            prefix: "road_test",
            start: record.start,
            rate: record.rate,
            channels: analysed.iter().map(|(c, a)| (*c, a)).collect(),
        }];
        if let Some(r) = &run {
            sets.push(SignalSet {
                prefix: "run",
                start: r.start,
                rate: r.rate,
                channels: run_analysed.iter().map(|(c, a)| (*c, a)).collect(),
            });
        }
        let pairs: Vec<CoherencePair> =
            coherences.iter().map(|(a, b, c)| CoherencePair { a, b, coherence: c }).collect();
        let title = format!("{} analysed", opts.file.file_name().map_or("record".into(), |n| n.to_string_lossy()));
        let mut properties = vec![
            ("version".to_string(), groan::output::version()),
            ("record".to_string(), opts.file.display().to_string()),
            (
                "analysis".to_string(),
                format!(
                    "{:?} frames of {} s, overlap {}, fundamental searched in {}-{} Hz",
                    opts.window, opts.frame_s, opts.overlap, opts.band_hz.0, opts.band_hz.1
                ),
            ),
        ];
        if let Some(d) = &opts.with_run {
            properties.push(("run".to_string(), d.display().to_string()));
        }
        for (name, n) in groan::output::rerun_signals::shortened_plots(&sets) {
            eprintln!(
                "note: {name} has {n} samples; its plot in the recording shows the smallest and largest of each \
                 run of {} (its envelope, {} points), the analyses every sample",
                n.div_ceil(groan::output::rerun_signals::PLOT_SAMPLES / 2),
                groan::output::rerun_signals::PLOT_SAMPLES
            );
        }
        save_signals(path, &title, &sets, &pairs, &settings, &properties)
            .with_context(|| format!("writing {}", path.display()))?;
        eprintln!("recording: {} (open it with `rerun {}`)", path.display(), path.display());
    }
    Ok(())
}

/// Each analysed channel's figures into `dir`: the signal with its stages' bounds, its
/// STFT, each stage's phase diagram and spectrum (files named after the channel).
fn write_figures(
    record: &Record,
    analysed: &[(&groan::records::Channel, ChannelAnalysis)],
    settings: &Settings,
    dir: &std::path::Path,
) -> Result<()> {
    use groan::output::figures::{self, run::channel_figures, Axis, Figure, Line, Panel, Plot};
    let t: Vec<f64> = (0..record.len()).map(|i| record.time(i)).collect();
    let mut figs = Vec::new();
    for (c, a) in analysed {
        let stem = groan::output::entity_name(&c.name);
        figs.push(Figure {
            name: format!("{stem}_signal"),
            title: format!("{}: the record (stage bounds in grey)", c.name),
            panels: vec![Panel {
                caption: None,
                x: Axis::new("time [s]"),
                y: Axis::new(format!("{} [{}]", c.name, c.unit)),
                plot: Plot::Lines(vec![Line { name: String::new(), x: t.clone(), y: c.values.clone() }]),
                marks: a.stages.iter().skip(1).map(|s| s.start_s).collect(),
            }],
        });
        let names = (format!("{stem}_spectrogram"), format!("{stem}_"));
        figs.extend(channel_figures(c, a, record.rate, record.start, settings, (&names.0, &names.1), "Fig. 4"));
    }
    let written =
        figures::write_all(&figs, dir).with_context(|| format!("writing the figures into {}", dir.display()))?;
    println!("\nfigures: {} SVG and {} PNG in {}", written.svg.len(), written.png.len(), dir.display());
    Ok(())
}

/// Whether coherence is estimated without `--coherence`: for the pair when exactly two
/// channels are analysed (a record of two, or two named), and for every pair of two to six
/// channels named with `--channel`.
fn automatic_pairs(analysed: usize, named: usize) -> bool {
    analysed == 2 || (2..=6).contains(&named)
}

fn print_text(
    record: &Record,
    analysed: &[(&groan::records::Channel, ChannelAnalysis)],
    coh: &[(String, String, Coherence)],
    not_estimated: &[(String, String, String)],
) {
    println!(
        "{}: {} channel(s), {} samples at {:.6} Hz from {:.6} s to {:.6} s",
        record.source.display(),
        record.channels.len(),
        record.len(),
        record.rate,
        record.start,
        record.end()
    );
    for (c, a) in analysed {
        let f = a.fundamental_hz.map_or("none".to_string(), |f| format!("{f:.2} Hz"));
        println!("\n{} [{}]: rms {:.4e}, fundamental {f}", c.name, c.unit, a.rms);
        if !a.harmonics.is_empty() {
            let top = a.harmonics.iter().cloned().fold(0.0, f64::max).max(f64::MIN_POSITIVE);
            let orders: Vec<String> =
                a.harmonics.iter().enumerate().map(|(k, h)| format!("{}:{:.2}", k + 1, h / top)).collect();
            println!("  harmonic orders (amplitude / largest): {}", orders.join(" "));
        }
        if c.unit == "Pa" {
            if let Ok(l) = groan::signal::weighting::a_weighted_level(&c.values, record.rate, record.start, 0.125) {
                let (lo, hi) = l.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
                if let Some(at) = l.iter().find(|p| p.1 == hi) {
                    println!("  A-weighted level (0.125 s frames): {lo:.1} to {hi:.1} dB(A), highest at {:.3} s", at.0);
                }
            }
        }
        if let Some(e) = &a.stages_error {
            println!("  no stages: {e}");
        }
        for s in &a.stages {
            let f = s.fundamental_hz.map_or(String::new(), |f| format!(" {f:.2} Hz"));
            println!("  {:>9.4} - {:>9.4} s  {}{f}", s.start_s, s.end_s, s.kind.name());
        }
    }
    for (a, b, c) in coh {
        let best = c
            .frequency_hz
            .iter()
            .zip(&c.value)
            .filter(|(f, _)| (20.0..=500.0).contains(*f))
            .max_by(|x, y| x.1.total_cmp(y.1));
        if let Some((f, v)) = best {
            println!("\ncoherence {a} / {b}: highest in 20-500 Hz {v:.3} at {f:.1} Hz ({} frames)", c.frames);
        }
    }
    for (a, b, e) in not_estimated {
        println!("\ncoherence {a} / {b}: none: {e}");
    }
}
