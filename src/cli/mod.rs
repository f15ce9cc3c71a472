//! Command-line interface: argument parsing, the subcommands, and the exit codes.

// First: the printing macros every module uses (`outln!`, `errln!`, ...).
#[macro_use]
mod print;

mod bench;
mod common;
#[cfg(test)]
mod docs_check;
mod execute;
mod experiment;
mod figures;
mod inspect;
mod landscape;
mod metric;
mod model;
mod output;
mod plan;
mod refine;
mod sample;
mod sample_output;
mod step;
mod suggest;

// The number formatting every output uses (the library's, shared with the logs and errors).
use contactplan::text as format;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

/// The exit codes of every command, defined once (listed by `--help` and in the README).
pub mod exit {
    /// The command did its job (`plan`: the goal was reached).
    pub const OK: i32 = 0;
    /// The work failed after it started: a solver or I/O failure, or `inspect` found the log
    /// invalid.
    pub const FAILED: i32 = 1;
    /// Bad input: the command line, a flag value, a task or input file, an output path. Found
    /// before any work started; nothing was written.
    pub const BAD_INPUT: i32 = 2;
    /// `plan` finished without reaching the goal (node, iteration or time limit, or Ctrl-C):
    /// its results are printed and its log is written. With `--seeds`: some run did not reach.
    /// `refine` was interrupted (Ctrl-C or SIGTERM): the best result so far is written whole;
    /// `execute` was interrupted: the steps done are reported and written.
    pub const NOT_REACHED: i32 = 3;
}

const EXIT_CODES: &str = "\
Exit codes:
  0  success (plan: the goal was reached)
  1  the work failed after it started (solver or I/O failure; inspect: the log is invalid)
  2  bad input: command line, flag value, task or input file, output path; nothing was written
  3  plan ended without reaching the goal (a limit or Ctrl-C), or refine or execute
     was interrupted; results and log are complete
";

/// Planning contact-rich robot manipulation.
#[derive(Parser, Debug)]
#[command(name = "contactplan", version, about, long_about = None, after_help = EXIT_CODES)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Plans from a start to a goal pose with the RRT (default: built-in planar pushing) and logs
    /// the run to MCAP for Foxglove.
    Plan(plan::PlanArgs),
    /// Runs a trajectory (`plan --trajectory`, `refine --trajectory`) in second-order dynamics
    /// and reports how far the object ends from the plan and from the goal.
    Execute(execute::ExecuteArgs),
    /// Refines a planned trajectory (`plan --trajectory`) by trajectory optimization on the
    /// smoothed dynamics, segment by segment, and reports steps, distances and smoothness.
    Refine(refine::RefineArgs),
    /// The goal-conditioned contact sampler: where to touch the object to move it to the goal.
    Sample(sample::SampleArgs),
    /// The n-best metric of a set of configurations (after the capped one-step command).
    Metric(metric::MetricArgs),
    /// A cost landscape over two robot coordinates, as a PNG heat map (and CSV/JSON numbers).
    Landscape(landscape::LandscapeArgs),
    /// The report's Figs. 1-16 on planar pushing, one PNG per figure (default: logs/figures/).
    Figures(figures::FiguresArgs),
    /// One quasi-dynamic step (exact or smoothed), optionally with the gradients A and B.
    Step(step::StepArgs),
    /// A task's model: coordinates, bodies, contact pairs with their signed distances, and at a
    /// configuration the object mass matrix, gravity and spring forces.
    Model(model::ModelArgs),
    /// Measures the step operations on this machine (single-threaded).
    Bench(bench::BenchArgs),
    /// Runs an experiment spec (tasks x variants x seeds), resumable and shardable, into tables
    /// and plots.
    Experiment(experiment::ExperimentArgs),
    /// Checks an MCAP log: channels, counts, time range, and that Foxglove can read every message.
    Inspect(inspect::InspectArgs),
}

/// The command definition: every value-taking flag of every subcommand accepts a negative
/// number after a space (`--time-limit -1` reaches the range check like `--time-limit=-1`).
fn command() -> clap::Command {
    fn negative_numbers(c: clap::Command) -> clap::Command {
        c.mut_args(|a| if a.get_action().takes_values() { a.allow_negative_numbers(true) } else { a })
            .mut_subcommands(negative_numbers)
    }
    negative_numbers(Cli::command())
}

/// `--flag -inf` (or `-nan`, `-infinity`, any case) as `--flag=-inf`: the parser takes these for
/// short flags (only numerals count as negative numbers), so that the flag's own check would never
/// see them and the error would name `-i` instead of the flag.
fn joined_non_finite(args: impl Iterator<Item = std::ffi::OsString>) -> Vec<std::ffi::OsString> {
    let mut out: Vec<std::ffi::OsString> = Vec::new();
    for a in args {
        let non_finite = a
            .to_str()
            .is_some_and(|t| ["-inf", "-infinity", "-nan"].contains(&t.to_ascii_lowercase().as_str()));
        if non_finite
            && let Some(prev) = out.last_mut()
            && let Some(flag) =
                prev.to_str().filter(|p| p.starts_with("--") && p.len() > 2 && !p.contains('='))
        {
            *prev = format!("{flag}={}", a.to_string_lossy()).into();
            continue;
        }
        out.push(a);
    }
    out
}

/// Runs the CLI; returns the process exit code (see [`exit`]).
pub fn run() -> i32 {
    let parsed = command()
        .try_get_matches_from(joined_non_finite(std::env::args_os()))
        .and_then(|m| Cli::from_arg_matches(&m));
    let cli = match parsed {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { exit::BAD_INPUT } else { exit::OK };
        }
    };
    let started = std::time::SystemTime::now();
    let result = match cli.command {
        Command::Plan(a) => plan::run(a),
        Command::Refine(a) => refine::run(a),
        Command::Execute(a) => execute::run(a),
        Command::Sample(a) => sample::run(a),
        Command::Metric(a) => metric::run(a),
        Command::Landscape(a) => landscape::run(a),
        Command::Figures(a) => figures::run(a),
        Command::Step(a) => step::run(a),
        Command::Model(a) => model::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Inspect(a) => inspect::run(a),
        Command::Experiment(a) => experiment::run(a),
    };
    output::report_written(started);
    match result {
        Ok(()) => exit::OK,
        // Not reached, or a refinement or an execution interrupted: not errors, exit code 3.
        Err(e)
            if e.is::<common::NotReached>()
                || e.is::<refine::Interrupted>()
                || e.is::<execute::Interrupted>() =>
        {
            errln!("{e}");
            exit::NOT_REACHED
        }
        Err(e) => {
            errln!("error: {}", message(&e));
            if common::work_started() { exit::FAILED } else { exit::BAD_INPUT }
        }
    }
}

/// The error and its causes, each said once: a cause whose text the message already contains
/// (`cannot read: No such file or directory (os error 2)` with the `io::Error` as its source) is
/// not repeated.
fn message(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let c = cause.to_string();
        if c.is_empty() || text.contains(&c) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&c);
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_command_definition_is_consistent() {
        command().debug_assert();
    }

    #[test]
    fn os_errors_are_said_once() {
        let io = std::io::Error::from(std::io::ErrorKind::NotFound);
        #[derive(Debug, thiserror::Error)]
        #[error("x.toml: cannot read: {source}")]
        struct E {
            source: std::io::Error,
        }
        let e = anyhow::Error::new(E { source: io });
        let m = message(&e);
        assert_eq!(m.matches("not found").count(), 1, "{m}");
        let e = anyhow::anyhow!("inner").context("outer");
        assert_eq!(message(&e), "outer: inner");
    }
}
