//! "Did you mean": the closest of a few known names to a misspelled one, by edit distance.
//!
//! Written by hand: the Levenshtein distance is a dozen lines, and clap's own suggestion code is
//! not public; no string-similarity crate is among the dependencies.

/// The Levenshtein distance between `a` and `b` (insertions, deletions, substitutions).
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diag = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let next = (row[j + 1] + 1).min(row[j] + 1).min(diag + usize::from(ca != *cb));
            diag = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

/// The name of `known` closest to `given`, if it is close enough to be a misspelling (at most a
/// third of its length away, at least 1, and strictly closer than the other names).
pub fn closest<'a>(given: &str, known: &[&'a str]) -> Option<&'a str> {
    let mut scored: Vec<(usize, &str)> = known.iter().map(|k| (edit_distance(given, k), *k)).collect();
    scored.sort();
    let (d, best) = *scored.first()?;
    let limit = (best.chars().count() / 3).max(1);
    let unique = scored.get(1).is_none_or(|(d2, _)| *d2 > d);
    (d <= limit && unique).then_some(best)
}

/// The shipped task file a task name means: `planners/<name>.toml` when it exists (from the
/// working folder), else the closest file name of `planners/` (a misspelling, see [`closest`]);
/// for `plan allegro_hand_ball`, which is no built-in task but a shipped file.
pub fn task_file(name: &str) -> Option<std::path::PathBuf> {
    let dir = std::path::Path::new("planners");
    let exact = dir.join(format!("{name}.toml"));
    if exact.is_file() {
        return Some(exact);
    }
    let stems: Vec<String> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok()?.file_name().to_str()?.strip_suffix(".toml").map(str::to_string))
        .collect();
    let known: Vec<&str> = stems.iter().map(String::as_str).collect();
    closest(name, &known).map(|s| dir.join(format!("{s}.toml")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_count_single_edits() {
        assert_eq!(edit_distance("planar_pushin", "planar_pushing"), 1);
        assert_eq!(edit_distance("planar_hnad", "planar_hand"), 2);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("same", "same"), 0);
    }

    #[test]
    fn only_close_names_are_suggested() {
        let known = ["planar_pushing", "planar_hand"];
        assert_eq!(closest("planar_pushin", &known), Some("planar_pushing"));
        assert_eq!(closest("planarhand", &known), Some("planar_hand"));
        assert_eq!(closest("box_stacking", &known), None);
    }
}
