//! Output files, checked before any work: every flag that names a file to write (`--out`, `--csv`,
//! `--plot`, `--log`, `--json-out`, ...) goes through [`check_output`] at the start of its command,
//! so a typo in a path fails at once instead of after minutes of computation, with the results
//! lost.
//!
//! One behaviour for every flag: the parent folder of an explicit path must exist (the error names
//! the flag and the path and says how to create it); nothing is created by the check. Only the
//! default log folder (`logs/`, used when `--log` is not given) is created, and the command says so.

use anyhow::{Result, bail};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::SystemTime;

/// Every output path checked in this process, in order: [`report_written`] says which of them the
/// command wrote.
static CHECKED: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Checks that `path`, given with `flag`, can be written: its parent is an existing, writable
/// folder and the path itself is not a folder. Creates nothing.
pub fn check_output(flag: &str, path: &Path) -> Result<()> {
    if path.as_os_str().is_empty() {
        bail!("{flag}: the path is empty");
    }
    check_named(&format!("{flag} {}", path.display()), path)
}

/// [`check_output`] with the path named as `name` in the errors (`--out x.png`, or `the default
/// log logs/x.mcap`, which names no flag the user did not give).
fn check_named(name: &str, path: &Path) -> Result<()> {
    if path.is_dir() {
        bail!("{name}: is a folder; give a file name, for example {}", path.join("out").display());
    }
    let parent = parent_of(path);
    match std::fs::metadata(&parent) {
        Err(_) => bail!(
            "{name}: the folder {} does not exist (create it first: mkdir -p {})",
            parent.display(),
            parent.display()
        ),
        Ok(m) if !m.is_dir() => bail!("{name}: {} is not a folder", parent.display()),
        Ok(m) if m.permissions().readonly() => {
            bail!("{name}: the folder {} is read-only", parent.display())
        }
        Ok(_) => {
            CHECKED.lock().unwrap_or_else(|e| e.into_inner()).push(path.to_path_buf());
            Ok(())
        }
    }
}

/// The checked outputs that were written since `since` (the start of the command).
pub fn written_since(since: SystemTime) -> Vec<PathBuf> {
    let checked = CHECKED.lock().unwrap_or_else(|e| e.into_inner());
    let mut seen = std::collections::HashSet::new();
    checked
        .iter()
        .filter(|p| seen.insert(p.as_path()))
        .filter(|p| std::fs::metadata(p).and_then(|m| m.modified()).is_ok_and(|t| t >= since))
        .cloned()
        .collect()
}

/// Says on stderr, one line each, `wrote PATH` for every output the command wrote (also after an
/// error, so that partial results are not lost from sight).
pub fn report_written(since: SystemTime) {
    for p in written_since(since) {
        errln!("wrote {}", p.display());
    }
}

/// [`check_output`] for an optional flag.
pub fn check_optional(flag: &str, path: Option<&Path>) -> Result<()> {
    path.map_or(Ok(()), |p| check_output(flag, p))
}

/// Prepares the default log path (no `--log` given): creates its folder if it is missing, saying
/// so on stderr, then checks it like any output. The errors name the default log folder, not a
/// `--log` flag the user never gave, and say how to choose another path.
pub fn prepare_default_log(path: &Path) -> Result<()> {
    const FIX: &str = "give --log PATH, or --no-log";
    let parent = parent_of(path);
    let folder = parent.display();
    match std::fs::metadata(&parent) {
        Ok(m) if !m.is_dir() => bail!("the default log folder {folder}: is not a folder; {FIX}"),
        Ok(_) => {}
        Err(_) => {
            std::fs::create_dir_all(&parent).map_err(|e| {
                anyhow::anyhow!("the default log folder {folder}: cannot create it: {e}; {FIX}")
            })?;
            errln!("created the log folder {folder}");
        }
    }
    check_named(&format!("the default log {} ({FIX})", path.display()), path)
}

fn parent_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_folders_are_errors_that_create_nothing() {
        let dir = std::env::temp_dir().join(format!("contactplan-output-test-{}", std::process::id()));
        let target = dir.join("sub").join("x.png");
        let e = check_output("--plot", &target).unwrap_err().to_string();
        assert!(e.contains("--plot") && e.contains("does not exist"), "{e}");
        assert!(!dir.exists());
        assert!(check_output("--out", Path::new("x.png")).is_ok());
        let e = check_output("--out", &std::env::temp_dir()).unwrap_err().to_string();
        assert!(e.contains("is a folder"), "{e}");
    }

    #[test]
    fn written_outputs_are_the_checked_ones_modified_since() {
        let dir = std::env::temp_dir().join(format!("contactplan-written-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (old, new, unchecked) = (dir.join("old.csv"), dir.join("new.csv"), dir.join("other.csv"));
        std::fs::write(&old, "old").unwrap();
        let t = SystemTime::now() + std::time::Duration::from_secs(3600);
        std::fs::File::options()
            .write(true)
            .open(&old)
            .unwrap()
            .set_modified(SystemTime::UNIX_EPOCH)
            .unwrap();
        check_output("--csv", &old).unwrap();
        check_output("--out", &new).unwrap();
        let since = SystemTime::UNIX_EPOCH + std::time::Duration::from_secs(1);
        std::fs::write(&new, "new").unwrap();
        std::fs::write(&unchecked, "x").unwrap();
        let w = written_since(since);
        assert!(w.contains(&new) && !w.contains(&old) && !w.contains(&unchecked), "{w:?}");
        assert!(written_since(t).is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_default_log_folder_is_created() {
        let dir = std::env::temp_dir().join(format!("contactplan-default-log-{}", std::process::id()));
        let log = dir.join("run.mcap");
        prepare_default_log(&log).unwrap();
        assert!(dir.is_dir() && !log.exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn default_log_errors_name_the_default_folder_not_a_flag() {
        let file = std::env::temp_dir().join(format!("contactplan-default-log-file-{}", std::process::id()));
        std::fs::write(&file, "not a folder").unwrap();
        let e = prepare_default_log(&file.join("run.mcap")).unwrap_err().to_string();
        assert!(e.starts_with("the default log folder") && e.contains("is not a folder"), "{e}");
        assert!(e.contains("give --log PATH, or --no-log") && !e.starts_with("--log"), "{e}");
        let e = prepare_default_log(&file.join("sub").join("run.mcap")).unwrap_err().to_string();
        assert!(e.starts_with("the default log folder") && e.contains("cannot create it"), "{e}");
        std::fs::remove_file(&file).unwrap();
    }
}
