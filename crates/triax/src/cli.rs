//! The command line: `triax run`, `check`, `study`, ... parsed by clap and
//! dispatched to the pipeline's modules.

use std::path::PathBuf;

use crate::{
    bench, check, config, generate_cmd, render_cmd, report_test, resume, run, signals, study,
};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// DEM simulator of the drained triaxial test with a flexible membrane.
#[derive(Parser, Debug)]
#[command(name = "triax", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run one triaxial test (no CONFIG: the built-in default test).
    Run {
        /// TOML configuration file.
        config: Option<PathBuf>,
        /// Output folder (default runs/<name>-<time>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (0 = all cores); overrides run.threads.
        #[arg(long)]
        threads: Option<usize>,
        /// Override a config key, e.g. --set test.confining_pressure_kpa=100.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Overwrite a non-empty output folder.
        #[arg(long)]
        force: bool,
    },
    /// Generate the specimen alone, reusable by later runs (specimen.packing_file).
    Generate {
        /// TOML configuration file.
        config: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Override a config key.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Worker threads (0 = all cores); overrides run.threads.
        #[arg(long)]
        threads: Option<usize>,
        /// Overwrite a non-empty output folder.
        #[arg(long)]
        force: bool,
        /// Also write the packing for another code: yade (packing.txt, YADE
        /// textExt x y z r) or lammps (packing.dump, a LAMMPS/LIGGGHTS dump for
        /// read_dump and OVITO); packing.csv is always written.
        #[arg(long, value_enum, default_value = "csv")]
        format: crate::packing_io::PackingFormat,
    },
    /// Run a parameter study (a preset name or a study file); resumable.
    Study {
        /// A preset (sensitivity-stiffness, sensitivity-friction, validation,
        /// case1, case2, case3, case4, paper, boundary) or a study file (TOML).
        what: String,
        /// Study folder (default studies/<name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Tests run at once, one thread each (default: the number of cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Override a key of the base configuration (the varied keys apply on top).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// A measured stress-strain curve (CSV: axial strain, q kPa) to overlay.
        #[arg(long)]
        measured: Option<PathBuf>,
        /// Threads of each test (default: 1 with several jobs, else all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Prepare the study folder and write a cluster scheduler's scripts
        /// (DIR/slurm/: array.sbatch, report.sbatch, submit.sh) instead of
        /// running (docs/cluster.md).
        #[arg(long, value_enum)]
        emit: Option<Emit>,
        /// --emit slurm: the partition (#SBATCH --partition).
        #[arg(long)]
        partition: Option<String>,
        /// --emit slurm: each task's time limit, HH:MM:SS or D-HH:MM:SS.
        #[arg(long, default_value = "04:00:00")]
        time: String,
        /// --emit slurm: cores of each task, also its test's threads.
        #[arg(long, default_value_t = 1)]
        cpus_per_task: usize,
        /// --emit slurm: at most this many tasks at once (--array=…%M).
        #[arg(long)]
        max_running: Option<usize>,
        /// --emit slurm: the account to charge (#SBATCH --account).
        #[arg(long)]
        account: Option<String>,
        /// Run only the K-th test (0-based) of the study in the folder WHAT:
        /// one task of a job array; resumes or skips it as needed.
        #[arg(long, value_name = "K")]
        task: Option<usize>,
        /// Print where each test of the study in the folder WHAT stands
        /// (finished, running, interrupted, stopped, failed, pending).
        #[arg(long)]
        status: bool,
    },
    /// Calibrate kn = ks from a target modulus, then the friction from a peak.
    Calibrate {
        /// Base configuration (default: the built-in one).
        config: Option<PathBuf>,
        /// Output folder (calibrated.toml, calibration.json, evaluations/).
        #[arg(long, default_value = "calibration")]
        out: PathBuf,
        /// Override a config key of every evaluation (e.g. a small specimen).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Worker threads of each evaluation run.
        #[arg(long)]
        threads: Option<usize>,
        /// Target initial tangent modulus, MPa.
        #[arg(long, conflicts_with = "target_e50_mpa")]
        target_initial_modulus_mpa: Option<f64>,
        /// Target secant modulus E50, MPa.
        #[arg(long)]
        target_e50_mpa: Option<f64>,
        /// Target peak deviatoric stress, kPa.
        #[arg(long, conflicts_with = "target_phi_deg")]
        target_q_peak_kpa: Option<f64>,
        /// Target peak friction angle, degrees.
        #[arg(long)]
        target_phi_deg: Option<f64>,
        /// Measured curve (CSV: axial strain, q kPa): targets from it, then the misfit minimised.
        #[arg(long)]
        curve: Option<PathBuf>,
        /// Relative tolerance on each target.
        #[arg(long, default_value_t = 0.05)]
        tolerance: f64,
        /// Evaluations per search.
        #[arg(long, default_value_t = 8)]
        max_evaluations: usize,
        /// Axial strain of the short modulus runs.
        #[arg(long, default_value_t = 0.005)]
        modulus_strain: f64,
        /// Golden-section steps on the curve misfit (with --curve).
        #[arg(long, default_value_t = 4)]
        refine_steps: usize,
        /// Which peak the friction search matches: the contact tensor's, or
        /// the platens' with the cell pressure (the laboratory's convention).
        #[arg(long, value_enum, default_value = "tensor")]
        peak_stress: study::calibrate::PeakStress,
    },
    /// Continue a stopped test from its last checkpoint.
    Resume {
        /// The test's output folder.
        dir: PathBuf,
        /// Worker threads (0 = all cores); overrides run.threads (results do not depend on it).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Rebuild the plots and report of a finished test or study.
    Report {
        /// The test or study folder.
        dir: PathBuf,
    },
    /// Render a picture of a VTK snapshot of a test (section or outside view).
    Render {
        /// The test's output folder (finished or still running).
        dir: PathBuf,
        /// Snapshot number (default: the last one written).
        #[arg(long)]
        snapshot: Option<usize>,
        /// Field: shear_strain, volumetric_strain, d2min, d2min_d50,
        /// displacement, displacement_z, rotation_angle, radial_displacement,
        /// radius, ... (outside: radial_expansion of the membrane).
        /// Default: shear_strain (section), radial_expansion (outside).
        #[arg(long)]
        field: Option<String>,
        /// section (a vertical slab through the axis) or outside.
        #[arg(long, default_value = "section")]
        view: triax_post::render::View,
        /// Output PNG (default DIR/plots/render-VIEW-FIELD-K.png).
        #[arg(long)]
        output: Option<PathBuf>,
        /// Turn the specimen about its axis first (degrees).
        #[arg(long, default_value_t = 0.0)]
        azimuth: f64,
        /// Image width in pixels.
        #[arg(long, default_value_t = 900)]
        width: u32,
        /// Leave out the force chains (drawn on sections only).
        #[arg(long)]
        no_chains: bool,
    },
    /// Benchmark scene (particle-steps per second) from a packing file.
    Bench {
        /// Packing file (`# box ...` header, `x y z r` lines).
        #[arg(long)]
        packing: PathBuf,
        /// Timed steps.
        #[arg(long, default_value_t = 1000)]
        steps: u64,
        /// Worker threads.
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Time step, s.
        #[arg(long)]
        dt: f64,
        /// Untimed warm-up steps.
        #[arg(long, default_value_t = 200)]
        warmup: u64,
        /// Instruction set of the step's loops: `widest` (x86-64-v4 where
        /// the CPU has AVX-512, else x86-64-v3 where it has AVX2 and FMA),
        /// `x86-64-v3`, or `baseline` (SSE2), for comparing them; results
        /// are the same bit for bit.
        #[arg(long, default_value = "widest")]
        isa: triax_core::isa::InstructionSet,
    },
    /// Print the full default configuration, with a comment on every key.
    Config {
        /// Print the key reference as Markdown instead (the tables of
        /// docs/config.md: every key with its default, unit and meaning, and
        /// the allowed ranges).
        #[arg(long)]
        markdown: bool,
    },
    /// Validate a configuration and print what it resolves to.
    Check {
        /// TOML configuration file.
        config: PathBuf,
        /// Override a config key.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Worker threads (only matters for the thread count shown).
        #[arg(long)]
        threads: Option<usize>,
    },
}

/// A cluster scheduler whose scripts `triax study --emit` writes.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum Emit {
    /// Slurm: a job array, a report job after it, a submit script.
    Slurm,
}

/// Parses the command line, runs the command, and returns the process's
/// exit status (130, 143, 129 after a stop signal; 1 after an error).
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match execute(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if signals::is_interruption(&e) => {
            eprintln!("{e:#}");
            ExitCode::from(
                signals::interruption(&e).map_or(signals::EXIT_INTERRUPTED, |i| i.exit_code()),
            )
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn execute(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Config { markdown } => {
            let text = if markdown {
                config::reference_markdown()
                    .into_iter()
                    .map(|(_, t)| t + "\n")
                    .collect()
            } else {
                config::default_toml_with_comments()
            };
            print_piped(&text)
        }
        Command::Check {
            config: path,
            sets,
            threads,
        } => check::command(&path, &sets, threads),
        Command::Run {
            config,
            out,
            threads,
            sets,
            force,
        } => run::command(run::RunArgs {
            config,
            out,
            threads,
            sets,
            force,
        }),
        Command::Generate {
            config,
            out,
            sets,
            threads,
            force,
            format,
        } => generate_cmd::command(&config, &out, &sets, threads, force, format),
        Command::Bench {
            packing,
            steps,
            threads,
            dt,
            warmup,
            isa,
        } => bench::run(&bench::BenchOptions {
            packing: &packing,
            steps,
            threads,
            dt,
            warmup,
            isa,
        }),
        Command::Render {
            dir,
            snapshot,
            field,
            view,
            output,
            azimuth,
            width,
            no_chains,
        } => {
            let out = render_cmd::command(&render_cmd::RenderArgs {
                dir,
                snapshot,
                field,
                view,
                output,
                azimuth_deg: azimuth,
                width_px: width,
                no_chains,
            })?;
            println!("{}", out.display());
            Ok(())
        }
        Command::Resume { dir, threads } => resume::command(&dir, threads).map(drop),
        Command::Study {
            what,
            out,
            jobs,
            sets,
            measured,
            threads,
            emit,
            partition,
            time,
            cpus_per_task,
            max_running,
            account,
            task,
            status,
        } => study::command(study::StudyArgs {
            what,
            out,
            jobs,
            sets,
            measured,
            emit_slurm: emit.map(|Emit::Slurm| study::cluster::SlurmOptions {
                partition,
                time,
                cpus_per_task,
                max_running,
                account,
            }),
            task,
            status,
            threads,
        }),
        Command::Report { dir } if dir.join(study::STUDY_FILE).is_file() => {
            study::report_command(&dir)
        }
        Command::Report { dir } => report_test::command(&dir),
        Command::Calibrate {
            config,
            out,
            sets,
            threads,
            target_initial_modulus_mpa,
            target_e50_mpa,
            target_q_peak_kpa,
            target_phi_deg,
            curve,
            tolerance,
            max_evaluations,
            modulus_strain,
            refine_steps,
            peak_stress,
        } => {
            let (modulus, peak) = study::calibrate::targets(
                target_initial_modulus_mpa,
                target_e50_mpa,
                target_q_peak_kpa,
                target_phi_deg,
                &study::calibrate::flag,
            )?;
            study::calibrate::command(study::calibrate::CalibrateArgs {
                config,
                sets,
                options: study::calibrate::CalibrateOptions {
                    out,
                    threads,
                    modulus,
                    peak,
                    curve,
                    tolerance,
                    max_evaluations,
                    modulus_strain,
                    refine_steps,
                    peak_stress,
                },
            })
        }
    }
}

/// Writes `text` to standard output; a reader that stops early (`triax
/// config | head`) is not an error.
fn print_piped(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}
