//! `triax`: DEM simulator of the drained triaxial test with a flexible
//! membrane. The command line lives in the library ([`triax::cli`]).

fn main() -> std::process::ExitCode {
    triax::cli::main()
}
