//! The paper's published values, that results are set beside (`groan report`): read from
//! `assets/paper_values.toml`, which is embedded in the binary, so they are the same from
//! any directory. Each value's section and figure are in that file.

use crate::signal::stages::StageKind;

/// The embedded `assets/paper_values.toml`.
pub const PAPER_VALUES_TOML: &str = include_str!("../../assets/paper_values.toml");

/// What the paper reports, to reproduce (DESIGN.md's table; the paper's sections 2.2, 3.3
/// and 4).
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperValues {
    /// The simulated span, s.
    pub simulated_s: f64,
    /// When the lining first slips relative to the disc, s.
    pub first_slip_s: f64,
    /// Stage A of the model with subsystems.
    pub stage_a: PaperStage,
    /// Stage B of the model with subsystems.
    pub stage_b: PaperStage,
    /// The benchmark model without subsystems.
    pub benchmark: PaperMotion,
    /// The system's modes related to the stages' fundamentals.
    pub system_modes: Vec<PaperMode>,
    /// The largest friction coefficients.
    pub friction_maximum: FrictionMaximum,
    /// The caliper acceleration's amplitude by axis.
    pub caliper_acceleration: AxisOrder,
    /// The road test's periodic stick-slip.
    pub road_test: Vec<RoadTestStage>,
}

/// A stage of the simulation: its span and motion.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperStage {
    /// s.
    pub start_s: f64,
    /// s.
    pub end_s: f64,
    pub kind: StageKind,
    /// Hz.
    pub fundamental_hz: f64,
}

/// A motion without a span: its kind and fundamental.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperMotion {
    pub kind: StageKind,
    /// Hz.
    pub fundamental_hz: f64,
}

/// A natural frequency of the system.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperMode {
    /// Hz.
    pub frequency_hz: f64,
    /// What moves, in the paper's words ("disc torsional", "caliper twist").
    pub name: String,
}

/// The largest friction coefficients (ratios).
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionMaximum {
    /// Of a single node of the friction face (microcosmic).
    pub single_node: f64,
    /// Of the lining's resultant (macroscopic).
    pub lining: f64,
}

/// An axis of the caliper's accelerometer (X tangential, Y radial, Z axial at the caliper).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    /// "X", "Y" or "Z".
    pub fn name(self) -> &'static str {
        match self {
            Axis::X => "X",
            Axis::Y => "Y",
            Axis::Z => "Z",
        }
    }
}

/// Which axis has the largest amplitude and which the smallest.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisOrder {
    pub largest: Axis,
    pub smallest: Axis,
}

/// Periodic stick-slip of the road test.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadTestStage {
    /// The road test's stages (of A to G) that show it.
    pub stages: String,
    pub kind: StageKind,
    /// Hz.
    pub fundamental_hz: f64,
}

impl PaperValues {
    /// The values of the embedded `assets/paper_values.toml`.
    pub fn published() -> Result<Self, toml::de::Error> {
        toml::from_str(PAPER_VALUES_TOML)
    }
}

impl PaperStage {
    /// As the paper states it: "0.9-1.6 s double-period 34 Hz".
    pub fn text(&self) -> String {
        format!("{}-{} s {} {} Hz", self.start_s, self.end_s, self.kind.name(), self.fundamental_hz)
    }
}

impl AxisOrder {
    /// "X largest, Y smallest".
    pub fn text(&self) -> String {
        format!("{} largest, {} smallest", self.largest.name(), self.smallest.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_file_parses_and_holds_the_papers_values() {
        let p = PaperValues::published().expect("assets/paper_values.toml parses");
        assert_eq!((p.simulated_s, p.first_slip_s), (2.2, 0.6));
        let a = PaperStage { start_s: 0.9, end_s: 1.6, kind: StageKind::DoublePeriod, fundamental_hz: 34.0 };
        let b = PaperStage { start_s: 1.8, end_s: 2.2, kind: StageKind::SinglePeriod, fundamental_hz: 78.0 };
        assert_eq!((&p.stage_a, &p.stage_b), (&a, &b));
        assert_eq!(p.benchmark, PaperMotion { kind: StageKind::SinglePeriod, fundamental_hz: 96.0 });
        let modes: Vec<(f64, &str)> = p.system_modes.iter().map(|m| (m.frequency_hz, m.name.as_str())).collect();
        assert_eq!(modes, [(29.4, "disc torsional"), (82.4, "caliper twist")]);
        assert_eq!(p.friction_maximum, FrictionMaximum { single_node: 0.328, lining: 0.31 });
        assert_eq!(p.caliper_acceleration, AxisOrder { largest: Axis::X, smallest: Axis::Y });
        let road: Vec<(StageKind, f64)> = p.road_test.iter().map(|s| (s.kind, s.fundamental_hz)).collect();
        assert_eq!(road, [(StageKind::DoublePeriod, 40.0), (StageKind::SinglePeriod, 86.0)]);
        // as `groan report` prints them
        assert_eq!(p.stage_a.text(), "0.9-1.6 s double-period 34 Hz");
        assert_eq!(p.stage_b.text(), "1.8-2.2 s single-period 78 Hz");
        assert_eq!(p.caliper_acceleration.text(), "X largest, Y smallest");
    }
}
