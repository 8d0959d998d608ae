//! A run in Rerun, logged by a thread of its own from the frames the solver sends
//! ([`crate::results::frames`]) on the `sim_time` timeline (the logger sets its own time:
//! Rerun's time cursor is per thread). Entity paths start with the run's prefix: none for
//! one run, `/<case>` for each of two runs compared in one recording.
//!
//! - `brake/<part>`: each part's skin (topology logged once), positions and colours per
//!   mesh frame: each part's rigid motion drawn as it is and its elastic displacement
//!   (what the rigid motion that fits the part best leaves; for the disc, after its spin
//!   frame's turn) magnified by the case's `deformation_scale` and coloured by its size
//!   (viridis, 0 to the frame's largest, logged at `brake/elastic_max` in um).
//! - `contact/<lining>/state`: the friction-face nodes as points in the disc's plane (mm),
//!   y up, coloured by stick / slip / separated (an annotation context, and a labelled
//!   point of each at `contact/<lining>/legend`) at every sample;
//!   `contact/<lining>/pressure` the same nodes below, coloured by contact
//!   pressure (0 to the frame's largest, logged at `.../pressure_max` in MPa).
//! - `plots/<figure>`: every column of series.csv, grouped by the paper's figures
//!   (velocities, energies, friction, lining nodes, bushing centres, caliper
//!   acceleration, forces, subsystems), a series each (an instance of the entity's
//!   scalars, [`plot_entities`]), named `name [unit]`: a few entities, not one a column,
//!   which a viewer would slow under.
//! - `spectrogram/caliper_accel_x`, `phase/lining`, `stages/A`, `stages/B`: see
//!   [`super::rerun_run_signals`].
//! - `events`: text entries (first slip, stages).
//! - the recording's properties: the case file's text, the tool's version, the solver
//!   settings (for two runs, each under its prefix's name).

use super::rerun_mesh::{part_colour, viridis, Skin};
use super::rerun_run_signals::{RunSignals, SignalColumns};
use super::OutputError;
use crate::results::frames::Frame;

/// The timeline of a run, s.
pub const TIMELINE: &str = super::SIM_TIME;
/// The series is sent to the recording in columns of this many rows (a chunk a column a
/// batch: small batches cost a schema each), to a live viewer also of what arrived in
/// `BATCH_WALL` seconds of wall time if fewer (long ones would hold it back).
const BATCH: usize = 1024;
const BATCH_WALL: f64 = 2.0;

/// Where a recording goes.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    Save(std::path::PathBuf),
    /// A viewer started from PATH.
    Spawn,
    /// A running viewer at this gRPC URL.
    Connect(String),
}

/// A contact pair drawn as a map.
pub struct ContactMap {
    /// The entity name (`inner_lining`).
    pub entity: String,
    /// The pair's index among the model's contacts.
    pub pair: usize,
    /// The nodes' places in the map, mm.
    pub points: Vec<[f32; 2]>,
}

/// What the logger draws, known before the first frame.
pub struct RunLayout {
    pub title: String,
    /// The entity prefix: "" for one run, `/<case>` for each of two compared.
    pub prefix: String,
    /// Whether a viewer watches live (a file is written in larger batches).
    pub live: bool,
    /// The series' output rate, Hz, and the run's end, s.
    pub rate: f64,
    pub end_time: f64,
    /// The series' columns (name, unit), time first.
    pub columns: Vec<(String, String)>,
    /// Each part's name, skin and the global index of its first node.
    pub parts: Vec<(String, Skin, usize)>,
    pub contacts: Vec<ContactMap>,
    /// Recording properties: name and text.
    pub properties: Vec<(String, String)>,
}

/// What the logger wrote.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Logged {
    pub series_rows: usize,
    pub contact_frames: usize,
    pub mesh_frames: usize,
    pub events: usize,
    /// Whether the stage excerpts were logged.
    pub stages: bool,
}

/// Opens a recording stream to `target` for runs under these (prefix, label)s; with
/// `recording_id`, as that recording (a resumed run's continuation gives the id of the
/// run it continues, so that `rerun rrd merge` of the two files is one recording).
pub fn open(
    target: &Target,
    title: &str,
    runs: &[(String, String)],
    recording_id: Option<&str>,
) -> Result<rerun::RecordingStream, OutputError> {
    // a slow solver sends a few rows every tick of the batcher's default 200 ms: chunks of
    // a few rows whose schemas were half the file; a file takes seconds-long batches, a
    // viewer one a second
    let tick = if matches!(target, Target::Save(_)) { 10.0 } else { 1.0 };
    let batching = rerun::log::ChunkBatcherConfig {
        flush_tick: std::time::Duration::from_secs_f64(tick),
        flush_num_bytes: 8 << 20,
        ..rerun::log::ChunkBatcherConfig::DEFAULT
    };
    let mut b = rerun::RecordingStreamBuilder::new("groan")
        .recording_name(title)
        .with_blueprint(blueprint(runs))
        .batcher_config(batching);
    if let Some(id) = recording_id {
        // an explicit id leaves the recording's name and start time unsent unless asked
        // (the viewer then lists the run as "<unknown>")
        b = b.recording_id(id).send_properties(true);
    }
    let rec = match target {
        Target::Save(path) => b.save(path)?,
        Target::Spawn => b.spawn()?,
        Target::Connect(url) => b.connect_grpc_opts(url.clone())?,
    };
    rec.set_log_time_enabled(false);
    Ok(rec)
}

/// The plot groups, in the order of the paper's figures.
pub const PLOT_GROUPS: [&str; 8] =
    ["velocities", "caliper", "friction", "energies", "lining_nodes", "bushing_centres", "forces", "subsystems"];

/// The default layout. For one run, a tab "run": the assembly beside the two linings'
/// contact maps on top, the plots (a tab a figure) beside the growing spectrogram and the
/// lining's phase diagram, the events at the bottom; and a tab "stages A and B": each
/// stage's note, phase diagram, caliper acceleration and spectrum side by side. For two
/// runs, the same columns for each side by side, and their four stages.
pub fn blueprint(runs: &[(String, String)]) -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{
        BarChartView, Blueprint, ContainerLike, Horizontal, Spatial2DView, Spatial3DView, Tabs, TextDocumentView,
        TextLogView, TimePanel, TimeSeriesView, Vertical,
    };
    let maps = |pre: &str, label: &str| -> Vec<ContainerLike> {
        ["inner_lining", "outer_lining"]
            .iter()
            .map(|l| {
                Spatial2DView::new(format!("{label}{l}: stick / slip / separated, and pressure below (mm)"))
                    .with_origin(format!("{pre}/contact/{l}"))
                    .with_contents(["$origin/state", "$origin/pressure", "$origin/legend"])
                    .into()
            })
            .collect()
    };
    let plots = |pre: &str, label: &str| -> ContainerLike {
        let tabs: Vec<ContainerLike> = PLOT_GROUPS
            .iter()
            .map(|g| TimeSeriesView::new(format!("{label}{g}")).with_origin(format!("{pre}/plots/{g}")).into())
            .collect();
        Tabs::new(tabs).into()
    };
    let signals = |pre: &str, label: &str| -> Vec<ContainerLike> {
        vec![
            Spatial2DView::new(format!(
                "{label}caliper acceleration x spectrogram (0-600 Hz up, the run across; -60 to +30 dB re 1 m/s^2)"
            ))
            .with_origin(format!("{pre}/spectrogram/caliper_accel_x"))
            .into(),
            Spatial2DView::new(format!("{label}inner lining phase diagram, last 50 ms (um, mm/s)"))
                .with_origin(format!("{pre}/phase/lining"))
                .into(),
        ]
    };
    let stage = |pre: &str, label: &str, s: &str| -> ContainerLike {
        let p = format!("{pre}/stages/{s}");
        Vertical::new([
            TextDocumentView::new(format!("{label}stage {s}")).with_origin(format!("{p}/about")).into(),
            Spatial2DView::new(format!("{label}stage {s}: caliper x phase diagram (um, mm/s)"))
                .with_origin(format!("{p}/phase"))
                .into(),
            TimeSeriesView::new(format!("{label}stage {s}: caliper acceleration x (m/s^2)"))
                .with_origin(format!("{p}/caliper_accel_x"))
                .into(),
            BarChartView::new(format!("{label}stage {s}: mean spectrum (Hz, m/s^2)"))
                .with_origin(format!("{p}/spectrum"))
                .into(),
        ])
        .with_row_shares([1.2, 3.0, 2.0, 2.0])
        .into()
    };
    let stages: Vec<ContainerLike> = runs
        .iter()
        .flat_map(|(pre, label)| {
            let l = if runs.len() > 1 { format!("{label}: ") } else { String::new() };
            [stage(pre, &l, "A"), stage(pre, &l, "B")]
        })
        .collect();
    let stages_tab = Horizontal::new(stages).with_name(if runs.len() > 1 {
        "stages A and B (stage_time aligns them)"
    } else {
        "stages A and B (the stage_time timeline aligns them)"
    });
    let events = TextLogView::new("events").with_origin("/");
    let run_tab: ContainerLike = match runs {
        [(pre, _)] => Vertical::new([
            Horizontal::new([
                Spatial3DView::new("brake corner (elastic deformation magnified)")
                    .with_origin(format!("{pre}/brake"))
                    .into(),
                Vertical::new(maps(pre, "")).into(),
            ])
            .into(),
            Horizontal::new([plots(pre, ""), Vertical::new(signals(pre, "")).into()])
                .with_column_shares([3.0, 2.0])
                .into(),
            events.into(),
        ])
        .with_row_shares([3.0, 3.0, 1.0])
        .with_name("run")
        .into(),
        _ => {
            let columns: Vec<ContainerLike> = runs
                .iter()
                .map(|(pre, label)| {
                    let l = format!("{label}: ");
                    Vertical::new([
                        Spatial3DView::new(format!("{l}brake corner (elastic deformation magnified)"))
                            .with_origin(format!("{pre}/brake"))
                            .into(),
                        Horizontal::new(maps(pre, &l)).into(),
                        plots(pre, &l),
                        Horizontal::new(signals(pre, &l)).into(),
                    ])
                    .with_row_shares([3.0, 2.0, 3.0, 2.0])
                    .into()
                })
                .collect();
            Vertical::new([Horizontal::new(columns).into(), events.into()])
                .with_row_shares([8.0, 1.0])
                .with_name("side by side")
                .into()
        }
    };
    Blueprint::new(Tabs::new([run_tab, stages_tab.into()]))
        .with_auto_views(false)
        .with_time_panel(TimePanel::new().with_timeline(TIMELINE))
}

/// The paper's figure a series column belongs to.
pub fn plot_group(name: &str) -> &'static str {
    let has = |s: &str| name.contains(s);
    if has("tangential velocity") {
        "velocities"
    } else if has("energy") || has("work") || has("dissipation") {
        "energies"
    } else if has("friction ratio") {
        "friction"
    } else if name.starts_with("lining_node_") {
        "lining_nodes"
    } else if name.starts_with("bushing_centre_") {
        "bushing_centres"
    } else if name.starts_with("accelerometer") {
        "caliper"
    } else if has(" angle") || has(" speed") {
        "subsystems"
    } else {
        "forces"
    }
}

/// Starts the logger thread: it logs what is known at once, then every frame until the
/// senders are dropped, and flushes the recording before it returns.
pub fn spawn_logger(
    rec: rerun::RecordingStream,
    layout: RunLayout,
    frames: crossbeam_channel::Receiver<Frame>,
) -> std::thread::JoinHandle<Result<Logged, OutputError>> {
    std::thread::spawn(move || {
        let out = log_all(&rec, &layout, &frames);
        let flushed = rec.flush_blocking().map_err(OutputError::Flush);
        drop(rec);
        let logged = out?;
        flushed?;
        Ok(logged)
    })
}

/// Logs what does not change; the plot entities with their member columns.
fn log_static(rec: &rerun::RecordingStream, layout: &RunLayout) -> Result<Vec<(String, Vec<usize>)>, OutputError> {
    let pre = layout.prefix.as_str();
    let named: Vec<(String, String)> = layout
        .properties
        .iter()
        .map(|(n, t)| {
            (if pre.is_empty() { n.clone() } else { format!("{}_{n}", pre.trim_start_matches('/')) }, t.clone())
        })
        .collect();
    super::send_properties(rec, &named)?;
    rec.log_static(format!("{pre}/brake"), &rerun::ViewCoordinates::RIGHT_HAND_Y_UP())?;
    rec.set_duration_secs(TIMELINE, 0.0);
    for (i, (name, skin, _)) in layout.parts.iter().enumerate() {
        // the albedo multiplies the vertex colours: white, so that the colour scale reads
        // true; the part's own colour is the undeformed skin's vertex colour at t = 0
        let [r, g, b] = part_colour(name, i);
        rec.log_static(
            format!("{pre}/brake/{name}"),
            &rerun::Mesh3D::update_fields()
                .with_triangle_indices(skin.triangles.clone())
                .with_vertex_normals(skin.normals.clone())
                .with_albedo_factor(rerun::Rgba32::from_rgb(255, 255, 255)),
        )?;
        // the undeformed skin at the start (positions are never static: they would hide
        // every frame's)
        rec.log(
            format!("{pre}/brake/{name}"),
            &rerun::Mesh3D::update_fields()
                .with_vertex_positions(skin.positions.clone())
                .with_vertex_colors(vec![rerun::Color::from_rgb(r, g, b); skin.positions.len()]),
        )?;
    }
    rec.log_static(
        format!("{pre}/contact"),
        &rerun::AnnotationContext::new([
            (0, "separated", rerun::Rgba32::from_rgb(150, 150, 150)),
            (1, "stick", rerun::Rgba32::from_rgb(40, 160, 70)),
            (2, "slip", rerun::Rgba32::from_rgb(220, 60, 40)),
        ]),
    )?;
    for c in &layout.contacts {
        // a 2-D view's y runs down: the map is drawn with the disc plane's y up
        let pts: Vec<[f32; 2]> = c.points.iter().map(|p| [p[0], -p[1]]).collect();
        let fold = |f: fn(&[f32; 2]) -> f32| {
            pts.iter().map(f).fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)))
        };
        let ((left, right), (top, bottom)) = (fold(|p| p[0]), fold(|p| p[1]));
        let shift = 1.2 * (bottom - top) + 5.0;
        rec.log_static(
            format!("{pre}/contact/{}/state", c.entity),
            &rerun::Points2D::new(pts.clone()).with_radii([2.5]),
        )?;
        rec.log_static(
            format!("{pre}/contact/{}/pressure", c.entity),
            &rerun::Points2D::new(pts.iter().map(|p| [p[0], p[1] + shift])).with_radii([2.5]),
        )?;
        // the legend: one point of each state, labelled, beside the map and clear of it
        // (a label is centred on its point and about half the map's width long in the
        // lining views' size), its rows a third of the map's height apart so that the
        // labels do not overlap
        let (gap, row) = (0.6 * (right - left) + 10.0, (bottom - top) / 3.0 + 2.0);
        rec.log_static(
            format!("{pre}/contact/{}/legend", c.entity),
            &rerun::Points2D::new((0..3).map(|k| [right + gap, top + row * k as f32]))
                .with_radii([2.5])
                .with_class_ids([0u16, 1, 2])
                .with_labels(["separated", "stick", "slip"]),
        )?;
    }
    let names: Vec<&str> = layout.columns.iter().map(|(n, _)| n.as_str()).collect();
    let groups = plot_entities(&names);
    let mut paths = Vec::with_capacity(groups.len());
    for (group, members) in groups {
        let path = format!("{pre}/plots/{group}");
        let lines = members.iter().map(|&k| format!("{} [{}]", layout.columns[k].0, layout.columns[k].1));
        rec.log_static(path.as_str(), &rerun::SeriesLines::new().with_names(lines))?;
        paths.push((path, members));
    }
    Ok(paths)
}

/// The plots' entities of a run's series columns (`columns` as series.csv's, time first):
/// each figure's group ([`plot_group`]) that has columns, in [`PLOT_GROUPS`]' order, with
/// its columns' indices in `columns`, in their order: the entity `plots/<group>` holds
/// them as one series each, its instance k being the k-th of them.
pub fn plot_entities(columns: &[&str]) -> Vec<(&'static str, Vec<usize>)> {
    PLOT_GROUPS
        .iter()
        .map(|&g| (g, (1..columns.len()).filter(|&k| plot_group(columns[k]) == g).collect::<Vec<_>>()))
        .filter(|(_, m)| !m.is_empty())
        .collect()
}

/// Sends the rows kept to each plot entity, a scalar a member column a row.
fn flush_rows(
    rec: &rerun::RecordingStream,
    paths: &[(String, Vec<usize>)],
    rows: &mut Vec<Vec<f64>>,
) -> Result<(), OutputError> {
    if rows.is_empty() {
        return Ok(());
    }
    let times: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    for (path, members) in paths {
        let values = rows.iter().flat_map(|r| members.iter().map(|&k| r[k]));
        rec.send_columns(
            path.as_str(),
            [rerun::TimeColumn::new_duration_secs(TIMELINE, times.iter().copied())],
            rerun::Scalars::new(values).columns(std::iter::repeat_n(members.len(), rows.len()))?,
        )?;
    }
    rows.clear();
    Ok(())
}

fn log_all(
    rec: &rerun::RecordingStream,
    layout: &RunLayout,
    frames: &crossbeam_channel::Receiver<Frame>,
) -> Result<Logged, OutputError> {
    let paths = log_static(rec, layout)?;
    let pre = layout.prefix.as_str();
    let mut signals = RunSignals::new(pre, layout.rate, layout.end_time, SignalColumns::find(&layout.columns));
    let mut last = 0.0;
    let mut logged = Logged::default();
    let mut rows: Vec<Vec<f64>> = Vec::with_capacity(BATCH);
    let mut batch_started = std::time::Instant::now();
    for frame in frames {
        let t = frame.time().max(0.0);
        match frame {
            Frame::Series(row) => {
                signals.push(rec, &row)?;
                last = row[0];
                rows.push(row);
                logged.series_rows += 1;
                if rows.len() == BATCH || (layout.live && batch_started.elapsed().as_secs_f64() > BATCH_WALL) {
                    flush_rows(rec, &paths, &mut rows)?;
                    batch_started = std::time::Instant::now();
                }
            }
            Frame::Contact { states, pressures, .. } => {
                rec.set_duration_secs(TIMELINE, t);
                for c in &layout.contacts {
                    let (Some(st), Some(pr)) = (states.get(c.pair), pressures.get(c.pair)) else { continue };
                    rec.log(
                        format!("{pre}/contact/{}/state", c.entity),
                        &rerun::Points2D::update_fields().with_class_ids(st.iter().map(|&s| s as u16)),
                    )?;
                    let top = pr.iter().cloned().fold(0.0f32, f32::max);
                    let colours = pr.iter().map(|&p| {
                        let [r, g, b] =
                            if p > 0.0 { viridis(if top > 0.0 { p / top } else { 0.0 }) } else { [150, 150, 150] };
                        rerun::Color::from_rgb(r, g, b)
                    });
                    rec.log(
                        format!("{pre}/contact/{}/pressure", c.entity),
                        &rerun::Points2D::update_fields().with_colors(colours),
                    )?;
                    rec.log(
                        format!("{pre}/contact/{}/pressure_max", c.entity),
                        &rerun::Scalars::single(top as f64 * 1e-6),
                    )?;
                }
                logged.contact_frames += 1;
            }
            Frame::Mesh { positions, elastic, .. } => {
                rec.set_duration_secs(TIMELINE, t);
                let top = elastic.iter().cloned().fold(0.0f32, f32::max);
                for (name, skin, first) in &layout.parts {
                    let pos: Vec<[f32; 3]> = skin.nodes.iter().map(|&n| positions[first + n]).collect();
                    let col: Vec<rerun::Color> = skin
                        .nodes
                        .iter()
                        .map(|&n| {
                            let [r, g, b] = viridis(if top > 0.0 { elastic[first + n] / top } else { 0.0 });
                            rerun::Color::from_rgb(r, g, b)
                        })
                        .collect();
                    rec.log(
                        format!("{pre}/brake/{name}"),
                        &rerun::Mesh3D::update_fields().with_vertex_positions(pos).with_vertex_colors(col),
                    )?;
                }
                rec.log(format!("{pre}/brake/elastic_max"), &rerun::Scalars::single(top as f64 * 1e6))?;
                logged.mesh_frames += 1;
            }
            Frame::Event { text, .. } => {
                flush_rows(rec, &paths, &mut rows)?;
                rec.set_duration_secs(TIMELINE, t);
                rec.log(format!("{pre}/events"), &rerun::TextLog::new(text))?;
                logged.events += 1;
            }
            // the ParaView fields are the records thread's
            Frame::Fields { .. } => {}
            Frame::Stages { a, b } => {
                flush_rows(rec, &paths, &mut rows)?;
                signals.log_spectrogram(rec, last)?;
                signals.log_stages(rec, a.as_ref(), b.as_ref())?;
                logged.stages = true;
            }
        }
    }
    flush_rows(rec, &paths, &mut rows)?;
    signals.log_spectrogram(rec, last)?;
    Ok(logged)
}
