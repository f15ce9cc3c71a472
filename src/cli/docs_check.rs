//! The docs check: every example command of `README.md` and `docs/*.md` parses with the CLI
//! definition, so that a renamed or removed flag cannot leave a documented command behind.
//!
//! A command is a line of a ```` ```sh ````, ```` ```bash ```` or ```` ```console ```` code block
//! of the form `cargo run --release -- ARGS` or `contactplan ARGS` (also a path ending in
//! `/contactplan`). Lines continued with a trailing backslash are joined, trailing `# comments`
//! are dropped, and a line with pipes, redirections or `&&` chains is cut at them, keeping the
//! contactplan part. In a `console` block with `$ ` prompts only the prompted lines are commands.
//! Usage lines (with placeholders: `[--json]`, `<task>`, `full|small` alternatives, `...`) are
//! not examples: they are counted and skipped.

use std::path::Path;

/// A documented command line: where it starts and the arguments after the program name.
#[derive(Debug, PartialEq)]
struct Example {
    /// 1-based line number of its first line.
    line: usize,
    /// Arguments after `contactplan` (or after `cargo run ... --`).
    args: Vec<String>,
}

/// The command lines of one Markdown text.
#[derive(Debug, Default, PartialEq)]
struct Extracted {
    /// Example lines, checked against the CLI definition.
    examples: Vec<Example>,
    /// Usage lines (with placeholders), skipped.
    usage: usize,
}

/// The example and usage command lines of a Markdown text.
fn extract(markdown: &str) -> Extracted {
    let mut out = Extracted::default();
    for (line, text) in shell_lines(markdown) {
        let words = shell_words(&text);
        let commands: Vec<Vec<String>> = words.segments.iter().filter_map(|s| contactplan_args(s)).collect();
        if words.placeholder && !commands.is_empty() {
            out.usage += 1;
            continue;
        }
        out.examples.extend(commands.into_iter().map(|args| Example { line, args }));
    }
    out
}

/// The logical lines (continuations joined) of the shell code blocks, each with the number of
/// its first line. In a `console` block that has `$ ` prompts, only the prompted lines.
fn shell_lines(markdown: &str) -> Vec<(usize, String)> {
    let mut blocks: Vec<(bool, Vec<(usize, &str)>)> = Vec::new();
    let mut open: Option<(bool, Vec<(usize, &str)>)> = None;
    let mut skipping = false;
    for (i, raw) in markdown.lines().enumerate() {
        let fence = raw.trim_start();
        let is_fence = fence.starts_with("```") || fence.starts_with("~~~");
        match (&mut open, is_fence) {
            (Some(_), true) => blocks.push(open.take().expect("an open block")),
            (Some((_, lines)), false) => lines.push((i + 1, raw)),
            (None, true) if skipping => skipping = false,
            (None, true) => {
                let lang = fence[3..].trim().split([' ', ',', '{']).next().unwrap_or("").to_ascii_lowercase();
                match lang.as_str() {
                    "sh" | "bash" | "shell" | "zsh" => open = Some((false, Vec::new())),
                    "console" => open = Some((true, Vec::new())),
                    _ => skipping = true,
                }
            }
            (None, false) => {}
        }
    }
    let mut out = Vec::new();
    for (console, lines) in blocks {
        let prompted = console && lines.iter().any(|(_, l)| l.trim_start().starts_with("$ "));
        let mut current: Option<(usize, String)> = None;
        for (n, l) in lines {
            let l = l.trim();
            let text = match (&current, prompted) {
                (Some(_), true) => l.strip_prefix("> ").unwrap_or(l),
                (None, true) => match l.strip_prefix("$ ") {
                    Some(t) => t,
                    None => continue,
                },
                (_, false) => l,
            };
            let (text, continued) = match text.strip_suffix('\\') {
                Some(t) => (t, true),
                None => (text, false),
            };
            let (start, mut joined) = current.take().unwrap_or((n, String::new()));
            joined.push_str(text);
            joined.push(' ');
            if continued {
                current = Some((start, joined));
            } else {
                out.push((start, joined.trim().to_string()));
            }
        }
        out.extend(current.map(|(n, t)| (n, t.trim().to_string())));
    }
    out
}

/// A shell line split into words: one list of words per command between the control operators
/// and redirections (`|`, `&&`, `;`, `>`, `2>&1`, ...), comments dropped, quotes removed.
struct ShellWords {
    segments: Vec<Vec<String>>,
    /// Whether the line holds a usage placeholder outside quotes: `[`, `<name`, `a|b`, `...`.
    placeholder: bool,
}

fn shell_words(line: &str) -> ShellWords {
    let c: Vec<char> = line.chars().collect();
    let mut segments = vec![Vec::new()];
    let mut word = String::new();
    let mut in_word = false;
    let mut placeholder = false;
    let mut i = 0;
    fn flush(segments: &mut [Vec<String>], word: &mut String, in_word: &mut bool) {
        if *in_word {
            segments.last_mut().expect("a segment").push(std::mem::take(word));
            *in_word = false;
        }
    }
    while i < c.len() {
        let next = c.get(i + 1).copied();
        match c[i] {
            q @ ('\'' | '"') => {
                in_word = true;
                i += 1;
                while i < c.len() && c[i] != q {
                    if q == '"' && c[i] == '\\' && matches!(c.get(i + 1), Some('"' | '\\' | '$' | '`')) {
                        i += 1;
                    }
                    word.push(c[i]);
                    i += 1;
                }
            }
            '\\' => {
                in_word = true;
                if let Some(n) = next {
                    word.push(n);
                    i += 1;
                }
            }
            '#' if !in_word => break,
            w if w.is_whitespace() => flush(&mut segments, &mut word, &mut in_word),
            op @ ('|' | '&' | ';' | '<' | '>') => {
                let operand = next.is_some_and(|n| !n.is_whitespace() && !"|&;<>".contains(n));
                placeholder |= op == '|' && in_word && operand;
                placeholder |= op == '<' && next.is_some_and(|n| n.is_ascii_alphabetic());
                // A file descriptor before a redirection (`2>`) is part of the operator.
                if matches!(op, '<' | '>') && in_word && word.chars().all(|d| d.is_ascii_digit()) {
                    word.clear();
                    in_word = false;
                }
                flush(&mut segments, &mut word, &mut in_word);
                if !segments.last().expect("a segment").is_empty() {
                    segments.push(Vec::new());
                }
            }
            ch => {
                placeholder |= ch == '[' || (ch == '.' && next == Some('.') && c.get(i + 2) == Some(&'.'));
                in_word = true;
                word.push(ch);
            }
        }
        i += 1;
    }
    flush(&mut segments, &mut word, &mut in_word);
    segments.retain(|s| !s.is_empty());
    ShellWords { segments, placeholder }
}

/// The contactplan arguments of one command's words: after `contactplan` (or a path to it), or
/// after the `--` of `cargo run` (not `cargo run --example`); leading `NAME=value` and `time`
/// are skipped. `None` for any other command.
fn contactplan_args(words: &[String]) -> Option<Vec<String>> {
    let start = words.iter().position(|w| !(w == "time" || w.contains('=') && !w.starts_with('-')))?;
    let words = &words[start..];
    let program = words.first()?;
    if program == "contactplan" || program.ends_with("/contactplan") {
        return Some(words[1..].to_vec());
    }
    if program != "cargo" || words.get(1).map(String::as_str) != Some("run") {
        return None;
    }
    let dashes = words.iter().position(|w| w == "--")?;
    if words[..dashes].iter().any(|w| w == "--example" || w.starts_with("--example=")) {
        return None;
    }
    Some(words[dashes + 1..].to_vec())
}

/// The Markdown files of the documentation: `README.md` and `docs/*.md` (sorted; none when
/// `docs/` does not exist).
fn doc_files(root: &Path) -> Vec<std::path::PathBuf> {
    let mut docs: Vec<_> = std::fs::read_dir(root.join("docs"))
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    docs.retain(|p: &std::path::PathBuf| p.extension().is_some_and(|e| e == "md"));
    docs.sort();
    std::iter::once(root.join("README.md")).chain(docs).collect()
}

/// Parses one command line with the CLI definition as `run` does; `Err` with clap's message on
/// one line (without its usage and help hint).
fn parse(args: &[String]) -> Result<(), String> {
    use clap::FromArgMatches;
    let one_line = |e: clap::Error| {
        let text = e.to_string();
        let lines = text.lines().map(str::trim).take_while(|l| !l.starts_with("Usage:"));
        lines.filter(|l| !l.is_empty()).collect::<Vec<_>>().join(" ")
    };
    let argv = std::iter::once("contactplan".into()).chain(args.iter().map(std::ffi::OsString::from));
    match super::command().try_get_matches_from(super::joined_non_finite(argv)) {
        Ok(m) => super::Cli::from_arg_matches(&m).map(|_| ()).map_err(one_line),
        // --help and --version "fail" to stdout: they are valid commands.
        Err(e) if !e.use_stderr() => Ok(()),
        Err(e) => Err(one_line(e)),
    }
}

/// At least this many example lines across the README and docs/ (the README's tour alone has
/// one per command).
const MIN_EXAMPLES: usize = 10;

#[test]
fn every_documented_command_parses() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let (mut checked, mut usage, mut failures) = (0, 0, Vec::new());
    let mut readme_main = false;
    for file in doc_files(root) {
        let text = std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let name = file.strip_prefix(root).unwrap_or(&file).display().to_string();
        let found = extract(&text);
        usage += found.usage;
        for ex in &found.examples {
            checked += 1;
            readme_main |= name == "README.md" && ex.args == ["plan"];
            if let Err(e) = parse(&ex.args) {
                failures.push(format!("{name}:{}: contactplan {}: {e}", ex.line, ex.args.join(" ")));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {checked} documented commands do not parse ({usage} usage lines skipped):\n{}",
        failures.len(),
        failures.join("\n")
    );
    assert!(
        checked >= MIN_EXAMPLES,
        "only {checked} example command lines found in README.md and docs/*.md ({usage} usage lines skipped); expected at least {MIN_EXAMPLES}"
    );
    assert!(
        readme_main,
        "README.md does not show the main command `cargo run --release -- plan` that .ci/run runs"
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    const MARKDOWN: &str = r#"
Text with `contactplan plan --nope` inline: not a code block.

```sh
cargo run --release -- plan      # the main command
cargo run --release -- sample --task planners/planar_pushing.toml \
    --goal 2,0,0 --json
contactplan plan [TASK] [--seed N]
contactplan figures --scale full|small
contactplan step --q ... --u ...
contactplan plan <task.toml>
mkdir -p /tmp/figs && contactplan figures --out /tmp/figs 2>&1 | head -4 > out.txt
cargo run --release --example plan
cargo test --release
RUST_BACKTRACE=1 ./target/release/contactplan inspect "logs/a b.mcap" --json
```

```toml
[task]
name = "contactplan plan"
```

```console
$ contactplan plan --goal -1,0,0 \
> --no-log
reached: 10 nodes
contactplan output that is not a command
```
"#;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn the_extraction_finds_examples_and_skips_usage_lines() {
        let found = extract(MARKDOWN);
        let got: Vec<(usize, Vec<String>)> = found.examples.into_iter().map(|e| (e.line, e.args)).collect();
        let want = vec![
            (5, args("plan")),
            (6, args("sample --task planners/planar_pushing.toml --goal 2,0,0 --json")),
            (12, args("figures --out /tmp/figs")),
            (15, vec!["inspect".into(), "logs/a b.mcap".into(), "--json".into()]),
            (24, args("plan --goal -1,0,0 --no-log")),
        ];
        assert_eq!(got, want);
        assert_eq!(found.usage, 4);
    }

    #[test]
    fn shell_words_cut_at_operators_and_drop_comments() {
        let w = shell_words("a 'b c' \"d\\\"e\" f\\ g # h | i");
        assert_eq!(w.segments, vec![vec!["a", "b c", "d\"e", "f g"]]);
        assert!(!w.placeholder);
        let w = shell_words("a 2>&1 | b; c && d > e");
        assert_eq!(w.segments, vec![vec!["a"], vec!["1"], vec!["b"], vec!["c"], vec!["d"], vec!["e"]]);
        assert!(!w.placeholder);
        assert!(shell_words("a x|y").placeholder);
        assert!(!shell_words("a 'x|y' '[z]'").placeholder);
    }

    #[test]
    fn the_check_rejects_a_bad_command_and_accepts_help() {
        let e = parse(&args("landscape --axes a,b")).unwrap_err();
        assert!(e.starts_with("error: the following required arguments were not provided: --out"), "{e}");
        assert!(parse(&args("plan --seed 3 --no-log")).is_ok());
        assert!(parse(&args("plan --help")).is_ok());
        assert!(parse(&args("plan --time-limit -inf")).is_ok());
    }
}
