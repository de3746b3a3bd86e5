//! Parsing the number lists people type on the command line, with errors that say which
//! option and which value was wrong.

use std::fmt::Display;
use std::ops::RangeInclusive;

use nalgebra::Point3;

use super::CliError;

/// Checks a count, size or limit option against its range, with the one message every command
/// gives: "--steps must be within 1..=1000000, found 0".
pub fn check_within<T: PartialOrd + Display + Copy>(
    option: &str,
    value: T,
    range: RangeInclusive<T>,
) -> Result<T, CliError> {
    if range.contains(&value) {
        Ok(value)
    } else {
        Err(CliError::usage(format!("{option} must be within {}..={}, found {value}", range.start(), range.end())))
    }
}

/// Checks that seeds `seed .. seed + count` exist (the largest seed is u64::MAX).
pub fn check_seed_span(seed_option: &str, seed: u64, count_option: &str, count: u64) -> Result<(), CliError> {
    match seed.checked_add(count) {
        Some(_) => Ok(()),
        None => Err(CliError::usage(format!(
            "{seed_option} {seed} + {count_option} {count} passes the largest seed ({}); expected {seed_option} at most {}",
            u64::MAX,
            u64::MAX - count
        ))),
    }
}

/// Parses `"a,b,c"` into exactly `expected` finite numbers (any count when `None`). `option`
/// names the flag in errors.
pub fn parse_numbers(option: &str, text: &str, expected: Option<usize>) -> Result<Vec<f64>, CliError> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if let Some(n) = expected
        && parts.len() != n
    {
        return Err(CliError::usage(format!(
            "{option}: expected {n} comma-separated numbers, got {} ('{text}')",
            parts.len()
        )));
    }
    parts
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let v: f64 =
                p.parse().map_err(|_| CliError::usage(format!("{option}: value {} ('{p}') is not a number", i + 1)))?;
            if !v.is_finite() {
                return Err(CliError::usage(format!("{option}: value {} ('{p}') is not finite", i + 1)));
            }
            Ok(v)
        })
        .collect()
}

/// Parses `"x,y,z;x,y,z"` into points.
pub fn parse_points(option: &str, text: &str) -> Result<Vec<Point3<f64>>, CliError> {
    let text = text.trim().trim_end_matches(';');
    if text.is_empty() {
        return Err(CliError::usage(format!("{option}: expected at least one point 'x,y,z'")));
    }
    text.split(';')
        .enumerate()
        .map(|(i, p)| {
            let v = parse_numbers(&format!("{option} point {}", i + 1), p, Some(3))?;
            Ok(Point3::new(v[0], v[1], v[2]))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn number_lists_are_checked() {
        assert_eq!(parse_numbers("--q", "1, 2,3", Some(3)).map_err(|e| e.message).ok(), Some(vec![1.0, 2.0, 3.0]));
        let e = parse_numbers("--q", "1,2", Some(3)).unwrap_err();
        assert_eq!(e.code, 2);
        assert!(e.message.contains("expected 3"), "{}", e.message);
        let e = parse_numbers("--q", "1,x,3", Some(3)).unwrap_err();
        assert!(e.message.contains("value 2 ('x') is not a number"), "{}", e.message);
        let e = parse_numbers("--q", "1,NaN,3", Some(3)).unwrap_err();
        assert!(e.message.contains("not finite"), "{}", e.message);
        let pts = parse_points("--points", "0,0,1;1,2,3;").map_err(|e| e.message).ok();
        assert_eq!(pts.map(|p| p.len()), Some(2));
        assert!(parse_points("--points", "0,0;1,2,3").is_err());
    }

    #[test]
    fn counts_and_seed_spans_are_checked_alike() {
        assert_eq!(check_within("-n", 5usize, 1..=10).ok(), Some(5));
        let e = check_within("-n", 0usize, 1..=10).unwrap_err();
        assert_eq!((e.code, e.message.as_str()), (2, "-n must be within 1..=10, found 0"));
        assert!(check_seed_span("--seed", u64::MAX - 3, "-n", 3).is_ok());
        let e = check_seed_span("--seed", u64::MAX - 2, "-n", 3).unwrap_err();
        assert!(e.message.contains("--seed 18446744073709551613 + -n 3 passes the largest seed"), "{}", e.message);
        assert!(e.message.contains("at most 18446744073709551612"), "{}", e.message);
    }
}
