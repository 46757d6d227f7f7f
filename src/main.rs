//! The `sdfbake` command: parses arguments, runs one subcommand, maps the outcome to an exit code
//! (0 ok, 1 a requested threshold was exceeded, 2 error).

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
