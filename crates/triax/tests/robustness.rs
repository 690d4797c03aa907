//! Robustness of a running test (SPEC §6, §9): a test killed (SIGKILL, also
//! in the middle of a checkpoint write) or interrupted (SIGINT) and resumed
//! gives the same `timeseries.csv` (byte for byte), `summary.json` (but for
//! its wall-clock values) and VTK series as an uninterrupted run; an injected
//! numerical blow-up stops the test with a diagnostic, a non-zero exit and
//! its earlier outputs intact; a full disk is reported at once.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

/// A tiny test (232 grains, ~5600 steps, about 40 s on a loaded machine),
/// its shear damped on the fluctuating velocity: the damping frame is state
/// that a resume must restore.
const TINY: [&str; 10] = [
    "specimen.diameter_mm=30",
    "specimen.height_mm=45",
    "specimen.gradation.diameter_mm=6",
    "test.final_axial_strain=0.003",
    "test.inertial_number=4e-3",
    "run.max_steps_per_stage=1000",
    "run.snapshots=2",
    "run.checkpoint_every_min=0.005",
    "run.threads=1",
    "test.shear_damping_velocity=fluctuating",
];

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_triax")
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("robust-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn run_args(out: &Path) -> Vec<String> {
    let mut a = vec![
        "run".to_string(),
        "--out".to_string(),
        out.display().to_string(),
    ];
    for s in TINY {
        a.push("--set".into());
        a.push(s.into());
    }
    a
}

fn spawn(args: &[String], env: &[(&str, &str)]) -> Child {
    let mut c = Command::new(bin());
    c.args(args).stdout(Stdio::null()).stderr(Stdio::piped());
    for (k, v) in env {
        c.env(k, v);
    }
    c.spawn().expect("triax starts")
}

fn resume(dir: &Path, env: &[(&str, &str)]) -> Child {
    spawn(&["resume".into(), dir.display().to_string()], env)
}

fn stderr_of(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Waits until `cond` holds (polling), panicking after two minutes.
fn wait_for(what: &str, mut cond: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !cond() {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "timed out waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn log_has(dir: &Path, text: &str) -> bool {
    std::fs::read_to_string(dir.join("log.txt")).is_ok_and(|l| l.contains(text))
}

fn checkpoints(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("log.txt"))
        .map_or(0, |l| l.matches("checkpoint at step").count())
}

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// `summary.json` without its wall-clock values (the only ones that differ
/// between two runs of one config, resumed or not).
fn deterministic_summary(dir: &Path) -> Value {
    let mut s = read_json(&dir.join("summary.json"));
    let m = s.as_object_mut().unwrap();
    m.remove("wall_time_s");
    m.remove("step_timers");
    if let Some(g) = m.get_mut("generation").and_then(Value::as_object_mut) {
        g.remove("wall_time_s");
    }
    s
}

fn kill(child: &mut Child, signal: &str) {
    let ok = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .is_ok_and(|s| s.success());
    assert!(ok, "kill {signal} failed");
}

fn finish(child: Child) -> Output {
    child.wait_with_output().expect("triax ends")
}

fn assert_same_results(reference: &Path, dir: &Path) {
    let a = std::fs::read(reference.join("timeseries.csv")).unwrap();
    let b = std::fs::read(dir.join("timeseries.csv")).unwrap();
    assert!(
        a == b,
        "timeseries.csv differs after resume:\n--- uninterrupted\n{}\n--- resumed\n{}",
        String::from_utf8_lossy(&a),
        String::from_utf8_lossy(&b)
    );
    assert_eq!(
        deterministic_summary(reference),
        deterministic_summary(dir),
        "summary.json differs after resume"
    );
    let pa = std::fs::read_to_string(reference.join("vtk/series.pvd")).unwrap();
    let pb = std::fs::read_to_string(dir.join("vtk/series.pvd")).unwrap();
    assert_eq!(pa, pb, "vtk/series.pvd differs");
    for line in pa.lines().filter(|l| l.contains("file=\"")) {
        let file = line
            .split("file=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap();
        assert!(
            std::fs::read(reference.join("vtk").join(file)).unwrap()
                == std::fs::read(dir.join("vtk").join(file)).unwrap(),
            "vtk/{file} differs"
        );
    }
    assert_eq!(read_json(&dir.join("triax-run.json"))["status"], "finished");
}

/// One test stopped three times — SIGKILL around the end of settling (often
/// between the stage-end record and its checkpoint, so that resume must drop
/// rows), SIGKILL in the middle of a checkpoint write, SIGINT in shear — and
/// resumed each time, against the same test run in one go.
#[test]
fn killed_and_resumed_test_gives_the_uninterrupted_results() {
    let started = Instant::now();
    let reference = scratch("reference");
    let o = finish(spawn(&run_args(&reference), &[]));
    assert!(o.status.success(), "{}", stderr_of(&o));

    let dir = scratch("killed");
    // 1. SIGKILL around the end of settling.
    let mut c = spawn(&run_args(&dir), &[]);
    wait_for("the confine stage", || {
        log_has(&dir, "stage confine:") && checkpoints(&dir) >= 3
    });
    kill(&mut c, "-KILL");
    let _ = finish(c);
    assert_eq!(read_json(&dir.join("triax-run.json"))["status"], "running");

    // 2. SIGKILL while a checkpoint is being written: the temporary file
    // exists, the last good checkpoint must still be whole.
    let sleepy = [("TRIAX_TEST_CHECKPOINT_SLEEP_MS", "2000")];
    let before = checkpoints(&dir);
    let mut c = resume(&dir, &sleepy);
    let tmp = dir.join("checkpoint/state.bin.tmp");
    wait_for("a checkpoint write after the resume", || {
        checkpoints(&dir) >= before + 2 && tmp.exists()
    });
    kill(&mut c, "-KILL");
    let _ = finish(c);
    assert!(tmp.exists(), "the kill was meant to land inside the write");

    // 3. SIGINT in shear: a checkpoint, exit status 130.
    let mut c = resume(&dir, &[]);
    wait_for("the shear stage", || log_has(&dir, "stage shear:"));
    kill(&mut c, "-INT");
    let o = finish(c);
    let e = stderr_of(&o);
    if o.status.code() == Some(0) {
        // The signal came after the last step (a very fast machine).
        eprintln!("note: SIGINT arrived after the test had finished");
    } else {
        assert_eq!(o.status.code(), Some(130), "SIGINT: {e}");
        assert!(e.contains("interrupted"), "{e}");
        assert_eq!(
            read_json(&dir.join("triax-run.json"))["status"],
            "interrupted"
        );
        let o = finish(resume(&dir, &[]));
        assert!(o.status.success(), "{}", stderr_of(&o));
    }
    assert!(!tmp.exists(), "a stale temporary checkpoint is removed");
    assert_same_results(&reference, &dir);
    let log = std::fs::read_to_string(dir.join("log.txt")).unwrap();
    assert!(log.matches("resume `").count() >= 2, "{log}");

    // A finished test has nothing to resume.
    let o = finish(resume(&dir, &[]));
    assert!(!o.status.success());
    assert!(stderr_of(&o).contains("finished"), "{}", stderr_of(&o));
    eprintln!(
        "kill/resume test took {:.1} s",
        started.elapsed().as_secs_f64()
    );
}

/// A grain given 1e5 m/s (test-only hook) blows the dynamics up: the run
/// stops with a diagnostic naming the step and the key to change, exits
/// non-zero, and keeps what it wrote; the checkpoint before the fault is
/// whole and resumes.
#[test]
fn injected_blow_up_stops_with_a_diagnostic_and_intact_outputs() {
    let dir = scratch("fault");
    // Fault in the consolidation (after the confining ramp).
    let args = run_args(&dir);
    let o = finish(spawn(&args, &[("TRIAX_TEST_KICK_GRAIN", "4150")]));
    let e = stderr_of(&o);
    assert!(!o.status.success(), "a blow-up must fail the run");
    assert_ne!(o.status.code(), Some(130));
    assert!(e.contains("at step"), "no step in: {e}");
    assert!(e.contains("run.time_step_safety"), "no knob in: {e}");
    assert!(
        e.contains("exploded") || e.contains("left the specimen") || e.contains("non-finite"),
        "no cause in: {e}"
    );
    let s = read_json(&dir.join("summary.json"));
    assert_eq!(s["status"], "failed");
    assert_eq!(read_json(&dir.join("triax-run.json"))["status"], "failed");
    let ts = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    assert!(ts.lines().count() >= 3, "records before the fault are kept");
    assert!(e.contains("fastest body: grain id"), "no body in: {e}");
    for f in [
        "config.toml",
        "packing.csv",
        "specimen.json",
        "checkpoint/state.bin",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing after the fault");
    }
    let pvd = std::fs::read_to_string(dir.join("vtk/series.pvd")).unwrap();
    assert!(
        pvd.contains("grains_9999.vtu"),
        "no snapshot at the failure"
    );
    let log = std::fs::read_to_string(dir.join("log.txt")).unwrap();
    assert!(log.contains("test hook TRIAX_TEST_KICK_GRAIN"), "{log}");
}

/// A full disk during the run is an error at once, not a silent loss.
#[cfg(target_os = "linux")]
#[test]
fn full_disk_is_reported() {
    let mnt = scratch("tmpfs");
    std::fs::create_dir_all(&mnt).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=200k", "tmpfs"])
        .arg(&mnt)
        .output()
        .is_ok_and(|o| o.status.success());
    if !mounted {
        eprintln!("skipped: cannot mount a 200k tmpfs here (needs root)");
        return;
    }
    let out = mnt.join("run");
    let o = finish(spawn(&run_args(&out), &[]));
    let _ = Command::new("umount").arg(&mnt).status();
    let e = stderr_of(&o);
    assert!(!o.status.success(), "a full disk must fail the run");
    assert!(
        e.contains("No space left") || e.contains("os error 28"),
        "the message must say the disk is full: {e}"
    );
}
