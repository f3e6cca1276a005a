//! Running the `trackdet` binary from integration tests. Each test crate uses a subset.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the binary with `args`.
pub fn trackdet(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_trackdet"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Runs the binary and returns its stdout; fails the test with its stderr if it fails.
pub fn ok(args: &[&str]) -> String {
    let out = trackdet(args);
    assert!(
        out.status.success(),
        "{args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Runs the binary: (success, stdout, stderr).
pub fn captured(args: &[&str]) -> (bool, String, String) {
    let output = trackdet(args);
    (
        output.status.success(),
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

/// Runs the binary with `args` in the working directory `dir`.
pub fn trackdet_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_trackdet"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

/// The default scenario cut down to a fast test: 300 m, 3 realisations, two 2-year cycles,
/// written to `dir/small.toml`.
pub fn small_scenario(dir: &Path) -> PathBuf {
    let text = ok(&["scenario", "show"])
        .replace("realisations = 8", "realisations = 3")
        .replace("length_m = 1000", "length_m = 300")
        .replace("section_m = 200", "section_m = 100")
        .replace("horizon_years = 10", "horizon_years = 4");
    let path = dir.join("small.toml");
    std::fs::write(&path, text).unwrap();
    path
}
