//! The friction law and the one friction rule every contact enforcement applies.
//!
//! The rule (Coulomb's, with a velocity-dependent coefficient): a contact point sticks
//! while the tangential force that holds it still lies inside the static cone,
//! |f_t| <= mu_s f_n; otherwise it slides, and the friction force is mu(v) f_n against the
//! sliding, v the sliding speed. Each enforcement computes its own trial force (an
//! impulse on lumped masses, a sticking spring, a block of the compliance matrix) and
//! asks [`rule`] which side of the cone it is on and with what coefficient it slides.

use crate::case;

/// A friction law mu(v), v the sliding speed (m/s). The case file's form is
/// [`case::FrictionLaw`]; this is what the contact kernels evaluate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FrictionLaw {
    /// mu(v) = mu_d + (mu_s - mu_d) exp(-decay v) (the paper's law, section 3.2).
    Exponential {
        /// mu_s.
        static_coefficient: f64,
        /// mu_d.
        dynamic_coefficient: f64,
        /// d, s/m.
        decay: f64,
    },
    /// Constant mu.
    Coulomb { coefficient: f64 },
    /// mu_s while sticking, mu_d while sliding (the classic stick-slip law).
    StaticDynamic { static_coefficient: f64, dynamic_coefficient: f64 },
}

impl From<&case::FrictionLaw> for FrictionLaw {
    fn from(law: &case::FrictionLaw) -> FrictionLaw {
        match *law {
            case::FrictionLaw::Exponential { static_coefficient, dynamic_coefficient, decay } => {
                FrictionLaw::Exponential { static_coefficient, dynamic_coefficient, decay }
            }
            case::FrictionLaw::Coulomb { coefficient } => FrictionLaw::Coulomb { coefficient },
            case::FrictionLaw::StaticDynamic { static_coefficient, dynamic_coefficient } => {
                FrictionLaw::StaticDynamic { static_coefficient, dynamic_coefficient }
            }
        }
    }
}

impl FrictionLaw {
    /// The friction coefficient at sliding speed `v` (m/s).
    pub fn mu(&self, v: f64) -> f64 {
        match *self {
            FrictionLaw::Exponential { static_coefficient, dynamic_coefficient, decay } => {
                dynamic_coefficient + (static_coefficient - dynamic_coefficient) * (-decay * v.abs()).exp()
            }
            FrictionLaw::Coulomb { coefficient } => coefficient,
            FrictionLaw::StaticDynamic { static_coefficient, dynamic_coefficient } => {
                if v == 0.0 {
                    static_coefficient
                } else {
                    dynamic_coefficient
                }
            }
        }
    }

    /// The slope d mu / d v at sliding speed `v` > 0 (s/m; negative where the law weakens
    /// with speed, zero for the laws that are constant while sliding).
    pub fn slope(&self, v: f64) -> f64 {
        match *self {
            FrictionLaw::Exponential { static_coefficient, dynamic_coefficient, decay } => {
                -(static_coefficient - dynamic_coefficient) * decay * (-decay * v.abs()).exp()
            }
            FrictionLaw::Coulomb { .. } | FrictionLaw::StaticDynamic { .. } => 0.0,
        }
    }

    /// The smallest and largest coefficient the law takes at any speed.
    pub fn range(&self) -> (f64, f64) {
        match *self {
            FrictionLaw::Exponential { static_coefficient: a, dynamic_coefficient: b, .. }
            | FrictionLaw::StaticDynamic { static_coefficient: a, dynamic_coefficient: b } => (a.min(b), a.max(b)),
            FrictionLaw::Coulomb { coefficient } => (coefficient, coefficient),
        }
    }

    /// The static coefficient, mu(0) (the same bits as `mu(0.0)`, without the exponential).
    pub fn static_mu(&self) -> f64 {
        match *self {
            FrictionLaw::Exponential { static_coefficient, dynamic_coefficient, .. } => {
                dynamic_coefficient + (static_coefficient - dynamic_coefficient)
            }
            FrictionLaw::Coulomb { coefficient } => coefficient,
            FrictionLaw::StaticDynamic { static_coefficient, .. } => static_coefficient,
        }
    }
}

/// A friction law as one step sees it at one contact point, with the friction memory
/// of [`case::Contact`]'s `friction_memory` tau (s): the coefficient relaxes towards
/// law.mu(v) with time constant tau, d mu / dt = (law.mu(v) - mu) / tau, taken over a
/// step dt by implicit Euler from the point's coefficient mu_0 at the start of the step:
/// mu = (tau mu_0 + dt law.mu(v)) / (tau + dt) = carried + share law.mu(v), v the
/// end-of-step sliding speed. Its static cone is the same combination at v = 0. With tau =
/// 0 (the paper's law, instantaneous) carried = 0 and share = 1, and every value has the
/// bits of the law's own.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepLaw {
    pub law: FrictionLaw,
    /// tau mu_0 / (tau + dt).
    carried: f64,
    /// dt / (tau + dt).
    share: f64,
}

impl From<FrictionLaw> for StepLaw {
    fn from(law: FrictionLaw) -> StepLaw {
        StepLaw { law, carried: 0.0, share: 1.0 }
    }
}

impl StepLaw {
    /// The law over a step `dt` (s) with memory `tau` (s) from coefficient `mu_0`.
    pub fn over_step(law: FrictionLaw, tau: f64, dt: f64, mu_0: f64) -> StepLaw {
        if tau <= 0.0 {
            return law.into();
        }
        StepLaw { law, carried: tau * mu_0 / (tau + dt), share: dt / (tau + dt) }
    }

    /// The end-of-step coefficient at sliding speed `v` (m/s).
    pub fn mu(&self, v: f64) -> f64 {
        self.carried + self.share * self.law.mu(v)
    }

    /// d mu / d v at `v` (s/m): the law's slope times the step's share.
    pub fn slope(&self, v: f64) -> f64 {
        self.share * self.law.slope(v)
    }

    /// The static cone's coefficient this step.
    pub fn static_mu(&self) -> f64 {
        self.carried + self.share * self.law.static_mu()
    }

    /// The smallest and largest coefficient this step can take.
    pub fn range(&self) -> (f64, f64) {
        let (lo, hi) = self.law.range();
        (self.carried + self.share * lo, self.carried + self.share * hi)
    }
}

/// Which side of the friction cone a contact point is on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Friction {
    /// The trial force holds: the point sticks.
    Stick,
    /// The point slides, with this coefficient mu(v).
    Slip { mu: f64 },
    /// No friction law: the point slides freely.
    Frictionless,
}

/// The one friction rule: a point pressed with normal force `normal` (N, > 0), whose
/// trial tangential force (the force that would hold it still) has magnitude `trial`
/// (N), sticks while `trial <= mu_s normal`; otherwise it slides with mu(v), v =
/// `speed()` (m/s, asked only then).
pub fn rule(law: Option<&StepLaw>, trial: f64, normal: f64, speed: impl FnOnce() -> f64) -> Friction {
    match law {
        None => Friction::Frictionless,
        Some(law) if trial <= law.static_mu() * normal => Friction::Stick,
        Some(law) => Friction::Slip { mu: law.mu(speed()) },
    }
}

/// The paper's law (section 3.2), for the contact kernels' tests.
#[cfg(test)]
pub(crate) const PAPERS_LAW: FrictionLaw =
    FrictionLaw::Exponential { static_coefficient: 0.3283, dynamic_coefficient: 0.2925, decay: 81.3 };

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_law_lies_between_its_coefficients_at_creep_speed() {
        let law = FrictionLaw::from(&case::FrictionLaw::Exponential {
            static_coefficient: 0.3283,
            dynamic_coefficient: 0.2925,
            decay: 81.3,
        });
        // 22 mm/s: the sliding speed of 0.2 rad/s at 0.11 m
        let mu = law.mu(0.022);
        assert!((mu - 0.2985).abs() < 1e-4, "{mu}");
        assert_eq!(law.static_mu(), 0.3283);
    }

    #[test]
    fn the_rule_sticks_inside_the_static_cone_and_slides_outside_it() {
        let law = FrictionLaw::StaticDynamic { static_coefficient: 0.4, dynamic_coefficient: 0.3 };
        let never = || -> f64 { unreachable!("a sticking point has no sliding speed") };
        assert_eq!(rule(Some(&law.into()), 39.9, 100.0, never), Friction::Stick);
        assert_eq!(rule(Some(&law.into()), 40.0, 100.0, never), Friction::Stick);
        assert_eq!(rule(Some(&law.into()), 40.1, 100.0, || 0.5), Friction::Slip { mu: 0.3 });
        assert_eq!(rule(None, 0.0, 100.0, || 0.0), Friction::Frictionless);
    }

    #[test]
    fn the_slope_is_the_derivative_of_the_law() {
        let law = PAPERS_LAW;
        for v in [1e-4, 1e-3, 0.02, 0.1] {
            let h = v * 1e-5;
            let fd = (law.mu(v + h) - law.mu(v - h)) / (2.0 * h);
            assert!((law.slope(v) - fd).abs() < 1e-6 * fd.abs(), "{v}: {} vs {fd}", law.slope(v));
        }
        // at rest the paper's law weakens at (mu_s - mu_d) d = 2.91 s/m
        assert!((law.slope(0.0) + 0.0358 * 81.3).abs() < 1e-9);
        assert_eq!(FrictionLaw::Coulomb { coefficient: 0.2 }.slope(0.01), 0.0);
    }

    #[test]
    fn the_static_coefficient_is_mu_at_rest_to_the_bit() {
        for law in [
            PAPERS_LAW,
            FrictionLaw::Coulomb { coefficient: 0.2 },
            FrictionLaw::StaticDynamic { static_coefficient: 0.4, dynamic_coefficient: 0.3 },
        ] {
            assert_eq!(law.static_mu().to_bits(), law.mu(0.0).to_bits(), "{law:?}");
        }
    }

    #[test]
    fn without_memory_the_step_law_is_the_law_to_the_bit() {
        for tau in [0.0, -1.0] {
            let l = StepLaw::over_step(PAPERS_LAW, tau, 2.5e-5, 0.2925);
            for v in [0.0, 1e-4, 3e-3, 0.1] {
                assert_eq!(l.mu(v).to_bits(), PAPERS_LAW.mu(v).to_bits());
                assert_eq!(l.slope(v).to_bits(), PAPERS_LAW.slope(v).to_bits());
            }
            assert_eq!(l.static_mu().to_bits(), PAPERS_LAW.static_mu().to_bits());
            assert_eq!(l.range(), PAPERS_LAW.range());
        }
    }

    /// Sliding at a constant speed from mu_s, the memory's coefficient relaxes to the
    /// law's as exp(-t / tau), to the first order in dt / tau of implicit Euler, and
    /// its slope in the end-of-step speed is the law's times dt / (tau + dt).
    #[test]
    fn with_memory_the_coefficient_relaxes_to_the_laws_with_its_time_constant() {
        let (tau, dt, v) = (2e-4, 1e-6, 5e-3);
        let target = PAPERS_LAW.mu(v);
        let mut mu = PAPERS_LAW.static_mu();
        for step in 1..=400 {
            let l = StepLaw::over_step(PAPERS_LAW, tau, dt, mu);
            assert!((l.slope(v) - PAPERS_LAW.slope(v) * dt / (tau + dt)).abs() < 1e-15);
            let (lo, hi) = l.range();
            assert!(lo <= l.mu(v) && l.mu(v) <= hi && hi <= l.static_mu() + 1e-15);
            mu = l.mu(v);
            let exact = target + (PAPERS_LAW.static_mu() - target) * (-(step as f64) * dt / tau).exp();
            let gap = PAPERS_LAW.static_mu() - target;
            assert!((mu - exact).abs() < 0.01 * gap, "step {step}: {mu} against {exact}");
        }
        // a stuck point's cone heals back towards mu_s
        let l = StepLaw::over_step(PAPERS_LAW, tau, tau, PAPERS_LAW.mu(1.0));
        assert!((l.static_mu() - 0.5 * (PAPERS_LAW.static_mu() + PAPERS_LAW.mu(1.0))).abs() < 1e-15);
    }
}
