//! The `contactplan` command-line tool.
//!
//! A closed stdout or stderr (`contactplan plan ... 2>&1 | head -4`) is no error: every command
//! prints through `cli`'s `outln!`/`errln!` macros, which drop what cannot be written, so the
//! command finishes its work (its log is complete) and exits with its usual code.

mod cli;

fn main() {
    std::process::exit(cli::run());
}
