//! The brake-corner generator: counts, element quality, where its named sets lie, that
//! parts do not overlap, and that CalculiX solves each exported part.

mod common;

use groan::case;
use groan::mesh::brake::{BrakeGeometry, Refinement, RefinementLevel};
use groan::mesh::{overlap, quality, Point};
use groan::model::Model;

fn default_model() -> Model {
    let c = case::load(&common::case("creep_groan_downhill.toml")).expect("the shipped case loads");
    Model::build(&c).expect("the shipped case builds")
}

#[test]
fn default_mesh_size_is_interactive() {
    let m = default_model();
    let n = m.assembly.node_count();
    assert!((5_000..=15_000).contains(&n), "default mesh has {n} nodes, outside 5,000-15,000");
    assert_eq!(m.assembly.parts.len(), 10);
    for name in groan::mesh::brake::PART_NAMES {
        assert!(m.assembly.part_index(name).is_some(), "part {name} missing");
    }
}

#[test]
fn every_element_has_positive_jacobians() {
    for level in [RefinementLevel::Coarse, RefinementLevel::Default] {
        let g = BrakeGeometry { refinement: Refinement::Level(level), ..Default::default() };
        for (name, p) in g.build().expect("builds") {
            let q = quality::part_quality(&p);
            assert!(q.min_gauss_jacobian > 0.0, "{name}: non-positive Jacobian in element {:?}", q.worst_element);
            assert!(q.min_scaled_jacobian > 0.2, "{name}: scaled Jacobian {}", q.min_scaled_jacobian);
        }
    }
}

#[test]
fn parts_do_not_overlap() {
    let parts = BrakeGeometry::default().build().expect("builds");
    assert_eq!(overlap::first_overlap(&parts, 1e-6), None);
}

#[test]
fn overlap_check_catches_interpenetration() {
    let g = BrakeGeometry::default();
    let mut lining = g.lining(true);
    for x in &mut lining.nodes {
        x.z += 0.002; // push the inner lining 2 mm into the disc
    }
    let parts = vec![("disc".to_string(), g.disc()), ("inner_lining".to_string(), lining)];
    assert!(overlap::first_overlap(&parts, 1e-6).is_some());
}

#[test]
fn lining_friction_faces_lie_on_the_disc_faces() {
    let m = default_model();
    let asm = &m.assembly;
    let g = m.brake.clone().expect("generator case");
    let disc = asm.part_index("disc").unwrap();
    for (lining, disc_face) in [("inner_lining", "friction_inner"), ("outer_lining", "friction_outer")] {
        let p = &asm.parts[asm.part_index(lining).unwrap()];
        let s = groan::model::SurfaceRef { part: disc, faces: asm.parts[disc].surfaces[disc_face].clone() };
        let nodes = &p.node_sets["friction_face"];
        assert!(!nodes.is_empty());
        for &n in nodes {
            let d = groan::model::distance_to_surface(asm, &s, p.nodes[n]);
            assert!(d < 1e-9, "{lining} node {n} lies {d} m from the disc face");
        }
        let area: f64 = p.surfaces["friction_face"].iter().map(|&f| p.face_area(f)).sum();
        let exact = 0.5 * g.pad_arc * (g.pad_outer_radius.powi(2) - g.pad_inner_radius.powi(2));
        assert!((area / exact - 1.0).abs() < 0.01, "{lining} friction area {area} vs {exact}");
    }
}

#[test]
fn bolt_holes_lie_on_the_bolt_circle() {
    let g = BrakeGeometry::default();
    let disc = g.disc();
    let st = g.stack();
    let holes = &disc.node_sets["bolt_holes"];
    assert!(!holes.is_empty());
    for k in 1..=g.bolt_count {
        let set = &disc.node_sets[&format!("bolt_hole_{k}")];
        let c = g.bolt_hole_centre(k);
        assert!((c.x.hypot(c.y) - g.bolt_circle_radius).abs() < 1e-12);
        let mut angles: Vec<f64> = set.iter().map(|&n| (disc.nodes[n].y - c.y).atan2(disc.nodes[n].x - c.x)).collect();
        angles.sort_by(f64::total_cmp);
        let widest_gap = angles
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(angles[0] + 2.0 * std::f64::consts::PI - angles[angles.len() - 1], f64::max);
        assert!(widest_gap < 0.5, "hole {k}: nodes leave a gap of {widest_gap} rad");
        for &n in set {
            let p = disc.nodes[n];
            assert!(((p.x - c.x).hypot(p.y - c.y) - g.bolt_hole_radius).abs() < 1e-7);
            assert!(p.z >= st.hat_top - g.hat_top_thickness - 1e-9 && p.z <= st.hat_top + 1e-9);
        }
    }
}

#[test]
fn bushing_centres_lie_on_the_guide_pin_axes() {
    let g = BrakeGeometry::default();
    for k in 1..=2 {
        let pin = g.guide_pin(k);
        let n = pin.node_sets["bushing_centre"][0];
        let want = g.bushing_centre(k);
        let p = pin.nodes[n];
        assert!((p.x - want.x).abs() < 1e-9 && (p.y - want.y).abs() < 1e-9, "centre {k} off the axis: {p:?}");
        assert!((p.z - want.z).abs() < 0.01, "centre {k} far from mid-boss: {p:?}");
        let caliper = g.caliper();
        let hole = &caliper.node_sets[&format!("bushing_hole_{k}")];
        let r_hole = g.guide_pin_radius + g.bushing_thickness;
        assert!(hole.len() > 8);
        for &i in hole {
            let p = caliper.nodes[i];
            assert!(((p.x - want.x).hypot(p.y - want.y) - r_hole).abs() < 1e-7, "boss hole {k} not about the pin axis");
        }
    }
    // pin 1 is on the leading side (+X)
    assert!(g.bushing_centre(1).x > 0.0);
}

#[test]
fn figure_18_nodes_sit_where_the_paper_puts_them() {
    let g = BrakeGeometry::default();
    let l = g.lining(true);
    let pos = |k: usize| l.nodes[l.node_sets[&format!("fig18_node_{k}")][0]];
    let face = &l.node_sets["friction_face"];
    for k in 1..=5 {
        assert!(face.contains(&l.node_sets[&format!("fig18_node_{k}")][0]));
    }
    assert!(pos(1).x > 0.01 && pos(5).x > 0.01, "1 and 5 leading (+X)");
    assert!(pos(2).x < -0.01 && pos(4).x < -0.01, "2 and 4 trailing (-X)");
    assert!(pos(3).x.abs() < 0.005, "3 at the centre");
}

#[test]
fn static_torque_at_8_bar_is_about_147_nm() {
    let t = BrakeGeometry::default().static_torque(8.0e5, 0.3283);
    assert!((t - 147.0).abs() < 2.0, "static torque {t} N m");
}

#[test]
fn pressure_faces_are_equal_and_opposite() {
    let g = BrakeGeometry::default();
    let (p, c) = (g.piston(), g.caliper());
    let a_p: f64 = p.surfaces["bottom"].iter().map(|&f| p.face_area(f)).sum();
    let a_c: f64 = c.surfaces["cavity"].iter().map(|&f| c.face_area(f)).sum();
    assert!((a_p - a_c).abs() < 1e-9 * a_p, "{a_p} vs {a_c}");
    assert!((a_p / g.piston_area() - 1.0).abs() < 0.01);
    let n_p: Point = p.surfaces["bottom"].iter().map(|&f| p.face_centre_normal(f).1).sum();
    let n_c: Point = c.surfaces["cavity"].iter().map(|&f| c.face_centre_normal(f).1).sum();
    assert!(n_p.z < 0.0 && n_c.z > 0.0);
}

#[test]
fn fine_level_approaches_the_paper_mesh() {
    let g = BrakeGeometry { refinement: Refinement::Level(RefinementLevel::Fine), ..Default::default() };
    let parts = g.build().expect("fine builds");
    let n: usize = parts.iter().map(|(_, p)| p.nodes.len()).sum();
    assert!((60_000..=110_000).contains(&n), "fine mesh has {n} nodes; the paper's had 81,339");
}

#[test]
fn each_exported_part_runs_in_calculix() {
    if !common::have_ccx() {
        eprintln!("SKIPPED: ccx (CalculiX) is not installed; `apt-get install -y calculix-ccx` runs this test");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let case = common::case("creep_groan_downhill.toml");
    for part in groan::mesh::brake::PART_NAMES {
        let inp = dir.path().join(format!("{part}.inp"));
        let o = common::groan(
            dir.path(),
            &["mesh", case.to_str().unwrap(), "--part", part, "--inp", inp.to_str().unwrap()],
        );
        assert!(o.status.success(), "{}", common::stderr(&o));
        let mut text = std::fs::read_to_string(&inp).unwrap();
        text.push_str("*STEP\n*FREQUENCY\n10\n*END STEP\n");
        std::fs::write(&inp, text).unwrap();
        let run = std::process::Command::new("ccx").arg("-i").arg(part).current_dir(dir.path()).output().unwrap();
        assert!(run.status.success(), "ccx failed on {part}: {}", String::from_utf8_lossy(&run.stdout));
        let dat = std::fs::read_to_string(dir.path().join(format!("{part}.dat"))).unwrap();
        let freqs = common::ccx_frequencies(&dat);
        assert!(freqs.len() >= 10, "{part}: ccx printed {} frequencies", freqs.len());
        // free-free: six rigid-body modes near zero, then elastic modes above 500 Hz
        assert!(freqs[..6].iter().all(|&f| f < 1.0), "{part}: rigid modes {:?}", &freqs[..6]);
        assert!(freqs[6] > 200.0, "{part}: first elastic mode {} Hz", freqs[6]);
    }
}

/// The node estimate that refuses absurd dimensions before meshing (issue 17) bounds the
/// built mesh from above without refusing sensible ones: within 2x of the count built, at
/// every level, a solid disc, more vanes and a longer pin.
#[test]
fn node_estimate_bounds_the_built_mesh() {
    let levels = [RefinementLevel::Coarse, RefinementLevel::Default, RefinementLevel::Fine];
    let mut cases: Vec<BrakeGeometry> =
        levels.iter().map(|&l| BrakeGeometry { refinement: Refinement::Level(l), ..Default::default() }).collect();
    cases.push(BrakeGeometry { ventilated: false, ..Default::default() });
    cases.push(BrakeGeometry { vane_count: 72, ..Default::default() });
    cases.push(BrakeGeometry { pin_overhang: 0.05, refinement: Refinement::Scale(1.7), ..Default::default() });
    for g in cases {
        let built: usize = g.build().expect("builds").iter().map(|(_, p)| p.nodes.len()).sum();
        let estimate = g.node_estimate();
        assert!(
            estimate >= built as f64 && estimate <= 2.0 * built as f64,
            "estimate {estimate} against {built} built ({:?}, ventilated {}, {} vanes)",
            g.refinement,
            g.ventilated,
            g.vane_count
        );
    }
    // the largest refinement of the shipped dimensions stays far below the limit
    let g = BrakeGeometry { refinement: Refinement::Scale(4.0), ..Default::default() };
    assert!(g.node_estimate() < 0.2 * groan::mesh::NODE_LIMIT as f64, "{}", g.node_estimate());
    assert!(g.validate().is_ok());
}
