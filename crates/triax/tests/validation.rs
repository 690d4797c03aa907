//! The catalogue of bad input of SPEC §9, one case each, through the binary:
//! the run exits non-zero before any work (no `timeseries.csv`, nothing in
//! the output folder), and the message names the key and what is allowed.
//! (`cli_run.rs` checks that several errors are reported at once; the
//! config loader's unit tests cover every key's range.)

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("validation-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn triax(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_triax"))
        .args(args)
        .output()
        .expect("the triax binary runs")
}

/// Runs `triax run [file] --out OUT --set ...`; asserts the refusal.
fn refused(name: &str, toml: Option<&str>, sets: &[&str], expected: &[&str]) {
    let dir = scratch(name);
    let out = dir.join("out");
    let cfg = dir.join("bad.toml");
    let mut args: Vec<String> = vec!["run".into()];
    if let Some(text) = toml {
        std::fs::write(&cfg, text).unwrap();
        args.push(cfg.display().to_string());
    }
    args.extend(["--out".into(), out.display().to_string()]);
    for s in sets {
        args.extend(["--set".into(), s.to_string()]);
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = triax(&args);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{name}: accepted");
    for text in expected {
        assert!(e.contains(text), "{name}: message lacks `{text}`:\n{e}");
    }
    assert!(
        !out.join("timeseries.csv").exists() && !out.exists(),
        "{name}: something was written"
    );
}

#[test]
fn malformed_toml_names_line_and_column() {
    refused(
        "syntax",
        Some("[specimen]\ndiameter_mm = = 70\n"),
        &[],
        &["bad.toml:2:15", "malformed TOML"],
    );
}

#[test]
fn missing_file_is_named() {
    let o = triax(&[
        "run",
        "/nonexistent/triax.toml",
        "--out",
        "/nonexistent/out",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/triax.toml"));
}

#[test]
fn unknown_key_gets_a_suggestion() {
    refused(
        "unknown-key",
        Some("[test]\nconfining_presure_kpa = 100\n"),
        &[],
        &[
            "test.confining_presure_kpa",
            "unknown key",
            "did you mean `test.confining_pressure_kpa`?",
        ],
    );
}

#[test]
fn wrong_type_names_the_expected_type() {
    refused(
        "wrong-type",
        Some("[test]\nconfining_pressure_kpa = \"high\"\n"),
        &[],
        &[
            "test.confining_pressure_kpa",
            "wrong type, expected a number",
        ],
    );
}

#[test]
fn non_positive_size() {
    refused(
        "size",
        None,
        &["specimen.diameter_mm=0"],
        &["specimen.diameter_mm", "allowed > 0"],
    );
    refused(
        "size-grain",
        None,
        &["specimen.gradation.diameter_mm=-2"],
        &["specimen.gradation.diameter_mm", "allowed"],
    );
}

#[test]
fn porosity_out_of_reach() {
    refused(
        "porosity",
        None,
        &["specimen.porosity=0.7"],
        &["specimen.porosity", "0.26 ≤ n ≤ 0.60"],
    );
}

#[test]
fn poisson_ratio_outside_the_lattice_range() {
    refused(
        "poisson",
        None,
        &["membrane.poisson_ratio=0.34"],
        &["membrane.poisson_ratio", "−1 < ν < 1/3"],
    );
}

#[test]
fn membrane_radius_ratio_outside_35_100() {
    refused(
        "radius-ratio",
        None,
        &["membrane.ball_radius_mm=0.1"],
        &[
            "membrane.ball_radius_mm",
            "[35, 100]",
            "between 0.3500 mm and 1.0000 mm",
        ],
    );
}

#[test]
fn largest_grain_too_large_for_the_mould() {
    refused(
        "d-max",
        None,
        &["specimen.gradation.diameter_mm=40"],
        &[
            "specimen.gradation.diameter_mm",
            "largest diameter < 35.0 mm",
        ],
    );
}

#[test]
fn fractions_not_summing_to_one() {
    refused(
        "fractions",
        Some(
            "[specimen.gradation]\nkind = \"mixture\"\ndiameters_mm = [4.0, 12.0]\nvolume_fractions = [0.5, 0.4]\n",
        ),
        &[],
        &["specimen.gradation.volume_fractions", "summing to 1", "0.9"],
    );
}

#[test]
fn non_monotonic_sieve_table() {
    refused(
        "sieve",
        Some(
            "[specimen.gradation]\nkind = \"table\"\nsieve_mm = [4, 8, 6]\npassing_percent = [0, 50, 100]\n",
        ),
        &[],
        &["specimen.gradation.sieve_mm", "strictly increasing"],
    );
}

#[test]
fn explicit_time_step_above_critical() {
    refused(
        "dt",
        None,
        &["run.time_step_s=1e-3"],
        &["run.time_step_s", "at most the critical time step"],
    );
}

#[test]
fn final_strain_not_positive() {
    for (k, v) in ["0", "-0.1"].iter().enumerate() {
        let set = format!("test.final_axial_strain={v}");
        refused(
            &format!("final-strain-{k}"),
            None,
            &[&set],
            &["test.final_axial_strain", "0 < ε1 ≤ 0.5"],
        );
    }
}

#[test]
fn foreign_folder_without_force() {
    let dir = scratch("foreign");
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    let o = triax(&["run", "--out", dir.to_str().unwrap()]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("not a triax output folder") && e.contains("--force"),
        "{e}"
    );
    assert!(!dir.join("timeseries.csv").exists());
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "nothing added");
}

#[test]
fn unwritable_output_folder() {
    let dir = scratch("unwritable");
    // A folder below a regular file cannot be created, even by root.
    std::fs::write(dir.join("file"), "").unwrap();
    let out = dir.join("file/out");
    let o = triax(&["run", "--out", out.to_str().unwrap()]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("output folder") && e.contains("cannot be created"),
        "{e}"
    );
}
