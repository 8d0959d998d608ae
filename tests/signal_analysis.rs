//! The signal analyses on synthetic records with known answers: a glued record of a
//! stick-slip sawtooth, a two-period signal, aperiodic impulses and quiet, with noise;
//! coherence of related and unrelated channels; the A-weighting against IEC 61672-1.

mod common;

use groan::signal::analysis::{analyze_channel, Settings};
use groan::signal::spectrum::{coherence, Frames, Window};
use groan::signal::stages::StageKind;
use groan::signal::weighting::a_weighting_db;

use common::{glued_record, Lcg, RATE};

#[test]
fn a_glued_record_splits_into_its_stages_with_their_fundamentals() {
    // as a velocity-like signal (analysed as it is) and as an acceleration (analysed on
    // its integral, whose maxima are the same events)
    for (seed, unit) in [(1, "m/s"), (2, "m/s"), (3, "m/s"), (1, "m/s^2"), (4, "m/s^2")] {
        let x = glued_record(seed);
        let a = analyze_channel("caliper x", unit, &x, RATE, 0.0, &Settings::for_rate(RATE));
        let st = &a.stages;
        let kinds: Vec<StageKind> = st.iter().map(|s| s.kind).collect();
        assert_eq!(
            kinds,
            [StageKind::SinglePeriod, StageKind::DoublePeriod, StageKind::Aperiodic, StageKind::Quiet],
            "seed {seed} {unit}: {st:#?}"
        );
        for (s, (start, end)) in st.iter().zip([(0.0, 0.6), (0.6, 1.2), (1.2, 1.8), (1.8, 2.3)]) {
            assert!((s.start_s - start).abs() < 0.05 && (s.end_s - end).abs() < 0.05, "seed {seed}: {s:?}");
        }
        let f = |k: usize| st[k].fundamental_hz.unwrap();
        assert!((f(0) - 86.0).abs() < 1.0, "seed {seed}: sawtooth {}", f(0));
        assert!((f(1) - 40.0).abs() < 1.0, "seed {seed}: two-period {}", f(1));
        assert_eq!((st[2].fundamental_hz, st[3].fundamental_hz), (None, None));
        // the longest periodic stage is the sawtooth (0.6 s against 0.6 s: the first),
        // whose orders fall as 1/k
        let h = &a.harmonics;
        assert!((h[1] / h[0] - 0.5).abs() < 0.05 && (h[2] / h[0] - 1.0 / 3.0).abs() < 0.05, "seed {seed}: {h:?}");
    }
}

fn filtered_copy(x: &[f64]) -> Vec<f64> {
    // a two-pole resonance at 120 Hz, damping 0.2 (a structural path)
    let (w, z, h) = (2.0 * std::f64::consts::PI * 120.0, 0.2, 1.0 / RATE);
    let (mut y, mut v) = (0.0, 0.0);
    x.iter()
        .map(|&u| {
            v += h * (u - 2.0 * z * w * v - w * w * y);
            y += h * v;
            y * w * w
        })
        .collect()
}

#[test]
fn coherence_is_near_one_through_a_linear_path_and_near_zero_for_independent_noise() {
    let mut rng = Lcg(7);
    let n = (20.0 * RATE) as usize;
    let a: Vec<f64> = (0..n).map(|_| rng.gauss()).collect();
    let b: Vec<f64> = filtered_copy(&a).iter().map(|v| v + 0.01 * rng.gauss()).collect();
    let c: Vec<f64> = (0..n).map(|_| rng.gauss()).collect();
    let frames = Frames { window: Window::Hann, length: 2000, overlap: 0.5 };
    let ab = coherence(&a, &b, RATE, &frames).unwrap();
    let ac = coherence(&a, &c, RATE, &frames).unwrap();
    assert!(ab.frames > 90);
    let band = |f: f64| (20.0..=500.0).contains(&f);
    for (f, v) in ab.frequency_hz.iter().zip(&ab.value).filter(|(f, _)| band(**f)) {
        assert!(*v > 0.95, "filtered copy at {f} Hz: {v}");
    }
    let mean_ac: f64 = ac.value.iter().zip(&ac.frequency_hz).filter(|(_, f)| band(**f)).map(|(v, _)| v).sum::<f64>()
        / ac.frequency_hz.iter().filter(|f| band(**f)).count() as f64;
    // the estimate of zero coherence is biased to about 1 / frames
    assert!(mean_ac < 3.0 / ac.frames as f64, "independent noise: mean {mean_ac} over {} frames", ac.frames);
    assert!(ac.value.iter().zip(&ac.frequency_hz).filter(|(_, f)| band(**f)).all(|(v, _)| *v < 0.1));
}

#[test]
fn the_a_weighting_follows_the_iec_61672_table() {
    // IEC 61672-1:2013 Table 3, A-weighting at the nominal third-octave frequencies (the
    // exact base-ten frequencies 1000 * 10^(k/10)), dB
    let table = [
        (-20, -70.4),
        (-19, -63.4),
        (-18, -56.7),
        (-17, -50.5),
        (-16, -44.7),
        (-15, -39.4),
        (-14, -34.6),
        (-13, -30.2),
        (-12, -26.2),
        (-11, -22.5),
        (-10, -19.1),
        (-9, -16.1),
        (-8, -13.4),
        (-7, -10.9),
        (-6, -8.6),
        (-5, -6.6),
        (-4, -4.8),
        (-3, -3.2),
        (-2, -1.9),
        (-1, -0.8),
        (0, 0.0),
        (1, 0.6),
        (2, 1.0),
        (3, 1.2),
        (4, 1.3),
        (5, 1.2),
        (6, 1.0),
        (7, 0.5),
        (8, -0.1),
        (9, -1.1),
        (10, -2.5),
        (11, -4.3),
        (12, -6.6),
        (13, -9.3),
    ];
    for (k, db) in table {
        let f = 1000.0 * 10f64.powf(k as f64 / 10.0);
        let a = a_weighting_db(f);
        // the table is rounded to 0.1 dB
        assert!((a - db).abs() <= 0.051, "{f:.1} Hz: {a:.3} dB against the table's {db}");
    }
}
