//! Helpers shared by the integration tests: running the binary and locating the cases.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A shipped case file.
pub fn case(name: &str) -> PathBuf {
    root().join("cases").join(name)
}

/// Runs `groan` with `args` in `dir`.
pub fn groan(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_groan")).args(args).current_dir(dir).output().expect("the groan binary runs")
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// True if CalculiX (`ccx`) is on PATH.
pub fn have_ccx() -> bool {
    Command::new("ccx").arg("-v").output().is_ok()
}

/// One chunk of a recording: entity path, whether it is static, and its row count.
#[derive(Debug, Clone)]
pub struct ChunkInfo {
    pub entity: String,
    pub is_static: bool,
    pub rows: usize,
    pub components: Vec<String>,
    pub timelines: Vec<String>,
}

/// Reads a `.rrd` file back with rerun's own decoder: the chunks of its recording store
/// (the blueprint store is skipped).
pub fn read_rrd(path: &Path) -> Vec<ChunkInfo> {
    use rerun::external::re_log_encoding::DecoderApp;
    use rerun::log::{Chunk, LogMsg};
    let file = std::io::BufReader::new(std::fs::File::open(path).expect("recording exists"));
    let mut out = Vec::new();
    for msg in DecoderApp::decode_lazy(file) {
        let msg = msg.expect("the recording decodes");
        if let LogMsg::ArrowMsg(store, arrow) = msg {
            if store.kind() != rerun::external::re_log_types::StoreKind::Recording {
                continue;
            }
            let chunk = Chunk::from_arrow_msg(&arrow).expect("a valid chunk");
            out.push(ChunkInfo {
                entity: chunk.entity_path().to_string(),
                is_static: chunk.is_static(),
                rows: chunk.num_rows(),
                components: chunk.components().component_descriptors().map(|d| d.to_string()).collect(),
                timelines: chunk.timelines().keys().map(|t| t.to_string()).collect(),
            });
        }
    }
    out
}

/// The recording stores a `.rrd` file holds data of (the blueprint's left out), by their ids.
#[allow(dead_code)]
pub fn recording_ids(path: &Path) -> Vec<String> {
    use rerun::external::re_log_encoding::DecoderApp;
    use rerun::log::LogMsg;
    let file = std::io::BufReader::new(std::fs::File::open(path).expect("recording exists"));
    let mut out: Vec<String> = Vec::new();
    for msg in DecoderApp::decode_lazy(file) {
        if let LogMsg::ArrowMsg(store, _) = msg.expect("the recording decodes") {
            let id = format!("{store:?}");
            if store.kind() == rerun::external::re_log_types::StoreKind::Recording && !out.contains(&id) {
                out.push(id);
            }
        }
    }
    out
}

/// The rows an entity has on timelines (its static rows left out), over all its chunks.
#[allow(dead_code)]
pub fn rows(chunks: &[ChunkInfo], entity: &str) -> usize {
    chunks.iter().filter(|c| c.entity == entity && !c.is_static).map(|c| c.rows).sum()
}

/// Like [`rows`], asserting that every chunk of them is on `timeline`.
#[allow(dead_code)]
pub fn rows_on(chunks: &[ChunkInfo], entity: &str, timeline: &str) -> usize {
    for c in chunks.iter().filter(|c| c.entity == entity && !c.is_static) {
        assert!(c.timelines.iter().any(|t| t == timeline), "{entity} is not on {timeline}: {:?}", c.timelines);
    }
    rows(chunks, entity)
}

/// The frequencies (Hz) CalculiX prints in a `.dat` file's eigenvalue table.
pub fn ccx_frequencies(dat: &str) -> Vec<f64> {
    dat.lines()
        .skip_while(|l| !l.contains("E I G E N V A L U E   O U T P U T"))
        .take_while(|l| !l.contains("P A R T I C I P A T I O N"))
        .filter_map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            (f.len() == 5 && f[0].parse::<usize>().is_ok()).then(|| f[3].parse::<f64>().ok()).flatten()
        })
        .collect()
}

/// Durations (s) of the sticking and of the sliding intervals of a sampled (time, all
/// nodes stick) series after `after` (s), with state changes that revert within `min_len`
/// (s, the chatter of the first or last node at a transition) merged away; the first and
/// the last, incomplete intervals are dropped.
#[allow(dead_code)]
pub fn stick_slip_intervals(samples: &[(f64, bool)], after: f64, min_len: f64) -> (Vec<f64>, Vec<f64>) {
    // runs of equal state
    let mut runs: Vec<(f64, f64, bool)> = Vec::new();
    for &(t, s) in samples.iter().filter(|s| s.0 > after) {
        match runs.last_mut() {
            Some(r) if r.2 == s => r.1 = t,
            _ => runs.push((t, t, s)),
        }
    }
    // merge short runs into the run before them
    let mut merged: Vec<(f64, f64, bool)> = Vec::new();
    for r in runs {
        match merged.last_mut() {
            Some(m) if r.1 - r.0 < min_len || m.2 == r.2 => m.1 = r.1,
            _ => merged.push(r),
        }
    }
    let (mut sticks, mut slips) = (Vec::new(), Vec::new());
    if merged.len() > 2 {
        for w in merged.windows(2).skip(1) {
            // the interval of w[0] runs from its start to the start of w[1]
            let d = w[1].0 - w[0].0;
            if w[0].2 {
                sticks.push(d)
            } else {
                slips.push(d)
            }
        }
    }
    (sticks, slips)
}

/// The friction-oscillator rigs' analytical cycle (block 8 g, spring 100 N/m, N = 1 N,
/// belt 0.05 m/s, mu_s 0.4, mu_d 0.3): stick time 2 Delta / v0, slip time
/// (pi + 2 atan(v0 / (w Delta))) / w, amplitude sqrt(Delta^2 + (v0 / w)^2) about mu_d N / k,
/// in s, s, m; and mu_d N / k, m.
pub fn oscillator_cycle() -> (f64, f64, f64, f64) {
    let (mass, k, n, v0, mus, mud) = (8.0e-3f64, 100.0f64, 1.0f64, 0.05f64, 0.4f64, 0.3f64);
    let w = (k / mass).sqrt();
    let delta = (mus - mud) * n / k;
    let stick = 2.0 * delta / v0;
    let slip = (std::f64::consts::PI + 2.0 * (v0 / (w * delta)).atan()) / w;
    let amplitude = (delta * delta + (v0 / w).powi(2)).sqrt();
    (stick, slip, amplitude, mud * n / k)
}

/// The sample rate of the synthetic signals, Hz.
pub const RATE: f64 = 5000.0;

/// A deterministic uniform pseudo-random sequence in [0, 1).
pub struct Lcg(pub u64);

impl Lcg {
    pub fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Roughly Gaussian noise of unit rms (the sum of 12 uniforms).
    pub fn gauss(&mut self) -> f64 {
        (0..12).map(|_| self.next()).sum::<f64>() - 6.0
    }
}

/// A sawtooth sub-cycle: a slow rise from -a to a over `len` seconds, then the drop.
fn ramp(tau: f64, len: f64, a: f64) -> f64 {
    a * (2.0 * tau / len - 1.0)
}

/// A synthetic stick-slip record at [`RATE`]: 0-0.6 s stick-slip sawtooth at 86 Hz; 0.6-1.2 s two-period motion at 40 Hz (a large
/// sub-cycle of a third of the period, a small one of two thirds, as the paper's stage A);
/// 1.2-1.8 s decaying 180 Hz impulses at random intervals of 8-40 ms; 1.8-2.3 s quiet;
/// noise of 0.03 rms throughout.
pub fn glued_record(seed: u64) -> Vec<f64> {
    let mut rng = Lcg(seed);
    let n = (2.3 * RATE) as usize;
    let mut x = vec![0.0; n];
    for (i, v) in x.iter_mut().enumerate() {
        let t = i as f64 / RATE;
        *v = if t < 0.6 {
            let p = 1.0 / 86.0;
            ramp(t % p, p, 1.0)
        } else if t < 1.2 {
            let p = 1.0 / 40.0;
            let tau = (t - 0.6) % p;
            if tau < p / 3.0 {
                ramp(tau, p / 3.0, 1.0)
            } else {
                ramp(tau - p / 3.0, 2.0 * p / 3.0, 0.5)
            }
        } else {
            0.0
        };
    }
    let mut t = 1.2 + 0.01;
    while t < 1.8 {
        let a = 0.5 + 0.5 * rng.next();
        let i0 = (t * RATE) as usize;
        for (k, v) in x[i0..].iter_mut().take((0.03 * RATE) as usize).enumerate() {
            let s = k as f64 / RATE;
            *v += a * (-s / 0.003).exp() * (2.0 * std::f64::consts::PI * 180.0 * s).sin();
        }
        t += 0.008 + 0.032 * rng.next();
    }
    for v in &mut x {
        *v += 0.03 * rng.gauss();
    }
    x
}

/// The values of one component of one entity in a recording, row by row: the row's time
/// on `timeline` (s; none for static rows) and the component's values as f64 (a scalar,
/// class ids), in the order the rows were written.
#[allow(dead_code)]
pub fn read_values(
    path: &Path,
    entity: &str,
    component: &'static str,
    timeline: &'static str,
) -> Vec<(Option<f64>, Vec<f64>)> {
    use rerun::external::re_log_encoding::DecoderApp;
    use rerun::log::{Chunk, LogMsg};
    let file = std::io::BufReader::new(std::fs::File::open(path).expect("recording exists"));
    let mut out = Vec::new();
    for msg in DecoderApp::decode_lazy(file) {
        let msg = msg.expect("the recording decodes");
        let LogMsg::ArrowMsg(store, arrow) = msg else { continue };
        if store.kind() != rerun::external::re_log_types::StoreKind::Recording {
            continue;
        }
        let chunk = Chunk::from_arrow_msg(&arrow).expect("a valid chunk");
        if chunk.entity_path().to_string() != entity {
            continue;
        }
        let times: Vec<Option<f64>> = match chunk.timelines().get(&timeline.into()) {
            Some(col) => col.times_raw().iter().map(|&ns| Some(ns as f64 * 1e-9)).collect(),
            None => vec![None; chunk.num_rows()],
        };
        let id = component.into();
        let values: Vec<Vec<f64>> = if component.ends_with("class_ids") {
            chunk.iter_slices::<u16>(id).map(|s| s.iter().map(|&v| v as f64).collect()).collect()
        } else {
            chunk.iter_slices::<f64>(id).map(|s| s.to_vec()).collect()
        };
        out.extend(times.into_iter().zip(values));
    }
    out
}
