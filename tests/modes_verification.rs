//! Modal verification: a clamped steel cantilever against Euler-Bernoulli beam theory, and
//! every part of the default brake against CalculiX 2.20 on the same exported mesh.

mod common;

use groan::case;
use groan::fem::element::Formulation;
use groan::modal::problem::part_modes;
use groan::model::Model;
use std::f64::consts::PI;

fn cantilever_case() -> String {
    // 200 x 20 x 10 mm steel beam along x, clamped at x = 0; 40 x 4 x 4 C3D8I
    r#"
[case]
name = "cantilever"
[materials.steel]
density = 7850.0
elastic.isotropic = { youngs_modulus = 210.0e9, poisson_ratio = 0.3 }
[parts.beam]
mesh.box = { origin = [0.0, 0.0, 0.0], size = [0.2, 0.02, 0.01], divisions = [40, 4, 4], element = "C3D8I" }
material = "steel"
[[boundaries]]
name = "clamp"
target = "beam.xmin"
dofs = ["x", "y", "z"]
[solver]
method = "explicit"
end_time = 0.01
damping = { rayleigh_alpha = 0.0, rayleigh_beta = 0.0 }
[output]
history_rate = 1000.0
mesh_rate = 10.0
"#
    .to_string()
}

#[test]
fn cantilever_matches_euler_bernoulli_within_one_percent() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cantilever.toml");
    std::fs::write(&path, cantilever_case()).unwrap();
    let c = case::load(&path).unwrap();
    let m = Model::build(&c).unwrap();
    let modes = part_modes(&m, 0, 8, Formulation::Full).unwrap();
    let mesh = &m.assembly.parts[0];
    // classify each mode by the tip's dominant transverse direction
    let tip: Vec<usize> = mesh.nodes_where(|p| (p.x - 0.2).abs() < 1e-9);
    let dir_of = |shape: &[f64]| {
        let (mut y, mut z, mut x) = (0.0, 0.0, 0.0);
        for &n in &tip {
            x += shape[3 * n].powi(2);
            y += shape[3 * n + 1].powi(2);
            z += shape[3 * n + 2].powi(2);
        }
        if z > 5.0 * y && z > 5.0 * x {
            'z'
        } else if y > 5.0 * z && y > 5.0 * x {
            'y'
        } else {
            '?'
        }
    };
    let (e, rho, l, b, h): (f64, f64, f64, f64, f64) = (210.0e9, 7850.0, 0.2, 0.02, 0.01);
    let area = b * h;
    let f = |beta_l: f64, i: f64| beta_l * beta_l / (2.0 * PI) * (e * i / (rho * area * l.powi(4))).sqrt();
    let thin_i = b * h.powi(3) / 12.0; // bending in z (10 mm direction)
    let stiff_i = h * b.powi(3) / 12.0; // bending in y
    let z_modes: Vec<f64> = modes.iter().filter(|r| dir_of(&r.nodal_shape) == 'z').map(|r| r.frequency_hz).collect();
    let y_modes: Vec<f64> = modes.iter().filter(|r| dir_of(&r.nodal_shape) == 'y').map(|r| r.frequency_hz).collect();
    let checks = [
        ("first bending, thin plane", z_modes[0], f(1.875_104_07, thin_i)),
        ("second bending, thin plane", z_modes[1], f(4.694_091_13, thin_i)),
        ("first bending, stiff plane", y_modes[0], f(1.875_104_07, stiff_i)),
    ];
    for (what, got, want) in checks {
        let err = got / want - 1.0;
        eprintln!("{what}: {got:.2} Hz vs Euler-Bernoulli {want:.2} Hz ({:+.3}%)", 100.0 * err);
        assert!(err.abs() < 0.01, "{what}: {got} Hz vs {want} Hz");
    }
}

#[test]
fn each_part_matches_calculix_within_half_a_percent() {
    if !common::have_ccx() {
        eprintln!("SKIPPED: ccx (CalculiX) is not installed; `apt-get install -y calculix-ccx` runs this test");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let case_path = common::case("creep_groan_downhill.toml");
    let c = case::load(&case_path).unwrap();
    let m = Model::build(&c).unwrap();
    let mut worst: f64 = 0.0;
    for part in groan::mesh::brake::PART_NAMES {
        let inp = dir.path().join(format!("{part}.inp"));
        let o = common::groan(
            dir.path(),
            &["mesh", case_path.to_str().unwrap(), "--part", part, "--inp", inp.to_str().unwrap()],
        );
        assert!(o.status.success(), "{}", common::stderr(&o));
        let mut text = std::fs::read_to_string(&inp).unwrap();
        text.push_str("*STEP\n*FREQUENCY\n16\n*END STEP\n");
        std::fs::write(&inp, text).unwrap();
        let run = std::process::Command::new("ccx").arg("-i").arg(part).current_dir(dir.path()).output().unwrap();
        assert!(run.status.success(), "ccx failed on {part}");
        let theirs = common::ccx_frequencies(&std::fs::read_to_string(dir.path().join(format!("{part}.dat"))).unwrap());
        assert_eq!(theirs.len(), 16, "{part}: ccx printed {} modes", theirs.len());
        let pi = m.assembly.part_index(part).unwrap();
        let ours = part_modes(&m, pi, 16, Formulation::Full).unwrap();
        assert!(ours[..6].iter().all(|r| r.frequency_hz == 0.0), "{part}: six rigid modes expected");
        for k in 6..16 {
            let err = ours[k].frequency_hz / theirs[k] - 1.0;
            worst = worst.max(err.abs());
            assert!(
                err.abs() < 0.005,
                "{part} mode {}: {:.3} Hz vs ccx {:.3} Hz ({:+.3}%)",
                k + 1,
                ours[k].frequency_hz,
                theirs[k],
                100.0 * err
            );
        }
        eprintln!("{part}: first elastic {:.1} Hz (ccx {:.1} Hz)", ours[6].frequency_hz, theirs[6]);
    }
    eprintln!("largest difference to ccx over the first 10 elastic modes of every part: {:.4}%", 100.0 * worst);
}
