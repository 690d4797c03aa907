//! `triax`: DEM simulator of the drained triaxial test with a flexible membrane.

mod bands;
mod bench;
mod bulging;
mod check;
mod checkpoint;
mod config;
mod frame;
mod generate_cmd;
mod outdir;
mod output;
mod pictures;
mod progress;
// The software renderer, for `triax render` and the end-of-shear pictures.
mod render;
mod render_cmd;
mod resolve;
mod resume;
mod run;
mod signals;
mod snapshot;
mod summary;
mod testhooks;
mod vtu_read;

use std::path::PathBuf;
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
    },
    /// Run a parameter study (a preset name or a study file).
    Study,
    /// Calibrate micro-parameters against a target.
    Calibrate,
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
        view: render::View,
        /// Output PNG (default DIR/plots/render-VIEW-FIELD-K.png).
        #[arg(long)]
        output: Option<PathBuf>,
        /// Turn the specimen about its axis first (degrees).
        #[arg(long, default_value_t = 0.0)]
        azimuth: f64,
        /// Image width in pixels.
        #[arg(long, default_value_t = 900)]
        width: u32,
        /// Leave out the force chains.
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
    },
    /// Print the full default configuration, with a comment on every key.
    Config,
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

fn main() -> ExitCode {
    let cli = Cli::parse();
    match execute(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if signals::is_interruption(&e) => {
            eprintln!("{e:#}");
            ExitCode::from(signals::EXIT_INTERRUPTED)
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn execute(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Config => {
            print!("{}", config::default_toml_with_comments());
            Ok(())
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
        } => generate_cmd::command(&config, &out, &sets, threads, force),
        Command::Bench {
            packing,
            steps,
            threads,
            dt,
            warmup,
        } => bench::run(&bench::BenchOptions {
            packing: &packing,
            steps,
            threads,
            dt,
            warmup,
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
        Command::Resume { dir, threads } => resume::command(&dir, threads),
        other => anyhow::bail!("`triax {}` is not implemented yet", name_of(&other)),
    }
}

fn name_of(command: &Command) -> &'static str {
    match command {
        Command::Run { .. } => "run",
        Command::Generate { .. } => "generate",
        Command::Study => "study",
        Command::Calibrate => "calibrate",
        Command::Resume { .. } => "resume",
        Command::Report { .. } => "report",
        Command::Render { .. } => "render",
        Command::Bench { .. } => "bench",
        Command::Config => "config",
        Command::Check { .. } => "check",
    }
}
