//! `groan check`: validate a case, print what the model holds, discretise it and run
//! every pre-run check.

use super::load_model;
use anyhow::{Context, Result};
use groan::case;
use groan::model::{PointRef, Target};
use std::path::Path;

/// Prints the model of the case at `path`.
pub fn check(path: &Path) -> Result<()> {
    let (c, m) = load_model(path)?;
    let asm = &m.assembly;
    out!("case {} ({}): valid", c.case.name, path.display());
    if !c.case.description.is_empty() {
        out!("  {}", c.case.description);
    }
    out!("\nparts ({}, {} nodes, {} elements):", asm.parts.len(), asm.node_count(), asm.element_count());
    out!("  {:<18} {:>7} {:>8} {:<12} {:>9}", "part", "nodes", "elements", "material", "mass [kg]");
    for (i, name) in asm.names.iter().enumerate() {
        let p = &asm.parts[i];
        out!(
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
    out!("\nnamed node sets: {sets}; surfaces: {surfs}");
    if !m.reference_points.is_empty() {
        out!("\nreference points:");
        for r in &m.reference_points {
            let free: Vec<&str> =
                ["x", "y", "z", "rx", "ry", "rz"].iter().zip(r.free).filter(|(_, f)| *f).map(|(n, _)| *n).collect();
            out!(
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
    let pt = |p: &PointRef| match *p {
        PointRef::Node(n) => format!("node {}", n + 1),
        PointRef::Reference(r) => m.reference_points[r].name.clone(),
    };
    out!("\nconnections:");
    for t in &m.ties {
        out!(
            "  tie       {:<28} {} slave nodes -> {} master faces of {}",
            t.name,
            t.slave_nodes.len(),
            t.master.faces.len(),
            asm.names[t.master.part]
        );
    }
    for k in &m.couplings {
        out!(
            "  coupling  {:<28} {} nodes -> {} ({:?})",
            k.name,
            k.nodes.len(),
            m.reference_points[k.reference_point].name,
            k.kind
        );
    }
    for s in &m.springs {
        out!("  spring    {:<28} {} - {}, k = {:?} N/m", s.name, pt(&s.between[0]), pt(&s.between[1]), s.stiffness);
    }
    for s in &m.spring_dampers {
        out!(
            "  spring-damper {:<24} {} - {}, {:?}: k = {}, c = {}",
            s.name,
            pt(&s.between[0]),
            pt(&s.between[1]),
            s.dof,
            s.stiffness,
            s.damping
        );
    }
    for b in &m.bushings {
        out!(
            "  bushing   {:<28} {} - {}, k = {:?} N/m, kr = {:?} N m/rad, c = {:?} N s/m",
            b.name,
            pt(&b.between[0]),
            pt(&b.between[1]),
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
        out!("  boundary  {:<28} {what} fixed in {:?}", b.name, b.dofs);
    }
    out!("\ncontact pairs:");
    for k in &m.contacts {
        let master = match &k.master {
            groan::model::ContactMaster::Surface(s) => format!("{} faces of {}", s.faces.len(), asm.names[s.part]),
            groan::model::ContactMaster::RigidPlane { .. } => "rigid plane".to_string(),
        };
        let friction = k.friction.as_ref().map_or("none (frictionless)".to_string(), |f| f.to_string());
        let penalty = k.penalty_stiffness.map(|p| format!(" ({p:e} Pa/m)")).unwrap_or_default();
        out!(
            "  {:<28} {} slave faces of {} on {master}, {}{penalty}, friction {friction}",
            k.name,
            k.slave.faces.len(),
            asm.names[k.slave.part],
            k.enforcement,
        );
    }
    out!("\nloads and motions:");
    for p in &m.pressures {
        let area: f64 = p.surface.faces.iter().map(|&f| asm.parts[p.surface.part].face_area(f)).sum();
        out!(
            "  pressure  {:<28} {:.3e} Pa on {:.4e} m^2 of {} ({:.1} N at full amplitude)",
            p.name,
            p.magnitude,
            area,
            asm.names[p.surface.part],
            p.magnitude * area
        );
    }
    for mo in &m.motions {
        out!(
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
        out!(
            "\nbrake: r_eff = {:.4} m, piston area = {:.4e} m^2; static torque 2 mu_s p A r_eff = {:.1} N m (mu_s = {mu}, p = {:.2} bar)",
            g.effective_radius(),
            g.piston_area(),
            g.static_torque(p, mu),
            p / 1e5
        );
    }
    let s = &m.solver;
    out!(
        "\nsolver: {}, end time {} s, time step {}, Rayleigh alpha {} beta {}; output {} Hz history, {} Hz mesh frames",
        match s.method {
            case::Method::Explicit => "explicit",
            case::Method::Implicit => "implicit",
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
    out!(
        "\ndiscretised: {} reduced dofs ({} free, {} driven), {} loads, {} spin frames; pre-run checks passed in {:.1} s (every free dof carries mass; every surface pair's slave lies over its master and faces it)",
        disc.dofs(),
        disc.free.len(),
        disc.driven.len(),
        disc.loads.len(),
        disc.kinematics.frames.len(),
        started.elapsed().as_secs_f64()
    );
    for pair in &disc.contacts {
        out!("  contact {:<28} {} slave nodes", pair.name(), pair.slave_nodes().len());
    }
    Ok(())
}
