//! Closed penalty pairs made part of the linear model (`[[contacts]] tie_touching`): a
//! penalty pair's slave nodes that touch their master at the start (within [`TOUCHING`])
//! are tied to their master point by the pair's own springs, k A along the normal and,
//! when the pair has friction, the same along the face (the sticking spring of
//! [`super::penalty`]), added to the stiffness instead of solved as contact. While such a
//! node stays pressed and stuck the penalty contact gives it exactly these forces, so the
//! tie changes nothing; [`TieCheck`] watches every step for the two ways it can stop
//! holding (the spring pulling, or its face force above mu_s times its normal force), and
//! the run reports them. The others of the pair's nodes stay in the contact problem.

use super::friction::FrictionLaw;
use super::pairing::{master_point_rows, SurfacePair, TOUCHING};
use crate::contact::compliance::SparseVector;
use crate::fem::system::System;
use crate::kinematics::Placement;
use crate::mesh::Point;
use faer::sparse::Triplet;

/// One tied slave node.
#[derive(Debug, Clone)]
pub struct PenaltyTie {
    /// The contact pair's index in the case.
    pub pair: usize,
    /// The slave's global node.
    pub node: usize,
    /// The slave's displacement less its master point's, along x, y and z, over reduced
    /// dofs.
    pub rows: [SparseVector; 3],
    /// The full dofs the rows read (the slave's and its master face's nodes').
    pub full_dofs: Vec<usize>,
    /// The master face's outward normal at the master point.
    pub normal: Point,
    /// The gap at the start (negative: penetration), m.
    pub gap: f64,
    /// k A, N/m.
    pub stiffness: f64,
    /// Whether the spring acts along the face too (the pair has friction).
    pub tangential: bool,
    /// The static friction coefficient (0 without friction).
    pub mu_s: f64,
}

/// A tied node's spring forces on the slave at reduced displacements `q`: the normal
/// force (N, positive pressing) and the force along the face (N).
pub fn tie_forces(t: &PenaltyTie, q: &[f64]) -> (f64, Point) {
    let d = Point::new(row_value(&t.rows[0], q), row_value(&t.rows[1], q), row_value(&t.rows[2], q));
    let along = d.dot(&t.normal);
    let normal = -t.stiffness * (t.gap + along);
    let face = if t.tangential { -(d - t.normal * along) * t.stiffness } else { Point::zeros() };
    (normal, face)
}

fn row_value(row: &SparseVector, q: &[f64]) -> f64 {
    row.iter().map(|&(d, w)| w * q[d]).sum()
}

/// Ties the slave nodes of the penalty pair `pair` (index `index` in the case, springs of
/// `stiffness` Pa/m) that touch their master at the undeformed placement `pl`, and leaves
/// them out of the pair. Returns the ties.
pub fn tie_touching(
    sys: &System,
    pl: &Placement,
    pair: &mut SurfacePair,
    index: usize,
    stiffness: f64,
) -> Vec<PenaltyTie> {
    let q = vec![0.0; sys.reduced_dofs];
    pair.refresh_grid(pl, &q);
    let mu_s = pair.law.as_ref().map_or(0.0, FrictionLaw::static_mu);
    let mut ties = Vec::new();
    let mut keep = Vec::new();
    for (k, pairing) in pair.pair_all(pl, &q).into_iter().enumerate() {
        let Some(p) = pairing.filter(|p| p.projection.gap.abs() <= TOUCHING) else {
            keep.push(true);
            continue;
        };
        keep.push(false);
        let g = pair.slaves[k].dofs.node;
        let face = pair.face_nodes(p.face).to_vec();
        let rows = master_point_rows(sys, g, &face, &p.projection.weights);
        let full_dofs = std::iter::once(g).chain(face.iter().copied()).flat_map(|n| 3 * n..3 * n + 3).collect();
        ties.push(PenaltyTie {
            pair: index,
            node: g,
            rows,
            full_dofs,
            normal: pl.to_global(face[0], p.projection.normal),
            gap: p.projection.gap,
            stiffness: stiffness * pair.slaves[k].area,
            tangential: pair.law.is_some(),
            mu_s,
        });
    }
    pair.keep_slaves(&keep);
    ties
}

/// What a run and `groan check` say of pair `pair`'s tied nodes after its slave count:
/// ", and N touching ones tied into the stiffness (start gaps within G m)", or nothing.
pub fn describe_tied(ties: &[PenaltyTie], pair: usize) -> String {
    let (count, gap) =
        ties.iter().filter(|t| t.pair == pair).fold((0, 0.0_f64), |(n, g), t| (n + 1, g.max(t.gap.abs())));
    if count == 0 {
        return String::new();
    }
    format!(", and {count} touching ones tied into the stiffness (start gaps within {gap:.1e} m)")
}

/// The ties' springs as stiffness triplets over reduced dofs, N/m: k A (I) on the
/// relative displacement of a tie with friction, k A n n^T of one without.
pub fn tie_triplets(ties: &[PenaltyTie]) -> Vec<Triplet<usize, usize, f64>> {
    let mut out = Vec::new();
    for t in ties {
        let mut add = |row: &SparseVector| {
            for &(a, wa) in row {
                for &(b, wb) in row {
                    out.push(Triplet::new(a, b, t.stiffness * wa * wb));
                }
            }
        };
        if t.tangential {
            t.rows.iter().for_each(&mut add);
        } else {
            let mut along: std::collections::BTreeMap<usize, f64> = Default::default();
            for (row, n) in t.rows.iter().zip(t.normal.iter()) {
                for &(d, w) in row {
                    *along.entry(d).or_default() += n * w;
                }
            }
            add(&along.into_iter().filter(|&(_, v)| v != 0.0).collect());
        }
    }
    out
}

/// Whether the ties held over a run: the largest ratio of a tied node's face force to
/// mu_s times its normal force, and the largest pull (a spring in tension), each with
/// when and where it was reached, and when one first stopped holding.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TieCheck {
    /// The largest |f_T| / (mu_s f_N) of a pressed tied node with friction so far.
    pub largest_ratio: f64,
    /// Its time (s) and node (global).
    pub ratio_at: Option<(f64, usize)>,
    /// The largest pull of a tied node's spring so far, N (0: none pulled).
    pub largest_pull: f64,
    pub pull_at: Option<(f64, usize)>,
    /// The first time (s) a tie stopped holding (a pull, or a ratio above 1), and the node.
    pub first_failure: Option<(f64, usize)>,
    /// The last time (s) one did not hold, and the node: the ties held from then on.
    #[serde(default)]
    pub last_failure: Option<(f64, usize)>,
}

impl TieCheck {
    /// Checks every tie at reduced displacements `q`, time `t` (s). Returns each pair's
    /// sums of the tied nodes' normal forces (N) and face forces (N, on the slaves),
    /// indexed by pair, for `pairs` pairs.
    pub fn check(&mut self, ties: &[PenaltyTie], q: &[f64], t: f64, pairs: usize) -> Vec<(f64, Point)> {
        let mut sums = vec![(0.0, Point::zeros()); pairs];
        for tie in ties {
            let (normal, face) = tie_forces(tie, q);
            sums[tie.pair].0 += normal;
            sums[tie.pair].1 += face;
            let mut failed = false;
            if normal < 0.0 {
                if -normal > self.largest_pull {
                    self.largest_pull = -normal;
                    self.pull_at = Some((t, tie.node));
                }
                failed = true;
            } else if tie.tangential && normal > 0.0 {
                let ratio = face.norm() / (tie.mu_s * normal);
                if ratio > self.largest_ratio {
                    self.largest_ratio = ratio;
                    self.ratio_at = Some((t, tie.node));
                }
                failed = ratio > 1.0;
            }
            if failed {
                self.first_failure.get_or_insert((t, tie.node));
                self.last_failure = Some((t, tie.node));
            }
        }
        sums
    }

    /// Whether every tie held.
    pub fn held(&self) -> bool {
        self.first_failure.is_none()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tie(tangential: bool) -> PenaltyTie {
        PenaltyTie {
            pair: 0,
            node: 7,
            // slave dofs 0..3, master point dofs 3..6
            rows: std::array::from_fn(|i| vec![(i, 1.0), (3 + i, -1.0)]),
            full_dofs: (0..6).collect(),
            normal: Point::new(0.0, 0.0, 1.0),
            gap: 0.0,
            stiffness: 1e6,
            tangential,
            mu_s: 0.5,
        }
    }

    #[test]
    fn a_pressed_tie_holds_until_its_face_force_passes_mu_s_times_its_normal_force() {
        let t = tie(true);
        let mut check = TieCheck::default();
        // slave 1 um into the master and 0.4 um along x: f_N = 1 N, f_T = 0.4 N
        let q = [0.4e-6, 0.0, -1e-6, 0.0, 0.0, 0.0];
        let sums = check.check(std::slice::from_ref(&t), &q, 0.1, 1);
        assert!((sums[0].0 - 1.0).abs() < 1e-12 && (sums[0].1.x + 0.4).abs() < 1e-12);
        assert!(check.held() && (check.largest_ratio - 0.8).abs() < 1e-12);
        let q = [0.6e-6, 0.0, -1e-6, 0.0, 0.0, 0.0];
        check.check(std::slice::from_ref(&t), &q, 0.2, 1);
        assert_eq!(check.first_failure, Some((0.2, 7)));
        assert!((check.largest_ratio - 1.2).abs() < 1e-12);
    }

    #[test]
    fn a_pulling_tie_fails_and_a_frictionless_one_has_no_face_force() {
        let t = tie(false);
        let mut check = TieCheck::default();
        let q = [5e-6, 0.0, 2e-6, 0.0, 0.0, 0.0];
        let sums = check.check(std::slice::from_ref(&t), &q, 0.3, 1);
        assert_eq!(sums[0].1, Point::zeros());
        assert!((check.largest_pull - 2.0).abs() < 1e-12);
        assert_eq!(check.first_failure, Some((0.3, 7)));
        // the frictionless tie's stiffness is along its normal only
        let k = tie_triplets(std::slice::from_ref(&t));
        assert!(k.iter().all(|e| e.row % 3 == 2 && e.col % 3 == 2));
        assert_eq!(tie_triplets(std::slice::from_ref(&tie(true))).len(), 12);
    }
}
