//! The `contactplan` command-line tool.

mod cli;

fn main() {
    // A closed stdout (`contactplan inspect LOG | head`) makes `println!` panic with "failed
    // printing to stdout: Broken pipe" (Rust ignores SIGPIPE). That is the reader's choice, not a
    // bug: end quietly with exit code 1 (`cli::exit::FAILED`) instead of a panic message.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let msg = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or_default();
        if msg.contains("failed printing to stdout") && msg.contains("Broken pipe") {
            std::process::exit(cli::exit::FAILED);
        }
        default_hook(info)
    }));
    std::process::exit(cli::run());
}
