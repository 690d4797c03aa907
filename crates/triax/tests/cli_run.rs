//! End-to-end tests of the `triax` binary: a small test run whose outputs
//! must all parse (SPEC §8.1), `generate`, `check`, and the refusals of bad
//! input before any work (SPEC §9).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

const SPEC_COLUMNS: [&str; 14] = [
    "step",
    "time_s",
    "stage",
    "axial_strain",
    "volumetric_strain",
    "sigma1_kpa",
    "sigma3_kpa",
    "q_kpa",
    "p_kpa",
    "platen_stress_kpa",
    "porosity",
    "coordination",
    "unbalanced_ratio",
    "inertial_number",
];

const SUMMARY_KEYS: [&str; 17] = [
    "q_peak_kpa",
    "axial_strain_at_peak",
    "q_residual_kpa",
    "friction_angle_deg",
    "q_peak_platen_kpa",
    "friction_angle_platen_deg",
    "dilatancy_angle_deg",
    "e50_mpa",
    "initial_modulus_mpa",
    "porosity",
    "coordination",
    "n_particles",
    "n_membrane_balls",
    "d50_mm",
    "confining_pressure_kpa",
    "steps",
    "wall_time_s",
];

const SPECIMEN_KEYS: [&str; 13] = [
    "porosity",
    "n_particles",
    "d_min_mm",
    "d_max_mm",
    "d10_mm",
    "d30_mm",
    "d50_mm",
    "d60_mm",
    "cu",
    "cc",
    "mean_overlap_ratio",
    "max_overlap_ratio",
    "wall_time_s",
];

/// A small specimen: 232 grains of 6 mm in a 30 mm x 60 mm mould. The
/// equilibrium stages are capped (the consolidation then ends "not
/// converged", which must show in the log and summary) and the shear runs at
/// I = 2e-3 to 1% strain, so the whole test takes about a minute.
const SMALL: [&str; 7] = [
    "specimen.diameter_mm=30",
    "specimen.height_mm=60",
    "specimen.gradation.diameter_mm=6",
    "test.final_axial_strain=0.01",
    "test.inertial_number=2e-3",
    "run.max_steps_per_stage=5000",
    "run.snapshots=3",
];

fn triax(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_triax"))
        .args(args)
        .output()
        .expect("the triax binary runs")
}

fn with_sets<'a>(mut args: Vec<&'a str>, sets: &[&'a str]) -> Vec<&'a str> {
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    args
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("cli-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The value of attribute `name` in the first tag of `xml` that has it.
fn attribute(xml: &str, name: &str) -> Option<String> {
    let pat = format!("{name}=\"");
    let start = xml.find(&pat)? + pat.len();
    let end = xml[start..].find('"')? + start;
    Some(xml[start..end].to_string())
}

/// Structure of a .vtu file written by triax: an UnstructuredGrid piece with
/// points, cells and balanced tags. Returns (points, cells).
fn check_vtu(path: &Path) -> (usize, usize) {
    let xml = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(xml.starts_with("<?xml"), "{}", path.display());
    assert!(
        xml.contains("<VTKFile type=\"UnstructuredGrid\""),
        "{}",
        path.display()
    );
    for tag in ["VTKFile", "UnstructuredGrid", "Piece", "Points", "Cells"] {
        assert_eq!(
            xml.matches(&format!("<{tag}")).count(),
            xml.matches(&format!("</{tag}>")).count(),
            "{}: unbalanced <{tag}>",
            path.display()
        );
    }
    let points: usize = attribute(&xml, "NumberOfPoints").unwrap().parse().unwrap();
    let cells: usize = attribute(&xml, "NumberOfCells").unwrap().parse().unwrap();
    (points, cells)
}

/// Whether python3 has meshio; where it has not and `TRIAX_REQUIRE_MESHIO=1`
/// (CI), a failure.
fn meshio_available() -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import meshio"])
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        ok || std::env::var("TRIAX_REQUIRE_MESHIO").as_deref() != Ok("1"),
        "TRIAX_REQUIRE_MESHIO=1 but python3 cannot import meshio (pip install meshio)"
    );
    ok
}

#[test]
fn small_test_end_to_end_outputs_parse() {
    let out = scratch("small-run");
    let out_s = out.to_str().unwrap();
    let args = with_sets(vec!["run", "--out", out_s, "--threads", "2"], &SMALL);
    let started = std::time::Instant::now();
    let o = triax(&args);
    eprintln!("small run took {:.1} s", started.elapsed().as_secs_f64());
    assert!(o.status.success(), "triax run failed:\n{}", stderr(&o));

    // timeseries.csv: SPEC columns first, in order; every row complete and numeric.
    let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let mut lines = ts.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&header[..SPEC_COLUMNS.len()], &SPEC_COLUMNS);
    assert!(header.contains(&"height_m") && header.contains(&"volume_m3"));
    let mut stages = Vec::new();
    let mut shear_rows = 0;
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    // The largest |σ3 − applied|/applied of the shear rows, for summary.json's figure.
    let mut largest_radial = 0.0f64;
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells.len(), header.len(), "row `{line}`");
        // The contact tensor's split adds up to its σ3 and σ1 (to the CSV's rounding).
        let num = |name: &str| cells[col(name)].parse::<f64>().unwrap();
        for (total, prefix) in [("sigma3_kpa", "sigma3"), ("sigma1_kpa", "sigma1")] {
            let parts: f64 = ["platens", "lateral", "rings", "drift"]
                .iter()
                .map(|p| num(&format!("{prefix}_{p}_kpa")))
                .sum();
            assert!(
                (parts - num(total)).abs() < 1e-6 * num(total).abs().max(1.0),
                "{total}: parts {parts} vs {} in `{line}`",
                num(total)
            );
        }
        if cells[2] == "shear" {
            let dev = (num("sigma3_kpa") - 150.0) / 150.0;
            if dev.abs() > largest_radial.abs() {
                largest_radial = dev;
            }
        }
        for (i, c) in cells.iter().enumerate() {
            if i != 2 {
                let v: f64 = c
                    .parse()
                    .unwrap_or_else(|_| panic!("cell `{c}` of `{line}`"));
                assert!(v.is_finite(), "row `{line}`");
            }
        }
        if !stages.contains(&cells[2].to_string()) {
            stages.push(cells[2].to_string());
        }
        shear_rows += usize::from(cells[2] == "shear");
    }
    assert_eq!(stages, ["settle", "confine", "consolidate", "shear"]);
    assert!(shear_rows >= 5, "{shear_rows} shear rows");

    // summary.json: every SPEC key, results of a finished run.
    let s = read_json(&out.join("summary.json"));
    for k in SUMMARY_KEYS {
        assert!(s.get(k).is_some(), "summary.json lacks `{k}`");
    }
    for k in [
        "q_peak_kpa",
        "porosity",
        "coordination",
        "d50_mm",
        "wall_time_s",
    ] {
        assert!(s[k].as_f64().is_some_and(f64::is_finite), "{k} = {}", s[k]);
    }
    assert_eq!(s["status"], "finished");
    assert_eq!(s["n_particles"].as_u64(), Some(232));
    let n_balls = s["n_membrane_balls"].as_u64().unwrap() as usize;
    assert!(n_balls > 1000);
    assert!((s["confining_pressure_kpa"].as_f64().unwrap() - 150.0).abs() < 1e-9);
    assert!(s["steps"].as_u64().unwrap() > 0);
    assert!(s["step_timers"]["stages"]
        .as_array()
        .is_some_and(|a| !a.is_empty()));
    assert!(s["analysis"]["dilatancy_smoothing_window_axial_strain"]
        .as_f64()
        .is_some());
    // The quasi-static figures agree with the time series.
    let qs = &s["quasi_static"];
    let radial = qs["radial_stress_deviation"].as_f64().unwrap();
    assert!(
        (radial - largest_radial).abs() < 1e-6,
        "{radial} vs {largest_radial} from timeseries.csv"
    );
    assert_eq!(qs["tolerance"].as_f64(), Some(0.02));
    assert_eq!(
        qs["met"].as_bool(),
        Some(radial.abs() <= 0.02 && qs["platen_stress_deviation"].as_f64().unwrap().abs() <= 0.02)
    );
    assert!(qs["radial_drift"].as_f64().is_some() && qs["dynamic_met"].is_boolean());
    // The capped consolidation is reported as not converged, in summary and log.
    let stages = s["stages"].as_array().unwrap();
    let names: Vec<&str> = stages
        .iter()
        .map(|r| r["stage"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["settle", "confine", "consolidate", "shear"]);
    for r in stages {
        if r["converged"] == false {
            let name = r["stage"].as_str().unwrap();
            assert!(
                s["warnings"].as_array().unwrap().iter().any(|w| w
                    .as_str()
                    .unwrap()
                    .contains(&format!("stage {name} did not converge"))),
                "a stage that hit its cap must be a warning"
            );
        }
    }
    let log = std::fs::read_to_string(out.join("log.txt")).unwrap();
    for stage in ["generate", "settle", "confine", "consolidate", "shear"] {
        assert!(
            log.contains(&format!("stage {stage} ended")),
            "log lacks the end of {stage}"
        );
    }
    assert!(log.contains("time step"));

    // specimen outputs.
    let spec = read_json(&out.join("specimen.json"));
    for k in SPECIMEN_KEYS {
        assert!(spec.get(k).is_some(), "specimen.json lacks `{k}`");
    }
    let packing = std::fs::read_to_string(out.join("packing.csv")).unwrap();
    assert!(packing.starts_with("id,x,y,z,r\n"));
    assert_eq!(packing.lines().count(), 233);
    let grading = std::fs::read_to_string(out.join("grading.csv")).unwrap();
    assert!(grading.starts_with("size_mm,percent_passing\n"));
    for p in [
        "grading",
        "q_axial_strain",
        "volumetric_strain_axial_strain",
    ] {
        for ext in ["png", "svg"] {
            let f = out.join("plots").join(format!("{p}.{ext}"));
            assert!(
                f.metadata().is_ok_and(|m| m.len() > 1000),
                "{}",
                f.display()
            );
        }
    }

    // VTK: every file of the collection exists and has the right size.
    let pvd = std::fs::read_to_string(out.join("vtk/series.pvd")).unwrap();
    let entries: Vec<&str> = pvd.lines().filter(|l| l.contains("<DataSet")).collect();
    assert_eq!(
        entries.len(),
        3 * 4,
        "3 snapshots and the start of shear, three parts each (grains, membrane, force chains)"
    );
    for e in entries {
        let file = attribute(e, "file").unwrap();
        let (points, cells) = check_vtu(&out.join("vtk").join(&file));
        if file.starts_with("grains_") {
            assert_eq!((points, cells), (232, 232), "{file}");
        } else if file.starts_with("chains_") {
            assert!(
                cells > 0 && points > 0,
                "{file}: force chains between grains"
            );
        } else {
            assert!(file.starts_with("membrane_"), "{file}");
            assert_eq!(points, n_balls, "{file}");
            assert!(cells > points, "{file}: about two triangles per ball");
        }
    }
    if meshio_available() {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tools/check_vtk_meshio.py");
        let o = Command::new("python3")
            .arg(&script)
            .arg(out.join("vtk"))
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "meshio check failed:\n{}{}",
            String::from_utf8_lossy(&o.stdout),
            stderr(&o)
        );
    } else {
        eprintln!("skipped: python3 has no meshio, tools/check_vtk_meshio.py not run");
    }

    // The resolved config loads back.
    let cfg = out.join("config.toml");
    let o = triax(&["check", cfg.to_str().unwrap()]);
    assert!(
        o.status.success(),
        "config.toml does not load back:\n{}",
        stderr(&o)
    );

    // A second run into the same folder is refused without --force, before any work.
    let o = triax(&args);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--force"), "{}", stderr(&o));
    assert!(
        out.join("summary.json").exists(),
        "the refused run must not touch the folder"
    );
}

#[test]
fn bad_config_fails_before_work_naming_every_key() {
    let dir = scratch("bad-config");
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("bad.toml");
    std::fs::write(
        &cfg,
        "[specimen]\nporosity = 0.9\ndiamter_mm = 70.0\n[membrane]\npoisson_ratio = 0.4\n",
    )
    .unwrap();
    let out = dir.join("out");
    let o = triax(&["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(!o.status.success());
    let e = stderr(&o);
    for key in [
        "specimen.porosity",
        "specimen.diamter_mm",
        "membrane.poisson_ratio",
    ] {
        assert!(e.contains(key), "message lacks `{key}`:\n{e}");
    }
    assert!(
        e.contains("diameter_mm"),
        "no suggestion for the misspelt key:\n{e}"
    );
    assert!(!out.exists(), "nothing may be written for a bad config");

    let o = triax(&["check", cfg.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("specimen.porosity"));
}

#[test]
fn physics_checks_fail_before_work() {
    let dir = scratch("physics-checks");
    let out = dir.join("out");
    let out_s = out.to_str().unwrap();
    let cases: [(&str, &str); 2] = [
        // R = 35 mm: r_m must lie in [0.35, 1.0] mm.
        ("membrane.ball_radius_mm=2.0", "membrane.ball_radius_mm"),
        ("run.time_step_s=1.0", "run.time_step_s"),
    ];
    for (set, key) in cases {
        let o = triax(&["run", "--out", out_s, "--set", set]);
        assert!(!o.status.success(), "{set} accepted");
        assert!(
            stderr(&o).contains(key),
            "{set}: message lacks `{key}`:\n{}",
            stderr(&o)
        );
        assert!(!out.exists(), "{set}: nothing may be written");
        let o = triax(&["check", "/dev/null", "--set", set]);
        assert!(!o.status.success(), "check accepted {set}");
        assert!(stderr(&o).contains(key));
    }
    let o = triax(&["check", "/dev/null", "--set", "membrane.ball_radius_mm=2.0"]);
    assert!(
        stderr(&o).contains("between 0.3500 mm and 1.0000 mm"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn foreign_output_folder_is_refused() {
    let dir = scratch("foreign");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("thesis.tex"), "precious").unwrap();
    let o = triax(&["run", "--out", dir.to_str().unwrap()]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("not a triax output folder") && e.contains("--force"),
        "{e}"
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("thesis.tex")).unwrap(),
        "precious"
    );
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
}

#[test]
fn generate_then_check_from_the_packing() {
    let out = scratch("generate");
    let o = triax(&with_sets(
        vec![
            "generate",
            "/dev/null",
            "--out",
            out.to_str().unwrap(),
            "--format",
            "lammps",
        ],
        &SMALL,
    ));
    assert!(o.status.success(), "{}", stderr(&o));
    let spec = read_json(&out.join("specimen.json"));
    for k in SPECIMEN_KEYS {
        assert!(spec.get(k).is_some(), "specimen.json lacks `{k}`");
    }
    assert!(out.join("plots/grading.png").exists() && out.join("plots/grading.svg").exists());
    assert!(!out.join("timeseries.csv").exists());

    // The packing, and the same as a LAMMPS dump (--format lammps).
    for file in ["packing.csv", "packing.dump"] {
        let set = format!("specimen.packing_file={}", out.join(file).display());
        let mut args = with_sets(vec!["check", "/dev/null"], &SMALL);
        args.extend(["--set", &set]);
        let o = triax(&args);
        assert!(o.status.success(), "{file}: {}", stderr(&o));
        assert!(
            String::from_utf8_lossy(&o.stdout).contains("232 grains"),
            "{file}"
        );
    }

    // A packing file that is not one is a config error naming the key.
    let bad = format!(
        "specimen.packing_file={}",
        out.join("specimen.json").display()
    );
    let o = triax(&["check", "/dev/null", "--set", &bad]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("specimen.packing_file"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn check_prints_derived_quantities() {
    let o = triax(&["check", "/dev/null"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    for what in [
        "expected",
        "membrane:",
        "time step",
        "inertial number",
        "shear",
        "expected time",
    ] {
        assert!(text.contains(what), "check output lacks `{what}`:\n{text}");
    }
}

/// A runtime fault (here a membrane too weak for σ3 tears) stops the test
/// with a diagnostic naming the keys to change, exits non-zero, and keeps
/// what was written; the run starts from a saved packing (no generation).
#[test]
fn runtime_fault_keeps_outputs_and_packing_file_skips_generation() {
    let dir = scratch("fault");
    let specimen = dir.join("specimen");
    let o = triax(&with_sets(
        vec!["generate", "/dev/null", "--out", specimen.to_str().unwrap()],
        &SMALL,
    ));
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.join("run");
    let packing = format!(
        "specimen.packing_file={}",
        specimen.join("packing.csv").display()
    );
    let mut args = with_sets(vec!["run", "--out", out.to_str().unwrap()], &SMALL);
    args.extend([
        "--set",
        &packing,
        "--set",
        "membrane.bond_normal_strength_n=1e-6",
        "--set",
        "run.max_steps_per_stage=1000",
    ]);
    let o = triax(&args);
    assert!(!o.status.success(), "a torn membrane must fail the run");
    let e = stderr(&o);
    assert!(e.contains("membrane.bond_normal_strength_n"), "{e}");
    let log = std::fs::read_to_string(out.join("log.txt")).unwrap();
    assert!(log.contains("stage generate skipped"), "{log}");
    assert!(!log.contains("stage generate ended"));
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["status"], "failed");
    assert!(s["error"].as_str().unwrap().contains("tore"));
    assert_eq!(read_json(&out.join("triax-run.json"))["status"], "failed");
    let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    assert!(
        ts.lines().count() >= 2,
        "the records before the fault are kept"
    );
    assert_eq!(
        read_json(&out.join("specimen.json"))["source"],
        "packing_file"
    );
}

/// `test.boundary = "rigid-box"` end to end: the specimen is generated in a
/// square box mould of side `test.box_width_mm`, the four side walls are
/// servoed to σ3, the run finishes with every output; `check` reports the
/// box; a box too narrow for the grains is refused before any work.
#[test]
fn rigid_box_run_finishes() {
    let out = scratch("rigid-box");
    let out_s = out.to_str().unwrap();
    let box_sets = [
        "test.boundary=\"rigid-box\"",
        "test.box_width_mm=36",
        "specimen.porosity=0.44",
    ];
    let mut args = with_sets(vec!["run", "--out", out_s, "--threads", "2"], &SMALL);
    args = with_sets(args, &box_sets);
    let o = triax(&args);
    assert!(o.status.success(), "rigid-box run failed:\n{}", stderr(&o));
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["status"], "finished");
    assert_eq!(s["n_membrane_balls"].as_u64(), Some(0));
    assert!(s["q_peak_kpa"].as_f64().is_some_and(|q| q > 0.0));

    // Generated in the box: every grain inside it (up to its wall overlap).
    let spec = read_json(&out.join("specimen.json"));
    assert_eq!(spec["mould"], "square box");
    assert_eq!(spec["width_mm"].as_f64(), Some(36.0));
    let packing = std::fs::read_to_string(out.join("packing.csv")).unwrap();
    let mut n = 0;
    let mut outside_cylinder = false;
    for line in packing.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|c| c.parse().unwrap()).collect();
        let (x, y, r) = (v[1], v[2], v[4]);
        assert!(
            x.abs().max(y.abs()) + r <= 0.018 + 0.05 * r,
            "grain outside the box: {line}"
        );
        outside_cylinder |= x.hypot(y) + r > 0.018 + 0.05 * r;
        n += 1;
    }
    assert_eq!(s["n_particles"].as_u64(), Some(n));
    assert!(outside_cylinder, "the box's corners must be filled too");

    // The side walls held σ3 through shear (boundary_stress_kpa column).
    let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let mut lines = ts.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (stage, wall) = (col("stage"), col("boundary_stress_kpa"));
    let mut shear = 0;
    for line in lines {
        let c: Vec<&str> = line.split(',').collect();
        if c[stage] == "shear" {
            let sw: f64 = c[wall].parse().unwrap();
            assert!((sw - 150.0).abs() < 0.05 * 150.0, "side walls at {sw} kPa");
            shear += 1;
        }
    }
    assert!(shear >= 5, "{shear} shear rows");

    // check: the box's counts and time step.
    let mut args = with_sets(vec!["check", "/dev/null"], &SMALL);
    args = with_sets(args, &box_sets);
    let o = triax(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    for what in [
        "square box 36.0 mm x 60.0 mm",
        "expected",
        "time step",
        "RigidBox",
    ] {
        assert!(text.contains(what), "check output lacks `{what}`:\n{text}");
    }
    assert!(!text.contains("membrane:"), "{text}");

    // A box too narrow for the grains: refused before work, naming the box width.
    let narrow = scratch("rigid-box-narrow");
    let o = triax(&with_sets(
        vec!["run", "--out", narrow.to_str().unwrap()],
        &["test.boundary=\"rigid-box\"", "test.box_width_mm=12"],
    ));
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("specimen.gradation.diameter_mm"),
        "{}",
        stderr(&o)
    );
    assert!(!narrow.exists(), "nothing may be written");
}
