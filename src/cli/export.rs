//! `groan export DIR`: a run's series channels in the files other tools read, into
//! DIR/export/ (a channel by series.csv's column name, with or without the unit, or
//! `<lining> slip speed`: the lining's tangential velocity less the disc's, m/s): `--wav` as WAV files (resampled to `--rate`, 32-bit float, scaled so the
//! largest value is full scale, the scale in a sidecar DIR/export/NAME.wav.json with the
//! `groan analyze` command that reads it back in physical units), `--uff` as one
//! universal file of datasets 58 (DIR/export/series.uff, ASCII or `--binary`, at the
//! series' own rate), as modal and road-test tools read them.

use anyhow::{bail, Context, Result};
use groan::records::uff58::{self, UffChannel};
use groan::records::{read_csv, Record};
use std::path::{Path, PathBuf};

/// What `groan export` was asked.
pub struct ExportOptions {
    /// The run's folder (or its series.csv).
    pub run: PathBuf,
    /// Channels for WAV files, by name with or without the unit.
    pub wav: Vec<String>,
    /// Channels for the UFF58 file.
    pub uff: Vec<String>,
    /// The WAV files' sample rate, Hz.
    pub rate: u32,
    /// The UFF58 file's values in binary (58b).
    pub binary: bool,
}

/// The smallest of 1, 2 and 5 times a power of ten at or above `peak` (1 for a silent
/// channel): a full scale a reader can remember.
fn full_scale(peak: f64) -> f64 {
    if !(peak > 0.0 && peak.is_finite()) {
        return 1.0;
    }
    let decade = 10f64.powf(peak.log10().floor());
    [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * decade).find(|&s| s >= peak).unwrap_or(10.0 * decade)
}

/// Writes the files the options ask for.
pub fn export(opts: &ExportOptions) -> Result<()> {
    if opts.wav.is_empty() && opts.uff.is_empty() {
        bail!("nothing to export: give --wav CHANNEL... or --uff CHANNEL... (series.csv's column names)");
    }
    let (dir, series) = if opts.run.is_dir() {
        (opts.run.clone(), opts.run.join("series.csv"))
    } else {
        (opts.run.parent().map(Path::to_path_buf).unwrap_or_default(), opts.run.clone())
    };
    let record = read_csv(&series).with_context(|| format!("reading the run's series in {}", dir.display()))?;
    let out = dir.join("export");
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    for name in &opts.wav {
        write_wav(&record, name, opts.rate, &out)?;
    }
    if !opts.uff.is_empty() {
        let channels = opts
            .uff
            .iter()
            .map(|n| Ok(UffChannel { channel: series_channel(&record, n)?, start: record.start, rate: record.rate }))
            .collect::<Result<Vec<_>>>()?;
        let date = crate::cli::utc(std::time::SystemTime::now());
        let bytes = uff58::write(&channels, &format!("groan run, {}", series.display()), &date, opts.binary);
        let path = out.join("series.uff");
        std::fs::write(&path, bytes).with_context(|| format!("writing {}", path.display()))?;
        println!(
            "{}: {} channel(s) as universal file datasets 58 ({}, {} Hz, from {} s)",
            path.display(),
            channels.len(),
            if opts.binary { "58b, binary doubles" } else { "ASCII" },
            record.rate,
            record.start
        );
    }
    Ok(())
}

/// A column of the series by its name (with or without the unit), or a lining's slip
/// speed (`<lining> slip speed [m/s]`: its tangential velocity less the disc's there).
fn series_channel(record: &Record, name: &str) -> Result<groan::records::Channel> {
    let missing = match record.channel(name) {
        Ok(c) => return Ok(c.clone()),
        Err(e) => e,
    };
    let (bare, _) = groan::records::split_header(name);
    let Some(lining) = bare.strip_suffix(" slip speed") else { return Err(missing.into()) };
    let Some(values) = groan::results::run_analysis::slip_speed(record, lining) else {
        bail!("{missing}; `{bare}` is not a lining's slip speed either: no `{lining} lining tangential velocity` and `{lining} disc tangential velocity` columns")
    };
    Ok(groan::records::Channel { name: bare, unit: "m/s".into(), values })
}

/// One channel as DIR/export/NAME.wav and its sidecar.
fn write_wav(record: &Record, name: &str, rate: u32, out: &Path) -> Result<()> {
    let c = &series_channel(record, name)?;
    let values = groan::signal::resample::resample(&c.values, record.rate, f64::from(rate));
    let peak = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let scale = full_scale(peak);
    let file = format!("{}.wav", groan::output::entity_name(&c.name));
    let path = out.join(&file);
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: rate,
        bits_per_sample: 32,
        sample_format: hound::SampleFormat::Float,
    };
    let mut w = hound::WavWriter::create(&path, spec).with_context(|| format!("creating {}", path.display()))?;
    for v in &values {
        w.write_sample((v / scale) as f32).with_context(|| format!("writing {}", path.display()))?;
    }
    w.finalize().with_context(|| format!("writing {}", path.display()))?;
    let header = groan::records::header(c);
    let analyze = format!("groan analyze {} --names '{header}' --calibration {scale}", path.display());
    let sidecar = serde_json::json!({
        "channel": c.name,
        "unit": c.unit,
        "full_scale": scale,
        "full_scale_means": format!("a sample of 1.0 is {scale} {}", c.unit),
        "rate_hz": rate,
        "series_rate_hz": record.rate,
        "start_s": record.start,
        "resampled": "band-limited (the series mirrored at its ends, its spectrum zero-padded or cut)",
        "read_back": analyze,
    });
    let side = out.join(format!("{file}.json"));
    std::fs::write(&side, serde_json::to_string_pretty(&sidecar)? + "\n")
        .with_context(|| format!("writing {}", side.display()))?;
    println!(
        "{}: {header} at {rate} Hz, full scale {scale} {} (the scale in {})",
        path.display(),
        c.unit,
        side.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_scales_are_one_two_or_five_decades_at_or_above_the_peak() {
        assert_eq!(full_scale(0.0), 1.0);
        assert_eq!(full_scale(37.0), 50.0);
        assert_eq!(full_scale(50.0), 50.0);
        assert_eq!(full_scale(0.0012), 0.002);
        assert!((full_scale(8.1e-4) - 1e-3).abs() < 1e-15);
        assert_eq!(full_scale(f64::NAN), 1.0);
    }
}
