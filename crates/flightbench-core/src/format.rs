//! Numbers for people: the one formatter of every table, report, page and terminal line of the
//! bench. Fixed-point for everyday magnitudes, scientific beyond them (a diverged run's numbers
//! can be huge, a converged error tiny), so a column never turns into forty digits.

/// `x` with `decimals` digits after the point when `1e-3 ≤ |x| < 1e5`, else in scientific
/// notation with `decimals − 1` digits after the mantissa's point. Zero is `0`, a NaN `NaN`,
/// infinities `∞` and `−∞`.
///
/// ```
/// use flightbench_core::format::number;
/// assert_eq!(number(0.5, 3), "0.500");
/// assert_eq!(number(123456.0, 3), "1.23e5");
/// assert_eq!(number(0.0, 3), "0");
/// assert_eq!(number(f64::INFINITY, 3), "∞");
/// ```
pub fn number(x: f64, decimals: usize) -> String {
    if x.is_nan() {
        return String::from("NaN");
    }
    if x.is_infinite() {
        return String::from(if x > 0.0 { "∞" } else { "−∞" });
    }
    if x == 0.0 {
        return String::from("0");
    }
    let a = x.abs();
    if (1e-3..1e5).contains(&a) {
        format!("{x:.decimals$}")
    } else {
        let m = decimals.saturating_sub(1);
        format!("{x:.m$e}")
    }
}

/// [`number`] of an optional value; `none` stands for the missing one (e.g. `–`, `never`).
pub fn optional(x: Option<f64>, decimals: usize, none: &str) -> String {
    x.map_or_else(|| none.to_string(), |v| number(v, decimals))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_magnitude_stays_short_and_the_sign_survives() {
        for k in -300..300 {
            for sign in [1.0, -1.0] {
                let x = sign * 10f64.powi(k) * 1.2345;
                let s = number(x, 4);
                assert!(s.chars().count() <= 12, "{x}: {s}");
                assert_eq!(s.starts_with('-'), sign < 0.0, "{x}: {s}");
                let back: f64 = s.parse().unwrap();
                let tol = (1e-3 * x.abs()).max(0.5e-4);
                assert!((back - x).abs() <= tol, "{x}: {s}");
            }
        }
        assert_eq!(number(-f64::INFINITY, 2), "−∞");
        assert_eq!(optional(None, 2, "never"), "never");
        assert_eq!(optional(Some(1.0), 2, "never"), "1.00");
    }
}
