//! Benchmark (not a test): 20 modes of the default assembly, and 20 modes of one part of
//! about 80,000 nodes side by side with CalculiX on the same exported mesh.
//!
//! Run with `cargo bench --bench modes`; results go to BENCHMARKS.md by hand.

use groan::case;
use groan::fem::element::Formulation;
use groan::modal::problem::{model_modes, part_modes};
use groan::model::Model;
use std::time::Instant;

fn main() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let case_path = root.join("cases/creep_groan_downhill.toml");
    let c = case::load(&case_path).expect("default case");
    let m = Model::build(&c).expect("model");
    println!("default assembly: {} nodes", m.assembly.node_count());
    for (label, f) in
        [("C3D8I as CalculiX (bubble dofs kept)", Formulation::Full), ("C3D8I condensed", Formulation::Condensed)]
    {
        let t = Instant::now();
        let modes = model_modes(&m, 20, f).expect("modes");
        println!(
            "  20 modes, {label}: {:.2} s (mode 1 {:.3} Hz, mode 20 {:.1} Hz)",
            t.elapsed().as_secs_f64(),
            modes[0].frequency_hz,
            modes[19].frequency_hz
        );
    }
    // one part of about 80,000 nodes: the disc at refinement 3.1
    let dir = std::env::temp_dir().join("groan-bench-modes");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(&case_path).unwrap().replace("refinement = \"default\"", "refinement = 3.1");
    let big = dir.join("disc80k.toml");
    std::fs::write(&big, text).unwrap();
    let cb = case::load(&big).expect("refined case");
    let mb = Model::build(&cb).expect("refined model");
    let disc = mb.assembly.part_index("disc").unwrap();
    println!(
        "disc at refinement 3.1: {} nodes, {} elements",
        mb.assembly.parts[disc].nodes.len(),
        mb.assembly.parts[disc].elements.len()
    );
    let t = Instant::now();
    let ours = part_modes(&mb, disc, 20, Formulation::Full).expect("disc modes");
    let t_ours = t.elapsed().as_secs_f64();
    println!("  groan, 20 modes (CalculiX's C3D8I form): {t_ours:.1} s");
    // the same solve by phases
    let t = Instant::now();
    let mat = &mb.materials[&mb.part_materials[disc]];
    let trip =
        groan::fem::assembly::part_system("disc", &mb.assembly.parts[disc], mat, None, Formulation::Full).unwrap();
    let t_trip = t.elapsed().as_secs_f64();
    let (k, m2) = trip.build().unwrap();
    let t_sparse = t.elapsed().as_secs_f64() - t_trip;
    let (_, stats) = groan::modal::lowest_modes_with_stats(&k, &m2, 20, groan::modal::problem::SHIFT).unwrap();
    println!(
        "  phases: element matrices and triplets {t_trip:.1} s, sparse K and M {t_sparse:.1} s, factor {:.1} s, Lanczos ({} vectors) {:.1} s",
        stats.factor_s, stats.basis, stats.lanczos_s
    );
    let inp = dir.join("disc80k.inp");
    let exe = root.join("target/release/groan");
    let exe =
        std::env::var("CARGO_TARGET_DIR").map(|d| std::path::PathBuf::from(d).join("release/groan")).unwrap_or(exe);
    let st = std::process::Command::new(&exe)
        .args(["mesh", big.to_str().unwrap(), "--part", "disc", "--inp", inp.to_str().unwrap()])
        .output();
    let ccx_ok = st.is_ok_and(|o| o.status.success()) && std::process::Command::new("ccx").arg("-v").output().is_ok();
    if !ccx_ok {
        println!("  ccx or the groan binary not available: CalculiX comparison skipped");
        return;
    }
    let mut deck = std::fs::read_to_string(&inp).unwrap();
    deck.push_str("*STEP\n*FREQUENCY\n20\n*END STEP\n");
    std::fs::write(&inp, deck).unwrap();
    let t = Instant::now();
    let run = std::process::Command::new("ccx").args(["-i", "disc80k"]).current_dir(&dir).output().expect("ccx runs");
    let t_ccx = t.elapsed().as_secs_f64();
    assert!(run.status.success(), "ccx failed");
    let dat = std::fs::read_to_string(dir.join("disc80k.dat")).unwrap();
    let theirs: Vec<f64> = dat
        .lines()
        .skip_while(|l| !l.contains("E I G E N V A L U E   O U T P U T"))
        .take_while(|l| !l.contains("P A R T I C I P A T I O N"))
        .filter_map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            (f.len() == 5 && f[0].parse::<usize>().is_ok()).then(|| f[3].parse::<f64>().ok()).flatten()
        })
        .collect();
    let worst = ours.iter().zip(&theirs).skip(6).map(|(a, b)| (a.frequency_hz / b - 1.0).abs()).fold(0.0, f64::max);
    println!(
        "  ccx 2.20, 20 modes: {t_ccx:.1} s; groan / ccx = {:.2}; largest frequency difference {:.4}%",
        t_ours / t_ccx,
        100.0 * worst
    );
}
