//! The clamp force (issue 17, 9c): the static solution of the stuck brake against p A and
//! against a short transient run of the paper's case on the coarse mesh.
//!
//! With the piston guided by its seal across a running clearance, the linings' clamp
//! force is the piston's p A less what the seal's elastic rollback holds back (and the
//! bore's friction, if the piston touches it): before the fix the piston was squeezed in
//! a bore of its own size and the clamp force was 1,560-1,580 N of 2,033 N.

use groan::case;
use groan::discrete::Discretised;
use groan::dynamics::implicit::Implicit;
use groan::mesh::brake::{Refinement, RefinementLevel};
use groan::model::Model;
use groan::statics::StuckBrake;

mod common;

fn coarse_paper_case() -> Model {
    let mut c = case::load(&common::case("creep_groan_downhill.toml")).expect("case loads");
    c.brake_corner.as_mut().expect("a generated brake").refinement = Refinement::Level(RefinementLevel::Coarse);
    Model::build(&c).expect("case builds")
}

/// The piston's p A at full pressure, N.
fn piston_force(m: &Model) -> f64 {
    let p = m.pressures.iter().find(|p| p.name == "piston_bottom").expect("the piston's pressure");
    p.magnitude * p.area(&m.assembly)
}

#[test]
fn static_clamp_force_is_p_a_less_the_seal_and_a_transient_settles_on_it() {
    let m = coarse_paper_case();
    let disc = Discretised::build(&m, None).expect("discretises");
    let stuck = StuckBrake::solve(&m, &disc).expect("static solution");
    let pa = piston_force(&m);
    let seal = stuck.layers.iter().find(|l| l.name == "piston_seal").expect("the seal").force_n;
    // the piston's axis is z: the seal holds the piston back by -seal[2]
    let drag = -seal[2];
    let inner = stuck.pair("disc_inner_lining").expect("inner pair").normal_force_n;
    let outer = stuck.pair("disc_outer_lining").expect("outer pair").normal_force_n;
    eprintln!("p A {pa:.1} N, static clamp inner {inner:.1} N outer {outer:.1} N, seal drag {drag:.1} N");
    assert!(drag > 0.0 && drag < 0.05 * pa, "the seal holds back {drag:.1} N of {pa:.1} N");
    for (name, clamp) in [("inner", inner), ("outer", outer)] {
        let e = (clamp - (pa - drag)).abs() / pa;
        assert!(
            e < 0.01,
            "{name} static clamp {clamp:.1} N against p A - seal = {:.1} N: {:.2}%",
            pa - drag,
            100.0 * e
        );
    }

    // the transient: HHT-alpha at the case's own step, the mean clamp force over 25-45 ms
    // (pressure full from 10 ms, the disc still nearly at rest)
    let dt = m.solver.time_step.expect("an implicit step");
    let mut im = Implicit::new(&m, dt, m.solver.hht_alpha()).expect("implicit set-up");
    let pairs: Vec<String> = im.disc.contacts.iter().map(|p| p.name().to_string()).collect();
    let at = |name: &str| pairs.iter().position(|p| p == name).expect("pair");
    let (ki, ko) = (at("disc_inner_lining"), at("disc_outer_lining"));
    let (mut sum_i, mut sum_o, mut count) = (0.0, 0.0, 0usize);
    while im.state.time < 0.045 {
        im.step().expect("step");
        if im.state.time >= 0.025 {
            let clamp = |k: usize| im.state.contact[k].iter().map(|n| n.normal_force).sum::<f64>();
            sum_i += clamp(ki);
            sum_o += clamp(ko);
            count += 1;
        }
    }
    let (ti, to) = (sum_i / count as f64, sum_o / count as f64);
    eprintln!("transient mean clamp 25-45 ms: inner {ti:.1} N outer {to:.1} N");
    for (name, t, s) in [("inner", ti, inner), ("outer", to, outer)] {
        let e = (t - s).abs() / s;
        assert!(e < 0.01, "{name}: transient {t:.1} N against static {s:.1} N: {:.2}%", 100.0 * e);
        assert!(t > 0.99 * (pa - drag), "{name}: transient {t:.1} N below p A - seal drag = {:.1} N", pa - drag);
    }
}
