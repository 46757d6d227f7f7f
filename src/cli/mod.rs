//! Command-line interface: one file per subcommand. The only place that prints or exits.
//!
//! Exit codes for every subcommand: 0 ok, 1 a requested threshold was exceeded, 2 error (the
//! message goes to stderr; a panic is reported as an internal error, also with code 2).

mod bake;
mod common;
mod convert;
mod demo;
mod eval;
mod info;
mod input;
mod mesh;
mod progress;
mod query;
mod ray;
mod render;
mod sweep;
mod sweep_report;
mod view;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// What a subcommand reports back to `main`.
pub enum Outcome {
    /// Everything asked for was done and met.
    Ok,
    /// The work was done, but a threshold the user set (e.g. `--max-error`) was exceeded.
    ThresholdExceeded,
}

#[derive(Parser)]
#[command(
    name = "sdfbake",
    version,
    about = "Bake triangle meshes into exact signed distance fields, render them, measure the error",
    after_help = "Examples:
  sdfbake demo                                     # bake, render and measure data/bunny.obj
  sdfbake bake data/bunny.obj -o bunny.sdfb --res 256
  sdfbake render bunny.sdfb -o bunny.png
  sdfbake eval bunny.sdfb --reference data/bunny.obj
  sdfbake <COMMAND> --help                         # each command's flags and examples"
)]
struct Cli {
    /// No progress output on stderr (results and errors are still printed).
    #[arg(short = 'q', long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Bake the bundled bunny, write the grid, render it, and print the error and speed summary.
    Demo(demo::Args),
    /// Load a mesh and report its size, bounds and topology.
    Info(info::Args),
    /// Signed distances at points from an NPY file.
    Query(query::Args),
    /// Bake a mesh into a signed distance grid.
    Bake(bake::Args),
    /// Convert a grid file: any format to any other (.sdfb, .npy, .exr, .vdb), band <-> dense.
    Convert(convert::Args),
    /// Render a field (scene:NAME, grid or mesh) to PNG or EXR; report rays, steps and speed.
    Render(render::Args),
    /// March one ray and print every step and the hit (t, steps, normal).
    Ray(ray::Args),
    /// Measure a grid against a reference (mesh or scene:NAME); exit 1 over --max-error.
    Eval(eval::Args),
    /// Bake at several resolutions and measure each: sweep.csv, sweep.md, PNG plots.
    Sweep(sweep::Args),
    /// Extract the iso-surface of a grid (or of a mesh or scene baked first) as a watertight mesh.
    Mesh(mesh::Args),
    /// Write one self-contained HTML page that sphere-traces and slices a grid in the browser.
    View(view::Args),
}

/// Parses the command line, runs it and maps the outcome to an exit code.
pub fn main() -> ExitCode {
    std::panic::set_hook(Box::new(|info| {
        let loc = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        eprintln!("sdfbake: internal error (a bug, please report it): {msg}{loc}");
    }));
    let cli = Cli::parse();
    progress::set_quiet(cli.quiet);
    let result = std::panic::catch_unwind(|| run(cli.command));
    match result {
        Ok(Ok(Outcome::Ok)) => ExitCode::SUCCESS,
        Ok(Ok(Outcome::ThresholdExceeded)) => ExitCode::from(1),
        Ok(Err(e)) => {
            eprintln!("sdfbake: error: {}", error_text(&e));
            ExitCode::from(2)
        }
        Err(_) => ExitCode::from(2),
    }
}

fn run(command: Command) -> anyhow::Result<Outcome> {
    match command {
        Command::Demo(a) => demo::run(a),
        Command::Info(a) => info::run(a),
        Command::Query(a) => query::run(a),
        Command::Bake(a) => bake::run(a),
        Command::Convert(a) => convert::run(a),
        Command::Render(a) => render::run(a),
        Command::Ray(a) => ray::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Mesh(a) => mesh::run(a),
        Command::View(a) => view::run(a),
    }
}

/// The error and its causes on one line, `outer: cause: cause`, each text once: a cause whose
/// text the message before it already ends with (an [`sdfbake::Error::Io`] shows its OS error
/// in its own message and also hands it out as its source) is not repeated.
pub fn error_text(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.ends_with(&text) || out.contains(&format!("{text}: ")) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

/// Prints a value as one line of JSON on stdout.
pub fn print_json(value: &serde_json::Value) {
    println!("{value}");
}
