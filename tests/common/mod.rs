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
