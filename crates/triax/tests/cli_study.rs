//! End-to-end tests of `triax study` and `triax report` (SPEC §7): a tiny
//! study of two tests runs into one folder with results.csv, summary.md,
//! plots and report.html; a study stopped midway and run again gives the
//! same results.csv, and so does any number of jobs.
//!
//! The specimen is tiny (232 grains of 6 mm in a 30 mm x 60 mm mould) inside
//! a rigid cylinder (the membrane's thousands of balls would make each test
//! take a minute on a loaded machine), with capped equilibrium stages and
//! shear to 0.3%: about a second per test.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const STUDY: &str = r#"
[study]
name = "tiny"
description = "Two tiny tests at two confining pressures."

[base]
specimen.diameter_mm = 30.0
specimen.height_mm = 60.0
specimen.gradation.diameter_mm = 6.0
test.final_axial_strain = 0.003
test.inertial_number = 2e-3
test.boundary = "rigid-cylinder"
run.max_steps_per_stage = 2000
run.snapshots = 0
run.record_every_axial_strain = 0.0005

[vary]
group = "s3"
test.confining_pressure_kpa = [100.0, 200.0]
"#;

/// Columns that depend on the machine (wall time, thread count).
const MACHINE: [&str; 2] = ["wall_time_s", "threads"];

fn triax(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_triax"))
        .args(args)
        .output()
        .expect("the triax binary runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run_study(dir: &Path, out: &str, extra: &[&str]) -> Output {
    let file = dir.join("tiny.toml");
    std::fs::write(&file, STUDY).unwrap();
    let out = dir.join(out);
    let mut args = vec![
        "study",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = triax(&args);
    assert!(
        o.status.success(),
        "triax study failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// results.csv without the machine-dependent columns.
fn results(dir: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("results.csv")).unwrap();
    let rows: Vec<Vec<String>> = text
        .lines()
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    let keep: Vec<usize> = rows[0]
        .iter()
        .enumerate()
        .filter(|(_, c)| !MACHINE.contains(&c.as_str()))
        .map(|(i, _)| i)
        .collect();
    rows.iter()
        .map(|r| {
            keep.iter()
                .map(|&i| r.get(i).cloned().unwrap_or_default())
                .collect()
        })
        .collect()
}

#[test]
fn a_tiny_study_runs_resumes_and_does_not_depend_on_jobs() {
    let dir = scratch("study_tiny");
    let t0 = std::time::Instant::now();
    run_study(&dir, "a", &["--jobs", "2"]);
    let a = dir.join("a");
    eprintln!(
        "tiny study of 2 tests, 2 jobs: {:.1} s",
        t0.elapsed().as_secs_f64()
    );

    // The collection.
    let rows = results(&a);
    assert_eq!(rows.len(), 3, "a header and two tests");
    let col = |n: &str| {
        rows[0]
            .iter()
            .position(|c| c == n)
            .unwrap_or_else(|| panic!("no column {n}"))
    };
    assert_eq!(
        &rows[0][..4],
        ["test", "group", "status", "test.confining_pressure_kpa"]
    );
    for r in &rows[1..] {
        assert_eq!(r[col("status")], "finished");
        let q: f64 = r[col("q_peak_kpa")].parse().unwrap();
        assert!(q > 0.0);
    }
    assert_eq!(rows[1][col("confining_pressure_kpa")], "100");
    assert_eq!(rows[2][col("confining_pressure_kpa")], "200");
    for f in ["summary.md", "report.html", "study.toml", "status.json"] {
        assert!(a.join(f).is_file(), "{f}");
    }
    let md = std::fs::read_to_string(a.join("summary.md")).unwrap();
    assert!(
        md.contains("Mohr–Coulomb"),
        "two σ3 of one specimen give an envelope:\n{md}"
    );
    for p in [
        "q_axial_strain_s3",
        "volumetric_strain_s3",
        "grading_s3",
        "mohr_01",
    ] {
        assert!(a.join("plots").join(format!("{p}.svg")).is_file(), "{p}");
    }
    let html = std::fs::read_to_string(a.join("report.html")).unwrap();
    assert!(html.contains("data:image/svg+xml;base64,"));
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "self-contained"
    );

    // Run again: nothing is rerun.
    let log = a.join("s3-01-100").join("log.txt");
    let before = std::fs::metadata(&log).unwrap().modified().unwrap();
    let o = run_study(&dir, "a", &[]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("2 already finished"));
    assert_eq!(std::fs::metadata(&log).unwrap().modified().unwrap(), before);

    // `triax study DIR` continues the study in DIR (not in ./studies/<name>).
    let o = Command::new(env!("CARGO_BIN_EXE_triax"))
        .args(["study", a.to_str().unwrap()])
        .current_dir(&dir)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{e}");
    assert!(e.contains("2 already finished"), "{e}");
    assert!(!dir.join("studies").exists(), "written elsewhere: {e}");

    // Stopped midway: the second test unfinished (marker `running`, no
    // summary, a truncated timeseries); the next call reruns only it.
    let second = a.join("s3-02-200");
    std::fs::remove_file(second.join("summary.json")).unwrap();
    std::fs::write(second.join("timeseries.csv"), "step\n").unwrap();
    std::fs::write(
        second.join("triax-run.json"),
        r#"{"program": "triax", "kind": "run", "status": "running"}"#,
    )
    .unwrap();
    let o = triax(&["report", a.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let partial = results(&a);
    assert_eq!(partial[2][col("status")], "running");
    let o = run_study(&dir, "a", &["--jobs", "1"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("1 already finished"));
    assert_eq!(std::fs::metadata(&log).unwrap().modified().unwrap(), before);
    assert_eq!(
        results(&a),
        rows,
        "resumed study gives the same results.csv"
    );

    // One job instead of two: the same results.
    run_study(&dir, "b", &["--jobs", "1"]);
    assert_eq!(results(&dir.join("b")), rows, "--jobs 1 and --jobs 2 agree");

    // `triax report` rebuilds the same table from the folders.
    std::fs::remove_file(a.join("results.csv")).unwrap();
    std::fs::remove_file(a.join("report.html")).unwrap();
    let o = triax(&["report", a.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(results(&a), rows);
    assert!(a.join("report.html").is_file());

    // A test folder deleted: the report names it missing, not finished.
    std::fs::remove_dir_all(a.join("s3-02-200")).unwrap();
    let o = triax(&["report", a.to_str().unwrap()]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{e}");
    assert!(e.contains("1 of 2 tests finished"), "{e}");
    assert!(e.contains("s3-02-200: missing"), "{e}");
    assert_eq!(results(&a)[2][col("status")], "missing");
}

#[test]
fn a_failed_test_is_recorded_and_the_study_goes_on() {
    let dir = scratch("study_failure");
    let file = dir.join("fail.toml");
    // Bad configurations are refused up front, so the failure is made at run
    // time: the second test's output folder cannot be created.
    let text = STUDY.replace("[100.0, 200.0]", "[100.0, 150.0]");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    // A plain file where the second test's folder goes.
    std::fs::write(out.join("s3-02-150"), "in the way").unwrap();
    let o = triax(&[
        "study",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--jobs",
        "1",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success(),
        "a failed test makes the study exit non-zero"
    );
    assert!(err.contains("1 of 2 tests failed"), "{err}");
    let rows = results(&out);
    let col = |n: &str| rows[0].iter().position(|c| c == n).unwrap();
    assert_eq!(rows[1][col("status")], "finished");
    assert_eq!(rows[2][col("status")], "failed");
    assert!(!rows[2][col("error")].is_empty());
    let status = std::fs::read_to_string(out.join("status.json")).unwrap();
    assert!(status.contains("\"failed\""), "{status}");
    assert!(out.join("report.html").is_file());
}

#[test]
fn bad_study_input_is_refused_before_any_work() {
    let dir = scratch("study_bad");
    let o = triax(&["study", "no-such-preset"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("sensitivity-stiffness"));
    let file = dir.join("bad.toml");
    std::fs::write(&file, "[vary]\ncontact.frction = [0.3, 0.5]\n").unwrap();
    let out = dir.join("out");
    let o = triax(&[
        "study",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("contact.frction") && err.contains("contact.friction"),
        "{err}"
    );
    assert!(!out.exists(), "nothing written");

    // The study's own inputs are checked before any test runs: a size
    // parameter that names no number, a measured curve that cannot be read.
    for (what, extra, expect) in [
        (
            "size",
            "size_parameter = \"contact.frction\"\n",
            "size_parameter = \"contact.frction\"",
        ),
        ("curve", "", "measured curve"),
    ] {
        let mut text = STUDY.replace("group = \"s3\"\n", &format!("group = \"s3\"\n{extra}"));
        if what == "curve" {
            text = text.replace(
                "[study]\n",
                "[study]\nmeasured_curve = \"no-such-curve.csv\"\n",
            );
        }
        let file = dir.join(format!("{what}.toml"));
        std::fs::write(&file, text).unwrap();
        let out = dir.join(format!("out-{what}"));
        let o = triax(&[
            "study",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{what}: {err}");
        assert!(err.contains(expect), "{what}: {err}");
        assert!(!out.exists(), "{what}: nothing written");
    }
}

/// `triax calibrate`'s own settings are checked before any work, every
/// error at once, each naming its flag, its value and what is allowed.
#[test]
fn calibrate_settings_are_checked_before_any_work() {
    let dir = scratch("calibrate_bad");
    let out = dir.join("cal");
    let o = triax(&[
        "calibrate",
        "--out",
        out.to_str().unwrap(),
        "--target-initial-modulus-mpa=-12",
        "--target-phi-deg",
        "95",
        "--tolerance",
        "0",
        "--max-evaluations",
        "0",
        "--modulus-strain",
        "0.5",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    for expect in [
        "--target-initial-modulus-mpa = -12: allowed a finite value above 0 MPa",
        "--target-phi-deg = 95: allowed above 0 and below 90°",
        "--tolerance = 0: allowed above 0 and below 1",
        "--max-evaluations = 0: allowed 1 or more",
        "--modulus-strain = 0.5: allowed above 0 and at most the evaluations' \
         test.final_axial_strain (0.06)",
    ] {
        assert!(err.contains(expect), "{expect}\n{err}");
    }
    assert!(!out.exists(), "nothing written");
    let o = triax(&["calibrate", "--out", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("nothing to calibrate"),
        "{err}"
    );
    assert!(!out.exists(), "nothing written");
}

/// `triax calibrate` on the tiny specimen, loose tolerance. Ignored: each
/// evaluation is a run (minutes in all on a loaded machine), and a 232-grain
/// specimen is too noisy for the modulus to follow kn closely; the search
/// logic is tested on a fake evaluator in `study::calibrate`.
#[test]
#[ignore]
fn calibrate_writes_a_config_for_the_tiny_specimen() {
    let dir = scratch("calibrate_tiny");
    let out = dir.join("cal");
    let mut args = vec![
        "calibrate",
        "--out",
        out.to_str().unwrap(),
        "--target-initial-modulus-mpa",
        "12",
        "--target-q-peak-kpa",
        "50",
        "--tolerance",
        "0.3",
        "--max-evaluations",
        "4",
    ];
    let sets = [
        "specimen.diameter_mm=30",
        "specimen.height_mm=60",
        "specimen.gradation.diameter_mm=6",
        "test.final_axial_strain=0.01",
        "test.boundary=rigid-cylinder",
        "test.confining_pressure_kpa=100",
        "run.max_steps_per_stage=50000",
    ];
    for s in &sets {
        args.push("--set");
        args.push(s);
    }
    let o = triax(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let toml = std::fs::read_to_string(out.join("calibrated.toml")).unwrap();
    assert!(toml.contains("kn_n_per_m"));
    let o = triax(&["check", out.join("calibrated.toml").to_str().unwrap()]);
    assert!(o.status.success(), "the calibrated config is valid");
}

/// Ctrl-C in the middle of the second test: the study exits 130 with the
/// test checkpointed; the next `triax study` resumes that test from its
/// checkpoint (not from scratch) and gives the results of an uninterrupted
/// study.
#[test]
fn a_study_interrupted_by_sigint_resumes_the_test_from_its_checkpoint() {
    let dir = scratch("study_sigint");
    let text = STUDY
        .replace("final_axial_strain = 0.003", "final_axial_strain = 0.02")
        .replace(
            "run.snapshots = 0",
            "run.snapshots = 0\nrun.checkpoint_every_min = 0.0",
        );
    let file = dir.join("long.toml");
    std::fs::write(&file, &text).unwrap();
    let study = |out: &str| {
        let out = dir.join(out);
        triax(&[
            "study",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--jobs",
            "1",
        ])
    };
    let o = study("ref");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let reference = results(&dir.join("ref"));

    let out = dir.join("cut");
    let mut child = Command::new(env!("CARGO_BIN_EXE_triax"))
        .args([
            "study",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--jobs",
            "1",
        ])
        .stderr(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let log = out.join("s3-02-200").join("log.txt");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    while !std::fs::read_to_string(&log).is_ok_and(|l| l.contains("stage shear:")) {
        assert!(
            std::time::Instant::now() < deadline,
            "the second test never reached the shear"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let pid = child.id().to_string();
    assert!(Command::new("kill")
        .args(["-INT", &pid])
        .status()
        .unwrap()
        .success());
    let status = child.wait().unwrap();
    assert_eq!(
        status.code(),
        Some(130),
        "interrupted during the shear of the second test"
    );
    assert!(out.join("s3-02-200").join("checkpoint").is_dir());

    let o = study("cut");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("1 already finished"), "{err}");
    assert!(err.contains("resuming from its checkpoint"), "{err}");
    assert_eq!(
        results(&out),
        reference,
        "the resumed study gives the uninterrupted results"
    );
}

#[test]
fn the_boundary_preset_tests_each_specimen_inside_the_membrane_and_a_rigid_cylinder() {
    // The preset as shipped, made tiny by --set (the varied keys stay: uniform
    // 8 mm and 4 mm grains, membrane and rigid cylinder, σ3 = 150 kPa): a
    // 30 mm x 30 mm specimen, capped stages, shear to 0.2%.
    let dir = scratch("study_boundary");
    let out = dir.join("b");
    let o = triax(&[
        "study",
        "boundary",
        "--out",
        out.to_str().unwrap(),
        "--jobs",
        "2",
        "--set",
        "specimen.diameter_mm=30",
        "--set",
        "specimen.height_mm=30",
        "--set",
        "test.final_axial_strain=0.002",
        "--set",
        "test.inertial_number=2e-3",
        "--set",
        "run.max_steps_per_stage=2000",
        "--set",
        "run.snapshots=0",
        "--set",
        "run.record_every_axial_strain=0.0005",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = results(&out);
    let col = |n: &str| {
        rows[0]
            .iter()
            .position(|c| c == n)
            .unwrap_or_else(|| panic!("no column {n}"))
    };
    let got: Vec<[&str; 4]> = rows[1..]
        .iter()
        .map(|r| {
            [
                r[col("test")].as_str(),
                r[col("group")].as_str(),
                r[col("specimen.gradation.diameter_mm")].as_str(),
                r[col("test.boundary")].as_str(),
            ]
        })
        .collect();
    assert_eq!(
        got,
        vec![
            [
                "boundary-01-d_8_membrane",
                "boundary diameter_mm=8",
                "8.0",
                "membrane"
            ],
            [
                "boundary-02-d_8_rigid-cylinder",
                "boundary diameter_mm=8",
                "8.0",
                "rigid-cylinder"
            ],
            [
                "boundary-03-d_4_membrane",
                "boundary diameter_mm=4",
                "4.0",
                "membrane"
            ],
            [
                "boundary-04-d_4_rigid-cylinder",
                "boundary diameter_mm=4",
                "4.0",
                "rigid-cylinder"
            ],
        ]
    );
    for r in &rows[1..] {
        assert_eq!(r[col("status")], "finished", "{}", r[0]);
        assert_eq!(r[col("confining_pressure_kpa")], "150");
        for k in [
            "q_peak_kpa",
            "q_residual_kpa",
            "q_final_kpa",
            "friction_angle_deg",
            "q_peak_platen_kpa",
            "friction_angle_platen_deg",
        ] {
            assert!(r[col(k)].parse::<f64>().is_ok(), "{}: {k}", r[0]);
        }
        let balls: f64 = r[col("n_membrane_balls")].parse().unwrap();
        assert_eq!(balls > 0.0, r[0].ends_with("membrane"), "{}", r[0]);
    }
    // One specimen per grain size: the same packing inside both boundaries.
    for (a, b) in [(1, 2), (3, 4)] {
        let read = |i: usize| std::fs::read(out.join(&rows[i][0]).join("packing.csv")).unwrap();
        assert_eq!(read(a), read(b), "{} / {}", rows[a][0], rows[b][0]);
    }
    // The two boundaries overlaid, one plot per specimen; the end-of-shear
    // pictures in each test's folder.
    for d in ["8", "4"] {
        for p in ["q_axial_strain", "volumetric_strain"] {
            let f = out
                .join("plots")
                .join(format!("{p}_boundary_diameter_mm_{d}.svg"));
            assert!(f.is_file(), "{}", f.display());
        }
    }
    for r in &rows[1..] {
        assert!(
            out.join(&r[0]).join("plots/outside.png").is_file(),
            "{}",
            r[0]
        );
    }
    // The report inlines both pictures of every test, captioned with its name.
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert_eq!(
        html.matches("data:image/png;base64,").count(),
        2 * (rows.len() - 1),
        "outside and section of each finished test"
    );
    for r in &rows[1..] {
        assert!(html.contains(&format!(": outside ({})", r[0])), "{}", r[0]);
    }
}

/// Two blocks that name one configuration (as the `paper` preset's case 3
/// and case 4 do): the second test is not run again but gets a copy of the
/// first one's outputs, under its own name; a second `triax study` keeps
/// both. results.csv holds the same results in both rows.
#[test]
fn a_configuration_named_twice_runs_once() {
    // The tiny study's base, with two blocks of one configuration.
    let base = &STUDY[STUDY.find("[base]").unwrap()..STUDY.find("[vary]").unwrap()];
    let study = format!(
        "[study]\nname = \"twice\"\ndescription = \"One configuration in two blocks.\"\n\n{base}\
         [[vary]]\ngroup = \"first\"\ntest.confining_pressure_kpa = [100.0]\n\n\
         [[vary]]\ngroup = \"second\"\ntest.confining_pressure_kpa = [150.0, 100.0]\n"
    );
    let dir = scratch("study_twice");
    let file = dir.join("twice.toml");
    std::fs::write(&file, study).unwrap();
    let out = dir.join("out");
    let args = [
        "study",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    // Runs the study; its last line must say `counts`.
    let run = |counts: &str| {
        let o = triax(&args);
        let stderr = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(o.status.success(), "triax study failed:\n{stderr}");
        assert!(stderr.contains(counts), "{stderr}");
    };
    run("3 tests, 2 run now, 0 already finished, 1 copied");
    let rows = results(&out);
    let header = &rows[0];
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (first, copy) = (&rows[1], &rows[3]);
    assert!(copy[0].starts_with("second-") && first[0].starts_with("first-"));
    assert_eq!(copy[col("status")], "finished");
    // Everything but the name and the group is the first test's, and the
    // copy says whose it is.
    let from = col("same_configuration_as");
    assert_eq!(copy[from], first[0]);
    assert_eq!(first[from], "");
    let others = |r: &[String]| -> Vec<String> {
        (2..r.len())
            .filter(|&i| i != from)
            .map(|i| r[i].clone())
            .collect()
    };
    assert_eq!(others(first), others(copy));
    let copied = out.join(&copy[0]);
    assert!(!copied.join("checkpoint").exists());
    let log = std::fs::read_to_string(copied.join("log.txt")).unwrap();
    assert!(
        log.contains(&format!("those of test `{}`", first[0])),
        "{log}"
    );
    let config = std::fs::read_to_string(copied.join("config.toml")).unwrap();
    assert!(config.contains(&format!("name = \"{}\"", copy[0])));
    let status = std::fs::read_to_string(out.join("status.json")).unwrap();
    assert!(status.contains("\"copied\": true"), "{status}");

    // Run again: nothing to do, the copy is kept as finished.
    run("3 tests, 0 run now, 3 already finished, 0 copied");
    assert_eq!(results(&out), rows);

    // As a cluster's tasks: the repeated configuration (task 2) is copied
    // from task 0 once that has finished, not run again.
    let tasks = dir.join("tasks");
    let emit = triax(&[
        "study",
        file.to_str().unwrap(),
        "--out",
        tasks.to_str().unwrap(),
        "--emit",
        "slurm",
    ]);
    assert!(
        emit.status.success(),
        "{}",
        String::from_utf8_lossy(&emit.stderr)
    );
    let task = |k: &str| {
        let o = triax(&["study", tasks.to_str().unwrap(), "--task", k]);
        let stderr = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(o.status.success(), "task {k} failed:\n{stderr}");
        stderr
    };
    task("0");
    let stderr = task("2");
    assert!(stderr.contains("its outputs copied"), "{stderr}");
    assert!(
        !stderr.contains("running"),
        "the copy was run again: {stderr}"
    );
    let summary = std::fs::read_to_string(tasks.join(&copy[0]).join("summary.json")).unwrap();
    assert!(summary.contains(&format!("\"same_configuration_as\": \"{}\"", first[0])));
    assert_eq!(
        std::fs::read(tasks.join(&copy[0]).join("timeseries.csv")).unwrap(),
        std::fs::read(out.join(&copy[0]).join("timeseries.csv")).unwrap()
    );
}

/// `replicates = 2`: two specimens of each configuration (μ = 0.3 and
/// 0.5), seeds 1 and 2 (replicate 1 under the configuration's own name),
/// distinct results, and `results_by_configuration.csv` holding their
/// mean, standard deviation and 95% interval, t(0.975, 1) = 12.7062 times
/// s/√2, computed here from results.csv's rows; the regression on μ over
/// the four specimens, with the slope's interval and error bars.
#[test]
fn replicates_run_with_distinct_seeds_and_are_pooled_with_their_interval() {
    let study = STUDY
        .replace(
            "description = \"Two tiny tests at two confining pressures.\"",
            "description = \"Two configurations, two specimens each.\"\nreplicates = 2",
        )
        .replace(
            "group = \"s3\"\ntest.confining_pressure_kpa = [100.0, 200.0]",
            "group = \"mu\"\nsize_parameter = \"contact.friction\"\ncontact.friction = [0.3, 0.5]",
        );
    let dir = scratch("study_replicates");
    let file = dir.join("rep.toml");
    std::fs::write(&file, study).unwrap();
    let out = dir.join("out");
    let o = triax(&[
        "study",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--jobs",
        "2",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = results(&out);
    let col = |n: &str| rows[0].iter().position(|c| c == n).unwrap();
    let names: Vec<&str> = rows[1..].iter().map(|r| r[0].as_str()).collect();
    assert_eq!(
        names,
        ["mu-01-0.3", "mu-01-0.3-s2", "mu-02-0.5", "mu-02-0.5-s2"]
    );
    let seeds: Vec<&str> = rows[1..].iter().map(|r| r[col("seed")].as_str()).collect();
    assert_eq!(seeds, ["1", "2", "1", "2"]);
    for (name, seed) in [("mu-01-0.3", 1), ("mu-01-0.3-s2", 2)] {
        let cfg =
            std::fs::read_to_string(out.join("configs").join(format!("{name}.toml"))).unwrap();
        assert!(cfg.contains(&format!("seed = {seed}\n")), "{name}:\n{cfg}");
    }
    let q: Vec<f64> = rows[1..3]
        .iter()
        .map(|r| r[col("q_peak_kpa")].parse().unwrap())
        .collect();
    assert_ne!(q[0], q[1], "two specimens, two results");

    let text = std::fs::read_to_string(out.join("results_by_configuration.csv")).unwrap();
    let agg: Vec<Vec<&str>> = text.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(agg.len(), 3, "a header and two configurations:\n{text}");
    let at = |n: &str| agg[0].iter().position(|c| *c == n).unwrap();
    let num = |n: &str| agg[1][at(n)].parse::<f64>().unwrap();
    assert_eq!(agg[1][at("configuration")], "mu-01-0.3");
    assert_eq!(agg[1][at("seeds")], "1 2");
    assert_eq!(agg[1][at("n")], "2");
    let mean = 0.5 * (q[0] + q[1]);
    let sd = (q[0] - q[1]).abs() / 2.0_f64.sqrt();
    let half = 12.7062 * sd / 2.0_f64.sqrt();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-4 * b.abs().max(1.0);
    assert!(close(num("q_peak_kpa_mean"), mean), "{text}");
    assert!(close(num("q_peak_kpa_sd"), sd), "{text}");
    assert!(close(num("q_peak_kpa_ci95_low"), mean - half), "{text}");
    assert!(close(num("q_peak_kpa_ci95_high"), mean + half), "{text}");
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("## Replicates: mean ± 95% interval"), "{md}");
    assert!(md.contains(&format!("{mean:.1} ± {half:.1}")), "{md}");
    // Four points, two sizes: a line with its slope's interval, error bars.
    assert!(md.contains("slope, 95% interval"), "{md}");
    let svg = std::fs::read_to_string(out.join("plots/q_peak_kpa_vs_size_mu.svg")).unwrap();
    assert!(svg.contains("mean ± 95% interval"));
}

/// `--emit slurm` prepares the study and writes the scripts; `--task K`
/// runs one test of the prepared study (what one array task does), and
/// `--status` says where each test stands. The real scheduler is
/// exercised by tools/slurm/test.sh (CI).
#[test]
fn emit_slurm_then_tasks_and_status() {
    let dir = scratch("study_slurm");
    let file = dir.join("tiny.toml");
    std::fs::write(&file, STUDY).unwrap();
    let out = dir.join("s");
    let o = triax(&[
        "study",
        file.to_str().unwrap(),
        "--emit",
        "slurm",
        "--out",
        out.to_str().unwrap(),
        "--time",
        "01:30:00",
        "--max-running",
        "1",
        "--partition",
        "short",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let array = std::fs::read_to_string(out.join("slurm/array.sbatch")).unwrap();
    for line in [
        "#SBATCH --array=0-1%1",
        "#SBATCH --time=01:30:00",
        "#SBATCH --requeue",
        "#SBATCH --signal=B:TERM@120",
        "#SBATCH --partition=short",
        "--task \"$SLURM_ARRAY_TASK_ID\"",
        env!("CARGO_BIN_EXE_triax"),
    ] {
        assert!(array.contains(line), "no `{line}` in:\n{array}");
    }
    let submit = std::fs::read_to_string(out.join("slurm/submit.sh")).unwrap();
    assert!(submit.contains("--dependency=afterany:"), "{submit}");
    assert!(out.join("slurm/report.sbatch").is_file());
    assert!(out.join("configs/s3-02-200.toml").is_file());
    assert!(!out.join("s3-01-100").exists(), "nothing is run");

    let status = |expect: &str| {
        let o = triax(&["study", out.to_str().unwrap(), "--status"]);
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(o.status.success());
        assert!(text.contains(expect), "{text}");
    };
    status("2 tests: 2 pending");
    let o = triax(&[
        "study",
        out.to_str().unwrap(),
        "--task",
        "1",
        "--threads",
        "1",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    status("1 pending, 1 finished");
    // Again: skipped, not rerun.
    let o = triax(&["study", out.to_str().unwrap(), "--task", "1"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("finished earlier, kept"));
    let o = triax(&["study", out.to_str().unwrap(), "--task", "2"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--task = 2: allowed 0 to 1"));
    let o = triax(&[
        "study",
        out.to_str().unwrap(),
        "--emit",
        "slurm",
        "--time",
        "2h",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--time = \"2h\""));
}
