//! The whole model as an input deck (issue 19, point 3): `groan mesh --inp --full` writes
//! every connection, reference point, contact pair, load and motion beside the mesh, in
//! SI or millimetre-tonne-second units; the CalculiX dialect's static step, solved by
//! ccx, gives groan's static solution of the stuck brake.

use groan::case::{self, FrictionLaw};
use groan::discrete::Discretised;
use groan::mesh::brake::{Refinement, RefinementLevel};
use groan::mesh::inp;
use groan::model::{tributary_areas, ContactMaster, Model};
use groan::output::input_deck::{write_deck, DeckSettings, Dialect, UnitSystem};
use groan::statics::StuckBrake;
use std::collections::HashMap;

mod common;

fn coarse_paper_case() -> Model {
    let mut c = case::load(&common::case("creep_groan_downhill.toml")).expect("case loads");
    c.brake_corner.as_mut().expect("a generated brake").refinement = Refinement::Level(RefinementLevel::Coarse);
    Model::build(&c).expect("case builds")
}

fn deck(m: &Model, dialect: Dialect, units: UnitSystem) -> String {
    let mut buf = Vec::new();
    write_deck(&mut buf, m, &DeckSettings::new(dialect, units)).expect("the deck is written");
    String::from_utf8(buf).expect("the deck is text")
}

/// Lines that start with keyword `k` (upper case, without the star), exactly or before a comma.
fn count(text: &str, k: &str) -> usize {
    text.lines().filter(|l| l.strip_prefix('*').is_some_and(|r| r == k || r.starts_with(&format!("{k},")))).count()
}

/// The data lines under the first line that starts with `head`.
fn data_after<'a>(text: &'a str, head: &str) -> Vec<&'a str> {
    text.lines()
        .skip_while(|l| !l.starts_with(head))
        .skip(1)
        .take_while(|l| !l.starts_with('*'))
        .filter(|l| !l.trim().is_empty())
        .collect()
}

fn numbers(line: &str) -> Vec<f64> {
    line.split(',').filter_map(|f| f.trim().parse().ok()).collect()
}

#[test]
fn abaqus_deck_holds_every_connection_contact_load_and_the_step_of_the_model() {
    let m = coarse_paper_case();
    let d = deck(&m, Dialect::Abaqus, UnitSystem::Si);
    assert_eq!(count(&d, "TIE"), m.ties.len());
    assert_eq!(count(&d, "COUPLING"), m.couplings.len());
    assert_eq!(count(&d, "KINEMATIC"), m.couplings.len());
    let spring_components = m.springs.iter().map(|s| s.stiffness.iter().filter(|&&k| k != 0.0).count()).sum::<usize>()
        + m.spring_dampers.len();
    assert_eq!(
        count(&d, "ELEMENT, TYPE=SPRING2") - m.elastic_layers.iter().map(|l| 3 * l.springs.len()).sum::<usize>(),
        spring_components
    );
    assert_eq!(count(&d, "DASHPOT"), m.spring_dampers.iter().filter(|s| s.damping != 0.0).count());
    assert_eq!(count(&d, "CONNECTOR SECTION"), m.bushings.len());
    let masses = m.reference_points.iter().filter(|r| r.mass > 0.0).count();
    let inertias = m.reference_points.iter().filter(|r| r.inertia.iter().any(|&i| i > 0.0)).count();
    assert_eq!(count(&d, "MASS"), masses);
    assert_eq!(count(&d, "ROTARY INERTIA"), inertias);
    assert_eq!(inertias, 4, "B, T, D and S");
    assert_eq!(data_after(&d, "*NODE, NSET=REFERENCE_POINTS").len(), m.reference_points.len());
    let surface_pairs = m.contacts.iter().filter(|c| matches!(c.master, ContactMaster::Surface(_))).count();
    assert_eq!(count(&d, "CONTACT PAIR"), surface_pairs);
    assert_eq!(count(&d, "SURFACE INTERACTION"), surface_pairs);
    assert_eq!(count(&d, "FRICTION"), m.contacts.iter().filter(|c| c.friction.is_some()).count());
    assert_eq!(count(&d, "AMPLITUDE"), m.pressures.len() + m.motions.len());
    assert_eq!(count(&d, "DSLOAD"), m.pressures.len());
    assert_eq!(count(&d, "BOUNDARY, TYPE=VELOCITY"), m.motions.len());
    assert_eq!(count(&d, "STEP"), 1);
    assert!(d.contains("units: m, kg, s, N, Pa"), "the comment block names the units");
    // the step is the case's
    let step = data_after(&d, "*DYNAMIC, EXPLICIT");
    assert_eq!(numbers(step[0].trim_start_matches(',')), vec![m.solver.end_time]);
    // the paper's law is Abaqus' exponential decay, parameter for parameter
    let law = numbers(data_after(&d, "*FRICTION, EXPONENTIAL DECAY")[0]);
    let Some(FrictionLaw::Exponential { static_coefficient, dynamic_coefficient, decay }) =
        m.contacts.iter().find(|c| c.name == "disc_inner_lining").and_then(|c| c.friction.clone())
    else {
        panic!("the paper's lining pair has the exponential law")
    };
    assert_eq!(law.len(), 3);
    assert_eq!(law[0], static_coefficient);
    assert_eq!(law[1], dynamic_coefficient);
    assert!((law[2] - decay).abs() < 1e-9 * decay, "d_c {} s/m against the case's {decay}", law[2]);
    // the mesh reader still reads the mesh of the whole deck: the same solids
    let read = inp::parse_mesh(&d, std::path::Path::new("deck.inp")).expect("the mesh reader reads the deck");
    assert_eq!(read.elements.len(), m.assembly.element_count());
    assert_eq!(read.nodes.len(), m.assembly.node_count() + m.reference_points.len() + seal_nodes(&m));
}

fn seal_nodes(m: &Model) -> usize {
    m.elastic_layers.iter().map(|l| l.springs.len()).sum()
}

#[test]
fn mm_t_s_deck_converts_every_quantity_once() {
    let m = coarse_paper_case();
    let si = deck(&m, Dialect::Abaqus, UnitSystem::Si);
    let mm = deck(&m, Dialect::Abaqus, UnitSystem::MmTonneSecond);
    assert!(mm.contains("units: mm, tonne, s"), "the comment block names the units");
    let first = |d: &str, head: &str| numbers(data_after(d, head)[0]);
    // the disc's material: 135 GPa = 135,000 MPa, 7310 kg/m^3 = 7.31e-9 t/mm^3
    let after_disc = |d: &str| d[d.find("*MATERIAL, NAME=DISC").expect("the disc's material")..].to_string();
    let (e_si, e_mm) = (first(&after_disc(&si), "*ELASTIC")[0], first(&after_disc(&mm), "*ELASTIC")[0]);
    assert!((e_si - 135e9).abs() < 1.0 && (e_mm - 135e3).abs() < 1e-6, "{e_si} Pa, {e_mm} MPa");
    let (r_si, r_mm) = (first(&after_disc(&si), "*DENSITY")[0], first(&after_disc(&mm), "*DENSITY")[0]);
    assert!((r_si - 7310.0).abs() < 1e-9 && (r_mm - 7.31e-9).abs() < 1e-18, "{r_si} kg/m^3, {r_mm} t/mm^3");
    // a node: m to mm
    let (n_si, n_mm) = (first(&si, "*NODE, NSET=NALL"), first(&mm, "*NODE, NSET=NALL"));
    for k in 1..4 {
        assert!((n_mm[k] - 1e3 * n_si[k]).abs() < 1e-9, "node coordinate {k}: {} m, {} mm", n_si[k], n_mm[k]);
    }
    // the pressure, 8 bar = 0.8 MPa; the tyre's torsion, 22,500 N m/rad = 2.25e7 N mm/rad;
    // the decay, 81.3 s/m = 0.0813 s/mm; J_B = 72.08 kg m^2 = 72.08e3 t mm^2
    let p = |d: &str| numbers(data_after(d, "*DSLOAD")[0].split_once(", P,").expect("a pressure").1)[0];
    assert!((p(&si) - 8e5).abs() < 1e-6 && (p(&mm) - 0.8).abs() < 1e-12);
    let sd1 = |d: &str| numbers(data_after(d, "*SPRING, ELSET=SD1_SD1")[1])[0];
    assert!((sd1(&si) - 22500.0).abs() < 1e-6 && (sd1(&mm) - 2.25e7).abs() < 1e-3, "{} {}", sd1(&si), sd1(&mm));
    let decay = |d: &str| first(d, "*FRICTION, EXPONENTIAL DECAY")[2];
    assert!((decay(&mm) - 0.0813).abs() < 1e-12, "{}", decay(&mm));
    let jb = |d: &str| first(d, "*ROTARY INERTIA, ELSET=INERTIA_B")[2];
    assert!((jb(&si) - 72.08).abs() < 1e-9 && (jb(&mm) - 72.08e3).abs() < 1e-6);
    // the leaf spring's 1600 N/mm is 1.6e6 N/m
    let leaf = |d: &str| numbers(data_after(d, "*SPRING, ELSET=SPR1_LEAF_INNER_LEADING_X")[1])[0];
    assert!((leaf(&si) - 1.6e6).abs() < 1e-3 && (leaf(&mm) - 1600.0).abs() < 1e-9);
    // the step is 2.2 s in both
    assert_eq!(first(&mm, "*DYNAMIC, EXPLICIT"), first(&si, "*DYNAMIC, EXPLICIT"));
}

/// The contact stresses ccx printed: slave node id to pressure.
fn ccx_pressures(dat: &str) -> HashMap<usize, f64> {
    let mut out = HashMap::new();
    let mut inside = false;
    let mut time = String::new();
    for line in dat.lines() {
        if line.contains("contact stress (slave node,press") {
            // one block per increment (each repeats every contact element): keep the last
            let t = line.rsplit(' ').next().unwrap_or_default().to_string();
            if t != time {
                out.clear();
                time = t;
            }
            inside = true;
            continue;
        }
        if inside {
            let v: Vec<&str> = line.split_whitespace().collect();
            if v.is_empty() {
                continue;
            }
            match (v[0].parse::<usize>(), v.get(1).and_then(|p| p.parse::<f64>().ok())) {
                (Ok(n), Some(p)) => {
                    out.insert(n, p);
                }
                _ => inside = false,
            }
        }
    }
    out
}

/// The pairs the clamp force passes through.
const CLAMP_PATH: [&str; 4] = ["piston_backplate", "finger_backplate", "disc_inner_lining", "disc_outer_lining"];

#[test]
fn calculix_solves_the_exported_paper_model_to_groans_static_clamp_forces() {
    if !common::have_ccx() {
        eprintln!("SKIPPED: ccx (CalculiX) is not installed; `apt-get install -y calculix-ccx` runs this test");
        return;
    }
    let m = coarse_paper_case();
    let disc = Discretised::build(&m, None).expect("discretises");
    let stuck = StuckBrake::solve(&m, &disc).expect("static solution");
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("stuck.inp"), deck(&m, Dialect::Calculix, UnitSystem::Si)).unwrap();
    let started = std::time::Instant::now();
    let run = std::process::Command::new("ccx")
        .arg("-i")
        .arg("stuck")
        .env("OMP_NUM_THREADS", "1")
        .current_dir(dir.path())
        .output()
        .expect("ccx runs");
    let seconds = started.elapsed().as_secs_f64();
    let log = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success() && !log.contains("*ERROR"), "ccx failed: {}", &log[log.len().saturating_sub(3000)..]);
    let dat = std::fs::read_to_string(dir.path().join("stuck.dat")).expect("ccx wrote its .dat");
    let press = ccx_pressures(&dat);
    eprintln!("ccx took {seconds:.1} s, {} slave nodes press", press.len());
    let mut worst_force = 0.0f64;
    let mut worst_rms = 0.0f64;
    for (c, load) in m.contacts.iter().zip(&stuck.pairs) {
        let areas = tributary_areas(&m.assembly, &c.slave);
        let groan: HashMap<usize, f64> = load.node_forces.iter().map(|&(n, f, a)| (n, f / a)).collect();
        let ccx_force: f64 = areas.iter().map(|(n, a)| press.get(&(n + 1)).copied().unwrap_or(0.0) * a).sum();
        let area: f64 = areas.values().sum();
        let mean = load.normal_force_n / area;
        let rms = (areas
            .keys()
            .map(|n| (press.get(&(n + 1)).copied().unwrap_or(0.0) - groan.get(n).copied().unwrap_or(0.0)).powi(2))
            .sum::<f64>()
            / areas.len() as f64)
            .sqrt();
        let e = if load.normal_force_n.abs() > 1.0 {
            (ccx_force - load.normal_force_n).abs() / load.normal_force_n.abs()
        } else {
            (ccx_force - load.normal_force_n).abs()
        };
        eprintln!(
            "{:<20} groan {:>9.2} N, ccx {:>9.2} N: {:>6.3}%; pressure rms difference {:>6.3}% of the mean {:.4e} Pa",
            c.name,
            load.normal_force_n,
            ccx_force,
            100.0 * e,
            if mean > 0.0 { 100.0 * rms / mean } else { 0.0 },
            mean
        );
        // the clamp path: the piston and the fingers on the backplates, the linings on
        // the disc (the bore's few pressing nodes, where the piston tilts into it, are
        // printed: 687 N in groan, 719 N in ccx when this was written)
        if CLAMP_PATH.contains(&c.name.as_str()) {
            worst_force = worst_force.max(e);
        }
        if c.name.contains("lining") {
            worst_rms = worst_rms.max(rms / mean);
        }
    }
    assert!(worst_force < 0.01, "a contact force differs by {:.2}%", 100.0 * worst_force);
    assert!(worst_rms < 0.05, "a lining's pressure differs by {:.2}% rms of its mean", 100.0 * worst_rms);
}

#[test]
fn groan_mesh_full_writes_the_deck_it_was_given_and_refuses_bad_flags() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::case("creep_groan_downhill.toml");
    let case = case.to_str().unwrap();
    let o = common::groan(dir.path(), &["mesh", case, "--inp", "deck.inp", "--full", "--units", "mm-t-s"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let text = std::fs::read_to_string(dir.path().join("deck.inp")).unwrap();
    assert!(text.contains("*DYNAMIC, EXPLICIT") && text.contains("units: mm, tonne, s"));
    assert!(common::stderr(&o).contains("friction memory"), "the notes name what the deck leaves out");
    for bad in [
        vec!["mesh", case, "--full"],
        vec!["mesh", case, "--inp", "x.inp", "--units", "mm-t-s"],
        vec!["mesh", case, "--inp", "x.inp", "--full", "--dialect", "nastran"],
        vec!["mesh", case, "--inp", "x.inp", "--full", "--part", "disc"],
    ] {
        let o = common::groan(dir.path(), &bad);
        assert!(!o.status.success(), "{bad:?} succeeded");
        assert!(!common::stderr(&o).contains("panicked"), "{bad:?}: {}", common::stderr(&o));
    }
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left, vec![std::ffi::OsString::from("deck.inp")], "only the deck asked for is written");
}
