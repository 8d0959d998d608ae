//! The reduced-order model of the discretised linear system (issue 18): the normal modes
//! of the whole assembled system (ties, couplings, springs, bushings, reference points,
//! the disc in its spin frame; contact open, driven dofs held) below a cutoff frequency,
//! and the exact static residual flexibility of the modes left out, at whatever dofs a
//! contact node or a load touches (MacNeal's residual flexibility):
//!
//! u = Phi eta + R f,   R = (K - s M)^-1 - sum_k phi_k phi_k^T / (omega_k^2 - s),
//!
//! Phi the mass-normalised modes (omega_k below the cutoff), f the forces the modes do not
//! carry dynamically (contact forces, and loads), s a small negative shift (so that
//! K - s M is positive definite while the pads float with the contact open; R then
//! errs from the static flexibility of the left-out modes by s / omega^2 < 1e-6 of it).
//! Every contact node stays a physical dof: its displacement is the modes' plus the
//! residual's, and the contact compliance follows from both. The residual part carries no
//! mass of its own: it follows the contact force quasi-statically.
//!
//! Residual columns are solved for on demand (one pair of triangular solves with the
//! factor of K - s M per column, as the implicit path's compliance columns) and never
//! stored at full length by this module.

pub mod cache;
pub mod propagate;
pub mod settings;
pub mod transient;

use crate::contact::compliance::SparseVector;
use crate::discrete::free::{scatter_columns, solve_batch, solve_batch_free, FreeFactor};
use crate::discrete::{DiscreteError, Discretised};
use crate::fem::assembly::Sparse;
use crate::modal::{modes_below, ModalError};
use cache::{CacheKey, Lookup};
pub use settings::{ReductionMass, ReductionSettings, ANALYSIS_BAND_TOP_HZ};
use std::path::{Path, PathBuf};

/// Rows of a residual column corrected at once by [`Reduced::residual_columns`]: the kept
/// modes' rows of such a run (62 modes: 250 kB) stay in a core's cache for the batch.
const RESIDUAL_ROWS: usize = 512;

/// The shift s of K - s M, (rad/s)^2: -(2 pi 1 Hz)^2, below every elastic mode and
/// (relative to the cutoff's omega^2) small enough that the residual flexibility is the
/// static one to s / omega_c^2 ~ 4e-8.
pub const SHIFT: f64 = -(2.0 * std::f64::consts::PI) * (2.0 * std::f64::consts::PI);

/// A linear damping of full velocities (m/s): adds its resisting forces (N) into the
/// second argument.
pub type VelocityDamping<'a> = &'a dyn Fn(&[f64], &mut [f64]);

/// Why a reduced model cannot be built.
#[derive(Debug, thiserror::Error)]
pub enum ReducedError {
    #[error(
        "the reduction's cutoff {cutoff_hz} Hz lies below the analysis band, which reaches {band_hz} Hz: \
         raise the cutoff to at least {band_hz} Hz (5000 Hz is the default)"
    )]
    CutoffBelowBand { cutoff_hz: f64, band_hz: f64 },
    #[error("the reduction's cutoff is infinite: that keeps every mode of the model; give a frequency (5000 Hz is the default)")]
    CutoffInfinite,
    #[error(transparent)]
    Discrete(#[from] DiscreteError),
    #[error("the modes of the reduction: {0}")]
    Modal(#[from] ModalError),
    #[error("the residual flexibility at the stuck contact nodes is singular: {0}")]
    Singular(&'static str),
}

/// The modes of a discretised model below a cutoff, with the factor for its residual
/// flexibility.
pub struct Reduced {
    /// The cutoff, Hz.
    pub cutoff_hz: f64,
    /// omega_k^2 of each kept mode, (rad/s)^2, ascending.
    pub eigenvalues: Vec<f64>,
    /// Each kept mode's mass-normalised shape over the free dofs (in the discretised
    /// model's free order).
    pub shapes: Vec<Vec<f64>>,
    factor: FreeFactor,
}

/// The block over the free dofs of a reduced sparse matrix.
fn free_block_of(disc: &Discretised, a: &Sparse) -> Result<Sparse, DiscreteError> {
    disc.free_block(crate::fem::assembly::entries(a))
}

/// What became of a reduction's cache file.
#[derive(Debug, Clone, PartialEq)]
pub enum CacheUse {
    /// No cache was asked for.
    None,
    /// The modes were read from this file.
    Read(PathBuf),
    /// The modes were built and written to this file; it held another reduction before
    /// (why it could not be used), or none.
    Written { path: PathBuf, replaced: Option<String> },
    /// The modes were built but could not be written (why); the run goes on without.
    NotWritten { path: PathBuf, replaced: Option<String>, why: String },
}

/// Checks a cutoff against the analysis band.
fn check_cutoff(cutoff_hz: f64) -> Result<(), ReducedError> {
    if cutoff_hz == f64::INFINITY {
        return Err(ReducedError::CutoffInfinite);
    }
    if !(cutoff_hz >= ANALYSIS_BAND_TOP_HZ) {
        return Err(ReducedError::CutoffBelowBand { cutoff_hz, band_hz: ANALYSIS_BAND_TOP_HZ });
    }
    Ok(())
}

impl Reduced {
    /// [`Reduced::build`], with the modes read from the cache file `file` when it holds
    /// this model's at this cutoff (built by this version of groan), and written there
    /// otherwise (replacing what it held).
    pub fn build_cached(
        disc: &Discretised,
        settings: &ReductionSettings,
        file: Option<&Path>,
    ) -> Result<(Reduced, CacheUse), ReducedError> {
        check_cutoff(settings.cutoff_hz)?;
        let Some(file) = file else { return Ok((Reduced::build(disc, settings)?, CacheUse::None)) };
        let key = CacheKey::of(disc, settings.cutoff_hz);
        let replaced = match cache::read(file, &key, disc.free.len()) {
            Lookup::Hit(modes) => {
                let (k, m) = (free_block_of(disc, &disc.k)?, free_block_of(disc, &disc.m)?);
                let shifted = crate::modal::shifted(&k, &m, SHIFT).map_err(DiscreteError::from)?;
                let factor =
                    disc.factor_free(&shifted, "K - s M of the reduction", "a free dof without mass or stiffness")?;
                let red = Reduced {
                    cutoff_hz: settings.cutoff_hz,
                    eigenvalues: modes.eigenvalues,
                    shapes: modes.shapes,
                    factor,
                };
                return Ok((red, CacheUse::Read(file.to_path_buf())));
            }
            Lookup::Missing => None,
            Lookup::Stale(why) => Some(why),
        };
        let red = Reduced::build(disc, settings)?;
        let path = file.to_path_buf();
        let used = match cache::write(file, &key, &red.eigenvalues, &red.shapes) {
            Ok(()) => {
                cache::prune_variants(file, cache::KEPT_VARIANTS);
                CacheUse::Written { path, replaced }
            }
            Err(e) => CacheUse::NotWritten { path, replaced, why: e.to_string() },
        };
        Ok((red, used))
    }

    /// The modes of `disc` (contact open, driven dofs held) below the settings' cutoff.
    pub fn build(disc: &Discretised, settings: &ReductionSettings) -> Result<Reduced, ReducedError> {
        let cutoff_hz = settings.cutoff_hz;
        check_cutoff(cutoff_hz)?;
        let (k, m) = (free_block_of(disc, &disc.k)?, free_block_of(disc, &disc.m)?);
        let (modes, factor) = modes_below(&k, &m, cutoff_hz, SHIFT, 40)?;
        let eigenvalues = modes.iter().map(|md| md.eigenvalue).collect();
        let shapes = modes.into_iter().map(|md| md.shape).collect();
        Ok(Reduced { cutoff_hz, eigenvalues, shapes, factor })
    }

    /// Leaves out of the kept modes those above `omega_max` (rad/s): the residual
    /// flexibility then carries them, quasi-statically and exactly in statics. Returns
    /// how many were left out.
    pub fn keep_below(&mut self, omega_max: f64) -> usize {
        let keep = self.eigenvalues.iter().take_while(|&&l| l <= omega_max * omega_max).count();
        let dropped = self.eigenvalues.len() - keep;
        self.eigenvalues.truncate(keep);
        self.shapes.truncate(keep);
        dropped
    }

    /// Number of kept modes.
    pub fn modes(&self) -> usize {
        self.eigenvalues.len()
    }

    /// The kept modes' frequencies, Hz (negative round-off of rigid modes as 0).
    pub fn frequencies_hz(&self) -> Vec<f64> {
        self.eigenvalues.iter().map(|&l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI)).collect()
    }

    /// The modal forces phi_k^T b of a sparse reduced force `b` (N; driven dofs left out).
    pub fn modal_force(&self, disc: &Discretised, b: &[(usize, f64)]) -> Vec<f64> {
        let pos = &disc.free_position;
        self.shapes
            .iter()
            .map(|phi| b.iter().filter(|&&(d, _)| pos[d] != usize::MAX).map(|&(d, w)| w * phi[pos[d]]).sum())
            .collect()
    }

    /// The modal damping matrix Phi^T C Phi (1/s, unit modal masses): the discrete
    /// dampers (spring-dampers, bushings), Rayleigh damping (alpha I + beta Omega^2 on the
    /// consistent mass and stiffness) and, given `bulk` (the forces, N, of a linear
    /// damping of full velocities, m/s, added into its second argument, resisting, as
    /// the explicit path's bulk viscosity), that damping projected on the modes exactly.
    /// Non-proportional: it couples the modes.
    pub fn modal_damping(&self, disc: &Discretised, bulk: Option<VelocityDamping>) -> nalgebra::DMatrix<f64> {
        let m = self.modes();
        let n = disc.dofs();
        let reduced = |k: usize| {
            let mut q = vec![0.0; n];
            for (i, &d) in disc.free.iter().enumerate() {
                q[d] = self.shapes[k][i];
            }
            q
        };
        let shapes: Vec<Vec<f64>> = (0..m).map(reduced).collect();
        let (alpha, beta) = disc.rayleigh;
        let mut c = nalgebra::DMatrix::<f64>::zeros(m, m);
        for l in 0..m {
            let mut cphi = vec![0.0; n];
            crate::fem::assembly::matvec(&disc.c, &shapes[l], &mut cphi);
            for k in 0..m {
                c[(k, l)] = shapes[k].iter().zip(&cphi).map(|(a, b)| a * b).sum::<f64>();
            }
            c[(l, l)] += alpha + beta * self.eigenvalues[l];
        }
        if let Some(bulk) = bulk {
            let full: Vec<Vec<f64>> = shapes.iter().map(|q| disc.sys.expand(q)).collect();
            for l in 0..m {
                let mut f = vec![0.0; full[l].len()];
                bulk(&full[l], &mut f);
                for k in 0..m {
                    c[(k, l)] -= full[k].iter().zip(&f).map(|(a, b)| a * b).sum::<f64>();
                }
            }
        }
        (&c + c.transpose()) * 0.5
    }

    /// The residual flexibility R b of each sparse reduced force of `batch`, as full
    /// reduced vectors (m; zero on driven dofs).
    pub fn residual_batch(&self, disc: &Discretised, batch: &[SparseVector]) -> Vec<Vec<f64>> {
        self.residual_columns(&disc.free, &disc.free_position, batch)
    }

    /// [`Reduced::residual_batch`] given the discretised model's free dofs `free` and
    /// each reduced dof's position among them `pos`.
    pub fn residual_columns(&self, free: &[usize], pos: &[usize], batch: &[SparseVector]) -> Vec<Vec<f64>> {
        let mut sol = solve_batch_free(&self.factor, free, pos, batch);
        let coefficients: Vec<Vec<f64>> = batch.iter().map(|b| self.modal_coefficients(pos, b)).collect();
        // each entry less the modes' terms in the modes' order, as the reference does, over
        // runs of rows short enough that the modes' rows stay in cache for all columns
        let n = free.len();
        for lo in (0..n).step_by(RESIDUAL_ROWS) {
            let hi = (lo + RESIDUAL_ROWS).min(n);
            for (j, c) in coefficients.iter().enumerate() {
                let col = &mut sol.col_as_slice_mut(j)[lo..hi];
                for (phi, &ck) in self.shapes.iter().zip(c) {
                    if ck != 0.0 {
                        for (x, p) in col.iter_mut().zip(&phi[lo..hi]) {
                            *x -= ck * p;
                        }
                    }
                }
            }
        }
        scatter_columns(&sol, free, pos.len())
    }

    /// Each kept mode's coefficient in the residual flexibility's correction of the
    /// sparse force `b`: phi_k . b / (omega_k^2 - s).
    fn modal_coefficients(&self, pos: &[usize], b: &SparseVector) -> Vec<f64> {
        self.shapes
            .iter()
            .zip(&self.eigenvalues)
            .map(|(phi, &l)| {
                let g: f64 = b.iter().filter(|&&(d, _)| pos[d] != usize::MAX).map(|&(d, w)| w * phi[pos[d]]).sum();
                g / (l - SHIFT)
            })
            .collect()
    }

    /// The kept reference of [`Reduced::residual_columns`]: each column corrected mode
    /// after mode over its whole length. The fast one gives the same bits
    /// (`tests/reduced_model.rs`).
    pub fn residual_columns_reference(&self, free: &[usize], pos: &[usize], batch: &[SparseVector]) -> Vec<Vec<f64>> {
        let mut cols = solve_batch(&self.factor, free, pos, batch);
        for (b, col) in batch.iter().zip(cols.iter_mut()) {
            for (phi, c) in self.shapes.iter().zip(self.modal_coefficients(pos, b)) {
                if c != 0.0 {
                    for (i, &d) in free.iter().enumerate() {
                        col[d] -= c * phi[i];
                    }
                }
            }
        }
        cols
    }

    /// The residual flexibility R f of a dense reduced force `f` (N; driven dofs left
    /// out) as a full reduced vector (m; zero on driven dofs): one pair of triangular
    /// solves with the factor of K - s M, less the kept modes' share.
    pub fn residual_dense(&self, disc: &Discretised, f: &[f64]) -> Vec<f64> {
        let mut out = disc.solve_free_serial(&self.factor, f);
        let g: Vec<f64> =
            self.shapes.iter().map(|phi| disc.free.iter().zip(phi).map(|(&d, p)| p * f[d]).sum()).collect();
        for ((phi, &l), gk) in self.shapes.iter().zip(&self.eigenvalues).zip(g) {
            let c = gk / (l - SHIFT);
            if c != 0.0 {
                for (o, p) in out.iter_mut().zip(phi) {
                    *o -= c * p;
                }
            }
        }
        let mut full = vec![0.0; disc.dofs()];
        for (i, &d) in disc.free.iter().enumerate() {
            full[d] = out[i];
        }
        full
    }

    /// The natural frequencies (Hz, ascending) of the reduced model with the scalar
    /// constraints `rows` (sparse rows over reduced dofs: each a relative displacement
    /// held at zero, as stuck contact holds a slave node to its master point) imposed
    /// through the residual flexibility: with u = Phi eta + R G^T l and G u = 0,
    /// l = -(G R G^T)^-1 G Phi eta, so the modal stiffness becomes
    /// Omega^2 + (G Phi)^T (G R G^T)^-1 (G Phi) (unit modal masses). Rows that depend on
    /// others are dropped by the pseudo-inverse.
    pub fn constrained_frequencies(&self, disc: &Discretised, rows: &[SparseVector]) -> Result<Vec<f64>, ReducedError> {
        let (m, r) = (self.modes(), rows.len());
        let pos = &disc.free_position;
        let b = nalgebra::DMatrix::<f64>::from_fn(r, m, |i, k| {
            rows[i]
                .iter()
                .filter(|&&(d, _)| pos[d] != usize::MAX)
                .map(|&(d, w)| w * self.shapes[k][pos[d]])
                .sum::<f64>()
        });
        let mut w = nalgebra::DMatrix::<f64>::zeros(r, r);
        for (chunk, block) in rows.chunks(64).enumerate() {
            let cols = self.residual_batch(disc, block);
            for (j, col) in cols.iter().enumerate() {
                for i in 0..r {
                    w[(i, 64 * chunk + j)] = rows[i].iter().map(|&(d, c)| c * col[d]).sum::<f64>();
                }
            }
        }
        let w = (&w + w.transpose()) * 0.5;
        let eig = w.symmetric_eigen();
        let top = eig.eigenvalues.iter().copied().fold(0.0, f64::max);
        if !(top > 0.0) {
            return Err(ReducedError::Singular("no constraint row moves under a force"));
        }
        let inv_d = eig.eigenvalues.map(|d| if d > 1e-12 * top { 1.0 / d } else { 0.0 });
        let winv = &eig.eigenvectors * nalgebra::DMatrix::from_diagonal(&inv_d) * eig.eigenvectors.transpose();
        let mut ks: nalgebra::DMatrix<f64> = b.transpose() * winv * &b;
        for k in 0..m {
            ks[(k, k)] += self.eigenvalues[k];
        }
        let ks = (&ks + ks.transpose()) * 0.5;
        let mut f: Vec<f64> = ks
            .symmetric_eigen()
            .eigenvalues
            .iter()
            .map(|&l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI))
            .collect();
        f.sort_by(f64::total_cmp);
        Ok(f)
    }
}

/// The stuck-contact rows of a discretised model's surface pairs at the undeformed
/// placement: three per paired slave node that touches its master (within
/// [`TOUCHING`](crate::contact::pairing::TOUCHING)) (its displacement less its master point's,
/// along x, y and z), over reduced dofs, as sparse rows.
pub fn stuck_rows(disc: &mut Discretised) -> Vec<SparseVector> {
    let q = vec![0.0; disc.dofs()];
    let mut rows = Vec::new();
    let Discretised { contacts, kinematics, sys, .. } = disc;
    let pl = kinematics.placement(sys, &q);
    for pair in contacts.iter_mut() {
        let crate::contact::ContactPair::Surface(pair) = pair else { continue };
        pair.refresh_grid(&pl, &q);
        for (k, pairing) in pair.pair_all(&pl, &q).into_iter().enumerate() {
            // only slaves that touch their master, as the full model's stuck ties take them
            let Some(p) = pairing.filter(|p| p.projection.gap.abs() <= crate::contact::pairing::TOUCHING) else {
                continue;
            };
            let g = pair.slaves[k].dofs.node;
            let face = pair.face_nodes(p.face);
            rows.extend(crate::contact::pairing::master_point_rows(sys, g, face, &p.projection.weights));
        }
    }
    rows
}
