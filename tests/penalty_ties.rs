//! A penalty pair's touching nodes tied into the stiffness (`[[contacts]] tie_touching`):
//! on the penalty rig (a block pressed on a base) with friction and a side load below the
//! friction limit, the tied model moves as the contact model does on every path, and the
//! check says the ties held; with a side load above the limit it says they did not.

mod common;

use groan::case;
use groan::contact::tie::TieCheck;
use groan::dynamics::explicit::Explicit;
use groan::dynamics::run::Stepper;
use groan::model::Model;
use groan::reduced::transient::ReducedTransient;
use groan::reduced::ReductionSettings;

/// The penalty rig with steel-on-steel friction `mu`, no stiffness damping (a
/// tie's springs are part of K, which Rayleigh's beta damps; a penalty pair's are not),
/// and a side pressure `side` (Pa) on the block's xmin face, ramped on once the top's
/// pressure is (from 2 to 4 ms); its pair tied if `tie`.
fn rig(side: f64, mu: f64, tie: bool) -> Model {
    let path = common::root().join("cases/verification/penalty_pressure.toml");
    let c = case::parse(&rig_text(side, mu, tie), &path).expect("the rig loads");
    Model::build(&c).expect("the rig builds")
}

/// The case text of [`rig`].
fn rig_text(side: f64, mu: f64, tie: bool) -> String {
    let path = common::root().join("cases/verification/penalty_pressure.toml");
    let mut text = std::fs::read_to_string(&path).unwrap();
    text = text.replace("rayleigh_beta = 2.0e-8", "rayleigh_beta = 0.0");
    text = text.replace(
        "penalty_stiffness = 1.0e13     # Pa/m\n",
        &format!("penalty_stiffness = 1.0e13\nfriction = \"steel\"\ntie_touching = {tie}\n"),
    );
    text.push_str(&format!(
        "\n[friction_laws.steel]\ncoulomb = {{ coefficient = {mu} }}\n\n[[pressures]]\nname = \"side\"\nsurface = \"block.xmin\"\nmagnitude = {side}\namplitude = \"side_ramp\"\n\n[amplitudes.side_ramp]\ntime = [0.0, 0.002, 0.004]\nvalue = [0.0, 0.0, 1.0]\n"
    ));
    text
}

/// The block's top corner at the largest x and z.
fn corner(m: &Model) -> usize {
    let n = m.assembly.node_count();
    (0..n)
        .max_by(|&a, &b| {
            let (pa, pb) = (groan::model::node_position(&m.assembly, a), groan::model::node_position(&m.assembly, b));
            (pa.z + pa.x).total_cmp(&(pb.z + pb.x))
        })
        .unwrap()
}

/// Runs `it` to the rig's end, observing the corner and the ties; returns the corner's
/// x and z displacement at every step and the ties' check.
fn run(m: &Model, it: &mut dyn Stepper) -> (Vec<[f64; 2]>, TieCheck) {
    let c = corner(m);
    let ties = it.discretised().ties.clone();
    let mut watched: Vec<usize> = vec![3 * c, 3 * c + 2];
    watched.extend(ties.iter().flat_map(|t| t.full_dofs.iter().copied()));
    it.observe(&watched);
    let mut check = TieCheck::default();
    let mut path = Vec::new();
    while it.state().time < m.solver.end_time - 1e-9 {
        it.advance().unwrap();
        let (d, st) = (it.discretised(), it.full_state());
        check.check(&ties, &st.q, st.time, st.contact.len());
        path.push([d.full_value(&st.q, 3 * c), d.full_value(&st.q, 3 * c + 2)]);
    }
    (path, check)
}

/// The explicit path at 7e-7 s, below the stable step with the ties' springs (7.13e-7 s)
/// and without (7.25e-7 s), so that both models step alike.
fn explicit(m: &Model) -> Box<dyn Stepper> {
    Box::new(Explicit::new(m, Some(7e-7)).unwrap())
}

fn reduced(m: &Model) -> Box<dyn Stepper> {
    Box::new(ReducedTransient::new(m, 2e-5, &ReductionSettings::default(), None).unwrap().0)
}

#[test]
fn touching_penalty_nodes_tied_move_as_the_pair_does_while_it_holds() {
    // 0.1 MPa on the side against 1 MPa on top: the side force is a ninth of the top's,
    // well below mu_s = 0.6 of it (dry steel; with 0.3 the wave of the top's pressure
    // slips a node for a microsecond as it first reaches the interface)
    let (contact, tied) = (rig(1e5, 0.6, false), rig(1e5, 0.6, true));
    for (method, make) in [("explicit", explicit as fn(&Model) -> Box<dyn Stepper>), ("reduced", reduced)] {
        let mut a = make(&contact);
        let mut b = make(&tied);
        assert!(a.discretised().ties.is_empty());
        assert_eq!(b.discretised().ties.len(), 16, "every slave node of the matching meshes touches");
        assert!(b.discretised().contacts[0].slave_nodes().is_empty(), "the tied nodes leave the pair");
        assert_eq!(a.state().dt, b.state().dt, "{method}: the same step for both");
        let (pa, check_a) = run(&contact, a.as_mut());
        let (pb, check_b) = run(&tied, b.as_mut());
        assert_eq!(check_a, TieCheck::default());
        assert!(check_b.held(), "{method}: {check_b:?}");
        assert!(check_b.largest_ratio > 0.05 && check_b.largest_ratio < 1.0, "{method}: {check_b:?}");
        let scale = pa.iter().flat_map(|p| p.iter()).fold(0.0_f64, |m, x| m.max(x.abs()));
        let worst =
            pa.iter().zip(&pb).flat_map(|(p, q)| p.iter().zip(q).map(|(x, y)| (x - y).abs())).fold(0.0_f64, f64::max);
        eprintln!("{method}: corner displacement up to {scale:.3e} m, tied against pair {worst:.3e} m");
        // the explicit models are the same to round-off; the reduced ones differ in what
        // lies above the cutoff: with the pair, the floating block's rigid modes are kept
        // and bounce on the penalty springs at ~57 kHz, with the ties that mode is above
        // the cutoff and quasi-static. Half the corner's motion is the penalty springs'
        // compliance (p / k = 0.1 um), so a tie stiffness off by 2x would be 25% off.
        let tolerance = if method == "explicit" { 1e-6 } else { 1e-2 };
        assert!(scale > 1e-8 && worst < tolerance * scale, "{method}: tied {worst:.3e} m off the pair's {scale:.3e} m");
    }
}

#[test]
fn a_side_load_above_the_friction_limit_shows_the_ties_did_not_hold() {
    // 3 MPa on the 30 x 10 mm side: 900 N against 0.3 x 900 N of friction
    let m = rig(3e6, 0.3, true);
    let mut it = explicit(&m);
    let (_, check) = run(&m, it.as_mut());
    let (t, _) = check.first_failure.expect("the ties stop holding");
    assert!(check.largest_ratio > 1.0, "{check:?}");
    assert!(t > 0.0 && t < m.solver.end_time, "{t}");
}

#[test]
fn a_run_whose_ties_did_not_hold_says_so_and_records_it() {
    let dir = tempfile::tempdir().unwrap();
    let case = dir.path().join("tied.toml");
    std::fs::write(&case, rig_text(3e6, 0.3, true)).unwrap();
    let o = common::groan(dir.path(), &["run", case.to_str().unwrap(), "--no-recording", "--out", "r"]);
    let (out, err) = (common::stdout(&o), common::stderr(&o));
    assert!(o.status.success(), "{out}\n{err}");
    assert!(out.contains("contact block_on_base: 0 slave nodes, and 16 touching ones"), "{out}");
    let check = common::groan(dir.path(), &["check", case.to_str().unwrap()]);
    let said = common::stdout(&check);
    assert!(check.status.success() && said.contains("0 slave nodes, and 16 touching ones tied"), "{said}");
    assert!(err.contains("warning: a tied penalty node stopped holding at t = "), "{err}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("r/summary.json")).unwrap()).unwrap();
    assert_eq!(s["tied_nodes"]["block_on_base"], 16);
    assert_eq!(s["ties_held"], false);
    assert!(s["tie_largest_friction_ratio"].as_f64().unwrap() > 1.0, "{s}");
    assert!(s["tie_first_failure"]["node"].as_str().unwrap().starts_with("part block, node "), "{s}");
    // the pair's normal force in the series is the ties' springs' (1 MPa on 30 x 30 mm at the end)
    let series = std::fs::read_to_string(dir.path().join("r/series.csv")).unwrap();
    let header: Vec<&str> = series.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "block_on_base normal force [N]").unwrap();
    let last: f64 = series.lines().last().unwrap().split(',').nth(col).unwrap().parse().unwrap();
    assert!((last / 900.0 - 1.0).abs() < 0.05, "{last} N");
}
