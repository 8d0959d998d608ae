//! Mode shapes in Rerun, in a run's conventions: each part's skin under `/brake/<part>`
//! (topology static, the part colours of the mesh and run recordings), and each mode
//! oscillating through one period, one mode after another, on the `mode` sequence
//! timeline (16 steps per mode), coloured by displacement magnitude (viridis); the
//! frequency and dominant part of the current mode under `/modes/`; the recording's
//! properties ([`super::send_properties`]) and a layout (the shapes beside the mode list
//! and the frequency).

use super::rerun_mesh::{part_colour, viridis, Skin};
use super::OutputError;
use crate::mesh::Assembly;
use crate::modal::problem::ModeReport;

/// Steps per mode on the `mode` timeline.
pub const STEPS_PER_MODE: i64 = 16;

/// Writes a recording of the modes of `asm` (whose global nodes the shapes span).
pub fn save_modes_recording(
    path: &std::path::Path,
    title: &str,
    asm: &Assembly,
    modes: &[ModeReport],
    properties: &[(String, String)],
) -> Result<(), OutputError> {
    use rerun::blueprint::{Blueprint, Horizontal, Spatial3DView, TextLogView, TimePanel, TimeSeriesView, Vertical};
    let layout = Horizontal::new([
        Spatial3DView::new(format!("{title}: mode shapes (scrub the mode timeline)")).with_origin("/brake").into(),
        Vertical::new([
            TextLogView::new("modes").with_origin("/modes/current").into(),
            TimeSeriesView::new("frequency (Hz)").with_origin("/modes/frequency_hz").into(),
        ])
        .into(),
    ])
    .with_column_shares([3.0, 1.0]);
    let rec = rerun::RecordingStreamBuilder::new("groan")
        .recording_name(format!("{title} modes"))
        .with_blueprint(
            Blueprint::new(layout).with_auto_views(false).with_time_panel(TimePanel::new().with_timeline("mode")),
        )
        .save(path)?;
    rec.set_log_time_enabled(false);
    super::send_properties(&rec, properties)?;
    rec.log_static("/brake", &rerun::ViewCoordinates::RIGHT_HAND_Y_UP())?;
    let skins: Vec<Skin> = asm.parts.iter().map(Skin::of).collect();
    let (lo, hi) = asm.parts.iter().map(|p| p.bounding_box()).fold(
        (crate::mesh::Point::repeat(f64::INFINITY), crate::mesh::Point::repeat(f64::NEG_INFINITY)),
        |(a, b), (c, d)| (a.inf(&c), b.sup(&d)),
    );
    let size = (hi - lo).norm();
    for (i, (name, skin)) in asm.names.iter().zip(&skins).enumerate() {
        let [r, g, b] = part_colour(name, i);
        rec.log_static(
            format!("/brake/{name}"),
            &rerun::Mesh3D::new(skin.positions.clone())
                .with_triangle_indices(skin.triangles.clone())
                .with_vertex_normals(skin.normals.clone())
                .with_albedo_factor(rerun::Rgba32::from_rgb(r, g, b)),
        )?;
    }
    for (k, mode) in modes.iter().enumerate() {
        let s = &mode.nodal_shape;
        let max = s.chunks(3).map(|c| (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()).fold(0.0, f64::max);
        let amp = if max > 0.0 { 0.05 * size / max } else { 0.0 };
        for step in 0..STEPS_PER_MODE {
            rec.set_time_sequence("mode", k as i64 * STEPS_PER_MODE + step);
            if step == 0 {
                rec.log("/modes/frequency_hz", &rerun::Scalars::single(mode.frequency_hz))?;
                rec.log(
                    "/modes/current",
                    &rerun::TextLog::new(format!(
                        "mode {}: {:.2} Hz, largest kinetic energy in {}",
                        mode.index, mode.frequency_hz, mode.dominant
                    )),
                )?;
            }
            let phase = (2.0 * std::f64::consts::PI * step as f64 / STEPS_PER_MODE as f64).sin();
            for (pi, skin) in skins.iter().enumerate() {
                let off = asm.node_offsets[pi];
                let mut pos = Vec::with_capacity(skin.nodes.len());
                let mut col = Vec::with_capacity(skin.nodes.len());
                for (v, &n) in skin.nodes.iter().enumerate() {
                    let g = 3 * (off + n);
                    let u = [s[g], s[g + 1], s[g + 2]];
                    let mag = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
                    let p = skin.positions[v];
                    pos.push([
                        p[0] + (amp * phase * u[0]) as f32,
                        p[1] + (amp * phase * u[1]) as f32,
                        p[2] + (amp * phase * u[2]) as f32,
                    ]);
                    let [r, gg, b] = viridis(if max > 0.0 { (mag / max) as f32 } else { 0.0 });
                    col.push(rerun::Color::from_rgb(r, gg, b));
                }
                rec.log(
                    format!("/brake/{}", asm.names[pi]),
                    &rerun::Mesh3D::update_fields().with_vertex_positions(pos).with_vertex_colors(col),
                )?;
            }
        }
    }
    rec.flush_blocking().map_err(OutputError::Flush)?;
    Ok(())
}
