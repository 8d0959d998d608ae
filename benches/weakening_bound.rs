//! Benchmark (not a test): would a Craig-Bampton basis, whose contact dofs carry the
//! Guyan mass, make the step's friction problem monotone at a useful step? The weakening
//! bound (`contact::newton::weakening_bound`) of the clamped coarse brake's linings, every
//! pressing node slid along one direction at the paper's law's steepest slope under its
//! static normal force, on two step compliances at steps from 5e-5 s down:
//!
//! - the full model's, (M / (beta dt^2) + (1 + alpha) K)^-1 at the contact rows (the
//!   implicit path's HHT-alpha, alpha = -1/3, its dampers left out), to set beside the
//!   runs' bounds in `summary.json`;
//! - its Guyan condensation onto the dofs the rows touch (the linings' friction faces and
//!   the disc's nodes under them): Psi = [I; -(K_ii - s M_ii)^-1 (K_ib - s M_ib)], s the
//!   reduced path's shift, and (Psi^T (M / (beta dt^2) + (1 + alpha) K) Psi)^-1. Each
//!   Ritz subspace holds less compliance than the next, so this bound lies below that of
//!   any Craig-Bampton basis whose boundary holds these dofs, whatever its fixed-interface
//!   modes, and below the full model's.
//!
//! Directions: the disc's turn (circumferential, the way the pads break away) and radial.
//! Run with `cargo bench --bench weakening_bound`; results go to BENCHMARKS.md by hand.

use faer::linalg::solvers::Solve;
use groan::case;
use groan::discrete::Discretised;
use groan::fem::assembly::entries;
use groan::mesh::Point;
use groan::model::{node_position, project_on_surface, ContactMaster, Model};
use groan::statics::StuckBrake;
use std::time::Instant;

const ALPHA: f64 = -1.0 / 3.0;

/// The largest eigenvalue of the symmetric matrix D^1/2 S D^1/2 / dt (D_k = f_N |mu'(0)|).
fn bound(s: &nalgebra::DMatrix<f64>, d: &[f64], dt: f64) -> f64 {
    let n = d.len();
    let b = nalgebra::DMatrix::from_fn(n, n, |i, j| (d[i] * d[j]).sqrt() * 0.5 * (s[(i, j)] + s[(j, i)]) / dt);
    b.symmetric_eigenvalues().iter().copied().fold(0.0, f64::max)
}

fn main() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("cases/creep_groan_downhill.toml")).unwrap();
    let dir = std::env::temp_dir().join("groan-bench-weakening-bound");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("coarse.toml");
    std::fs::write(&path, text.replace("refinement = \"default\"", "refinement = \"coarse\"")).unwrap();
    let c = case::load(&path).expect("coarse case");
    let model = Model::build(&c).expect("model");
    let disc = Discretised::build(&model, None).expect("discretised model");
    let stuck = StuckBrake::solve(&model, &disc).expect("static clamp");
    let asm = &model.assembly;

    // the pressing nodes of the pairs whose law weakens: a row over full dofs per node and
    // direction (slave minus master point), and D_k
    let mut rows: [Vec<Vec<(usize, f64)>>; 2] = [Vec::new(), Vec::new()];
    let mut d = Vec::new();
    for pair in &model.contacts {
        let Some(law) = pair.friction.as_ref().map(groan::contact::friction::FrictionLaw::from) else { continue };
        let slope = law.slope(0.0).abs();
        let ContactMaster::Surface(master) = &pair.master else { continue };
        if slope == 0.0 {
            continue;
        }
        let (centre, axis) = disc.kinematics.spin_axis(master.part).expect("the disc turns");
        let axis = axis.normalize();
        let load = stuck.pair(&pair.name).expect("pair in the static solution");
        println!(
            "{}: {} of {} nodes pressing, {:.1} N; |mu'(0)| = {slope:.3} s/m",
            pair.name, load.pressing_nodes, load.slave_nodes, load.normal_force_n
        );
        for &(s, f_n, _) in &load.node_forces {
            let x = node_position(asm, s);
            let Some((w, _)) = project_on_surface(asm, master, x) else { continue };
            let arm = (x - centre) - axis * axis.dot(&(x - centre));
            let dirs: [Point; 2] = [axis.cross(&arm).normalize(), arm.normalize()];
            for (r, t) in rows.iter_mut().zip(dirs) {
                let mut row: Vec<(usize, f64)> = (0..3).map(|i| (3 * s + i, t[i])).collect();
                for &(m, wm) in &w {
                    row.extend((0..3).map(|i| (3 * m + i, -wm * t[i])));
                }
                r.push(row);
            }
            d.push(f_n * slope);
        }
    }
    let nr = d.len();
    // the rows over the free dofs, through T
    let pos = &disc.free_position;
    let nf = disc.free.len();
    let free_rows: [Vec<Vec<(usize, f64)>>; 2] = rows.clone().map(|rs| {
        rs.iter()
            .map(|row| {
                let mut out: Vec<(usize, f64)> = Vec::new();
                for &(a, ca) in row {
                    for &(q, t) in &disc.sys.t_rows[a] {
                        if pos[q] != usize::MAX {
                            out.push((pos[q], ca * t));
                        }
                    }
                }
                out
            })
            .collect()
    });
    // the boundary: every free dof a row touches
    let mut boundary: Vec<usize> = free_rows.iter().flatten().flatten().map(|&(p, _)| p).collect();
    boundary.sort_unstable();
    boundary.dedup();
    let nb = boundary.len();
    let mut at = vec![usize::MAX; nf];
    for (j, &p) in boundary.iter().enumerate() {
        at[p] = j;
    }
    println!("{nr} pressing nodes, {nf} free dofs, {nb} boundary dofs");
    let (k_e, m_e): (Vec<_>, Vec<_>) = (entries(&disc.k).collect(), entries(&disc.m).collect());

    // Psi: the static constraint modes, from K_s = K - s M with the boundary held
    let t0 = Instant::now();
    let s = groan::reduced::SHIFT;
    let held = k_e
        .iter()
        .copied()
        .chain(m_e.iter().map(|&(r, c, v)| (r, c, -s * v)))
        .filter(|&(r, c, _)| {
            let (pr, pc) = (pos[r], pos[c]);
            pr != usize::MAX && pc != usize::MAX && at[pr] == usize::MAX && at[pc] == usize::MAX
        })
        .chain(boundary.iter().map(|&p| (disc.free[p], disc.free[p], 1.0)));
    let ks_ii = disc.free_block(held).expect("K_ii");
    let llt = disc.factor_free(&ks_ii, "K_ii - s M_ii", "").expect("factor of K_ii");
    // the coupling columns -(K_ib - s M_ib) e_j, with 1 at the boundary dof itself
    let mut rhs = faer::Mat::<f64>::zeros(nf, nb);
    for (list, scale) in [(&k_e, 1.0), (&m_e, -s)] {
        for &(r, c, v) in list.iter() {
            let (pr, pc) = (pos[r], pos[c]);
            if pr == usize::MAX || pc == usize::MAX {
                continue;
            }
            if at[pr] == usize::MAX && at[pc] != usize::MAX {
                rhs[(pr, at[pc])] -= scale * v;
            }
        }
    }
    for (j, &p) in boundary.iter().enumerate() {
        rhs[(p, j)] = 1.0;
    }
    llt.solve_in_place(rhs.as_mut());
    let psi = rhs;
    // K Psi and M Psi over the free dofs, then the condensed matrices
    let product = |list: &[(usize, usize, f64)]| {
        let mut out = faer::Mat::<f64>::zeros(nf, nb);
        for &(r, c, v) in list {
            let (pr, pc) = (pos[r], pos[c]);
            if pr == usize::MAX || pc == usize::MAX {
                continue;
            }
            for j in 0..nb {
                out[(pr, j)] += v * psi[(pc, j)];
            }
        }
        psi.transpose() * out
    };
    let (k_g, m_g) = (product(&k_e), product(&m_e));
    println!("Guyan condensation: {:.1} s", t0.elapsed().as_secs_f64());
    // the rows on the boundary, dense
    let rb: [faer::Mat<f64>; 2] = free_rows.clone().map(|rs| {
        let mut r = faer::Mat::<f64>::zeros(nb, nr);
        for (i, row) in rs.iter().enumerate() {
            for &(p, c) in row {
                r[(at[p], i)] += c;
            }
        }
        r
    });

    println!("| step | full model: circumferential / radial | Guyan: circumferential / radial |");
    for dt in [5e-5, 2.5e-5, 1.25e-5, 6.25e-6, 3.125e-6, 1.5625e-6, 7.8125e-7, 3.90625e-7, 1.953125e-7] {
        let beta = 0.25 * (1.0 - ALPHA) * (1.0 - ALPHA);
        let (ck, cm) = (1.0 + ALPHA, 1.0 / (beta * dt * dt));
        // full: factor the step's matrix over the free dofs, solve each row
        let a = disc
            .free_block(k_e.iter().map(|&(r, c, v)| (r, c, ck * v)).chain(m_e.iter().map(|&(r, c, v)| (r, c, cm * v))))
            .expect("step matrix");
        let llt = disc.factor_free(&a, "the step's matrix", "").expect("factor");
        let full: Vec<f64> = free_rows
            .iter()
            .map(|rs| {
                let mut x = faer::Mat::<f64>::zeros(nf, nr);
                for (i, row) in rs.iter().enumerate() {
                    for &(p, c) in row {
                        x[(p, i)] += c;
                    }
                }
                let b = x.clone();
                llt.solve_in_place(x.as_mut());
                let sm = b.transpose() * &x;
                bound(&nalgebra::DMatrix::from_fn(nr, nr, |i, j| sm[(i, j)]), &d, dt)
            })
            .collect();
        // Guyan: the condensed step matrix, dense
        let ag = nalgebra::DMatrix::from_fn(nb, nb, |i, j| {
            ck * 0.5 * (k_g[(i, j)] + k_g[(j, i)]) + cm * 0.5 * (m_g[(i, j)] + m_g[(j, i)])
        });
        let chol = ag.cholesky().expect("condensed step matrix");
        let guyan: Vec<f64> = rb
            .iter()
            .map(|r| {
                let r = nalgebra::DMatrix::from_fn(nb, nr, |i, j| r[(i, j)]);
                let sm = r.transpose() * chol.solve(&r);
                bound(&sm, &d, dt)
            })
            .collect();
        println!("| {dt:.4e} s | {:.3} / {:.3} | {:.3} / {:.3} |", full[0], full[1], guyan[0], guyan[1]);
    }
}
