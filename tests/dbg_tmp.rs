use groan::dynamics::explicit::Explicit;
#[test]
fn dbg() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/verification/friction_oscillator.toml");
    let case = groan::case::load(&path).unwrap();
    let m = groan::model::Model::build(&case).unwrap();
    let mut ex = Explicit::new(&m, m.solver.time_step).unwrap();
    let x_dof = ex.reference_dof(&m, "holder", 0).unwrap();
    let d_dof = x_dof;
    eprintln!("dt {}", ex.dt);
    let mut next = 0.0;
    while ex.time < 0.0 {
        ex.step().unwrap();
        if ex.time >= next {
            next += 0.01;
            let st = &ex.contact_states[0];
            let s: Vec<String> = st.iter().map(|c| format!("{:?}{:.3}", c.state, c.normal_force)).collect();
            eprintln!("t {:.3} holder {:.4} mm driver {:.4} mm sweeps {:?} {:?}", ex.time, 1e3*ex.full_displacement(x_dof), 1e3*ex.full_displacement(d_dof), ex.contact_sweeps(0), s);
        }
    }
}
