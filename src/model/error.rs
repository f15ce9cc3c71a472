//! Errors for invalid system descriptions.

/// A field of a task file that is missing, malformed or out of range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("field `{field}` = {value}: {reason}")]
pub struct FieldError {
    /// Path of the field, e.g. `bodies[1].joints[0].kp`.
    pub field: String,
    /// The offending value as written (or `missing`).
    pub value: String,
    /// What is wrong and what is expected.
    pub reason: String,
}

impl FieldError {
    /// A new error.
    pub fn new(field: impl Into<String>, value: impl std::fmt::Debug, reason: impl Into<String>) -> Self {
        FieldError { field: field.into(), value: format!("{value:?}"), reason: reason.into() }
    }
    /// A missing required field.
    pub fn missing(field: impl Into<String>, reason: impl Into<String>) -> Self {
        FieldError { field: field.into(), value: "missing".into(), reason: reason.into() }
    }
}

/// Checks that every value is finite.
pub fn check_finite(field: &str, v: &[f64]) -> Result<(), FieldError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(FieldError::new(field, v, "every value must be finite (no NaN or inf)"))
    }
}

/// Checks that a value is finite and > 0.
pub fn check_positive(field: &str, v: f64) -> Result<(), FieldError> {
    if v.is_finite() && v > 0.0 { Ok(()) } else { Err(FieldError::new(field, v, "must be finite and > 0")) }
}

/// Checks that a value is finite and >= 0.
pub fn check_nonnegative(field: &str, v: f64) -> Result<(), FieldError> {
    if v.is_finite() && v >= 0.0 { Ok(()) } else { Err(FieldError::new(field, v, "must be finite and >= 0")) }
}

/// Checks a name used in file names and prefixes: non-empty ASCII letters, digits, `_` or `-`.
pub fn check_identifier(field: &str, name: &str) -> Result<(), FieldError> {
    if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
        return Err(FieldError::new(field, name, "must be non-empty ASCII letters, digits, `_` or `-`"));
    }
    Ok(())
}

/// Checks a vector's length and finiteness.
pub fn check_vec(field: &str, v: &[f64], len: usize) -> Result<(), FieldError> {
    if v.len() != len {
        let expected = crate::text::plural(len, "value");
        return Err(FieldError::new(field, v, format!("expected {expected}, got {}", v.len())));
    }
    check_finite(field, v)
}

/// Checks a list of `len` finite `[lower, upper]` bounds with `lower < upper`; `what` says what
/// each bounds (for the length error).
pub fn check_bounds(field: &str, bounds: &[[f64; 2]], len: usize, what: &str) -> Result<(), FieldError> {
    if bounds.len() != len {
        return Err(FieldError::new(field, bounds, format!("expected {len} [lower, upper] pairs ({what})")));
    }
    for (i, b) in bounds.iter().enumerate() {
        check_finite(&format!("{field}[{i}]"), b)?;
        if b[0] >= b[1] {
            return Err(FieldError::new(format!("{field}[{i}]"), b, "lower bound must be below upper bound"));
        }
    }
    Ok(())
}

/// The largest magnitude a number in a task or model file may have. Units are SI (m, rad, kg, s,
/// N/m); no physical value or setting comes near, and beyond it the products the step forms
/// (`kp h^2`, squared forces and distances) overflow or lose all precision.
pub const MAX_MAGNITUDE: f64 = 1e12;
