//! Command-line interface: argument parsing and the subcommands.

mod bench;
mod common;
// Shared by the subcommands (issue 11 moves every output onto them).
#[allow(dead_code)]
mod format;
mod inspect;
mod landscape;
mod metric;
#[allow(dead_code)]
mod output;
mod plan;
mod sample;
mod sample_output;
mod step;

use clap::{Parser, Subcommand};

/// Planning contact-rich robot manipulation.
#[derive(Parser, Debug)]
#[command(name = "contactplan", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Plans from a start to a goal pose with the RRT (default: built-in planar pushing) and logs
    /// the run to MCAP for Foxglove.
    Plan(plan::PlanArgs),
    /// The goal-conditioned contact sampler: where to touch the object to move it to the goal.
    Sample(sample::SampleArgs),
    /// The n-best metric of a set of configurations (after the capped one-step command).
    Metric(metric::MetricArgs),
    /// A cost landscape over two robot coordinates, as a PNG heat map (and CSV/JSON numbers).
    Landscape(landscape::LandscapeArgs),
    /// One quasi-dynamic step (exact or smoothed), optionally with the gradients A and B.
    Step(step::StepArgs),
    /// Measures the step operations on this machine (single-threaded).
    Bench(bench::BenchArgs),
    /// Checks an MCAP log: channels, counts, time range, and that Foxglove can read every message.
    Inspect(inspect::InspectArgs),
}

/// Runs the CLI; returns the process exit code.
pub fn run() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    let result = match cli.command {
        Command::Plan(a) => plan::run(a),
        Command::Sample(a) => sample::run(a),
        Command::Metric(a) => metric::run(a),
        Command::Landscape(a) => landscape::run(a),
        Command::Step(a) => step::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Inspect(a) => inspect::run(a),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e:#}");
            1
        }
    }
}
