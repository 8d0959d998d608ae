//! Macroscopic slip of a lining, from its sampled tangential velocity and the disc's at
//! the friction radius: the lining slips when its speed relative to the disc exceeds
//! [`SLIP_THRESHOLD`] of the disc's speed (but at least [`SLIP_FLOOR`]), and sticks again
//! when the relative speed falls below half of that (hysteresis, so that noise at the
//! threshold does not count as cycles). Edge nodes slip long before: this is the whole
//! lining's slip. A stick-slip cycle is a return to sticking after a slip.
//!
//! The rule reads the lining's motion in the analysis band: both speeds smoothed by the
//! Gaussian whose gain is 1/2 at [`SLIP_BAND_HZ`]
//! ([`crate::signal::filter::gaussian_smooth`]: no phase shift, and no overshoot, so that
//! no ringing of the filter's own crosses the threshold or its hysteresis) before the
//! threshold, so that the kHz ringing of a lining that still creeps with the disc does
//! not count as its breakaway. Before breakaway on the coarse brake the
//! explicit reference's lining rings 4-7 times more than the reduced path's, broadband to
//! 2.5 kHz, and single 0.2 ms excursions of it crossed the unfiltered threshold 46-58 ms
//! before either path's lining left the disc. The first such excursion, unfiltered, is
//! kept beside it ([`LiningSlip::first_excursion`]).

/// Relative slip speed, as a fraction of the disc's speed, above which the lining slips.
pub const SLIP_THRESHOLD: f64 = 0.1;
/// The smallest relative slip speed that counts as slip, m/s: 1 mm/s. While the disc is
/// still held (its speed at the friction radius well below 1 mm/s before breakaway), the
/// linings settle tangentially under the rising clamp: 0.13 mm/s relative to the disc at
/// 6.8 ms of the pressure ramp on the default mesh, which a 0.1 mm/s floor took for the
/// first slip.
pub const SLIP_FLOOR: f64 = 1e-3;
/// The band in which the rule reads a lining's slip, Hz: the top of the analysis band of
/// creep groan (20-500 Hz, the spectrograms' 600 Hz).
pub const SLIP_BAND_HZ: f64 = crate::signal::ANALYSIS_BAND_TOP_HZ;

/// One lining's slip in a record.
#[derive(Debug, Clone, PartialEq)]
pub struct LiningSlip {
    /// The lining's contact pair, by name.
    pub lining: String,
    /// Its macroscopic slip in the analysis band.
    pub slip: SlipTracker,
    /// The first time its unfiltered relative speed crossed the threshold, s (at or
    /// before [`SlipTracker::first_slip`]).
    pub first_excursion: Option<f64>,
}

/// Tracks one lining's macroscopic slip over the samples.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SlipTracker {
    slipping: bool,
    /// Time of the first macroscopic slip, s.
    pub first_slip: Option<f64>,
    /// Returns to sticking after a slip.
    pub cycles: usize,
}

impl SlipTracker {
    /// Takes a sample: time (s), the disc's and the lining's tangential velocity (m/s).
    pub fn push(&mut self, t: f64, disc: f64, lining: f64) {
        let threshold = (SLIP_THRESHOLD * disc.abs()).max(SLIP_FLOOR);
        let rel = (lining - disc).abs();
        if !self.slipping && rel > threshold {
            self.slipping = true;
            self.first_slip.get_or_insert(t);
        } else if self.slipping && rel < 0.5 * threshold {
            self.slipping = false;
            self.cycles += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_the_first_slip_and_the_returns_to_sticking() {
        let mut s = SlipTracker::default();
        // held, then three slips of 2 ms in a 10 ms period, disc at 0.05 m/s
        for i in 0..400 {
            let t = i as f64 * 1e-4;
            let slipping = t > 0.01 && (t * 100.0).fract() < 0.2;
            s.push(t, 0.05, if slipping { 0.0 } else { 0.05 });
        }
        assert!((s.first_slip.unwrap() - 0.0101).abs() < 2e-4, "{:?}", s.first_slip);
        assert_eq!(s.cycles, 3);
    }
}
