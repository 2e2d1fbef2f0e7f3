//! Memory estimates checked before large allocations, so that a request that cannot fit is
//! refused with the estimate and the limit instead of aborting on allocation.
//!
//! The limit is, in order of precedence:
//! 1. the value given to [`set_limit`] (a library parameter, process-wide);
//! 2. the environment variable `MESHLESS_MEMORY_LIMIT`, in bytes with an optional binary suffix
//!    (`512MiB`, `16GiB`, `1TiB`; `K`, `M`, `G`, `T` are read as the same binary multiples);
//! 3. 75 % of the physical memory (`MemTotal` of `/proc/meminfo`), or 16 GiB where that file
//!    cannot be read.
//!
//! Estimates count the arrays the request allocates at its peak (e.g. the points of a cloud and
//! the generator's scratch), not the allocator's overhead: they are lower bounds, good to an
//! order of magnitude, which is what refusing `n = 10¹¹` needs.

use crate::{Error, Result};
use std::sync::atomic::{AtomicU64, Ordering};

/// The fraction of physical memory allowed by default.
pub const DEFAULT_FRACTION: f64 = 0.75;
/// The default limit where the physical memory cannot be read.
pub const FALLBACK_LIMIT: u64 = 16 << 30;
/// The environment variable that overrides the default limit.
pub const LIMIT_VARIABLE: &str = "MESHLESS_MEMORY_LIMIT";

/// 0 means "not set": use the environment or the default.
static LIMIT: AtomicU64 = AtomicU64::new(0);

/// Sets the process-wide memory limit in bytes (`None` restores the default).
pub fn set_limit(bytes: Option<u64>) {
    LIMIT.store(bytes.map_or(0, |b| b.max(1)), Ordering::Relaxed);
}

/// The memory limit in force, in bytes.
///
/// # Errors
/// [`Error::Parse`] if `MESHLESS_MEMORY_LIMIT` is set but not a size.
pub fn limit() -> Result<u64> {
    let set = LIMIT.load(Ordering::Relaxed);
    if set != 0 {
        return Ok(set);
    }
    if let Ok(text) = std::env::var(LIMIT_VARIABLE) {
        return parse_size(&text).ok_or_else(|| Error::Parse {
            file: LIMIT_VARIABLE.to_string(),
            line: 1,
            message: format!("`{text}` is not a size in bytes (e.g. 17179869184, 16GiB, 512MiB)"),
        });
    }
    Ok(physical_memory().map_or(FALLBACK_LIMIT, |total| {
        (total as f64 * DEFAULT_FRACTION) as u64
    }))
}

/// Refuses `request` (a description such as "a cloud of 10 nodes") if `estimate` bytes exceed
/// the limit.
///
/// # Errors
/// [`Error::MemoryLimit`] with the estimate and the limit; the errors of [`limit`].
pub fn check(request: impl FnOnce() -> String, estimate: u64) -> Result<()> {
    let limit = limit()?;
    if estimate > limit {
        return Err(Error::MemoryLimit {
            request: request(),
            estimate,
            limit,
        });
    }
    Ok(())
}

/// Peak bytes per vertex of a mesh with its topology and geometry: measured with
/// `meshless mesh` (peak RSS difference between two sizes, 2026-12-15) at 1.2 KB per vertex for
/// 2-D triangulations and 2.2 KB for hexahedra; tetrahedra are counted as hexahedra.
pub fn mesh_bytes_per_vertex(dimension: usize) -> u64 {
    if dimension <= 2 {
        1200
    } else {
        2200
    }
}

/// Bytes per node of a generated cloud: the points, their Morton-ordered copy and the sort
/// keys.
pub fn cloud_bytes_per_node(dimension: usize) -> u64 {
    16 * dimension as u64 + 16
}

/// `count × bytes_each`, saturating (an estimate that overflows `u64` is "too much" anyway).
pub fn bytes_for(count: f64, bytes_each: u64) -> u64 {
    let total = count * bytes_each as f64;
    if total.is_finite() && total < u64::MAX as f64 {
        total as u64
    } else {
        u64::MAX
    }
}

/// The physical memory in bytes, from `/proc/meminfo`.
fn physical_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// Parses `123`, `512MiB`, `16G`, `1.5TiB` (binary multiples) into bytes.
pub fn parse_size(text: &str) -> Option<u64> {
    let text = text.trim();
    let split = text
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(text.len());
    let (number, unit) = text.split_at(split);
    let number: f64 = number.parse().ok()?;
    let shift = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 0,
        "k" | "kib" | "kb" => 10,
        "m" | "mib" | "mb" => 20,
        "g" | "gib" | "gb" => 30,
        "t" | "tib" | "tb" => 40,
        _ => return None,
    };
    let bytes = number * (1u64 << shift) as f64;
    (bytes.is_finite() && bytes >= 1.0 && bytes < u64::MAX as f64).then_some(bytes as u64)
}

/// `1536` → `1.5 KiB`: a size for a person.
pub fn format_bytes(bytes: u64) -> String {
    const UNITS: [&str; 7] = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut value = bytes as f64;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{bytes} B")
    } else {
        format!("{value:.1} {}", UNITS[unit])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_print() {
        assert_eq!(parse_size("17179869184"), Some(16 << 30));
        assert_eq!(parse_size("16GiB"), Some(16 << 30));
        assert_eq!(parse_size("512M"), Some(512 << 20));
        assert_eq!(parse_size("1.5 KiB"), Some(1536));
        assert_eq!(parse_size("lots"), None);
        assert_eq!(parse_size("0"), None);
        assert_eq!(parse_size("-3G"), None);
        assert_eq!(format_bytes(1536), "1.5 KiB");
        assert_eq!(format_bytes(12), "12 B");
        assert_eq!(format_bytes(16 << 30), "16.0 GiB");
        assert_eq!(bytes_for(1e30, 16), u64::MAX);
        assert_eq!(bytes_for(10.0, 16), 160);
    }

    #[test]
    fn the_default_limit_is_positive() {
        assert!(limit().unwrap() > 0);
    }
}
