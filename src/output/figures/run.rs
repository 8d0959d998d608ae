//! Which figures a run's series and a measured record get, by their columns' names: the
//! paper's set (Figs. 13, 14, 15, 17, 19-20, 22, 23 and, for each stage of the caliper
//! acceleration, the phase diagram and spectrum of Figs. 24-26) where the brake's probes
//! are recorded, and for any run (a verification rig) its contact pairs' velocities,
//! forces and friction ratios, its energies and its phase diagrams.

use super::{Axis, Figure, Line, Panel, Plot};
use crate::records::{Channel, Record};
use crate::results::run_analysis::{RunAnalysis, CALIPER_ACCELERATION};
use crate::signal::analysis::{is_acceleration, ChannelAnalysis, Settings};
use crate::signal::spectrum::{stft, Frames, Window};
use crate::signal::stages::{Stage, StageKind};

/// The upper end of the spectra drawn, Hz (the paper's Fig. 23b).
const SPECTRUM_MAX_HZ: f64 = 500.0;

/// The dynamic range of the spectrograms, dB below their largest value.
const SPECTROGRAM_RANGE_DB: f64 = 60.0;

fn time(r: &Record) -> Vec<f64> {
    (0..r.len()).map(|i| r.time(i)).collect()
}

fn line(name: &str, t: &[f64], c: &Channel) -> Line {
    Line { name: name.into(), x: t.to_vec(), y: c.values.clone() }
}

fn panel(caption: Option<String>, y: &str, lines: Vec<Line>, marks: &[f64]) -> Panel {
    Panel { caption, x: Axis::new("time [s]"), y: Axis::new(y), plot: Plot::Lines(lines), marks: marks.to_vec() }
}

/// "disc_inner_lining" as the paper says it: "disc inner lining".
fn words(name: &str) -> String {
    name.replace('_', " ")
}

/// The contact pairs of a series: every prefix of a `<pair> friction ratio` column that
/// also has a clamp force (linings and the five nodes have only the ratio).
fn pairs(r: &Record) -> Vec<String> {
    r.channels
        .iter()
        .filter_map(|c| c.name.strip_suffix(" clamp force"))
        .filter(|p| r.channel(&format!("{p} friction ratio")).is_ok())
        .map(str::to_string)
        .collect()
}

/// The figures of a run: the paper's set where its probes are in the series, and the
/// contact pairs', energies' and phase diagrams' figures of any run.
pub fn run_figures(r: &Record, analysis: Option<&RunAnalysis>) -> Vec<Figure> {
    let t = time(r);
    let stages: Vec<Stage> = analysis.map(|a| a.caliper_x.stages.clone()).unwrap_or_default();
    let marks: Vec<f64> = stages.iter().skip(1).map(|s| s.start_s).collect();
    let pairs = pairs(r);
    let brake = r.channel(CALIPER_ACCELERATION[0]).is_ok();
    let mut figs = Vec::new();
    // Fig. 13: the disc's and linings' tangential velocities, a panel a pair
    let velocity_panels: Vec<Panel> = pairs
        .iter()
        .filter_map(|p| {
            let d = r.channel(&format!("{p} disc tangential velocity")).ok()?;
            let l = r.channel(&format!("{p} lining tangential velocity")).ok()?;
            let lines = vec![line("disc", &t, d), line("lining", &t, l)];
            Some(panel(Some(words(p)), "tangential velocity [m/s]", lines, &marks))
        })
        .collect();
    if !velocity_panels.is_empty() {
        figs.push(Figure {
            name: "fig13_velocities".into(),
            title: "Fig. 13: tangential velocities of the disc and the linings".into(),
            panels: velocity_panels,
        });
    }
    // Fig. 14: the linings' phase diagrams in the tangential direction
    let phase: Vec<Line> = pairs
        .iter()
        .filter_map(|p| {
            let u = r.channel(&format!("{p} lining tangential displacement")).ok()?;
            let v = r.channel(&format!("{p} lining tangential velocity")).ok()?;
            Some(Line { name: words(p), x: u.values.clone(), y: v.values.clone() })
        })
        .collect();
    if !phase.is_empty() {
        figs.push(Figure {
            name: "fig14_phase_diagram".into(),
            title: "Fig. 14: phase diagram of the linings, tangential".into(),
            panels: vec![Panel {
                caption: None,
                x: Axis::new("lining tangential displacement [m]"),
                y: Axis::new("lining tangential velocity [m/s]"),
                plot: Plot::Trajectory(phase),
                marks: Vec::new(),
            }],
        });
    }
    // Fig. 15: energies
    let energies: Vec<Line> = crate::results::series::ENERGY_COLUMNS
        .iter()
        .filter_map(|n| r.channel(n).ok().map(|c| line(n, &t, c)))
        .collect();
    if !energies.is_empty() {
        figs.push(Figure {
            name: "fig15_energies".into(),
            title: "Fig. 15: input energy, its storage and its dissipation".into(),
            panels: vec![panel(None, "energy [J]", energies, &marks)],
        });
    }
    // Fig. 17: the friction coefficients, the single nodes' (a) and the linings' (b)
    let ratio = |c: &&Channel| c.name.ends_with(" friction ratio");
    let nodes: Vec<Line> = r
        .channels
        .iter()
        .filter(ratio)
        .filter(|c| !pairs.iter().any(|p| c.name == format!("{p} friction ratio")))
        .map(|c| line(&words(c.name.trim_end_matches(" friction ratio")), &t, c))
        .collect();
    let linings: Vec<Line> = pairs
        .iter()
        .filter_map(|p| r.channel(&format!("{p} friction ratio")).ok().map(|c| line(&words(p), &t, c)))
        .collect();
    let mut friction = Vec::new();
    if !nodes.is_empty() {
        friction.push(panel(Some("(a) single nodes (microcosmic)".into()), "friction coefficient [1]", nodes, &marks));
    }
    if !linings.is_empty() {
        let caption = if friction.is_empty() { None } else { Some("(b) linings (macroscopic)".into()) };
        friction.push(panel(caption, "friction coefficient [1]", linings, &marks));
    }
    if !friction.is_empty() {
        figs.push(Figure {
            name: "fig17_friction_coefficients".into(),
            title: "Fig. 17: friction coefficients (friction force over normal force)".into(),
            panels: friction,
        });
    }
    // the contact pairs' forces (no figure of the paper: what a rig is checked by)
    let forces: Vec<Line> = r.channels.iter().filter(|c| c.unit == "N").map(|c| line(&words(&c.name), &t, c)).collect();
    if !forces.is_empty() {
        figs.push(Figure {
            name: "contact_forces".into(),
            title: "Contact forces of the pairs".into(),
            panels: vec![panel(None, "force [N]", forces, &marks)],
        });
    }
    // Figs. 19-20 and 22: the five lining nodes' and the bushing centres' displacements
    for (name, title, probes) in [
        ("fig19_20_lining_nodes", "Figs. 19-20: displacements of the inner lining's five nodes", "lining_node_"),
        ("fig22_bushing_centres", "Fig. 22: displacements of the rubber bushing centres", "bushing_centre_"),
    ] {
        let axis_panel = |axis: &str, k: usize| {
            let lines: Vec<Line> = r
                .channels
                .iter()
                .filter(|c| c.name.starts_with(probes) && c.name.ends_with(&format!(" displacement {axis}")))
                .map(|c| line(&words(c.name.trim_end_matches(&format!(" displacement {axis}"))), &t, c))
                .collect();
            let caption = format!("({}) {}", ["a", "b", "c"][k], axis.to_uppercase());
            (!lines.is_empty())
                .then(|| panel(Some(caption), &format!("displacement {} [m]", axis.to_uppercase()), lines, &marks))
        };
        let panels: Vec<Panel> = ["x", "y", "z"].iter().enumerate().filter_map(|(k, a)| axis_panel(a, k)).collect();
        if !panels.is_empty() {
            figs.push(Figure { name: name.into(), title: title.into(), panels });
        }
    }
    if brake {
        // Fig. 23(a): the caliper's accelerations
        let panels: Vec<Panel> = CALIPER_ACCELERATION
            .iter()
            .zip(["X", "Y", "Z"])
            .filter_map(|(n, a)| {
                let c = r.channel(n).ok()?;
                Some(panel(Some(a.into()), &format!("acceleration {a} [m/s^2]"), vec![line("", &t, c)], &marks))
            })
            .collect();
        figs.push(Figure {
            name: "fig23a_caliper_acceleration".into(),
            title: "Fig. 23(a): caliper accelerations (stage bounds in grey)".into(),
            panels,
        });
        if let (Ok(c), Some(a)) = (r.channel(CALIPER_ACCELERATION[0]), analysis) {
            let settings = Settings::for_rate(r.rate);
            figs.extend(channel_figures(
                c,
                &a.caliper_x,
                r.rate,
                r.start,
                &settings,
                ("fig23b_spectrogram", "fig24_26_"),
                "Fig. 23(b)",
            ));
        }
    }
    figs
}

/// The figures of one analysed channel (a run's caliper acceleration, a road test's
/// channel): its STFT spectrogram with the stages' bounds, and each periodic or aperiodic
/// stage's phase diagram and spectrum (the paper's Figs. 24-26). `names` are the
/// spectrogram's file name and what starts the stages' (`stage1_phase_diagram` after it);
/// `figure` starts the spectrogram's title.
pub fn channel_figures(
    c: &Channel,
    a: &ChannelAnalysis,
    rate: f64,
    start: f64,
    settings: &Settings,
    (spectrogram, stage_prefix): (&str, &str),
    figure: &str,
) -> Vec<Figure> {
    let mut figs = Vec::new();
    let top = SPECTRUM_MAX_HZ.min(0.5 * rate);
    if let Ok(s) = stft(&c.values, rate, start, &settings.frames) {
        let db: Vec<f64> = s.amplitude.iter().map(|v| 20.0 * v.max(1e-300).log10()).collect();
        let ny = s.frequencies.len();
        // the loudest cell within the band drawn sets the top of the colour bar
        let hi = (0..s.times.len())
            .flat_map(|i| (0..ny).filter(|&j| s.frequencies[j] <= top).map(move |j| i * ny + j))
            .map(|k| db[k])
            .fold(f64::NEG_INFINITY, f64::max);
        let hi = if hi.is_finite() { (hi / 5.0).ceil() * 5.0 } else { 0.0 };
        figs.push(Figure {
            name: spectrogram.to_string(),
            title: format!("{figure}: STFT of {} (stage bounds in white)", c.name),
            panels: vec![Panel {
                caption: None,
                x: Axis::new("time [s]"),
                y: Axis::with_range("frequency [Hz]", 0.0, top),
                plot: Plot::HeatMap {
                    x: s.times.clone(),
                    y: s.frequencies.clone(),
                    values: db,
                    bar_label: format!("amplitude [dB re 1 {}]", c.unit),
                    bar_range: (hi - SPECTROGRAM_RANGE_DB, hi),
                },
                marks: a.stages.iter().skip(1).map(|s| s.start_s).collect(),
            }],
        });
    }
    let acceleration = is_acceleration(&c.unit);
    let phase = if acceleration {
        crate::signal::phase::from_acceleration(&c.values, rate, settings.phase_high_pass_hz).ok()
    } else {
        None
    };
    for (k, st) in a.stages.iter().enumerate().filter(|(_, s)| s.kind != StageKind::Quiet) {
        let i0 = (((st.start_s - start) * rate).round().max(0.0) as usize).min(c.values.len());
        let i1 = (((st.end_s - start) * rate).round().max(0.0) as usize).min(c.values.len());
        if i1 < i0 + 8 {
            continue;
        }
        let what = format!(
            "stage {} ({:.2}-{:.2} s, {}{})",
            k + 1,
            st.start_s,
            st.end_s,
            st.kind.name(),
            st.fundamental_hz.map_or(String::new(), |f| format!(", {f:.1} Hz"))
        );
        // the phase diagram of 0.1 s in the middle of the stage, as the paper's Figs. 24-26
        let mid = (i0 + i1) / 2;
        let half = ((0.05 * rate) as usize).min((i1 - i0) / 2);
        let (j0, j1) = (mid - half, mid + half);
        let (x, y, xl, yl) = match &phase {
            Some(p) => (
                p.displacement[j0..j1].to_vec(),
                p.velocity[j0..j1].to_vec(),
                if c.unit == "m/s^2" {
                    "displacement [m]".to_string()
                } else {
                    format!("displacement [{} s^2]", c.unit)
                },
                if c.unit == "m/s^2" { "velocity [m/s]".to_string() } else { format!("velocity [{} s]", c.unit) },
            ),
            None => {
                let v = crate::signal::phase::integrate(&c.values[j0..j1], rate);
                let m = crate::signal::mean(&v);
                (
                    v.iter().map(|v| v - m).collect(),
                    c.values[j0..j1].to_vec(),
                    format!("integral [{} s]", c.unit),
                    format!("{} [{}]", c.name, c.unit),
                )
            }
        };
        figs.push(Figure {
            name: format!("{stage_prefix}stage{}_phase_diagram", k + 1),
            title: format!(
                "Figs. 24-26 (b): phase diagram, {what}, {:.3}-{:.3} s",
                start + j0 as f64 / rate,
                start + j1 as f64 / rate
            ),
            panels: vec![Panel {
                caption: None,
                x: Axis::new(xl),
                y: Axis::new(yl),
                plot: Plot::Trajectory(vec![Line { name: String::new(), x, y }]),
                marks: Vec::new(),
            }],
        });
        // the stage's spectrum: one Hann frame over the whole stage
        let frames = Frames { window: Window::Hann, length: i1 - i0, overlap: 0.0 };
        if let Ok(s) = stft(&c.values[i0..i1], rate, st.start_s, &frames) {
            let keep: Vec<usize> = (0..s.frequencies.len()).filter(|&j| s.frequencies[j] <= top).collect();
            figs.push(Figure {
                name: format!("{stage_prefix}stage{}_spectrum", k + 1),
                title: format!("Figs. 24-26 (c): spectrum of {}, {what}", c.name),
                panels: vec![Panel {
                    caption: None,
                    x: Axis::with_range("frequency [Hz]", 0.0, top),
                    y: Axis::new(format!("amplitude [{}]", c.unit)),
                    plot: Plot::Lines(vec![Line {
                        name: String::new(),
                        x: keep.iter().map(|&j| s.frequencies[j]).collect(),
                        y: keep.iter().map(|&j| s.frame(0)[j]).collect(),
                    }]),
                    marks: st.fundamental_hz.into_iter().collect(),
                }],
            });
        }
    }
    figs
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::records::Channel;

    /// A series with the brake's columns (two linings, the five nodes, the bushing
    /// centres, the caliper accelerometer): constants but for the caliper's X, which rings
    /// at 80 Hz from 0.3 s.
    fn brake_series() -> Record {
        let (rate, n) = (2000.0, 1600);
        let mut channels = Vec::new();
        let mut add =
            |name: String, unit: &str, values: Vec<f64>| channels.push(Channel { name, unit: unit.into(), values });
        for l in ["disc_inner_lining", "disc_outer_lining"] {
            for (q, u) in [
                ("disc tangential velocity", "m/s"),
                ("lining tangential velocity", "m/s"),
                ("lining tangential displacement", "m"),
                ("clamp force", "N"),
                ("friction ratio", "1"),
            ] {
                add(format!("{l} {q}"), u, vec![0.1; n]);
            }
        }
        for q in ["external work", "kinetic energy", "strain energy", "friction dissipation"] {
            add(q.into(), "J", (0..n).map(|i| i as f64).collect());
        }
        for k in 1..=5 {
            add(format!("lining_node_{k} friction ratio"), "1", vec![0.3; n]);
            for a in ["x", "y", "z"] {
                add(format!("lining_node_{k} displacement {a}"), "m", vec![1e-6; n]);
            }
        }
        for k in 1..=2 {
            for a in ["x", "y", "z"] {
                add(format!("bushing_centre_{k} displacement {a}"), "m", vec![1e-6; n]);
            }
        }
        let ring = |i: usize| {
            let t = i as f64 / rate;
            if t > 0.3 {
                (2.0 * std::f64::consts::PI * 80.0 * t).sin().powi(3)
            } else {
                1e-4 * (t * 3e3).sin()
            }
        };
        add(CALIPER_ACCELERATION[0].into(), "m/s^2", (0..n).map(ring).collect());
        add(CALIPER_ACCELERATION[1].into(), "m/s^2", vec![0.0; n]);
        add(CALIPER_ACCELERATION[2].into(), "m/s^2", vec![0.0; n]);
        Record { source: "series.csv".into(), start: 0.0, rate, channels }
    }

    #[test]
    fn a_brake_series_gets_the_papers_figures_and_each_stage_its_own() {
        let r = brake_series();
        let a = crate::results::run_analysis::analyze_run(&r).unwrap();
        let figs = run_figures(&r, Some(&a));
        let names: Vec<&str> = figs.iter().map(|f| f.name.as_str()).collect();
        for n in [
            "fig13_velocities",
            "fig14_phase_diagram",
            "fig15_energies",
            "fig17_friction_coefficients",
            "contact_forces",
            "fig19_20_lining_nodes",
            "fig22_bushing_centres",
            "fig23a_caliper_acceleration",
            "fig23b_spectrogram",
        ] {
            assert!(names.contains(&n), "no {n} in {names:?}");
        }
        let stages = &a.caliper_x.stages;
        let loud: Vec<usize> = (0..stages.len()).filter(|&k| stages[k].kind != StageKind::Quiet).collect();
        assert!(!loud.is_empty(), "{stages:?}");
        for k in loud {
            assert!(names.contains(&format!("fig24_26_stage{}_phase_diagram", k + 1).as_str()), "{names:?}");
            assert!(names.contains(&format!("fig24_26_stage{}_spectrum", k + 1).as_str()), "{names:?}");
        }
        // the friction figure: the five nodes (a) above the two linings (b)
        let f = figs.iter().find(|f| f.name == "fig17_friction_coefficients").unwrap();
        let count = |p: &Panel| match &p.plot {
            Plot::Lines(l) => l.len(),
            _ => 0,
        };
        assert_eq!(f.panels.iter().map(count).collect::<Vec<_>>(), [5, 2]);
        // the caliper's panels, X Y Z, and the spectrogram's band
        let f = figs.iter().find(|f| f.name == "fig23a_caliper_acceleration").unwrap();
        assert_eq!(f.panels.len(), 3);
        let f = figs.iter().find(|f| f.name == "fig23b_spectrogram").unwrap();
        assert_eq!(f.panels[0].y.range, Some((0.0, 500.0)));
        // a series without the brake's probes gets none of their figures
        let mut rig = r.clone();
        rig.channels.retain(|c| c.name.starts_with("disc_inner_lining") || c.unit == "J");
        let names: Vec<String> = run_figures(&rig, None).into_iter().map(|f| f.name).collect();
        assert_eq!(
            names,
            [
                "fig13_velocities",
                "fig14_phase_diagram",
                "fig15_energies",
                "fig17_friction_coefficients",
                "contact_forces"
            ]
        );
    }
}
