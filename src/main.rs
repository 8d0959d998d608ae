//! The `groan` command line: the edge where errors become messages and exit codes.

mod analyze_command;
mod compare_command;
mod report_command;
mod run_command;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use groan::case;
use groan::mesh::{inp, quality, ElementKind};
use groan::model::{Model, PointRef, Target};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Prints a line to stdout; a closed pipe (`groan check | head`) ends the program quietly.
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        if writeln!(std::io::stdout(), $($t)*).is_err() {
            std::process::exit(0);
        }
    }};
}

const DEFAULT_CASE: &str = "cases/creep_groan_downhill.toml";

#[derive(Parser)]
#[command(
    name = "groan",
    version,
    about = "Brake creep groan: transient FE simulation of a disc brake corner, streamed to Rerun"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum MethodArg {
    /// Central differences with lumped mass (Abaqus/Explicit's).
    Explicit,
    /// HHT-alpha with exact contact.
    Implicit,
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
        #[arg(long, value_name = "S")]
        end_time: Option<f64>,
        /// Output folder (default out/<case name>/).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Simulated time between checkpoints, s (one is also written at the end and at a
        /// stop) [default: 0.05; a resumed run keeps its own]
        #[arg(long, value_name = "S")]
        checkpoint_interval: Option<f64>,
        /// Continue the run in DIR from its checkpoint (the case is the checkpoint's).
        #[arg(long, value_name = "DIR", conflicts_with = "out")]
        resume: Option<PathBuf>,
        /// The integrator instead of the case's solver.method (implicit needs the case's
        /// solver.time_step; for explicit it is a cap on the stable step).
        #[arg(long, value_enum, conflicts_with = "resume")]
        method: Option<MethodArg>,
        /// The time step instead of the case's solver.time_step, s.
        #[arg(long, value_name = "S", conflicts_with = "resume")]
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
        #[arg(long, value_name = "HZ")]
        mesh_rate: Option<f64>,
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
    },
    /// A run's series against a reference run's over their common span: each quantity's
    /// largest difference before breakaway and over the span, values at chosen times, and
    /// both runs' first slip, stick-slip cycles and caliper frequency after it.
    Compare {
        /// The reference run's output folder (or its series.csv).
        reference: PathBuf,
        /// The run checked against it.
        run: PathBuf,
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
    /// stages A and B, the benchmark's fundamental, caliper axes, friction maxima.
    Report {
        /// Run output folders (each with summary.json and series.csv).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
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
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = run(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Check { case } => check(&case),
        Command::Mesh { case, part, inp, save, json } => {
            mesh(&case, part.as_deref(), inp.as_deref(), save.as_deref(), json)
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
        } => {
            let recording = match (spawn, connect, save, no_recording) {
                (true, _, _, _) => run_command::Recording::Spawn,
                (_, Some(url), _, _) => run_command::Recording::Connect(url),
                (_, _, Some(p), _) => run_command::Recording::Save(p),
                (_, _, _, true) => run_command::Recording::None,
                _ => run_command::Recording::Default,
            };
            let method = method.map(|m| match m {
                MethodArg::Explicit => case::Method::Explicit,
                MethodArg::Implicit => case::Method::Implicit,
            });
            run_command::run(run_command::RunOptions {
                case,
                end_time,
                out,
                checkpoint_interval,
                resume,
                method,
                time_step,
                refinement: refinement.map(|r| match r {
                    RefinementArg::Coarse => groan::mesh::brake::RefinementLevel::Coarse,
                    RefinementArg::Default => groan::mesh::brake::RefinementLevel::Default,
                    RefinementArg::Fine => groan::mesh::brake::RefinementLevel::Fine,
                }),
                recording,
                compare,
                mesh_rate,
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
        } => analyze_command::analyze(analyze_command::AnalyzeOptions {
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
        }),
        Command::Compare { reference, run, from, until, at, quantity, tolerance, json } => {
            compare_command::compare_runs(&compare_command::CompareOptions {
                reference,
                run,
                from,
                until,
                at,
                quantities: quantity,
                tolerance,
                json,
            })
        }
        Command::Report { dirs } => report_command::report(&dirs),
        Command::Modes { input, count, part, condensed, json, save, contact, allow_rigid } => {
            let opts = ModesOptions { condensed, json, contact, allow_rigid };
            modes(&input, count, part.as_deref(), save.as_deref(), opts)
        }
    }
}

fn load_model(path: &Path) -> Result<(case::Case, Model)> {
    let c = case::load(path)?;
    let m = Model::build(&c)?;
    Ok((c, m))
}

fn check(path: &Path) -> Result<()> {
    let (c, m) = load_model(path)?;
    let asm = &m.assembly;
    out!("case {} ({}): valid", c.case.name, path.display());
    if !c.case.description.is_empty() {
        out!("  {}", c.case.description);
    }
    out!("\nparts ({}, {} nodes, {} elements):", asm.parts.len(), asm.node_count(), asm.element_count());
    out!("  {:<18} {:>7} {:>8} {:<12} {:>9}", "part", "nodes", "elements", "material", "mass [kg]");
    for (i, name) in asm.names.iter().enumerate() {
        let p = &asm.parts[i];
        out!(
            "  {:<18} {:>7} {:>8} {:<12} {:>9.3}",
            name,
            p.nodes.len(),
            p.elements.len(),
            m.part_materials[i],
            m.part_mass(i)
        );
    }
    let sets: usize = asm.parts.iter().map(|p| p.node_sets.len()).sum();
    let surfs: usize = asm.parts.iter().map(|p| p.surfaces.len()).sum();
    out!("\nnamed node sets: {sets}; surfaces: {surfs}");
    if !m.reference_points.is_empty() {
        out!("\nreference points:");
        for r in &m.reference_points {
            let free: Vec<&str> =
                ["x", "y", "z", "rx", "ry", "rz"].iter().zip(r.free).filter(|(_, f)| *f).map(|(n, _)| *n).collect();
            out!(
                "  {:<22} at ({:.4}, {:.4}, {:.4}) m, free [{}], mass {} kg, inertia {:?} kg m^2",
                r.name,
                r.position.x,
                r.position.y,
                r.position.z,
                free.join(", "),
                r.mass,
                r.inertia
            );
        }
    }
    let pt = |p: &PointRef| match *p {
        PointRef::Node(n) => format!("node {}", n + 1),
        PointRef::Reference(r) => m.reference_points[r].name.clone(),
    };
    out!("\nconnections:");
    for t in &m.ties {
        out!(
            "  tie       {:<28} {} slave nodes -> {} master faces of {}",
            t.name,
            t.slave_nodes.len(),
            t.master.faces.len(),
            asm.names[t.master.part]
        );
    }
    for k in &m.couplings {
        out!(
            "  coupling  {:<28} {} nodes -> {} ({:?})",
            k.name,
            k.nodes.len(),
            m.reference_points[k.reference_point].name,
            k.kind
        );
    }
    for s in &m.springs {
        out!("  spring    {:<28} {} - {}, k = {:?} N/m", s.name, pt(&s.between[0]), pt(&s.between[1]), s.stiffness);
    }
    for s in &m.spring_dampers {
        out!(
            "  spring-damper {:<24} {} - {}, {:?}: k = {}, c = {}",
            s.name,
            pt(&s.between[0]),
            pt(&s.between[1]),
            s.dof,
            s.stiffness,
            s.damping
        );
    }
    for b in &m.bushings {
        out!(
            "  bushing   {:<28} {} - {}, k = {:?} N/m, kr = {:?} N m/rad, c = {:?} N s/m",
            b.name,
            pt(&b.between[0]),
            pt(&b.between[1]),
            b.translational_stiffness,
            b.rotational_stiffness,
            b.translational_damping
        );
    }
    for b in &m.boundaries {
        let what = match &b.target {
            Target::Nodes(n) => format!("{} nodes", n.len()),
            Target::Reference(r) => m.reference_points[*r].name.clone(),
        };
        out!("  boundary  {:<28} {what} fixed in {:?}", b.name, b.dofs);
    }
    out!("\ncontact pairs:");
    for k in &m.contacts {
        let master = match &k.master {
            groan::model::ContactMaster::Surface(s) => format!("{} faces of {}", s.faces.len(), asm.names[s.part]),
            groan::model::ContactMaster::RigidPlane { .. } => "rigid plane".to_string(),
        };
        out!(
            "  {:<28} {} slave faces of {} on {master}, {:?}, friction {:?}",
            k.name,
            k.slave.faces.len(),
            asm.names[k.slave.part],
            k.enforcement,
            k.friction
        );
    }
    out!("\nloads and motions:");
    for p in &m.pressures {
        let area: f64 = p.surface.faces.iter().map(|&f| asm.parts[p.surface.part].face_area(f)).sum();
        out!(
            "  pressure  {:<28} {:.3e} Pa on {:.4e} m^2 of {} ({:.1} N at full amplitude)",
            p.name,
            p.magnitude,
            area,
            asm.names[p.surface.part],
            p.magnitude * area
        );
    }
    for mo in &m.motions {
        out!(
            "  velocity  {:<28} {:?} = {} x amplitude (ends at {})",
            mo.name,
            mo.dof,
            mo.velocity,
            mo.amplitude.value.last().copied().unwrap_or(0.0)
        );
    }
    if let Some(g) = &m.brake {
        let p = m.pressures.iter().map(|p| p.magnitude).fold(0.0, f64::max);
        let mu = m
            .contacts
            .iter()
            .filter_map(|k| k.friction.as_ref())
            .map(|f| groan::contact::friction::FrictionLaw::from(f).static_mu())
            .fold(0.0, f64::max);
        out!(
            "\nbrake: r_eff = {:.4} m, piston area = {:.4e} m^2; static torque 2 mu_s p A r_eff = {:.1} N m (mu_s = {mu}, p = {:.2} bar)",
            g.effective_radius(),
            g.piston_area(),
            g.static_torque(p, mu),
            p / 1e5
        );
    }
    let s = &m.solver;
    out!(
        "\nsolver: {:?}, end time {} s, time step {:?}, Rayleigh alpha {} beta {}; output {} Hz history, {} Hz mesh frames",
        s.method, s.end_time, s.time_step, s.damping.rayleigh_alpha, s.damping.rayleigh_beta, m.output.history_rate, m.output.mesh_rate
    );
    // the discretised model and every pre-run check the integrators would make
    let started = std::time::Instant::now();
    let disc = groan::discrete::Discretised::build(&m, None)
        .with_context(|| format!("{}: the discretised model fails its pre-run checks", path.display()))?;
    out!(
        "\ndiscretised: {} reduced dofs ({} free, {} driven), {} loads, {} spin frames; pre-run checks passed in {:.1} s (every free dof carries mass; every surface pair's slave lies over its master and faces it)",
        disc.dofs(),
        disc.free.len(),
        disc.driven.len(),
        disc.loads.len(),
        disc.kinematics.frames.len(),
        started.elapsed().as_secs_f64()
    );
    for pair in &disc.contacts {
        out!("  contact {:<28} {} slave nodes", pair.name(), pair.slave_nodes().len());
    }
    Ok(())
}

#[derive(serde::Serialize)]
struct PartJson {
    nodes: usize,
    elements: BTreeMap<String, usize>,
    min_scaled_jacobian: f64,
    max_aspect_ratio: f64,
}

#[derive(serde::Serialize)]
struct MeshJson {
    parts: BTreeMap<String, PartJson>,
    sets: BTreeMap<String, usize>,
    total_nodes: usize,
    total_elements: usize,
}

fn create_parent(f: &Path) -> Result<()> {
    if let Some(dir) = f.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create the folder {}", dir.display()))?;
    }
    Ok(())
}

fn mesh(path: &Path, part: Option<&str>, inp_out: Option<&Path>, save: Option<&Path>, json: bool) -> Result<()> {
    let (c, m) = load_model(path)?;
    for f in inp_out.iter().chain(save.iter()) {
        create_parent(f)?;
    }
    let asm = &m.assembly;
    if let Some(p) = part {
        if asm.part_index(p).is_none() {
            anyhow::bail!("{}: no part '{p}' (parts: {})", path.display(), asm.names.join(", "));
        }
    }
    let chosen: Vec<usize> = (0..asm.parts.len()).filter(|&i| part.is_none_or(|p| asm.names[i] == p)).collect();
    let mut out = MeshJson { parts: BTreeMap::new(), sets: BTreeMap::new(), total_nodes: 0, total_elements: 0 };
    for &i in &chosen {
        let p = &asm.parts[i];
        let q = quality::part_quality(p);
        let mut elements: BTreeMap<String, usize> =
            [ElementKind::C3D8I, ElementKind::C3D6].iter().map(|k| (k.name().to_string(), 0)).collect();
        for (k, n) in p.element_counts() {
            *elements.entry(k.name().to_string()).or_insert(0) += n;
        }
        out.parts.insert(
            asm.names[i].clone(),
            PartJson {
                nodes: p.nodes.len(),
                elements,
                min_scaled_jacobian: q.min_scaled_jacobian,
                max_aspect_ratio: q.max_aspect_ratio,
            },
        );
        for (s, nodes) in &p.node_sets {
            out.sets.insert(format!("{}.{s}", asm.names[i]), nodes.len());
        }
        out.total_nodes += p.nodes.len();
        out.total_elements += p.elements.len();
    }
    if let Some(f) = inp_out {
        let sub =
            groan::mesh::Assembly::new(chosen.iter().map(|&i| (asm.names[i].clone(), asm.parts[i].clone())).collect());
        let sections = m.sections();
        let sub_sections: Vec<_> = chosen.iter().map(|&i| sections[i]).collect();
        let mut w = std::io::BufWriter::new(
            std::fs::File::create(f).with_context(|| format!("cannot create {}", f.display()))?,
        );
        inp::write_assembly(&mut w, &format!("groan case {}", c.case.name), &sub, &sub_sections)
            .with_context(|| format!("writing {}", f.display()))?;
        use std::io::Write;
        w.flush()?;
    }
    if let Some(f) = save {
        let mut props = vec![("version".to_string(), groan::output::version())];
        if let Some(src) = &c.source {
            props.push(("case".into(), src.text.clone()));
        }
        props.push(("case_file".into(), path.display().to_string()));
        props.push(("mesh".into(), format!("{} nodes; part: {}", m.assembly.node_count(), part.unwrap_or("all"))));
        groan::output::rerun_mesh::save_mesh_recording(f, &m, part, &props)
            .with_context(|| format!("writing {}", f.display()))?;
    }
    if json {
        out!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        out!("{:<18} {:>7} {:>7} {:>6} {:>10} {:>10}", "part", "nodes", "C3D8I", "C3D6", "min s.jac", "max aspect");
        for (name, p) in &out.parts {
            let hex: usize = p.elements.iter().filter(|(k, _)| k.starts_with("C3D8")).map(|(_, v)| v).sum();
            out!(
                "{:<18} {:>7} {:>7} {:>6} {:>10.3} {:>10.2}",
                name,
                p.nodes,
                hex,
                p.elements["C3D6"],
                p.min_scaled_jacobian,
                p.max_aspect_ratio
            );
        }
        out!("total: {} nodes, {} elements, {} named sets", out.total_nodes, out.total_elements, out.sets.len());
        if let Some(f) = inp_out {
            out!("wrote {} (append a *STEP to solve it in CalculiX)", f.display());
        }
        if let Some(f) = save {
            out!("wrote {}: open it with `rerun {}` (pip install rerun-sdk==0.36.3)", f.display(), f.display());
        }
    }
    Ok(())
}

#[derive(serde::Serialize)]
struct ModeJson {
    index: usize,
    frequency_hz: f64,
    dominant: String,
}

struct ModesOptions {
    condensed: bool,
    json: bool,
    contact: ContactArg,
    allow_rigid: bool,
}

fn modes(
    input: &Path,
    count: Option<usize>,
    part: Option<&str>,
    save: Option<&Path>,
    opts: ModesOptions,
) -> Result<()> {
    let ModesOptions { condensed, json, contact, allow_rigid } = opts;
    use groan::fem::element::Formulation;
    use groan::modal::problem;
    let formulation = if condensed { Formulation::Condensed } else { Formulation::Full };
    let is_inp = input.extension().is_some_and(|e| e.eq_ignore_ascii_case("inp"));
    let started = std::time::Instant::now();
    // whether the model holds itself: then a rigid-body mode means a part lacks a constraint
    let mut fixed_model;
    let (label, reports, asm) = if is_inp {
        if part.is_some() {
            anyhow::bail!("--part applies to case files; an .inp model is solved whole");
        }
        let m = inp::read_model(input)?;
        for w in m.warnings.iter().filter(|w| !["HEADING", "STEP", "END STEP"].contains(&w.keyword.as_str())) {
            eprintln!(
                "warning: {}:{}: *{} skipped (it does not change the frequencies)",
                input.display(),
                w.line,
                w.keyword
            );
        }
        let n = count.or(m.frequency_count).unwrap_or(10);
        fixed_model = !m.fixed.is_empty();
        let r = problem::inp_modes(&m, n, formulation).with_context(|| format!("{}", input.display()))?;
        let mesh = m.mesh.part(None, input)?;
        (input.display().to_string(), r, groan::mesh::Assembly::new(vec![("model".to_string(), mesh)]))
    } else {
        let (_, m) = load_model(input)?;
        let n = count.unwrap_or(10);
        fixed_model = !m.boundaries.is_empty()
            || m.reference_points.iter().any(|r| r.free.iter().any(|f| !f))
            || !m.motions.is_empty();
        match part {
            Some(p) => {
                let pi = m.assembly.part_index(p).ok_or_else(|| {
                    anyhow::anyhow!("{}: no part '{p}' (parts: {})", input.display(), m.assembly.names.join(", "))
                })?;
                let r = problem::part_modes(&m, pi, n, formulation)?;
                let (lo, hi) =
                    (m.assembly.node_offsets[pi], m.assembly.node_offsets[pi] + m.assembly.parts[pi].nodes.len());
                fixed_model = m
                    .boundaries
                    .iter()
                    .any(|b| matches!(&b.target, Target::Nodes(ns) if ns.iter().any(|&x| x >= lo && x < hi)));
                let one = groan::mesh::Assembly::new(vec![(p.to_string(), m.assembly.parts[pi].clone())]);
                (format!("part {p} of {}", m.name), r, one)
            }
            None => {
                use groan::fem::system::ContactState;
                let (state, what) = match contact {
                    ContactArg::Stuck => (ContactState::Stuck, "contact closed and stuck"),
                    ContactArg::Open => (ContactState::Open, "contact open"),
                };
                // open contact lets the pads float by design
                fixed_model &= matches!(contact, ContactArg::Stuck);
                let r = problem::model_modes_with(&m, n, formulation, state)?;
                (format!("{} ({what})", m.name), r, m.assembly.clone())
            }
        }
    };
    if fixed_model && !allow_rigid {
        if let Some(r) = reports.iter().find(|r| r.frequency_hz == 0.0) {
            anyhow::bail!(
                "{}: mode {} is a rigid-body mode of {}, though the model fixes other dofs: that part lacks a constraint (a tie, coupling or boundary); pass --allow-rigid to list such modes anyway",
                input.display(),
                r.index,
                r.dominant
            );
        }
    }
    if let Some(f) = save {
        create_parent(f)?;
        let mut props = vec![("version".to_string(), groan::output::version())];
        if let Ok(text) = std::fs::read_to_string(input) {
            props.push((if is_inp { "inp" } else { "case" }.to_string(), text));
        }
        props.push(("case_file".into(), input.display().to_string()));
        props.push((
            "modes".into(),
            format!("{} modes of {label}, {:?} C3D8I", reports.len(), formulation).to_lowercase(),
        ));
        groan::output::rerun_modes::save_modes_recording(f, &label, &asm, &reports, &props)
            .with_context(|| format!("writing {}", f.display()))?;
    }
    if json {
        let v: Vec<ModeJson> = reports
            .iter()
            .map(|r| ModeJson { index: r.index, frequency_hz: r.frequency_hz, dominant: r.dominant.clone() })
            .collect();
        out!("{}", serde_json::to_string_pretty(&serde_json::json!({ "modes": v }))?);
    } else {
        out!("modes of {label} ({:.2} s):", started.elapsed().as_secs_f64());
        out!("{:>5} {:>14}  {}", "mode", "frequency [Hz]", "dominant");
        for r in &reports {
            out!("{:>5} {:>14.3}  {}", r.index, r.frequency_hz, r.dominant);
        }
        out!("(modes below {} Hz are rigid-body modes, listed as 0 Hz)", groan::modal::RIGID_THRESHOLD_HZ);
        if let Some(f) = save {
            out!("wrote {}: open it with `rerun {}` (pip install rerun-sdk==0.36.3)", f.display(), f.display());
        }
    }
    Ok(())
}
