//! Parsing the number lists people type on the command line, with errors that say which
//! option and which value was wrong.

use nalgebra::Point3;

use super::CliError;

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
}
