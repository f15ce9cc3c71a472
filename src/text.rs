//! Numbers as a reader wants them: a precision that fits the value, never `0.6200000000000001`,
//! `-0.00000` or `2.350896778391056e-5`, and never Rust debug formatting (`Some(..)`, `[..]` of
//! raw floats). Every human-readable output (the CLI's, the logs' event texts, error messages)
//! prints numbers through these functions; JSON output keeps full precision. A leaf module: it
//! depends on nothing and every layer may use it.

/// `x` with `sig` significant digits (at least 1), trailing zeros trimmed: `0.62`, `3.1416`,
/// `-1.5`, `1200`, `2.351e-5`, `inf`. Values that round to zero print as `0` (never `-0`).
pub fn num_sig(x: f64, sig: usize) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let sig = sig.max(1);
    if x == 0.0 {
        return "0".into();
    }
    let mag = x.abs().log10().floor() as i32;
    if !(-4..6).contains(&mag) {
        let s = format!("{:.*e}", sig - 1, x);
        // `2.3510e-5` -> `2.351e-5`
        return match s.split_once('e') {
            Some((m, e)) => format!("{}e{e}", trim_zeros(m)),
            None => s,
        };
    }
    let decimals = (sig as i32 - 1 - mag).max(0) as usize;
    let s = trim_zeros(&format!("{x:.decimals$}"));
    if s == "-0" { "0".into() } else { s }
}

/// `x` with 4 significant digits (see [`num_sig`]): the default of summaries.
pub fn num(x: f64) -> String {
    num_sig(x, 4)
}

/// `x` with exactly `decimals` decimals for a table column: what rounds to zero prints as
/// `0.000` (never `-0.000`, never `5.28e-16` from round-off in a column of `0.83531`), values of
/// 1e9 and more switch to 3 significant digits in scientific notation.
pub fn fixed(x: f64, decimals: usize) -> String {
    if !x.is_finite() {
        return num(x);
    }
    if x.abs() >= 1e9 {
        return num_sig(x, 3);
    }
    let s = format!("{x:.decimals$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}

/// A vector as `(a, b, c)` with [`num`] for each entry.
pub fn vector(v: &[f64]) -> String {
    vector_sig(v, 4)
}

/// A vector as `(a, b, c)` with `sig` significant digits per entry.
pub fn vector_sig(v: &[f64], sig: usize) -> String {
    let parts: Vec<String> = v.iter().map(|&x| num_sig(x, sig)).collect();
    format!("({})", parts.join(", "))
}

/// A count and its noun, the noun in the plural unless the count is 1: `plural(1, "regrasp")` is
/// `1 regrasp`, `plural(3, "regrasp")` is `3 regrasps`, `plural(0, "run")` is `0 runs`. For
/// nouns whose plural adds an `s` (what the outputs count: nodes, steps, runs, regrasps,
/// iterations); a phrase pluralizes its last word (`plural(2, "consecutive regrasp")`). Every
/// human-readable count goes through it (or [`plural_noun`]), never `"{n} regrasps"`.
pub fn plural(n: usize, noun: &str) -> String {
    format!("{n} {}", plural_noun(n, noun))
}

/// The noun alone, in the plural unless `n` is 1 (for a count printed apart, such as a padded
/// table column): `plural_noun(1, "node")` is `node`, `plural_noun(2, "node")` is `nodes`.
pub fn plural_noun(n: usize, noun: &str) -> String {
    if n == 1 { noun.to_string() } else { format!("{noun}s") }
}

/// [`plural`] for a noun whose plural is not `noun + s`: `plural_of(1, "pass", "passes")` is
/// `1 pass`, `plural_of(3, "pass", "passes")` is `3 passes`.
pub fn plural_of(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

fn trim_zeros(s: &str) -> String {
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s.to_string() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_fit_their_value() {
        assert_eq!(num(0.6200000000000001), "0.62");
        assert_eq!(num(-0.020000000000000018), "-0.02");
        assert_eq!(num(2.350896778391056e-5), "2.351e-5");
        assert_eq!(num(std::f64::consts::PI), "3.142");
        assert_eq!(num_sig(std::f64::consts::PI, 6), "3.14159");
        assert_eq!(num(-1e-12), "-1e-12");
        assert_eq!(num_sig(-0.00001, 1), "-1e-5");
        assert_eq!(num(-0.0), "0");
        assert_eq!(num(1234.5678), "1235");
        assert_eq!(num(1.5e7), "1.5e7");
        assert_eq!(num(f64::INFINITY), "inf");
        assert_eq!(num(f64::NAN), "nan");
        assert_eq!(num(100.0), "100");
    }

    #[test]
    fn columns_have_fixed_decimals_and_no_negative_zero() {
        assert_eq!(fixed(-0.000001, 5), "0.00000");
        assert_eq!(fixed(5.28e-16, 5), "0.00000");
        assert_eq!(fixed(0.0, 5), "0.00000");
        assert_eq!(fixed(-0.0, 3), "0.000");
        assert_eq!(fixed(3.7776123, 4), "3.7776");
        assert_eq!(fixed(-0.00006, 4), "-0.0001");
        assert_eq!(fixed(2.5e9, 2), "2.5e9");
    }

    #[test]
    fn counts_take_the_plural_unless_one() {
        assert_eq!(plural(1, "regrasp"), "1 regrasp");
        assert_eq!(plural(0, "regrasp"), "0 regrasps");
        assert_eq!(plural(2, "consecutive regrasp"), "2 consecutive regrasps");
        assert_eq!(plural_noun(1, "node"), "node");
        assert_eq!(plural_noun(668, "node"), "nodes");
    }

    #[test]
    fn vectors_are_tuples() {
        assert_eq!(vector(&[0.0, -1.0, 0.6200000000000001]), "(0, -1, 0.62)");
        assert_eq!(vector(&[]), "()");
    }
}
