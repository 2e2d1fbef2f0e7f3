//! Point clouds as CSV: a header `x,y[,z]` and one node per line.
//!
//! The format is simple enough that a dependency would add nothing: comma-separated decimal
//! numbers, blank lines and lines starting with `#` ignored.

use crate::cloud::PointCloud;
use crate::{Error, Point, Result};
use std::fmt::Write as _;
use std::path::Path;

const AXES: [&str; 3] = ["x", "y", "z"];

/// The CSV text of a cloud (header `x,y[,z]`, 17 significant digits so values round-trip).
pub fn to_string<const D: usize>(cloud: &PointCloud<D>) -> String {
    let mut out = AXES[..D.min(3)].join(",");
    out.push('\n');
    for p in &cloud.points {
        let line: Vec<String> = p.iter().map(|c| format!("{c:?}")).collect();
        let _ = writeln!(out, "{}", line.join(","));
    }
    out
}

/// Writes a cloud to `path` atomically ([`super::atomic`]).
///
/// # Errors
/// [`Error::Io`] if the file cannot be written; a previous file at `path` is then intact.
pub fn write<const D: usize>(cloud: &PointCloud<D>, path: &Path) -> Result<()> {
    let text = to_string(cloud);
    super::atomic::write_atomically(path, |w| w.write_all(text.as_bytes()))
}

/// The number of columns of a cloud file, read from its first data or header line.
///
/// # Errors
/// [`Error::Io`] if the file cannot be read, [`Error::Parse`] if it has no lines.
pub fn dimension(path: &Path) -> Result<usize> {
    let text = std::fs::read_to_string(path).map_err(|e| io_error(path, e))?;
    text.lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| l.split(',').count())
        .ok_or_else(|| parse_error(path, 1, "the file has no data".into()))
}

/// Parses CSV text (`file` names it in errors).
///
/// # Errors
/// [`Error::Parse`] naming the line for a wrong column count or a value that is not a number;
/// [`Error::EmptyCloud`] for a file without nodes; [`Error::NonFiniteCoordinate`] for NaN or
/// infinite values.
pub fn parse<const D: usize>(text: &str, file: &str) -> Result<PointCloud<D>> {
    let mut points = Vec::new();
    let mut header_allowed = true;
    for (k, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != D {
            return Err(Error::Parse {
                file: file.into(),
                line: k + 1,
                message: format!("expected {D} columns, found {}", fields.len()),
            });
        }
        let numbers: std::result::Result<Vec<f64>, _> =
            fields.iter().map(|f| f.parse::<f64>()).collect();
        match numbers {
            Ok(values) => points.push(Point::from_fn(|a, _| values[a])),
            Err(_)
                if header_allowed
                    && fields.iter().zip(AXES).all(|(f, a)| f.eq_ignore_ascii_case(a)) => {}
            Err(_) => {
                return Err(Error::Parse {
                    file: file.into(),
                    line: k + 1,
                    message: format!("not a list of {D} numbers: {line:?}"),
                })
            }
        }
        header_allowed = false;
    }
    let cloud = PointCloud::new(points);
    cloud.validate()?;
    Ok(cloud)
}

/// Reads a cloud from `path`.
///
/// # Errors
/// [`Error::Io`] if the file cannot be read; otherwise as [`parse`].
pub fn read<const D: usize>(path: &Path) -> Result<PointCloud<D>> {
    let text = std::fs::read_to_string(path).map_err(|e| io_error(path, e))?;
    parse(&text, &path.display().to_string())
}

fn io_error(path: &Path, error: std::io::Error) -> Error {
    Error::Io {
        path: path.display().to_string(),
        message: error.to_string(),
    }
}

fn parse_error(path: &Path, line: usize, message: String) -> Error {
    Error::Parse {
        file: path.display().to_string(),
        line,
        message,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_exact() {
        let cloud = PointCloud::new(vec![
            Point::<3>::new(0.1, 1.0 / 3.0, -2.5e-7),
            Point::<3>::new(1.0, 2.0, 3.0),
        ]);
        let back: PointCloud<3> = parse(&to_string(&cloud), "mem").unwrap();
        assert_eq!(back.points, cloud.points);
    }

    #[test]
    fn errors_name_the_line() {
        let err = parse::<2>("x,y\n0.1,0.2\n0.3,0.4,0.5\n", "c.csv").unwrap_err();
        assert_eq!(
            err,
            Error::Parse {
                file: "c.csv".into(),
                line: 3,
                message: "expected 2 columns, found 3".into()
            }
        );
        assert!(matches!(
            parse::<2>("x,y\n0.1,abc\n", "c.csv"),
            Err(Error::Parse { line: 2, .. })
        ));
        assert_eq!(parse::<2>("x,y\n", "c.csv"), Err(Error::EmptyCloud));
        assert!(matches!(
            parse::<2>("0.1,NaN\n", "c.csv"),
            Err(Error::NonFiniteCoordinate { node: 0, .. })
        ));
    }
}
