//! The run's series on a rig with known answers: the block on the turning ring
//! (cases/verification/friction_oscillator_on_disc.toml) is a "lining" on a "disc".

mod common;

use groan::dynamics::explicit::Explicit;
use groan::results::series::SeriesRecorder;

#[test]
fn the_series_reads_the_ring_speed_the_held_block_and_the_torque() {
    let c = groan::case::load(&common::root().join("cases/verification/friction_oscillator_on_disc.toml")).unwrap();
    let m = groan::model::Model::build(&c).unwrap();
    let mut ex = Explicit::new(&m, m.solver.time_step).unwrap();
    let mut rec = SeriesRecorder::new(&m, &ex.disc, ex.state.dt);
    let names: Vec<String> = rec.columns().iter().map(|c| c.header()).collect();
    let mut rows = Vec::new();
    while ex.state.time < 0.15 {
        ex.step().unwrap();
        for r in rec.record(&ex.disc, &ex.state) {
            rows.push(r);
        }
    }
    check_ring_series(&names, &rows);
}

#[test]
fn the_implicit_path_fills_the_same_series_on_the_turning_ring() {
    // HHT-alpha with exact contact, the ring in its spin frame
    let c = groan::case::load(&common::root().join("cases/verification/friction_oscillator_on_disc.toml")).unwrap();
    let m = groan::model::Model::build(&c).unwrap();
    let mut im = groan::dynamics::implicit::Implicit::new(&m, 1e-4, -1.0 / 3.0).unwrap();
    let mut rec = SeriesRecorder::new(&m, &im.disc, im.state.dt);
    let names: Vec<String> = rec.columns().iter().map(|c| c.header()).collect();
    let mut rows = Vec::new();
    while im.state.time < 0.15 - 1e-9 {
        im.step().unwrap();
        for r in rec.record(&im.disc, &im.state) {
            rows.push(r);
        }
    }
    check_ring_series(&names, &rows);
}

/// The ring's speed, the clamp force, and while held the block moving with the ring and
/// the torque being the friction at 80 mm.
fn check_ring_series(names: &[String], rows: &[Vec<f64>]) {
    let col = |n: &str| names.iter().position(|h| h.starts_with(n)).unwrap_or_else(|| panic!("no {n} in {names:?}"));
    let (disc, lining, stick, torque, clamp, ratio) = (
        col("block_on_belt disc tangential velocity"),
        col("block_on_belt lining tangential velocity"),
        col("block_on_belt sticking fraction"),
        col("block_on_belt brake torque"),
        col("block_on_belt clamp force"),
        col("block_on_belt friction ratio"),
    );
    // 2 kHz over 0.15 s
    assert!((299..=302).contains(&rows.len()), "{} rows", rows.len());
    // the ring turns at -0.625 rad/s; the block's mean radius is 80 mm
    let last = rows.last().unwrap();
    assert!((last[disc] + 0.05).abs() < 0.0005, "disc speed {}", last[disc]);
    assert!((last[clamp] - 1.0).abs() < 0.01, "clamp force {}", last[clamp]);
    // while the block is held it moves with the ring, and the torque is the friction
    // (ratio times 1 N) at 80 mm, opposing the ring's turn on the ring
    let held: Vec<&Vec<f64>> = rows.iter().filter(|r| r[0] > 0.05 && r[stick] > 0.999).collect();
    assert!(held.len() > 20, "{} held samples", held.len());
    for r in held {
        assert!((r[lining] - r[disc]).abs() < 0.01 * r[disc].abs(), "held: {} vs {}", r[lining], r[disc]);
        let expected = -0.08 * r[ratio] * r[clamp];
        assert!((r[torque] - expected).abs() < 0.03 * expected.abs(), "torque {} vs {expected}", r[torque]);
    }
}

#[test]
fn a_spring_damper_torque_is_what_accelerates_the_rotor() {
    // torsional_chain.toml: D driven, the shaft (D - A) turns the rotor A (0.01 kg m^2)
    let c = groan::case::load(&common::root().join("cases/verification/torsional_chain.toml")).unwrap();
    let m = groan::model::Model::build(&c).unwrap();
    let mut ex = Explicit::new(&m, m.solver.time_step).unwrap();
    let mut rec = SeriesRecorder::new(&m, &ex.disc, ex.state.dt);
    let names: Vec<String> = rec.columns().iter().map(|c| c.header()).collect();
    let torque = names.iter().position(|h| h == "shaft torque [N m]").expect("shaft torque column");
    let speed = names.iter().position(|h| h == "A speed [rad/s]").expect("A speed column");
    let mut rows = Vec::new();
    while ex.state.time < 0.2 {
        ex.step().unwrap();
        for r in rec.record(&ex.disc, &ex.state) {
            rows.push(r);
        }
    }
    let mut worst: f64 = 0.0;
    let peak = rows.iter().map(|r| r[torque].abs()).fold(0.0, f64::max);
    for w in rows.windows(3).skip(10) {
        let alpha = (w[2][speed] - w[0][speed]) / (w[2][0] - w[0][0]);
        worst = worst.max((0.01 * alpha - w[1][torque]).abs() / peak);
    }
    assert!(peak > 0.01, "the shaft carries torque: {peak}");
    assert!(worst < 0.02, "J alpha and the shaft torque differ by {:.2}% of the peak", 100.0 * worst);
}

#[test]
fn the_five_lining_nodes_carry_their_mobilised_friction_within_the_static_coefficient() {
    // the paper's case on the coarse mesh, the first 2 ms of the pressure ramp (HHT-alpha
    // with exact contact): the linings close and their nodes take friction
    let mut c = groan::case::load(&common::root().join("cases/creep_groan_downhill.toml")).unwrap();
    c.brake_corner.as_mut().unwrap().refinement = serde_json::from_value(serde_json::json!("coarse")).unwrap();
    let m = groan::model::Model::build(&c).unwrap();
    let mut im = groan::dynamics::implicit::Implicit::new(&m, 5e-5, -1.0 / 3.0).unwrap();
    let mut rec = SeriesRecorder::new(&m, &im.disc, im.state.dt);
    let names: Vec<String> = rec.columns().iter().map(|c| c.header()).collect();
    let nodes: Vec<usize> = (1..=5)
        .map(|k| names.iter().position(|h| h == &format!("lining_node_{k} friction ratio [1]")).unwrap())
        .collect();
    let mut last = Vec::new();
    while im.state.time < 0.002 - 1e-9 {
        im.step().unwrap();
        for r in rec.record(&im.disc, &im.state) {
            last = r;
        }
    }
    let mu_s = 0.3283;
    let raw = rec.raw_maxima();
    for &i in &nodes {
        assert!((0.0..=mu_s + 1e-9).contains(&raw[i]), "{}: largest {}", names[i], raw[i]);
        // the filtered series may over- and undershoot a little where a node closes
        assert!(last[i].abs() <= 1.05 * mu_s, "{}: {}", names[i], last[i]);
    }
    // they are pressed and take friction by then
    assert!(nodes.iter().any(|&i| raw[i] > 0.01), "{:?}", nodes.iter().map(|&i| raw[i]).collect::<Vec<_>>());
}
