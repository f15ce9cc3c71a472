//! The printing macros of every command: `outln!`/`out!` (stdout) and `errln!` (stderr), drop-in
//! replacements for `println!`/`print!`/`eprintln!` that ignore write errors.
//!
//! The standard macros panic when the stream is closed (`contactplan plan ... 2>&1 | head -4`:
//! "failed printing to stdout: Broken pipe"; Rust ignores SIGPIPE, so the write fails instead of
//! the process being killed). A reader that stops reading is the reader's choice, not a failure:
//! these macros drop what cannot be written and the command finishes its work (its log is
//! finished and valid) and exits with its usual code.

/// Writes with `$write` (`write` or `writeln`) to `$stream`, dropping a write error.
macro_rules! write_ignoring_errors {
    ($stream:expr, $write:ident, $($arg:tt)*) => {{
        use ::std::io::Write as _;
        let _ = ::std::$write!($stream, $($arg)*);
    }};
}

/// `println!` that ignores write errors (a closed stdout).
macro_rules! outln {
    ($($arg:tt)*) => { write_ignoring_errors!(::std::io::stdout(), writeln, $($arg)*) };
}

/// `print!` that ignores write errors (a closed stdout).
macro_rules! out {
    ($($arg:tt)*) => { write_ignoring_errors!(::std::io::stdout(), write, $($arg)*) };
}

/// `eprintln!` that ignores write errors (a closed stderr).
macro_rules! errln {
    ($($arg:tt)*) => { write_ignoring_errors!(::std::io::stderr(), writeln, $($arg)*) };
}
