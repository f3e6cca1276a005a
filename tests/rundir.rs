//! The run directory (`engine::rundir`) end to end: trackdet never deletes what it did not
//! write, one run at a time holds a directory, resume and merge never mix runs, stale and
//! temporary files go, and the binary behaves in batch jobs (full stdout, progress lines).

use std::path::Path;
use std::process::{Command, Stdio};

use crate::common;
use common::{captured, ok, small_scenario, trackdet, trackdet_in};

fn text(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn refused(args: &[&str]) -> String {
    let out = trackdet(args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    stderr
}

#[test]
fn a_users_work_directory_survives() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = small_scenario(dir.path());
    let s = scenario.to_str().unwrap();
    // `--out .` in a directory whose `work/` is the user's: refused, nothing deleted.
    let user = dir.path().join("project");
    std::fs::create_dir_all(user.join("work")).unwrap();
    std::fs::write(user.join("work/thesis.tex"), "mine").unwrap();
    let out = trackdet_in(
        &user,
        &["run", s, "--out", ".", "--realisations", "1", "--quiet"],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("work") && stderr.contains("trackdet did not write"),
        "{stderr}"
    );
    assert_eq!(text(&user.join("work/thesis.tex")), "mine");
    // The same in a run directory trackdet owns: its work/ is replaced only when it is
    // trackdet's (a user's work/ dropped into it is refused, not emptied).
    let run = dir.path().join("run");
    let r = run.to_str().unwrap();
    ok(&["run", s, "--out", r, "--realisations", "1", "--quiet"]);
    assert!(run.join(".trackdet").is_file() && run.join("work/.trackdet").is_file());
    std::fs::remove_dir_all(run.join("work")).unwrap();
    std::fs::create_dir_all(run.join("work")).unwrap();
    std::fs::write(run.join("work/data.csv"), "1,2").unwrap();
    let stderr = refused(&["run", s, "--out", r, "--realisations", "1", "--quiet"]);
    assert!(stderr.contains("not written by trackdet"), "{stderr}");
    assert_eq!(text(&run.join("work/data.csv")), "1,2");
    // A user's file inside trackdet's own work/ is left alone by a fresh run.
    std::fs::remove_dir_all(run.join("work")).unwrap();
    ok(&["run", s, "--out", r, "--realisations", "1", "--quiet"]);
    std::fs::write(run.join("work/notes.txt"), "keep").unwrap();
    ok(&["run", s, "--out", r, "--realisations", "1", "--quiet"]);
    assert_eq!(text(&run.join("work/notes.txt")), "keep");
    // A foreign directory holding a file of one of trackdet's names is refused.
    let foreign = dir.path().join("foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("summary.parquet"), "not parquet").unwrap();
    let f = foreign.to_str().unwrap();
    let stderr = refused(&["run", s, "--out", f, "--realisations", "1", "--quiet"]);
    assert!(stderr.contains("summary.parquet"), "{stderr}");
    assert_eq!(text(&foreign.join("summary.parquet")), "not parquet");
}

#[test]
fn scenario_names_that_are_path_components_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let base = ok(&["scenario", "show"]);
    let line = base
        .lines()
        .find(|l| l.starts_with("name = "))
        .expect("a name line")
        .to_string();
    for name in ["..", ".", "a/b"] {
        let path = dir.path().join("bad.toml");
        std::fs::write(
            &path,
            base.replacen(&line, &format!("name = \"{name}\""), 1),
        )
        .unwrap();
        let p = path.to_str().unwrap();
        for args in [vec!["scenario", "check", p], vec!["run", p, "--quiet"]] {
            let out = trackdet_in(dir.path(), &args);
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
            assert!(
                stderr.contains("bad.toml") && stderr.contains("name"),
                "{name}: {stderr}"
            );
        }
    }
    assert!(!dir.path().join("out").exists());
}

#[test]
fn a_second_run_on_a_locked_directory_fails_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = small_scenario(dir.path());
    let out = dir.path().join("run");
    std::fs::create_dir_all(&out).unwrap();
    // Another process holds the directory (as a running `trackdet run` does).
    let lock = std::fs::File::create(out.join(".trackdet.lock")).unwrap();
    lock.lock().unwrap();
    let o = out.to_str().unwrap();
    let s = scenario.to_str().unwrap();
    let stderr = refused(&["run", s, "--out", o, "--quiet"]);
    assert!(stderr.contains("another trackdet run"), "{stderr}");
    assert!(!out.join("work").exists(), "nothing written while locked");
    drop(lock);
    ok(&["run", s, "--out", o, "--realisations", "1", "--quiet"]);
    // Two runs started together: exactly one holds the directory at a time, so the second
    // either waits for nothing (the first has finished) or is refused; never both mixed.
    let spawn = || {
        Command::new(env!("CARGO_BIN_EXE_trackdet"))
            .args(["run", s, "--out", o, "--quiet"])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (first, second) = (spawn(), spawn());
    let results = [
        first.wait_with_output().unwrap(),
        second.wait_with_output().unwrap(),
    ];
    let succeeded = results.iter().filter(|r| r.status.success()).count();
    assert!(succeeded >= 1);
    for result in results.iter().filter(|r| !r.status.success()) {
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert!(stderr.contains("another trackdet run"), "{stderr}");
    }
    // Whatever happened, the directory holds one consistent finished run.
    ok(&["compare", o, "--resamples", "0"]);
}

#[test]
fn refused_resumes_change_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = small_scenario(dir.path());
    let s = scenario.to_str().unwrap();
    let out = dir.path().join("run");
    let o = out.to_str().unwrap();
    ok(&["run", s, "--out", o, "--quiet"]);
    let manifest = text(&out.join("manifest.json"));
    let cycles = std::fs::read(out.join("cycles.parquet")).unwrap();
    // Another seed: another fingerprint.
    let stderr = refused(&["run", s, "--out", o, "--resume", "--seed", "5", "--quiet"]);
    assert!(stderr.contains("another scenario"), "{stderr}");
    assert_eq!(text(&out.join("manifest.json")), manifest);
    // Work without a fingerprint cannot be resumed: its items may be of any seed.
    std::fs::remove_file(out.join("work/fingerprint.sha256")).unwrap();
    let stderr = refused(&["run", s, "--out", o, "--resume", "--seed", "5", "--quiet"]);
    assert!(stderr.contains("no fingerprint.sha256"), "{stderr}");
    assert_eq!(text(&out.join("manifest.json")), manifest);
    assert_eq!(std::fs::read(out.join("cycles.parquet")).unwrap(), cycles);
    assert!(out.join("work/p0-r0.cycles.parquet").exists());
    // Without --resume the old work goes and the new seed runs.
    ok(&["run", s, "--out", o, "--seed", "5", "--quiet"]);
    let manifest: serde_json::Value =
        serde_json::from_str(&text(&out.join("manifest.json"))).unwrap();
    assert_eq!(manifest["seed"], 5);
}

#[test]
fn merge_into_a_finished_run_never_leaves_its_manifest_over_new_tables() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = small_scenario(dir.path());
    let s = scenario.to_str().unwrap();
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    ok(&[
        "run",
        s,
        "--out",
        &path("part0"),
        "--shard",
        "0/2",
        "--quiet",
    ]);
    ok(&[
        "run",
        s,
        "--out",
        &path("part1"),
        "--shard",
        "1/2",
        "--quiet",
    ]);
    ok(&["run", s, "--out", &path("whole"), "--quiet"]);
    // A finished run of another seed in the target directory.
    ok(&["run", s, "--out", &path("target"), "--seed", "5", "--quiet"]);
    let target = dir.path().join("target");
    // A refused merge (a part missing) changes nothing.
    let stderr = refused(&["merge", &path("part0"), "--out", &path("target")]);
    assert!(stderr.contains("missing"), "{stderr}");
    assert!(target.join("manifest.json").exists());
    // A write that fails midway (summary.parquet cannot be replaced) leaves no manifest, so
    // no planner command takes the mixed tables for a finished run.
    std::fs::remove_file(target.join("summary.parquet")).unwrap();
    std::fs::create_dir(target.join("summary.parquet")).unwrap();
    std::fs::write(target.join("summary.parquet/x"), "").unwrap();
    let merge = [
        "merge",
        &path("part0"),
        &path("part1"),
        "--out",
        &path("target"),
    ];
    refused(&merge);
    assert!(!target.join("manifest.json").exists());
    let stderr = refused(&["compare", &path("target")]);
    assert!(stderr.contains("does not hold a finished run"), "{stderr}");
    // Once the merge succeeds, the directory holds the unsharded run's tables and manifest.
    std::fs::remove_dir_all(target.join("summary.parquet")).unwrap();
    ok(&merge);
    for table in ["cycles", "events", "spectra", "summary"] {
        let file = format!("{table}.parquet");
        assert_eq!(
            std::fs::read(target.join(&file)).unwrap(),
            std::fs::read(dir.path().join("whole").join(&file)).unwrap(),
            "{file}"
        );
    }
    let merged: serde_json::Value =
        serde_json::from_str(&text(&target.join("manifest.json"))).unwrap();
    let whole: serde_json::Value =
        serde_json::from_str(&text(&dir.path().join("whole/manifest.json"))).unwrap();
    assert_eq!(merged["scenario_hash"], whole["scenario_hash"]);
    assert_eq!(merged["merged_from"].as_array().map(Vec::len), Some(2));
    assert_eq!(merged["part_shards"][1]["index"], 1);
}

#[test]
fn a_new_run_removes_stale_outputs_and_temporaries_only() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = small_scenario(dir.path());
    let s = scenario.to_str().unwrap();
    let out = dir.path().join("run");
    let o = out.to_str().unwrap();
    ok(&["run", s, "--out", o, "--realisations", "1", "--quiet"]);
    ok(&["compare", o, "--resamples", "0"]);
    assert!(out.join("compare.parquet").exists());
    let plots = out.join("plots");
    ok(&[
        "plot",
        o,
        "--out",
        plots.to_str().unwrap(),
        "--format",
        "svg",
    ]);
    assert!(plots.join("sd_d1_fan.svg").exists());
    std::fs::write(plots.join("mine.svg"), "x").unwrap();
    for file in [
        "spectrum.png",
        "sd_d1_fan.svg",
        "notes.txt",
        ".cycles.parquet.4242.tmp",
        ".notes.txt.4242.tmp",
        "work/.p0-r0.cycles.parquet.4242.tmp",
    ] {
        std::fs::write(out.join(file), "x").unwrap();
    }
    ok(&[
        "run",
        s,
        "--out",
        o,
        "--realisations",
        "1",
        "--seed",
        "9",
        "--quiet",
    ]);
    for gone in [
        "compare.parquet",
        "spectrum.png",
        "sd_d1_fan.svg",
        ".cycles.parquet.4242.tmp",
        "work/.p0-r0.cycles.parquet.4242.tmp",
    ] {
        assert!(!out.join(gone).exists(), "{gone} survived");
    }
    // Every chart plot wrote is one trackdet names as its own: only the user's file is left.
    let mut left: Vec<String> = std::fs::read_dir(&plots)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left, [".trackdet", "mine.svg"], "stale charts survived");
    for kept in ["notes.txt", ".notes.txt.4242.tmp", "plots/mine.svg"] {
        assert!(out.join(kept).exists(), "{kept} was deleted");
    }
}

#[test]
fn an_item_that_fails_stops_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = small_scenario(dir.path());
    let s = scenario.to_str().unwrap();
    let out = dir.path().join("run");
    let o = out.to_str().unwrap();
    ok(&["run", s, "--out", o, "--quiet"]);
    // Two items to redo; the first cannot be saved (its events file is a directory).
    let work = out.join("work");
    for file in [
        "p0-r1.cycles.parquet",
        "p0-r1.events.parquet",
        "p1-r2.cycles.parquet",
    ] {
        std::fs::remove_file(work.join(file)).unwrap();
    }
    std::fs::create_dir_all(work.join("p0-r1.events.parquet/blocked")).unwrap();
    let args = [
        "run",
        s,
        "--out",
        o,
        "--resume",
        "--threads",
        "1",
        "--quiet",
    ];
    let stderr = refused(&args);
    assert!(stderr.contains("p0-r1.events.parquet"), "{stderr}");
    // The failure stopped the run: the later item was never started, no manifest was written.
    assert!(!work.join("p1-r2.cycles.parquet").exists());
    assert!(!out.join("manifest.json").exists());
}

#[test]
fn a_full_or_closed_stdout_is_an_error_not_a_panic() {
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full");
    if let Ok(full) = full {
        let out = Command::new(env!("CARGO_BIN_EXE_trackdet"))
            .args(["scenario", "show"])
            .stdout(full)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(
            stderr.contains("stdout") && !stderr.contains("panicked"),
            "{stderr}"
        );
    }
    // `| head`: the reader is gone before the output is written.
    let mut child = Command::new(env!("CARGO_BIN_EXE_trackdet"))
        .args(["psd", "list"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn without_a_terminal_progress_goes_to_stderr_as_lines() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = small_scenario(dir.path());
    let s = scenario.to_str().unwrap();
    let out = dir.path().join("run");
    let o = out.to_str().unwrap();
    // The test harness's stderr pipe is not a terminal.
    let (success, stdout, stderr) = captured(&["run", s, "--out", o]);
    assert!(success, "{stderr}");
    assert!(
        stderr.contains("trackdet run: 6 items (policy x realisation)"),
        "{stderr}"
    );
    assert!(
        stderr.contains("6/6 items (policy x realisation) done (100 %)"),
        "{stderr}"
    );
    let lines = stderr
        .lines()
        .filter(|l| l.starts_with("trackdet run:"))
        .count();
    assert!((2..=12).contains(&lines), "{stderr}");
    assert!(stdout.contains("6 realisations x policies"), "{stdout}");
    let (success, _, stderr) = captured(&["run", s, "--out", o, "--quiet", "--resume"]);
    assert!(success && stderr.is_empty(), "{stderr}");
}
