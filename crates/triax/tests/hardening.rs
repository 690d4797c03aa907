//! The failures a probe of the CLI found (issue 20), each reproduced by the
//! command that showed it: two processes on one test folder, a resume of a
//! `timeseries.csv` changed since its checkpoint, SIGTERM and SIGHUP,
//! `triax report` on a test folder.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A tiny test (232 grains, a few thousand steps, seconds on a quiet
/// machine, about 40 s on a loaded one).
const TINY: [&str; 8] = [
    "specimen.diameter_mm=30",
    "specimen.height_mm=45",
    "specimen.gradation.diameter_mm=6",
    "test.final_axial_strain=0.003",
    "test.inertial_number=4e-3",
    "run.max_steps_per_stage=1000",
    "run.checkpoint_every_min=0.005",
    "run.threads=1",
];

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_triax")
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("hardening-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn run_args(out: &Path, extra: &[&str]) -> Vec<String> {
    let mut a = vec!["run".to_string(), "--out".into(), out.display().to_string()];
    for s in TINY {
        a.push("--set".into());
        a.push(s.into());
    }
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

fn spawn(args: &[String]) -> Child {
    Command::new(bin())
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("triax starts")
}

fn resume(dir: &Path) -> Child {
    spawn(&["resume".into(), dir.display().to_string()])
}

fn finish(child: Child) -> Output {
    child.wait_with_output().expect("triax ends")
}

fn stderr_of(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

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

fn status(dir: &Path) -> String {
    let text = std::fs::read_to_string(dir.join("triax-run.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["status"].as_str().unwrap().to_string()
}

fn kill(child: &Child, signal: &str) {
    let ok = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .is_ok_and(|s| s.success());
    assert!(ok, "kill {signal} failed");
}

/// Every row of `timeseries.csv` whole (the header's field count) and the
/// steps strictly increasing: no torn and no duplicated rows.
fn assert_rows_whole(dir: &Path) {
    let text = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    assert!(text.ends_with('\n'), "a torn last row");
    let mut lines = text.lines();
    let fields = lines.next().unwrap().split(',').count();
    let mut last = None;
    for l in lines {
        assert_eq!(l.split(',').count(), fields, "a torn row: {l}");
        let step: u64 = l.split(',').next().unwrap().parse().unwrap();
        assert!(last.is_none_or(|s| step > s), "a duplicated row: {l}");
        last = Some(step);
    }
}

/// Stops a running test with `signal` once it is settling; returns the
/// exit status, or None when the test had finished first.
fn stop_in_settle(child: Child, dir: &Path, signal: &str) -> Option<(i32, String)> {
    wait_for("the settle stage", || log_has(dir, "stage settle:"));
    kill(&child, signal);
    let o = finish(child);
    let code = o.status.code().unwrap_or(-1);
    if code == 0 {
        eprintln!("note: {signal} arrived after the test had finished");
        return None;
    }
    Some((code, stderr_of(&o)))
}

/// `triax run cfg --out X & triax resume X` (and `run --force` on it) used
/// to interleave two writers in one folder; the second is now refused,
/// naming the holder's PID. SIGTERM then stops the run like SIGINT (a
/// checkpoint, the folder marked interrupted, exit 143). Two resumes at
/// once: one continues, the other is refused. The timeseries.csv re-saved
/// with CRLF line endings in between is rebuilt from the checkpoint, not
/// continued with a torn row: the result is byte-identical to an
/// uninterrupted run.
#[test]
fn one_writer_per_folder_sigterm_checkpoints_and_a_changed_timeseries_is_rebuilt() {
    let reference = scratch("reference");
    let o = finish(spawn(&run_args(&reference, &[])));
    assert!(o.status.success(), "{}", stderr_of(&o));

    let dir = scratch("busy");
    let child = spawn(&run_args(&dir, &[]));
    wait_for("the settle stage", || log_has(&dir, "stage settle:"));
    let pid = child.id().to_string();
    for args in [
        vec!["resume".to_string(), dir.display().to_string()],
        run_args(&dir, &["--force"]),
    ] {
        let o = finish(spawn(&args));
        let e = stderr_of(&o);
        assert!(!o.status.success(), "{args:?} must be refused: {e}");
        assert!(e.contains("in use by another triax process"), "{e}");
        assert!(e.contains(&format!("PID {pid}")), "no holder PID: {e}");
    }
    let Some((code, e)) = stop_in_settle(child, &dir, "-TERM") else {
        return;
    };
    assert_eq!(code, 143, "SIGTERM: {e}");
    assert!(e.contains("interrupted (SIGTERM)"), "{e}");
    assert_eq!(status(&dir), "interrupted");
    assert!(log_has(&dir, "interrupted (SIGTERM)"));
    assert!(dir.join("checkpoint/state.bin").is_file());
    assert_rows_whole(&dir);

    // Re-saved with CRLF line endings (an editor, a spreadsheet).
    let csv = dir.join("timeseries.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    std::fs::write(&csv, text.replace('\n', "\r\n")).unwrap();

    let (a, b) = (resume(&dir), resume(&dir));
    let (a, b) = (finish(a), finish(b));
    let (ea, eb) = (stderr_of(&a), stderr_of(&b));
    assert!(
        a.status.success() != b.status.success(),
        "exactly one resume continues the test:\n--- a\n{ea}\n--- b\n{eb}"
    );
    let (won, lost) = if a.status.success() {
        (ea, eb)
    } else {
        (eb, ea)
    };
    assert!(
        lost.contains("in use by another triax process") || lost.contains("finished"),
        "{lost}"
    );
    assert!(
        won.contains("rebuilt from the checkpoint's records"),
        "{won}"
    );
    assert!(won.contains("CRLF"), "{won}");
    assert_eq!(status(&dir), "finished");
    assert_rows_whole(&dir);
    assert!(
        std::fs::read(&csv).unwrap() == std::fs::read(reference.join("timeseries.csv")).unwrap(),
        "the resumed timeseries.csv differs from the uninterrupted run's"
    );
    let kept_aside = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(Result::ok)
        .any(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with("timeseries.changed-")
        });
    assert!(
        kept_aside,
        "the changed file is kept beside the rebuilt one"
    );
}

/// SIGHUP (the terminal closed) stops a test like SIGINT: exit 129, a
/// checkpoint, `triax resume` continues it.
#[test]
fn sighup_checkpoints_and_resumes() {
    let dir = scratch("hup");
    let child = spawn(&run_args(&dir, &[]));
    let Some((code, e)) = stop_in_settle(child, &dir, "-HUP") else {
        return;
    };
    assert_eq!(code, 129, "SIGHUP: {e}");
    assert!(e.contains("interrupted (SIGHUP)"), "{e}");
    assert_eq!(status(&dir), "interrupted");
    let o = finish(resume(&dir));
    assert!(o.status.success(), "{}", stderr_of(&o));
    assert_eq!(status(&dir), "finished");
    assert_rows_whole(&dir);
}

/// A resume whose timeseries.csv lost rows (cut short) rebuilds it as well.
#[test]
fn a_timeseries_cut_short_is_rebuilt_on_resume() {
    let dir = scratch("short");
    let child = spawn(&run_args(&dir, &[]));
    let Some((code, _)) = stop_in_settle(child, &dir, "-INT") else {
        return;
    };
    assert_eq!(code, 130);
    let csv = dir.join("timeseries.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    let cut = &text[..text.len() / 2];
    std::fs::write(&csv, cut).unwrap();
    let o = finish(resume(&dir));
    let e = stderr_of(&o);
    assert!(o.status.success(), "{e}");
    assert!(e.contains("rebuilt from the checkpoint's records"), "{e}");
    assert_rows_whole(&dir);
}

/// `summary.json` without its wall-clock values.
fn deterministic_summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let mut s: serde_json::Value = serde_json::from_str(&text).unwrap();
    let m = s.as_object_mut().unwrap();
    m.remove("wall_time_s");
    m.remove("step_timers");
    if let Some(g) = m
        .get_mut("generation")
        .and_then(serde_json::Value::as_object_mut)
    {
        g.remove("wall_time_s");
    }
    s
}

/// `triax report TESTDIR` used to say "not implemented yet": it now writes
/// a finished test's summary, plots and pictures again from its final
/// checkpoint, the same as the run wrote them; an unfinished test is
/// refused with what to do.
#[test]
fn report_rebuilds_a_finished_test() {
    let dir = scratch("report");
    let o = finish(spawn(&run_args(&dir, &["--set", "run.snapshots=2"])));
    assert!(o.status.success(), "{}", stderr_of(&o));
    let summary = deterministic_summary(&dir);
    let plots: Vec<String> = std::fs::read_dir(dir.join("plots"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(plots.iter().any(|p| p == "q_axial_strain.svg"), "{plots:?}");
    let svg = std::fs::read(dir.join("plots/q_axial_strain.svg")).unwrap();
    std::fs::remove_dir_all(dir.join("plots")).unwrap();
    std::fs::remove_file(dir.join("summary.json")).unwrap();

    let o = Command::new(bin())
        .args(["report"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr_of(&o));
    assert_eq!(deterministic_summary(&dir), summary, "summary.json differs");
    for p in &plots {
        assert!(dir.join("plots").join(p).is_file(), "plots/{p} not rebuilt");
    }
    assert!(
        std::fs::read(dir.join("plots/q_axial_strain.svg")).unwrap() == svg,
        "the q–ε1 plot differs"
    );

    // Not finished: refused, pointing at resume.
    std::fs::write(
        dir.join("triax-run.json"),
        r#"{"program": "triax", "kind": "run", "status": "interrupted"}"#,
    )
    .unwrap();
    let o = Command::new(bin())
        .args(["report"])
        .arg(&dir)
        .output()
        .unwrap();
    let e = stderr_of(&o);
    assert!(!o.status.success());
    assert!(
        e.contains("not finished") && e.contains("triax resume"),
        "{e}"
    );
}

fn triax(args: &[&str]) -> Output {
    Command::new(bin()).args(args).output().expect("triax runs")
}

/// The absurd and non-finite values the probe passed through `check`, now
/// refused by `check` and by `run` alike, naming the key, before `run`
/// creates anything: σ3 = inf (the run used to die on NaN after settling),
/// kn = 1e300 (steps printed as 18446744073709551615), a diameter of
/// 1e300 mm ("inf grains"), σ3 = 1e-300, a gradation needing 6e11 grains
/// (check said valid, run refused after creating its folder).
#[test]
fn absurd_values_are_refused_by_check_and_run_before_any_work() {
    let dir = scratch("absurd");
    std::fs::create_dir_all(&dir).unwrap();
    for (set, key, says) in [
        (
            "test.confining_pressure_kpa=inf",
            "test.confining_pressure_kpa",
            "1 Pa to 1 GPa",
        ),
        (
            "test.confining_pressure_kpa=1e-300",
            "test.confining_pressure_kpa",
            "1 Pa to 1 GPa",
        ),
        (
            "contact.kn_n_per_m=1e300",
            "contact.kn_n_per_m",
            "≤ value ≤",
        ),
        (
            "specimen.gradation.diameter_mm=1e300",
            "specimen.gradation.diameter_mm",
            "1 µm to 1 m",
        ),
        (
            "specimen.gradation.diameter_mm=0.01",
            "specimen.gradation.diameter_mm",
            "at most 2e7 grains",
        ),
        (
            "test.inertial_number=1e-30",
            "test.inertial_number",
            "≤ value ≤",
        ),
        ("run.threads=1000", "run.threads", "this machine's cores"),
        ("membrane.thickness_mm=nan", "membrane.thickness_mm", "> 0"),
    ] {
        let o = triax(&["check", "--set", set, "/dev/null"]);
        let e = stderr_of(&o);
        assert!(!o.status.success(), "check accepted {set}: {e}");
        assert!(
            e.contains(&format!("{key} = ")) && e.contains(says),
            "{set}: {e}"
        );
        let out = dir.join("out");
        let o = triax(&["run", "--set", set, "--out", out.to_str().unwrap()]);
        let e = stderr_of(&o);
        assert!(!o.status.success(), "run accepted {set}: {e}");
        assert!(e.contains(&format!("{key} = ")), "{set}: {e}");
        assert!(
            !out.exists(),
            "{set}: run created its folder before refusing"
        );
    }
    // `check` says what memory the test needs.
    let o = triax(&["check", "/dev/null"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", stderr_of(&o));
    assert!(text.contains("memory: about"), "{text}");
}

/// A saved packing and the config used to disagree silently (the config's
/// mould ignored, q_peak 20.9 kPa); grains written in millimetres or all at
/// one point were reported as a kinetic-energy explosion. Now `check`
/// names the contradiction, and says which values win.
#[test]
fn a_packing_that_contradicts_the_config_is_named() {
    let dir = scratch("packing");
    std::fs::create_dir_all(&dir).unwrap();
    // A simple cubic lattice of 6 mm grains filling a 30 mm x 45 mm cylinder.
    let r = 0.003;
    let mut lattice = Vec::new();
    for k in 0..7 {
        for i in -2i32..=2 {
            for j in -2i32..=2 {
                let (x, y) = (f64::from(i) * 2.0 * r, f64::from(j) * 2.0 * r);
                if x.hypot(y) + r <= 0.015 {
                    lattice.push((x, y, r + f64::from(k) * 2.0 * r * 45.0 / 42.0 * 0.98));
                }
            }
        }
    }
    let write = |name: &str, scale: f64, one_point: bool| {
        let mut text = String::from("id,x,y,z,r\n");
        for (n, &(x, y, z)) in lattice.iter().enumerate() {
            let (x, y, z) = if one_point {
                (0.0, 0.0, 0.02)
            } else {
                (x, y, z)
            };
            text.push_str(&format!(
                "{n},{},{},{},{}\n",
                x * scale,
                y * scale,
                z * scale,
                r * scale
            ));
        }
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let mould = [
        "specimen.diameter_mm=30",
        "specimen.height_mm=45",
        "specimen.gradation.diameter_mm=6",
    ];
    let check = |packing: &Path, extra: &[&str]| {
        let mut args = vec!["check".to_string(), "/dev/null".to_string()];
        for s in mould.iter().chain(extra) {
            args.push("--set".into());
            args.push(s.to_string());
        }
        args.push("--set".into());
        args.push(format!("specimen.packing_file={}", packing.display()));
        let o = Command::new(bin()).args(&args).output().unwrap();
        (o.status.success(), stderr_of(&o))
    };
    let good = write("good.csv", 1.0, false);
    let (ok, e) = check(&good, &[]);
    assert!(ok, "{e}");
    assert!(e.contains("specimen.porosity = 0.38 is not used"), "{e}");
    let (ok, e) = check(&good, &["specimen.height_mm=90"]);
    assert!(
        !ok && e.contains("a packing that fills the config's mould"),
        "{e}"
    );
    let (ok, e) = check(&write("mm.csv", 1000.0, false), &[]);
    assert!(!ok && e.contains("written in millimetres?"), "{e}");
    let (ok, e) = check(&write("point.csv", 1.0, true), &[]);
    assert!(!ok && e.contains("all at one point"), "{e}");
}

/// Resource arguments: `--threads 1000`, `--jobs 0`, `render --width
/// 100000` (used to abort on a 48 GB allocation), and `bench` with NaN in
/// the packing, `--dt 0`, an inverted box, no spheres: each a clear error.
#[test]
fn resource_arguments_are_checked() {
    let dir = scratch("resources");
    std::fs::create_dir_all(&dir).unwrap();
    let o = triax(&["check", "/dev/null", "--threads", "1000"]);
    assert!(!o.status.success() && stderr_of(&o).contains("this machine's cores"));
    let o = triax(&[
        "study",
        "validation",
        "--jobs",
        "0",
        "--out",
        dir.join("s").to_str().unwrap(),
    ]);
    assert!(
        !o.status.success() && stderr_of(&o).contains("--jobs = 0"),
        "{}",
        stderr_of(&o)
    );
    assert!(!dir.join("s").exists());
    let o = triax(&["render", dir.to_str().unwrap(), "--width", "100000"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr_of(&o));
    assert!(
        stderr_of(&o).contains("--width = 100000"),
        "{}",
        stderr_of(&o)
    );
    for (name, text, dt, says) in [
        (
            "nan",
            "# box 0 0 0 1 1 1\nnan 0.5 0.5 0.1\n",
            "1e-6",
            "finite",
        ),
        (
            "inverted",
            "# box 0 0 0 -1 1 1\n0.5 0.5 0.5 0.1\n",
            "1e-6",
            "x1 > x0",
        ),
        ("empty", "# box 0 0 0 1 1 1\n", "1e-6", "no spheres"),
        ("dt", "# box 0 0 0 1 1 1\n0.5 0.5 0.5 0.1\n", "0", "--dt"),
    ] {
        let p = dir.join(format!("{name}.txt"));
        std::fs::write(&p, text).unwrap();
        let o = triax(&[
            "bench",
            "--packing",
            p.to_str().unwrap(),
            "--dt",
            dt,
            "--steps",
            "1",
        ]);
        let e = stderr_of(&o);
        assert!(!o.status.success(), "{name}: {e}");
        assert!(e.contains(says), "{name}: {e}");
        assert!(!String::from_utf8_lossy(&o.stdout).contains("particle_steps_per_s"));
    }
}
