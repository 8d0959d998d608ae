//! The command line, one file a subcommand: check, mesh, modes, run, analyze, report,
//! compare. Errors become messages here (anyhow); the library below knows none of it.

/// Prints a line to stdout; a closed pipe (`groan check | head`) ends the program quietly.
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        if writeln!(std::io::stdout(), $($t)*).is_err() {
            std::process::exit(0);
        }
    }};
}

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use groan::case;
use groan::model::Model;
use std::path::{Path, PathBuf};

/// The case every subcommand that takes one defaults to.
const DEFAULT_CASE: &str = "cases/creep_groan_downhill.toml";

#[derive(Parser)]
#[command(
    name = "groan",
    version,
    about = "Brake creep groan: transient FE simulation of a disc brake corner, streamed to Rerun"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Use at most N threads for the computation (default: every core; the results do
    /// not depend on it).
    #[arg(long, global = true, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=65536))]
    threads: Option<u64>,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum FieldsArg {
    /// VTK unstructured grids, one a frame (DIR/fields/*.vtu), indexed by DIR/<case>.pvd.
    Vtu,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum MethodArg {
    /// Central differences with lumped mass (Abaqus/Explicit's).
    Explicit,
    /// HHT-alpha with exact contact.
    Implicit,
    /// The reduced-order path: modes propagated exactly, velocity-level contact.
    Reduced,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum RefinementArg {
    /// About 9,000 nodes.
    Coarse,
    /// About 14,000 nodes.
    Default,
    /// Near the paper's 81,339 nodes.
    Fine,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum WindowArg {
    Hann,
    Hamming,
    Blackman,
    Rectangular,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum ContactArg {
    Stuck,
    Open,
}

#[derive(Subcommand)]
enum Command {
    /// Validate a case and print what the model holds.
    Check {
        /// Case file (TOML).
        #[arg(default_value = DEFAULT_CASE)]
        case: PathBuf,
        /// Print the report as one JSON object (parts, reference points, connections,
        /// contact pairs, pressures with area and force, the static clamp forces).
        #[arg(long)]
        json: bool,
        /// A case value instead of the file's, as `groan run --set` takes it (checked
        /// before a run is queued).
        #[arg(long = "set", value_name = "KEY=VALUE", value_parser = case::overrides::parse_set)]
        set: Vec<(String, String)>,
    },
    /// Build a case's meshes: quality figures, .inp export, a Rerun recording.
    Mesh {
        /// Case file (TOML).
        #[arg(default_value = DEFAULT_CASE)]
        case: PathBuf,
        /// Only this part.
        #[arg(long)]
        part: Option<String>,
        /// Write an Abaqus/CalculiX input file (nodes, elements, sets, surfaces, materials).
        #[arg(long, value_name = "OUT.inp")]
        inp: Option<PathBuf>,
        /// With --inp: the whole model as an input deck (connections, reference points,
        /// contact with friction, loads, motions and a step; README, "The whole model
        /// as an input deck").
        #[arg(long, requires = "inp")]
        full: bool,
        /// The deck's units (with --full).
        #[arg(long, value_enum, default_value = "si", requires = "full")]
        units: mesh::UnitsArg,
        /// The deck's solver (with --full): Abaqus/Explicit's transient, or CalculiX's
        /// static solution of the stuck brake.
        #[arg(long, value_enum, default_value = "abaqus", requires = "full")]
        dialect: mesh::DialectArg,
        /// Write a Rerun recording of the undeformed assembly.
        #[arg(long, value_name = "OUT.rrd")]
        save: Option<PathBuf>,
        /// Print the figures as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Run a case's transient and write its time history, summary and stages; Ctrl-C
    /// stops and keeps what was written.
    Run {
        /// Case file (TOML).
        #[arg(default_value = DEFAULT_CASE)]
        case: PathBuf,
        /// Simulated end time, s (default: the case's solver.end_time).
        #[arg(long, value_name = "S", allow_negative_numbers = true)]
        end_time: Option<f64>,
        /// Output folder (default out/<case name>/).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Simulated time between checkpoints, s (one is also written at the end and at a
        /// stop) [default: 0.05; a resumed run keeps its own]
        #[arg(long, value_name = "S", allow_negative_numbers = true)]
        checkpoint_interval: Option<f64>,
        /// Continue the run in DIR from its checkpoint (the case is the checkpoint's).
        #[arg(long, value_name = "DIR", conflicts_with = "out")]
        resume: Option<PathBuf>,
        /// The integrator instead of the case's solver.method (the shipped cases: reduced;
        /// implicit and reduced need the case's solver.time_step; for explicit it is a cap on
        /// the stable step).
        #[arg(long, value_enum, conflicts_with = "resume")]
        method: Option<MethodArg>,
        /// The time step instead of the case's solver.time_step, s (longer than the case's
        /// solver.converged_time_step: a warning).
        #[arg(long, value_name = "S", conflicts_with = "resume", allow_negative_numbers = true)]
        time_step: Option<f64>,
        /// The brake corner's mesh density instead of the case's (the default output
        /// folder then ends in _<refinement>).
        #[arg(long, value_enum, conflicts_with = "resume")]
        refinement: Option<RefinementArg>,
        /// Stream the run to the `rerun` viewer on PATH (saved to DIR/<case>.rrd instead
        /// when there is none or no display).
        #[arg(long, conflicts_with_all = ["connect", "save", "no_recording"])]
        spawn: bool,
        /// Stream the run to a running viewer, e.g. rerun+http://127.0.0.1:9876/proxy.
        #[arg(long, value_name = "URL", conflicts_with_all = ["save", "no_recording"])]
        connect: Option<String>,
        /// Save the recording here (default DIR/<case>.rrd).
        #[arg(long, value_name = "FILE.rrd", conflicts_with = "no_recording")]
        save: Option<PathBuf>,
        /// No recording, only the result files.
        #[arg(long)]
        no_recording: bool,
        /// Run this case too, after the first, and log both into one recording side by
        /// side (each under /<case>; results in DIR/<case>/, DIR being --out or out/;
        /// recording DIR/<case>_vs_<other>.rrd unless --save or --connect).
        #[arg(long, value_name = "OTHER_CASE", conflicts_with_all = ["resume", "no_recording"])]
        compare: Option<PathBuf>,
        /// Mesh frames a second of simulated time in the recording, instead of the case's
        /// output.mesh_rate (the recording's size is mostly mesh frames and contact maps).
        #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
        mesh_rate: Option<f64>,
        /// The reduced method: the cache folder for the reduced model's modes instead of
        /// the user's (XDG_CACHE_HOME/groan or ~/.cache/groan on Linux).
        #[arg(long, value_name = "DIR")]
        cache: Option<PathBuf>,
        /// A case value instead of the file's, by its dotted key (repeat for more), e.g.
        /// `--set pressures.0.magnitude=6e5` or `--set solver.method=explicit`: checked as
        /// the same value in the file would be, and kept in summary.json, the recording and
        /// the checkpoint.
        #[arg(long = "set", value_name = "KEY=VALUE", value_parser = case::overrides::parse_set, conflicts_with = "resume")]
        set: Vec<(String, String)>,
        /// Also write the fields for ParaView at the mesh rate: DIR/<case>.pvd indexing
        /// DIR/fields/<case>_<n>.vtu, the whole mesh with U and the slave faces' CSTATUS,
        /// CPRESS, CSHEAR1/2 and CSLIP1/2 as point data (a resumed run keeps its own).
        #[arg(long, value_enum, value_name = "FORMAT", conflicts_with = "resume")]
        fields: Option<FieldsArg>,
    },
    /// Analyse signals: a road test's CSV or WAV, or a run's series.csv (stages,
    /// fundamental, harmonic orders, coherence; phase diagrams, spectrograms and A-weighted
    /// levels in a recording).
    Analyze {
        /// CSV (header `time [s],name [unit],...`, evenly sampled) or WAV file.
        file: PathBuf,
        /// Analyse only this channel (repeat for more; default: all).
        #[arg(long, value_name = "NAME")]
        channel: Vec<String>,
        /// WAV: the channels' names, `name [unit]` each, comma-separated.
        #[arg(long, value_delimiter = ',', value_name = "NAMES")]
        names: Vec<String>,
        /// WAV: each channel's physical value at full scale, comma-separated (default 1).
        #[arg(long, value_delimiter = ',', value_name = "FACTORS")]
        calibration: Vec<f64>,
        /// The coherence of two channels, `A,B` (repeat for more; default: the pair when
        /// exactly two channels are analysed, else every pair of the channels named with
        /// --channel, up to six).
        #[arg(long, value_name = "A,B")]
        coherence: Vec<String>,
        /// Write a Rerun recording of the signals and analyses.
        #[arg(long, value_name = "OUT.rrd")]
        save: Option<PathBuf>,
        /// Put a saved run's signals into the recording under /run/ beside the record's
        /// under /road_test/.
        #[arg(long, value_name = "DIR", requires = "save")]
        with_run: Option<PathBuf>,
        /// The run's channels for --with-run (default: the caliper accelerometer's X, Y, Z).
        #[arg(long, value_name = "NAME", requires = "with_run")]
        run_channel: Vec<String>,
        /// Print {"channels": [{"name", "fundamental_hz", "stages", ...}], "coherence": [...]}.
        #[arg(long)]
        json: bool,
        /// The short-time Fourier transform's and coherence's window.
        #[arg(long, value_enum, default_value = "hann")]
        window: WindowArg,
        /// Their frame length, s.
        #[arg(long, value_name = "S", default_value_t = 0.2)]
        frame: f64,
        /// Their frames' overlap, a fraction in [0, 1).
        #[arg(long, default_value_t = 0.75)]
        overlap: f64,
        /// The lowest fundamental looked for, Hz.
        #[arg(long, value_name = "HZ", default_value_t = 20.0)]
        min_hz: f64,
        /// The highest fundamental looked for, Hz.
        #[arg(long, value_name = "HZ", default_value_t = 500.0)]
        max_hz: f64,
        /// Write the channels' figures (the signal, its STFT, each stage's phase diagram
        /// and spectrum) into DIR as SVG and PNG.
        #[arg(long, value_name = "DIR")]
        figures: Option<PathBuf>,
    },
    /// A run's series channels as files other tools read, into DIR/export/: WAV files
    /// (resampled, scaled to full scale, the scale in a sidecar) and a universal file of
    /// datasets 58 (UFF58) for modal and road-test tools.
    Export {
        /// The run's output folder (or its series.csv).
        run: PathBuf,
        /// Write this channel as DIR/export/NAME.wav (series.csv's column name, with or
        /// without the unit; repeat for more).
        #[arg(long, value_name = "CHANNEL", num_args = 1..)]
        wav: Vec<String>,
        /// The WAV files' sample rate, Hz.
        #[arg(long, value_name = "HZ", default_value_t = 44_100, value_parser = clap::value_parser!(u32).range(1000..=768_000))]
        rate: u32,
        /// Write these channels into DIR/export/series.uff as datasets 58, at the series'
        /// rate.
        #[arg(long, value_name = "CHANNEL", num_args = 1..)]
        uff: Vec<String>,
        /// The UFF file's values in binary (dataset 58b, little-endian doubles).
        #[arg(long, requires = "uff")]
        binary: bool,
    },
    /// A run's series against a reference run's over their common span: each quantity's
    /// largest difference before breakaway and over the span, values at chosen times, and
    /// both runs' first slip, stick-slip cycles and caliper frequency after it.
    Compare {
        /// The reference run's output folder (or its series.csv).
        reference: PathBuf,
        /// The run checked against it; with more than one, each against the reference and
        /// the stick-slip's figures of all side by side with their spread (an ensemble:
        /// runs that differ by a perturbation, or steps of a study).
        #[arg(required = true)]
        runs: Vec<PathBuf>,
        /// Compare from this time on, s (default: the later of the two starts).
        #[arg(long, value_name = "S")]
        from: Option<f64>,
        /// Compare up to this time only, s (default: the earlier of the two ends).
        #[arg(long, value_name = "S")]
        until: Option<f64>,
        /// Print both values at these times, s, comma-separated.
        #[arg(long, value_delimiter = ',', value_name = "S,...", default_value = "0.01,0.1,0.2,0.4,0.6,0.8")]
        at: Vec<f64>,
        /// Compare the channels whose names contain this (repeat for more; `*` for every
        /// channel; default: forces, torques, energies, the linings' motion and stick, the
        /// caliper's displacement).
        #[arg(long, value_name = "TEXT")]
        quantity: Vec<String>,
        /// Fail when a quantity departs by more than this fraction of its peak before the
        /// reference's breakaway.
        #[arg(long, value_name = "FRACTION")]
        tolerance: Option<f64>,
        /// Print the comparison as JSON.
        #[arg(long)]
        json: bool,
    },
    /// The paper's table from saved runs (the paper's case and the benchmark): first slip,
    /// stages A and B, the benchmark's fundamental, caliper axes, friction maxima; and
    /// report.html with the table, the stages and the runs' figures side by side.
    Report {
        /// Run output folders (each with summary.json and series.csv).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Print the table as JSON.
        #[arg(long)]
        json: bool,
        /// Write report.html into DIR (default: the first run's folder).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Natural frequencies of a case (contact closed and stuck) or an .inp model.
    Modes {
        /// Case file (TOML) or Abaqus/CalculiX input (.inp).
        #[arg(default_value = DEFAULT_CASE)]
        input: PathBuf,
        /// Number of modes (default: the .inp's *FREQUENCY, else 10).
        #[arg(long)]
        count: Option<usize>,
        /// Only this part, free-free unless the case fixes it.
        #[arg(long)]
        part: Option<String>,
        /// Use the transient solver's condensed C3D8I (24 dofs, no bubble mass) instead of
        /// CalculiX's form with the 9 incompatible-mode dofs kept.
        #[arg(long)]
        condensed: bool,
        /// Print {"modes": [{"index", "frequency_hz", "dominant"}]}.
        #[arg(long)]
        json: bool,
        /// Write a Rerun recording with each mode shape oscillating on the mesh.
        #[arg(long, value_name = "OUT.rrd")]
        save: Option<PathBuf>,
        /// Contact pairs closed and stuck (tied, as under the brake pressure) or open
        /// (the pads then float: their rigid modes appear at 0 Hz).
        #[arg(long, value_enum, default_value = "stuck")]
        contact: ContactArg,
        /// Accept rigid-body modes in a model that fixes something (by default they are an
        /// error there: a part that floats in a fixed model lacks a constraint).
        #[arg(long)]
        allow_rigid: bool,
    },
    /// The reduced-order model of a case: the assembled system's modes (contact open,
    /// driven dofs held) below a cutoff, with the residual flexibility of the rest at the
    /// contact nodes; with --verify, its modes with the contact stuck and open against
    /// the full model's.
    Reduce {
        /// Case file (TOML).
        #[arg(default_value = DEFAULT_CASE)]
        case: PathBuf,
        /// Keep the modes below this frequency, Hz (at least 600, the analysis band's top).
        #[arg(long, value_name = "HZ", default_value_t = 5000.0, allow_negative_numbers = true)]
        cutoff: f64,
        /// The brake corner's mesh density instead of the case's.
        #[arg(long, value_enum)]
        refinement: Option<RefinementArg>,
        /// Compare the modes from 1 Hz up to this frequency with the full model's.
        #[arg(long, value_name = "HZ")]
        verify: Option<f64>,
        /// The cache folder for the reduced model's modes instead of the user's
        /// (XDG_CACHE_HOME/groan or ~/.cache/groan on Linux).
        #[arg(long, value_name = "DIR")]
        cache: Option<PathBuf>,
    },
}

mod analyze;
mod check;
mod compare;
pub mod exit;
mod export;
mod mesh;
mod modes;
mod reduce;
mod report;
mod run;

/// Runs the subcommand the command line names.
pub fn dispatch(cli: Cli) -> Result<()> {
    if let Some(n) = cli.threads {
        groan::fem::assembly::limit_threads(usize::try_from(n).unwrap_or(usize::MAX));
    }
    match cli.command {
        Command::Check { case, json, set } => check::check(&case, json, &set),
        Command::Mesh { case, part, inp, full, units, dialect, save, json } => {
            let deck = full.then_some((dialect, units));
            mesh::mesh(&case, part.as_deref(), inp.as_deref(), deck, save.as_deref(), json)
        }
        Command::Run {
            case,
            end_time,
            out,
            checkpoint_interval,
            resume,
            method,
            time_step,
            refinement,
            spawn,
            connect,
            save,
            no_recording,
            compare,
            mesh_rate,
            cache,
            set,
            fields,
        } => {
            let recording = match (spawn, connect, save, no_recording) {
                (true, _, _, _) => run::Recording::Spawn,
                (_, Some(url), _, _) => run::Recording::Connect(url),
                (_, _, Some(p), _) => run::Recording::Save(p),
                (_, _, _, true) => run::Recording::None,
                _ => run::Recording::Default,
            };
            let method = method.map(|m| match m {
                MethodArg::Explicit => case::Method::Explicit,
                MethodArg::Implicit => case::Method::Implicit,
                MethodArg::Reduced => case::Method::Reduced,
            });
            run::run(run::RunOptions {
                case,
                end_time,
                out,
                checkpoint_interval,
                resume,
                method,
                time_step,
                refinement: refinement.map(refinement_level),
                recording,
                compare,
                mesh_rate,
                cache,
                values_set: set,
                fields: fields.is_some(),
            })
        }
        Command::Analyze {
            file,
            channel,
            names,
            calibration,
            coherence,
            save,
            with_run,
            run_channel,
            json,
            window,
            frame,
            overlap,
            min_hz,
            max_hz,
            figures,
        } => analyze::analyze(analyze::AnalyzeOptions {
            file,
            channels: channel,
            names,
            calibration,
            coherence,
            save,
            with_run,
            run_channels: run_channel,
            json,
            window: match window {
                WindowArg::Hann => groan::signal::spectrum::Window::Hann,
                WindowArg::Hamming => groan::signal::spectrum::Window::Hamming,
                WindowArg::Blackman => groan::signal::spectrum::Window::Blackman,
                WindowArg::Rectangular => groan::signal::spectrum::Window::Rectangular,
            },
            frame_s: frame,
            overlap,
            band_hz: (min_hz, max_hz),
            figures,
        }),
        Command::Compare { reference, runs, from, until, at, quantity, tolerance, json } => {
            compare::compare_runs(&compare::CompareOptions {
                reference,
                runs,
                from,
                until,
                at,
                quantities: quantity,
                tolerance,
                json,
            })
        }
        Command::Report { dirs, json, out } => report::report(&dirs, json, out.as_deref()),
        Command::Export { run, wav, rate, uff, binary } => {
            export::export(&export::ExportOptions { run, wav, uff, rate, binary })
        }
        Command::Reduce { case, cutoff, refinement, verify, cache } => reduce::reduce(
            &case,
            reduce::ReduceOptions {
                cutoff_hz: cutoff,
                refinement: refinement.map(refinement_level),
                verify_hz: verify,
                cache,
            },
        ),
        Command::Modes { input, count, part, condensed, json, save, contact, allow_rigid } => {
            let opts = modes::ModesOptions { condensed, json, contact, allow_rigid };
            modes::modes(&input, count, part.as_deref(), save.as_deref(), opts)
        }
    }
}

/// The mesh level a `--refinement` names.
fn refinement_level(r: RefinementArg) -> groan::mesh::brake::RefinementLevel {
    match r {
        RefinementArg::Coarse => groan::mesh::brake::RefinementLevel::Coarse,
        RefinementArg::Default => groan::mesh::brake::RefinementLevel::Default,
        RefinementArg::Fine => groan::mesh::brake::RefinementLevel::Fine,
    }
}

/// Loads and builds a case.
pub(crate) fn load_model(path: &Path) -> Result<(case::Case, Model)> {
    let c = case::load(path)?;
    let m = Model::build(&c)?;
    Ok((c, m))
}

/// Creates the folder a file goes into.
pub(crate) fn create_parent(f: &Path) -> Result<()> {
    if let Some(dir) = f.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create the folder {}", dir.display()))?;
    }
    Ok(())
}

/// Writes `bytes` to `path` through a temporary file beside it, so that a reader (or a
/// stop while writing) sees the old file or the new one, never a part.
pub(crate) fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".partial");
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path)
}

/// A time as ISO 8601 in UTC, to the second (`2026-12-25T01:02:03Z`).
pub(crate) fn utc(t: std::time::SystemTime) -> String {
    let secs = t.duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rest) = (secs / 86_400, secs % 86_400);
    // civil from days (H. Hinnant, "chrono-Compatible Low-Level Date Algorithms")
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z", rest / 3600, rest / 60 % 60, rest % 60)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::UNIX_EPOCH;

    #[test]
    fn utc_dates_are_the_calendars() {
        assert_eq!(utc(UNIX_EPOCH), "1970-01-01T00:00:00Z");
        // 2000-02-29 (a leap day of a century year) 12:34:56
        assert_eq!(utc(UNIX_EPOCH + std::time::Duration::from_secs(951_827_696)), "2000-02-29T12:34:56Z");
        assert_eq!(utc(UNIX_EPOCH + std::time::Duration::from_secs(1_798_156_800)), "2026-12-25T00:00:00Z");
    }
}
