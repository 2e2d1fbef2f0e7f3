//! `convergence.png`: the errors of a study against `h` in log–log scale, with the fitted
//! slopes in the legend.
//!
//! Text needs a TrueType font; the first of a few usual system fonts is loaded once. Without
//! one the plot is still written, with curves and markers but no labels or legend.

use super::case::RunReport;
use super::study::Rates;
use anyhow::{anyhow, Result};
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

const FONT_PATHS: [&str; 4] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/System/Library/Fonts/Supplemental/Arial.ttf",
];

/// Registers a system font as `sans-serif`; whether one was found.
fn font_available() -> bool {
    static FOUND: OnceLock<bool> = OnceLock::new();
    *FOUND.get_or_init(|| {
        FONT_PATHS.iter().any(|path| {
            std::fs::read(path).is_ok_and(|bytes| {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok()
            })
        })
    })
}

/// Writes the log–log plot of the three error norms of `runs` against `h`.
pub fn convergence_plot(path: &Path, title: &str, runs: &[RunReport], rates: &Rates) -> Result<()> {
    let text = font_available();
    let h: Vec<f64> = runs.iter().map(|r| r.h).collect();
    let series: [(&str, Vec<f64>, Option<f64>, RGBColor); 3] = [
        (
            "L² cloud",
            runs.iter().map(|r| r.errors.l2_cloud).collect(),
            rates.l2_cloud,
            BLUE,
        ),
        (
            "L² mesh",
            runs.iter().map(|r| r.errors.l2_mesh).collect(),
            rates.l2_mesh,
            RED,
        ),
        (
            "H¹ cloud",
            runs.iter().map(|r| r.errors.h1_cloud).collect(),
            rates.h1_cloud,
            GREEN,
        ),
    ];
    let positive = |v: &f64| *v > 0.0 && v.is_finite();
    let values: Vec<f64> = series
        .iter()
        .flat_map(|s| s.1.iter().copied())
        .filter(positive)
        .collect();
    if values.is_empty() || !h.iter().all(positive) {
        return Err(anyhow!("no positive errors to plot"));
    }
    let (e_min, e_max) = values
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let (h_min, h_max) = h.iter().fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let root = BitMapBackend::new(path, (900, 650)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let mut builder = ChartBuilder::on(&root);
    builder.margin(20);
    if text {
        builder
            .caption(title, ("sans-serif", 24))
            .x_label_area_size(45)
            .y_label_area_size(70);
    }
    let mut chart = builder
        .build_cartesian_2d(
            (h_min / 1.2..h_max * 1.2).log_scale(),
            (e_min / 2.0..e_max * 2.0).log_scale(),
        )
        .map_err(|e| anyhow!("{e}"))?;
    if text {
        chart
            .configure_mesh()
            .x_desc("h (support radius)")
            .y_desc("relative error")
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
    }
    for (name, errors, rate, color) in &series {
        let points: Vec<(f64, f64)> = h
            .iter()
            .copied()
            .zip(errors.iter().copied())
            .filter(|p| positive(&p.1))
            .collect();
        let label = match rate {
            Some(r) => format!("{name}: h^{r:.2}"),
            None => name.to_string(),
        };
        let color = *color;
        chart
            .draw_series(LineSeries::new(points.clone(), color.stroke_width(2)))
            .map_err(|e| anyhow!("{e}"))?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 4, color.filled())))
            .map_err(|e| anyhow!("{e}"))?;
    }
    if text {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
    }
    root.present().map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

/// Writes a picture of a 2-D cloud: `points` as black dots and `highlighted` (boundary nodes) as
/// red ones, in the square bounding box `[lower, upper]` (no text, so no font is needed).
pub fn cloud_plot(
    path: &Path,
    points: &[(f64, f64)],
    highlighted: &[(f64, f64)],
    lower: (f64, f64),
    upper: (f64, f64),
) -> Result<()> {
    let side = (upper.0 - lower.0).max(upper.1 - lower.1);
    let margin = 0.02 * side;
    let root = BitMapBackend::new(path, (900, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let mut chart = ChartBuilder::on(&root)
        .margin(10)
        .build_cartesian_2d(
            lower.0 - margin..lower.0 + side + margin,
            lower.1 - margin..lower.1 + side + margin,
        )
        .map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let radius =
        ((2.0e5 / (points.len() + highlighted.len()).max(1) as f64).sqrt() as u32).clamp(1, 4);
    for (set, colour) in [(points, BLACK), (highlighted, RED)] {
        chart
            .draw_series(set.iter().map(|&p| Circle::new(p, radius, colour.filled())))
            .map_err(|e| anyhow!("{}: {e}", path.display()))?;
    }
    root.present().map_err(|e| anyhow!("{}: {e}", path.display()))?;
    Ok(())
}
