//! The assembly in Rerun: each part's outer skin as a `Mesh3D` under `/brake/<part>`
//! with its own colour, and the named node sets as points under `/sets/<part>/<set>`.
//! Positions are metres in the global frame (y up: the caliper at the top).

use crate::mesh::PartMesh;
use crate::model::Model;
use std::collections::HashMap;

/// A part's outer skin ready for a `Mesh3D`: the boundary nodes it uses, their positions,
/// triangles into them and smooth vertex normals.
#[derive(Debug, Clone)]
pub struct Skin {
    /// Part-local node index of each vertex.
    pub nodes: Vec<usize>,
    pub positions: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
    pub normals: Vec<[f32; 3]>,
}

impl Skin {
    /// The skin of a part's mesh, triangulated from its boundary faces.
    pub fn of(mesh: &PartMesh) -> Skin {
        let mut index: HashMap<usize, u32> = HashMap::new();
        let mut nodes = Vec::new();
        let mut triangles = Vec::new();
        let mut vid = |n: usize, nodes: &mut Vec<usize>| {
            *index.entry(n).or_insert_with(|| {
                nodes.push(n);
                (nodes.len() - 1) as u32
            })
        };
        for f in mesh.boundary_faces() {
            let fnodes = mesh.elements[f.element].face_nodes(f.face);
            let v: Vec<u32> = fnodes.iter().map(|&n| vid(n, &mut nodes)).collect();
            for k in 1..v.len() - 1 {
                triangles.push([v[0], v[k], v[k + 1]]);
            }
        }
        let positions = positions_f32(mesh, &nodes);
        let mut normals = vec![nalgebra::Vector3::<f64>::zeros(); nodes.len()];
        for t in &triangles {
            let p: Vec<nalgebra::Vector3<f64>> = t.iter().map(|&i| mesh.nodes[nodes[i as usize]]).collect();
            let n = (p[1] - p[0]).cross(&(p[2] - p[0]));
            for &i in t {
                normals[i as usize] += n;
            }
        }
        let normals = normals
            .into_iter()
            .map(|n| {
                let n = n.try_normalize(1e-30).unwrap_or_else(nalgebra::Vector3::z);
                [n.x as f32, n.y as f32, n.z as f32]
            })
            .collect();
        Skin { nodes, positions, triangles, normals }
    }
}

/// The colour of `t` in [0, 1] on matplotlib's viridis map.
pub fn viridis(t: f32) -> [u8; 3] {
    // a few stops of matplotlib's viridis, linearly interpolated
    const STOPS: [[f32; 3]; 5] =
        [[68.0, 1.0, 84.0], [59.0, 82.0, 139.0], [33.0, 145.0, 140.0], [94.0, 201.0, 98.0], [253.0, 231.0, 37.0]];
    let t = t.clamp(0.0, 1.0) * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f32;
    let c = |k: usize| (STOPS[i][k] + (STOPS[i + 1][k] - STOPS[i][k]) * f) as u8;
    [c(0), c(1), c(2)]
}

/// The coordinates of some of a part's nodes as the f32 triples Rerun takes.
pub fn positions_f32(mesh: &PartMesh, nodes: &[usize]) -> Vec<[f32; 3]> {
    nodes
        .iter()
        .map(|&n| {
            let p = mesh.nodes[n];
            [p.x as f32, p.y as f32, p.z as f32]
        })
        .collect()
}

/// A distinct, readable colour per part.
pub fn part_colour(name: &str, index: usize) -> [u8; 3] {
    match name {
        "disc" => [150, 150, 160],
        "inner_lining" | "outer_lining" => [176, 118, 66],
        "inner_backplate" | "outer_backplate" => [70, 110, 170],
        "piston" => [200, 200, 205],
        "caliper" => [190, 40, 40],
        "anchor" => [90, 90, 90],
        "guide_pin_1" | "guide_pin_2" => [220, 190, 60],
        _ => {
            const PALETTE: [[u8; 3]; 8] = [
                [31, 119, 180],
                [255, 127, 14],
                [44, 160, 44],
                [214, 39, 40],
                [148, 103, 189],
                [140, 86, 75],
                [227, 119, 194],
                [127, 127, 127],
            ];
            PALETTE[index % PALETTE.len()]
        }
    }
}

/// Logs the undeformed assembly and its node sets as static data.
pub fn log_assembly(
    rec: &rerun::RecordingStream,
    model: &Model,
    part: Option<&str>,
) -> Result<(), rerun::RecordingStreamError> {
    rec.log_static("/", &rerun::ViewCoordinates::RIGHT_HAND_Y_UP())?;
    let asm = &model.assembly;
    for (i, (name, mesh)) in asm.names.iter().zip(&asm.parts).enumerate() {
        if part.is_some_and(|p| p != name) {
            continue;
        }
        let skin = Skin::of(mesh);
        let [r, g, b] = part_colour(name, i);
        rec.log_static(
            format!("/brake/{name}"),
            &rerun::Mesh3D::new(skin.positions.clone())
                .with_triangle_indices(skin.triangles.clone())
                .with_vertex_normals(skin.normals.clone())
                .with_albedo_factor(rerun::Rgba32::from_rgb(r, g, b)),
        )?;
        for (k, (set, nodes)) in mesh.node_sets.iter().enumerate() {
            let pts = positions_f32(mesh, nodes);
            let radius = if nodes.len() <= 2 { 0.0015 } else { 0.0006 };
            let [r, g, b] = part_colour("", k + 1);
            rec.log_static(
                format!("/sets/{name}/{set}"),
                &rerun::Points3D::new(pts).with_radii([radius]).with_colors([rerun::Color::from_rgb(r, g, b)]),
            )?;
        }
    }
    // reference points at the same place (B, T, D, S, F on the disc axis; the two ends
    // of a bushing) share one point whose label names them all
    let mut groups: Vec<(crate::mesh::Point, Vec<&str>)> = Vec::new();
    for rp in &model.reference_points {
        match groups.iter_mut().find(|(p, _)| (p - rp.position).norm() < 1e-9) {
            Some((_, names)) => names.push(&rp.name),
            None => groups.push((rp.position, vec![&rp.name])),
        }
    }
    for (p, names) in groups {
        rec.log_static(
            format!("/reference_points/{}", names.join("+")),
            &rerun::Points3D::new([[p.x as f32, p.y as f32, p.z as f32]])
                .with_radii([0.003])
                .with_labels([names.join(", ")])
                .with_colors([rerun::Color::from_rgb(255, 255, 255)]),
        )?;
    }
    Ok(())
}

/// Writes a recording of the undeformed assembly to `path` (application id "groan") with
/// its properties ([`super::send_properties`]) and a layout: the assembly, its node sets
/// and reference points in one 3-D view.
pub fn save_mesh_recording(
    path: &std::path::Path,
    model: &Model,
    part: Option<&str>,
    properties: &[(String, String)],
) -> Result<(), super::OutputError> {
    use rerun::blueprint::{Blueprint, Spatial3DView};
    let view = Spatial3DView::new(format!("{}: the brake corner, its node sets and reference points", model.name))
        .with_origin("/");
    let rec = rerun::RecordingStreamBuilder::new("groan")
        .recording_name(format!("{} mesh", model.name))
        .with_blueprint(Blueprint::new(view).with_auto_views(false))
        .save(path)?;
    rec.set_log_time_enabled(false);
    super::send_properties(&rec, properties)?;
    log_assembly(&rec, model, part)?;
    rec.flush_blocking().map_err(super::OutputError::Flush)?;
    Ok(())
}
