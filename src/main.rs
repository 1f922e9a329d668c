//! The `raypack` command line: parse, run, map the outcome to an exit code.

/// `eprintln!` that drops what stderr cannot take (`2>/dev/full`, a pipe whose reader has
/// gone) instead of panicking: messages are no part of the work, which goes on with its exit
/// code, as with a closed stdout ([`cli::print`]).
macro_rules! stderr_line {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

mod cli;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use cli::{
    bench::BenchArgs, check::CheckArgs, diff::DiffArgs, generate::GenerateArgs, render::RenderArgs,
};

const EXIT_CODES: &str = "Exit codes: 0 success, 1 failure (I/O, or `diff` over its limits), \
2 usage error, 3 invalid scene (nothing is traced or written; with --keep-going, the other \
scenes are), 129 / 130 / 131 / 143 stopped by SIGHUP / SIGINT / SIGQUIT / SIGTERM (finished \
images are kept; rerun with --skip-existing; `bench` prints what finished).";

#[derive(Parser)]
#[command(
    name = "raypack",
    version = version(),
    about = "A throughput raytracer for Computer Graphics From Scratch: a scalar reference backend and a SIMD packet backend of 8 lanes (16 in an AVX-512 build)",
    after_help = EXIT_CODES
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render scenes or animations (the book's reflections demo when none is given) to PNG, PPM or
    /// EXR.
    #[command(after_help = EXIT_CODES)]
    Render(RenderArgs),
    /// Validate scene files without rendering them.
    #[command(after_help = EXIT_CODES)]
    Check(CheckArgs),
    /// Compare two images pixel by pixel.
    #[command(after_help = EXIT_CODES)]
    Diff(DiffArgs),
    /// Time the packet backend against the scalar one: full frames, trace-only replays per ray
    /// kind, or sweeps over sphere count, image size or depth.
    #[command(after_help = EXIT_CODES)]
    Bench(BenchArgs),
    /// Write a seeded benchmark scene (the generators of the bench sweeps) as a scene file,
    /// with its spheres inline or in a PLY sphere file.
    #[command(after_help = EXIT_CODES)]
    Generate(GenerateArgs),
}

/// A failure and the exit code it maps to.
struct Failure {
    code: u8,
    error: anyhow::Error,
}

impl Failure {
    /// A run stopped by `signal`: the exit status a shell reports for a process it ended.
    fn stopped(signal: i32, error: anyhow::Error) -> Failure {
        Failure {
            code: u8::try_from(128 + signal).unwrap_or(1),
            error,
        }
    }
}

impl From<anyhow::Error> for Failure {
    fn from(error: anyhow::Error) -> Failure {
        let code = match error.downcast_ref::<raypack::Error>() {
            Some(raypack::Error::Scene(_)) => 3,
            Some(raypack::Error::UnsupportedFormat { .. }) => 2,
            _ => 1,
        };
        Failure { code, error }
    }
}

impl From<raypack::Error> for Failure {
    fn from(error: raypack::Error) -> Failure {
        anyhow::Error::from(error).into()
    }
}

fn usage(message: String) -> Failure {
    Failure {
        code: 2,
        error: anyhow::anyhow!(message),
    }
}

// The processor has been checked before `main` (see `cli::cpu`).
fn main() -> ExitCode {
    let cli = Cli::parse();
    let outcome = match cli.command {
        Command::Render(args) => cli::render::run(args),
        Command::Check(args) => cli::check::run(&args),
        Command::Diff(args) => cli::diff::run(&args),
        Command::Bench(args) => cli::bench::run(args),
        Command::Generate(args) => cli::generate::run(&args),
    };
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            stderr_line!("raypack: {}", message(&failure.error));
            ExitCode::from(failure.code)
        }
    }
}

/// An error and its causes, `: `-separated, each said once: many errors (an I/O error of a
/// path, an image error) already include the cause they carry in their own text.
fn message(error: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in error.chain() {
        let part = cause.to_string();
        if text.contains(&part) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&part);
    }
    text
}

/// `--version`: the crate version and the SIMD instruction set the packet backend was built for.
fn version() -> &'static str {
    static VERSION: std::sync::LazyLock<String> = std::sync::LazyLock::new(|| {
        format!(
            "{} (packet backend: {})",
            env!("CARGO_PKG_VERSION"),
            raypack::packet::instruction_set()
        )
    });
    VERSION.as_str()
}
