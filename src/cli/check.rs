//! `groan check`: validate a case, print what the model holds, discretise it and run
//! every pre-run check.

use anyhow::{Context, Result};
use groan::case;
use groan::model::{PointRef, Target};
use serde_json::{json, Value};
use std::path::Path;

/// Appends a line to the text report.
macro_rules! say {
    ($buf:expr, $($t:tt)*) => {{
        use std::fmt::Write as _;
        let _ = writeln!($buf, $($t)*);
    }};
}

/// Prints the model of the case at `path`: as text, or with `json` as one JSON object
/// holding the same (parts, reference points, connections, contact pairs, pressures,
/// the discretised model and the static clamp forces).
pub fn check(path: &Path, as_json: bool, values_set: &[(String, String)]) -> Result<()> {
    let mut text = String::new();
    let overrides: Vec<groan::case::Override> = values_set
        .iter()
        .map(|(key, value)| {
            let setting = groan::case::Setting::Value { key: key.clone(), value: value.clone() };
            groan::case::Override::new(setting, format!("--set {key}={value}"))
        })
        .collect();
    let c = groan::case::load_with(path, &overrides)?;
    let m = groan::model::Model::build(&c)?;
    let asm = &m.assembly;
    let mut parts = Vec::new();
    for (i, name) in asm.names.iter().enumerate() {
        let p = &asm.parts[i];
        parts.push(json!({"name": name, "nodes": p.nodes.len(), "elements": p.elements.len(), "material": m.part_materials[i], "mass_kg": m.part_mass(i)}));
    }
    let reference_points: Vec<Value> = m
        .reference_points
        .iter()
        .map(|r| {
            let free: Vec<&str> =
                ["x", "y", "z", "rx", "ry", "rz"].iter().zip(r.free).filter(|(_, f)| *f).map(|(n, _)| *n).collect();
            json!({"name": r.name, "position_m": [r.position.x, r.position.y, r.position.z], "free_dofs": free, "mass_kg": r.mass, "inertia_kg_m2": r.inertia})
        })
        .collect();
    let point_name = |p: &PointRef| match *p {
        PointRef::Node(n) => format!("node {}", n + 1),
        PointRef::Reference(r) => m.reference_points[r].name.clone(),
    };
    let mut connections = Vec::new();
    for t in &m.ties {
        connections.push(json!({"kind": "tie", "name": t.name, "slave_nodes": t.slave_nodes.len(), "master_part": asm.names[t.master.part], "master_faces": t.master.faces.len()}));
    }
    for k in &m.couplings {
        connections.push(json!({"kind": "coupling", "name": k.name, "nodes": k.nodes.len(), "reference_point": m.reference_points[k.reference_point].name, "coupling": format!("{:?}", k.kind).to_lowercase()}));
    }
    for s in &m.springs {
        connections.push(json!({"kind": "spring", "name": s.name, "between": [point_name(&s.between[0]), point_name(&s.between[1])], "stiffness_n_per_m": s.stiffness, "damping_n_s_per_m": s.damping}));
    }
    for s in &m.spring_dampers {
        connections.push(json!({"kind": "spring_damper", "name": s.name, "between": [point_name(&s.between[0]), point_name(&s.between[1])], "dof": format!("{:?}", s.dof).to_lowercase(), "stiffness": s.stiffness, "damping": s.damping}));
    }
    for b in &m.bushings {
        connections.push(json!({"kind": "bushing", "name": b.name, "between": [point_name(&b.between[0]), point_name(&b.between[1])], "translational_stiffness_n_per_m": b.translational_stiffness, "rotational_stiffness_n_m_per_rad": b.rotational_stiffness, "translational_damping_n_s_per_m": b.translational_damping, "rotational_damping_n_m_s_per_rad": b.rotational_damping}));
    }
    for l in &m.elastic_layers {
        connections.push(json!({"kind": "elastic_layer", "name": l.name, "slave_nodes": l.springs.len(), "normal_stiffness_pa_per_m": l.normal_stiffness, "tangential_stiffness_pa_per_m": l.tangential_stiffness}));
    }
    for b in &m.boundaries {
        let target = match &b.target {
            Target::Nodes(n) => json!({"nodes": n.len()}),
            Target::Reference(r) => json!({"reference_point": m.reference_points[*r].name}),
        };
        let dofs: Vec<String> = b.dofs.iter().map(|d| format!("{d:?}").to_lowercase()).collect();
        connections.push(json!({"kind": "boundary", "name": b.name, "target": target, "fixed_dofs": dofs}));
    }
    let contacts: Vec<Value> = m
        .contacts
        .iter()
        .map(|k| {
            let master = match &k.master {
                groan::model::ContactMaster::Surface(s) => json!({"part": asm.names[s.part], "faces": s.faces.len()}),
                groan::model::ContactMaster::RigidPlane { point, normal, .. } => {
                    json!({"rigid_plane": {"point_m": [point.x, point.y, point.z], "normal": [normal.x, normal.y, normal.z]}})
                }
            };
            json!({"name": k.name, "slave_part": asm.names[k.slave.part], "slave_faces": k.slave.faces.len(), "master": master, "enforcement": k.enforcement.to_string(), "friction": k.friction.as_ref().map(|f| f.to_string()), "penalty_stiffness_pa_per_m": k.penalty_stiffness})
        })
        .collect();
    let pressures: Vec<Value> = m
        .pressures
        .iter()
        .map(|p| {
            let area = p.area(asm);
            json!({"name": p.name, "surface_part": asm.names[p.surface.part], "magnitude_pa": p.magnitude, "area_m2": area, "force_n": p.magnitude * area})
        })
        .collect();
    say!(text, "case {} ({}): valid", c.case.name, path.display());
    if !c.case.description.is_empty() {
        say!(text, "  {}", c.case.description);
    }
    say!(text, "\nparts ({}, {} nodes, {} elements):", asm.parts.len(), asm.node_count(), asm.element_count());
    say!(text, "  {:<18} {:>7} {:>8} {:<12} {:>9}", "part", "nodes", "elements", "material", "mass [kg]");
    for (i, name) in asm.names.iter().enumerate() {
        let p = &asm.parts[i];
        say!(
            text,
            "  {:<18} {:>7} {:>8} {:<12} {:>9.3}",
            name,
            p.nodes.len(),
            p.elements.len(),
            m.part_materials[i],
            m.part_mass(i)
        );
    }
    let sets: usize = asm.parts.iter().map(|p| p.node_sets.len()).sum();
    let surfs: usize = asm.parts.iter().map(|p| p.surfaces.len()).sum();
    say!(text, "\nnamed node sets: {sets}; surfaces: {surfs}");
    if !m.reference_points.is_empty() {
        say!(text, "\nreference points:");
        for r in &m.reference_points {
            let free: Vec<&str> =
                ["x", "y", "z", "rx", "ry", "rz"].iter().zip(r.free).filter(|(_, f)| *f).map(|(n, _)| *n).collect();
            say!(
                text,
                "  {:<22} at ({:.4}, {:.4}, {:.4}) m, free [{}], mass {} kg, inertia {:?} kg m^2",
                r.name,
                r.position.x,
                r.position.y,
                r.position.z,
                free.join(", "),
                r.mass,
                r.inertia
            );
        }
    }
    say!(text, "\nconnections:");
    for t in &m.ties {
        say!(
            text,
            "  tie       {:<28} {} slave nodes -> {} master faces of {}",
            t.name,
            t.slave_nodes.len(),
            t.master.faces.len(),
            asm.names[t.master.part]
        );
    }
    for k in &m.couplings {
        say!(
            text,
            "  coupling  {:<28} {} nodes -> {} ({:?})",
            k.name,
            k.nodes.len(),
            m.reference_points[k.reference_point].name,
            k.kind
        );
    }
    for s in &m.springs {
        say!(
            text,
            "  spring    {:<28} {} - {}, k = {:?} N/m",
            s.name,
            point_name(&s.between[0]),
            point_name(&s.between[1]),
            s.stiffness
        );
    }
    for s in &m.spring_dampers {
        say!(
            text,
            "  spring-damper {:<24} {} - {}, {:?}: k = {}, c = {}",
            s.name,
            point_name(&s.between[0]),
            point_name(&s.between[1]),
            s.dof,
            s.stiffness,
            s.damping
        );
    }
    for b in &m.bushings {
        say!(
            text,
            "  bushing   {:<28} {} - {}, k = {:?} N/m, kr = {:?} N m/rad, c = {:?} N s/m",
            b.name,
            point_name(&b.between[0]),
            point_name(&b.between[1]),
            b.translational_stiffness,
            b.rotational_stiffness,
            b.translational_damping
        );
    }
    for b in &m.boundaries {
        let what = match &b.target {
            Target::Nodes(n) => format!("{} nodes", n.len()),
            Target::Reference(r) => m.reference_points[*r].name.clone(),
        };
        say!(text, "  boundary  {:<28} {what} fixed in {:?}", b.name, b.dofs);
    }
    say!(text, "\ncontact pairs:");
    for k in &m.contacts {
        let master = match &k.master {
            groan::model::ContactMaster::Surface(s) => format!("{} faces of {}", s.faces.len(), asm.names[s.part]),
            groan::model::ContactMaster::RigidPlane { .. } => "rigid plane".to_string(),
        };
        let friction = k.friction.as_ref().map_or("none (frictionless)".to_string(), |f| f.to_string());
        let penalty = k.penalty_stiffness.map(|p| format!(" ({p:e} Pa/m)")).unwrap_or_default();
        say!(
            text,
            "  {:<28} {} slave faces of {} on {master}, {}{penalty}, friction {friction}",
            k.name,
            k.slave.faces.len(),
            asm.names[k.slave.part],
            k.enforcement,
        );
    }
    say!(text, "\nloads and motions:");
    for p in &m.pressures {
        let area = p.area(asm);
        say!(
            text,
            "  pressure  {:<28} {:.3e} Pa on {:.4e} m^2 of {} ({:.1} N at full amplitude)",
            p.name,
            p.magnitude,
            area,
            asm.names[p.surface.part],
            p.magnitude * area
        );
    }
    for mo in &m.motions {
        say!(
            text,
            "  velocity  {:<28} {:?} = {} x amplitude (ends at {})",
            mo.name,
            mo.dof,
            mo.velocity,
            mo.amplitude.value.last().copied().unwrap_or(0.0)
        );
    }
    if let Some(g) = &m.brake {
        let p = m.pressures.iter().map(|p| p.magnitude).fold(0.0, f64::max);
        let mu = m
            .contacts
            .iter()
            .filter_map(|k| k.friction.as_ref())
            .map(|f| groan::contact::friction::FrictionLaw::from(f).static_mu())
            .fold(0.0, f64::max);
        say!(text,
            "\nbrake: r_eff = {:.4} m, piston area = {:.4e} m^2; static torque 2 mu_s p A r_eff = {:.1} N m (mu_s = {mu}, p = {:.2} bar)",
            g.effective_radius(),
            g.piston_area(),
            g.static_torque(p, mu),
            p / 1e5
        );
    }
    let s = &m.solver;
    say!(
        text,
        "\nsolver: {}, end time {} s, time step {}, Rayleigh alpha {} beta {}; output {} Hz history, {} Hz mesh frames",
        match s.method {
            case::Method::Explicit => "explicit",
            case::Method::Implicit => "implicit",
            case::Method::Reduced => "reduced",
        },
        s.end_time,
        s.time_step.map_or("from the stable step".to_string(), |dt| format!("{dt:e} s")),
        s.damping.rayleigh_alpha,
        s.damping.rayleigh_beta,
        m.output.history_rate,
        m.output.mesh_rate
    );
    // the discretised model and every pre-run check the integrators would make
    let started = std::time::Instant::now();
    let disc = groan::discrete::Discretised::build(&m, None)
        .with_context(|| format!("{}: the discretised model fails its pre-run checks", path.display()))?;
    say!(text,
        "\ndiscretised: {} reduced dofs ({} free, {} driven), {} loads, {} spin frames; pre-run checks passed in {:.1} s (every free dof carries mass; every surface pair's slave lies over its master and faces it)",
        disc.dofs(),
        disc.free.len(),
        disc.driven.len(),
        disc.loads.len(),
        disc.kinematics.frames.len(),
        started.elapsed().as_secs_f64()
    );
    for (k, pair) in disc.contacts.iter().enumerate() {
        let tied = groan::contact::tie::describe_tied(&disc.ties, k);
        say!(text, "  contact {:<28} {} slave nodes{tied}", pair.name(), pair.slave_nodes().len());
    }
    // the static solution, for a model with surface contact pairs; a model that needs no
    // static equilibrium (a free rigid motion, held only by friction or inertia) has none,
    // which is no fault of the case
    let has_pairs = m.contacts.iter().any(|k| matches!(k.master, groan::model::ContactMaster::Surface(_)));
    let started = std::time::Instant::now();
    let (stuck, static_note) = if has_pairs {
        match groan::statics::StuckBrake::solve(&m, &disc) {
            Ok(s) => (Some(s), None),
            Err(e) => (None, Some(format!("{e}; a transient run needs none"))),
        }
    } else {
        (None, Some("the case has no contact pair between surfaces".to_string()))
    };
    match (&stuck, &static_note) {
        (Some(stuck), _) => {
            say!(text,
                "\nstatic solution of the stuck brake (the disc held, each pressure at its peak, every contact pair unilateral and frictionless), in {:.1} s:",
                started.elapsed().as_secs_f64()
            );
            for p in &stuck.pairs {
                say!(
                    text,
                    "  contact {:<28} normal {:>9.1} N ({} of {} slave nodes pressing)",
                    p.name,
                    p.normal_force_n,
                    p.pressing_nodes,
                    p.slave_nodes
                );
            }
            for l in &stuck.layers {
                let f = l.force_n;
                say!(text, "  layer   {:<28} force on its slave ({:.1}, {:.1}, {:.1}) N", l.name, f[0], f[1], f[2]);
            }
        }
        (None, Some(note)) => say!(text, "\nno static solution: {note}"),
        (None, None) => {}
    }
    if as_json {
        let clamp: serde_json::Map<String, Value> =
            stuck.iter().flat_map(|s| &s.pairs).map(|p| (p.name.clone(), json!(p.normal_force_n))).collect();
        let report = json!({
            "case": c.case.name,
            "path": path.display().to_string(),
            "parts": parts,
            "reference_points": reference_points,
            "connections": connections,
            "contacts": contacts,
            "pressures": pressures,
            "discretised": {"reduced_dofs": disc.dofs(), "free_dofs": disc.free.len(), "driven_dofs": disc.driven.len()},
            "static_solution": stuck,
            "static_note": static_note,
            "clamp_force_n": clamp,
        });
        out!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{text}");
    }
    Ok(())
}
