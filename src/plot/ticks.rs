//! Tick positions at "nice" values (multiples of 1, 2, 2.5 or 5 times a power of ten) and their
//! labels, with the same number of decimals along an axis.

/// The ticks of one axis.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Ticks {
    /// Tick values, increasing, inside the axis range.
    pub values: Vec<f64>,
    /// Spacing between consecutive ticks (> 0).
    pub step: f64,
    /// Largest |value| among the ticks (0 without ticks): chooses fixed or scientific notation.
    max_abs: f64,
}

impl Ticks {
    /// No ticks.
    pub fn none() -> Ticks {
        Ticks { values: vec![], step: 1.0, max_abs: 0.0 }
    }

    /// About `target` ticks at nice values inside `[lo, hi]` (`lo < hi`, both finite); with
    /// `integer`, the step is at least 1 (counts, iteration numbers).
    pub fn nice(lo: f64, hi: f64, target: usize, integer: bool) -> Ticks {
        let span = hi - lo;
        if !(span > 0.0 && span.is_finite()) {
            return Ticks::none();
        }
        // The smallest step of the form {1, 2, 2.5, 5} x 10^k giving at most target + 1 ticks.
        let target = target.max(1) as f64;
        let magnitude = 10f64.powf((span / target).log10().floor() - 1.0);
        let count = |step: f64| (hi / step + 1e-9).floor() - (lo / step - 1e-9).ceil() + 1.0;
        let mut step = (0..4)
            .flat_map(|k| [1.0, 2.0, 2.5, 5.0].map(|m| m * magnitude * 10f64.powi(k)))
            .filter(|&s| !integer || (s >= 1.0 && (s - s.round()).abs() < 1e-9))
            .find(|&s| count(s) <= target + 1.0)
            .unwrap_or(100.0 * magnitude);
        if integer {
            step = step.round().max(1.0);
        }
        let first = (lo / step - 1e-9).ceil() as i64;
        let last = (hi / step + 1e-9).floor() as i64;
        let values: Vec<f64> = (first..=last).map(|k| k as f64 * step).collect();
        let max_abs = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        Ticks { values, step, max_abs }
    }

    /// The label of tick value `v`: fixed notation with as many decimals as the step needs, or,
    /// when the values are very large (>= 1e5) or very small (< 1e-3), scientific notation with
    /// the exponent of the largest tick shared by all (`0.5e-4`, `1.0e-4`). Negative values take
    /// a true minus sign (U+2212), as in the report's matplotlib figures.
    pub fn format(&self, v: f64) -> String {
        let label = if v.abs() < self.step * 1e-6 {
            if self.scientific() { "0".to_string() } else { format!("{:.*}", decimals(self.step), 0.0) }
        } else if self.scientific() {
            let exponent = self.max_abs.log10().floor() as i32;
            let unit = 10f64.powi(exponent);
            format!("{:.*}e{exponent}", decimals(self.step / unit).min(4), v / unit)
        } else {
            format!("{v:.*}", decimals(self.step))
        };
        label.replace('-', "\u{2212}")
    }

    /// Every tick label, in order.
    pub fn labels(&self) -> Vec<String> {
        self.values.iter().map(|&v| self.format(v)).collect()
    }

    fn scientific(&self) -> bool {
        self.max_abs >= 1e5 || (self.max_abs > 0.0 && self.max_abs < 1e-3)
    }
}

/// The smallest number of decimals that writes `x` (> 0) exactly enough, at most 10.
fn decimals(x: f64) -> usize {
    (0..=10)
        .find(|&d| {
            let scaled = x * 10f64.powi(d as i32);
            (scaled - scaled.round()).abs() <= 1e-6 * scaled.abs().max(1.0)
        })
        .unwrap_or(10)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_range_gets_uniform_decimals() {
        let t = Ticks::nice(0.0, 1.0, 5, false);
        assert_eq!(t.labels(), ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
    }

    #[test]
    fn negative_ranges_and_quarter_steps() {
        let t = Ticks::nice(-2.1, 2.1, 6, false);
        assert_eq!(t.step, 1.0);
        assert_eq!(t.labels(), ["\u{2212}2", "\u{2212}1", "0", "1", "2"]);
        let t = Ticks::nice(0.0, 1.0, 4, false);
        assert_eq!(t.step, 0.25);
        assert_eq!(t.labels(), ["0.00", "0.25", "0.50", "0.75", "1.00"]);
    }

    #[test]
    fn integer_steps_and_scientific_labels() {
        let t = Ticks::nice(0.0, 3.0, 10, true);
        assert_eq!(t.labels(), ["0", "1", "2", "3"]);
        let t = Ticks::nice(0.0, 19.0, 8, true);
        assert_eq!(t.labels(), ["0", "5", "10", "15"]);
        let t = Ticks::nice(0.0, 4e-4, 4, false);
        assert_eq!(t.labels(), ["0", "1e\u{2212}4", "2e\u{2212}4", "3e\u{2212}4", "4e\u{2212}4"]);
        let t = Ticks::nice(0.0, 1.5e-4, 3, false);
        assert_eq!(t.labels(), ["0", "0.5e\u{2212}4", "1.0e\u{2212}4", "1.5e\u{2212}4"]);
        let t = Ticks::nice(0.0, 3e5, 3, false);
        assert_eq!(t.labels(), ["0", "1e5", "2e5", "3e5"]);
    }

    #[test]
    fn empty_range_has_no_ticks() {
        assert!(Ticks::nice(1.0, 1.0, 5, false).values.is_empty());
        assert!(Ticks::nice(0.0, f64::NAN, 5, false).values.is_empty());
    }
}
