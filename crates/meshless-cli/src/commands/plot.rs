//! `convergence.png`: the errors of a study against `h` in log–log scale, with the fitted
//! slopes in the legend.
//!
//! Text needs a TrueType font; the first of a few usual system fonts is loaded once. Without
//! one the plot is still written, with curves and markers but no labels or legend.

use anyhow::{anyhow, Result};
use plotters::element::DashedPathElement;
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

/// One curve of a convergence plot: errors against `h`, with the fitted slope.
pub struct Curve {
    pub label: String,
    pub h: Vec<f64>,
    pub errors: Vec<f64>,
    pub rate: Option<f64>,
    /// Index into the palette: curves of one series share a colour.
    pub colour: usize,
    /// Dashed rather than solid line.
    pub dashed: bool,
}

const PALETTE: [RGBColor; 8] = [
    BLUE,
    RED,
    GREEN,
    MAGENTA,
    CYAN,
    RGBColor(230, 140, 0),
    BLACK,
    RGBColor(120, 60, 160),
];

/// Draws with `draw` into a temporary `.png` beside `path`, then renames it over `path`
/// ([`meshless::io::atomic`]): a failed plot leaves a previous file intact.
fn atomic_png(path: &Path, draw: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let temporary = meshless::io::atomic::temporary_path(path);
    match draw(&temporary) {
        Ok(()) => Ok(meshless::io::atomic::commit(&temporary, path, None)?),
        Err(error) => {
            let _ = std::fs::remove_file(&temporary);
            Err(error.context(format!("writing {}", path.display())))
        }
    }
}

/// Writes the log–log plot of `curves`, each labelled with its slope (atomically).
pub fn convergence_plot(path: &Path, title: &str, curves: &[Curve]) -> Result<()> {
    atomic_png(path, |temporary| {
        draw_convergence_plot(temporary, title, curves)
    })
}

fn draw_convergence_plot(path: &Path, title: &str, curves: &[Curve]) -> Result<()> {
    let text = font_available();
    let positive = |v: &f64| *v > 0.0 && v.is_finite();
    let values: Vec<f64> = curves
        .iter()
        .flat_map(|c| c.errors.iter().copied())
        .filter(positive)
        .collect();
    let h: Vec<f64> = curves.iter().flat_map(|c| c.h.iter().copied()).collect();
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
            // x is log10 h: plotters' log axis draws no labels over less than a decade.
            (h_min / 1.2).log10()..(h_max * 1.2).log10(),
            (e_min / 2.0..e_max * 2.0).log_scale(),
        )
        .map_err(|e| anyhow!("{e}"))?;
    if text {
        chart
            .configure_mesh()
            .x_desc("h (support radius)")
            .y_desc("absolute error")
            .x_labels(8)
            .x_label_formatter(&|log_h| format!("{:.3}", 10f64.powf(*log_h)))
            .y_label_formatter(&|e| format!("{e:.0e}"))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
    }
    for curve in curves {
        let points: Vec<(f64, f64)> = curve
            .h
            .iter()
            .map(|h| h.log10())
            .zip(curve.errors.iter().copied())
            .filter(|p| positive(&p.1))
            .collect();
        let label = match curve.rate {
            Some(r) => format!("{}: h^{r:.2}", curve.label),
            None => curve.label.clone(),
        };
        let style = PALETTE[curve.colour % PALETTE.len()].stroke_width(2);
        let drawn = if curve.dashed {
            chart.draw_series(DashedLineSeries::new(points.clone(), 8, 5, style))
        } else {
            chart.draw_series(LineSeries::new(points.clone(), style))
        };
        let dashed = curve.dashed;
        drawn.map_err(|e| anyhow!("{e}"))?.label(label).legend(move |(x, y)| {
            let ends = vec![(x, y), (x + 24, y)];
            if dashed {
                DashedPathElement::new(ends, 8, 5, style).into_dyn()
            } else {
                PathElement::new(ends, style).into_dyn()
            }
        });
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 4, style.color.filled())))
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
/// red ones, in the square bounding box `[lower, upper]` (no text, so no font is needed),
/// atomically.
pub fn cloud_plot(
    path: &Path,
    points: &[(f64, f64)],
    highlighted: &[(f64, f64)],
    lower: (f64, f64),
    upper: (f64, f64),
) -> Result<()> {
    let dots: Vec<_> = (points.iter().map(|&p| (p, BLACK)))
        .chain(highlighted.iter().map(|&p| (p, RED)))
        .collect();
    painted_cloud_plot(path, &dots, lower, upper)
}

/// Writes a picture of a 2-D cloud whose every dot has its own colour, in the square bounding
/// box `[lower, upper]`, atomically.
pub fn painted_cloud_plot(
    path: &Path,
    dots: &[((f64, f64), RGBColor)],
    lower: (f64, f64),
    upper: (f64, f64),
) -> Result<()> {
    atomic_png(path, |temporary| {
        draw_cloud_plot(temporary, dots, lower, upper)
    })
}

fn draw_cloud_plot(
    path: &Path,
    dots: &[((f64, f64), RGBColor)],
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
    let radius = ((2.0e5 / dots.len().max(1) as f64).sqrt() as u32).clamp(1, 4);
    chart
        .draw_series(
            dots.iter()
                .map(|&(p, colour)| Circle::new(p, radius, colour.filled())),
        )
        .map_err(|e| anyhow!("{}: {e}", path.display()))?;
    root.present().map_err(|e| anyhow!("{}: {e}", path.display()))?;
    Ok(())
}
