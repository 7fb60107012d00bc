//! Multi-panel line charts, each written as SVG and PNG.

use std::path::Path;
use std::sync::OnceLock;

use anyhow::{Result, anyhow, bail};
use plotters::coord::Shift;
use plotters::prelude::*;

/// One line in a panel, with optional circle markers (the passes of figures 5-7).
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label (empty: no legend entry).
    pub label: String,
    /// The line's points.
    pub points: Vec<(f64, f64)>,
    /// Line colour.
    pub color: RGBColor,
    /// Points marked with a circle.
    pub markers: Vec<(f64, f64)>,
    /// Thin lines for the background runs.
    pub thin: bool,
}

/// A shaded interval band (x, low, high) behind a panel's lines.
#[derive(Debug, Clone)]
pub struct Band {
    /// The band's points, in increasing x.
    pub points: Vec<(f64, f64, f64)>,
    /// Fill colour (drawn translucent).
    pub color: RGBColor,
}

/// One panel: a y axis with its series, sharing the figure's x axis.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// y-axis label.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Interval bands, drawn under the lines.
    pub bands: Vec<Band>,
}

/// A qualitative palette (Tableau 10).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

const FONT_PATHS: [&str; 4] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

/// Registers a TrueType font for plotters' text once: `OFFNAC_FONT` if set, else the first
/// of the usual DejaVu and Liberation paths.
pub fn ensure_font() -> Result<()> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        let candidates: Vec<String> = std::env::var("OFFNAC_FONT")
            .into_iter()
            .chain(FONT_PATHS.iter().map(|s| s.to_string()))
            .collect();
        for path in &candidates {
            if let Ok(bytes) = std::fs::read(path) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                return plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
                    .map_err(|_| format!("{path} is not a usable TrueType font"));
            }
        }
        Err(format!(
            "no TrueType font found for the figures (tried {}); install fonts-dejavu-core or set OFFNAC_FONT to a .ttf file",
            candidates.join(", ")
        ))
    })
    .clone()
    .map_err(|e| anyhow!(e))
}

/// Draws the panels stacked vertically into `<stem>.svg` and `<stem>.png`.
pub fn draw_panels(stem: &Path, title: &str, x_label: &str, panels: &[Panel]) -> Result<()> {
    if panels.is_empty() {
        bail!("a figure needs at least one panel");
    }
    ensure_font()?;
    if let Some(dir) = stem.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let height = 60 + 260 * panels.len() as u32;
    let size = (1000, height);
    let svg = stem.with_extension("svg");
    let png = stem.with_extension("png");
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        render(&root, title, x_label, panels)?;
        root.present()
            .map_err(|e| anyhow!("writing {}: {e:?}", svg.display()))?;
    }
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        render(&root, title, x_label, panels)?;
        root.present()
            .map_err(|e| anyhow!("writing {}: {e:?}", png.display()))?;
    }
    Ok(())
}

fn bounds(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let band_points: Vec<(f64, f64)> = panel
        .bands
        .iter()
        .flat_map(|b| b.points.iter().flat_map(|&(x, lo, hi)| [(x, lo), (x, hi)]))
        .collect();
    let pts = panel
        .series
        .iter()
        .flat_map(|s| s.points.iter().chain(&s.markers))
        .chain(&band_points);
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in pts {
        if x.is_finite() && y.is_finite() {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    if !x0.is_finite() {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    let pad = ((y1 - y0) * 0.05).max(1e-9);
    if y1 - y0 < 1e-12 {
        y0 -= 0.5;
        y1 += 0.5;
    }
    ((x0, x1), (y0 - pad, y1 + pad))
}

fn render<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    panels: &[Panel],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, ("sans-serif", 24)).map_err(err)?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, panel) in areas.iter().zip(panels) {
        let ((x0, x1), (y0, y1)) = bounds(panel);
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 17))
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(&panel.y_label)
            .label_style(("sans-serif", 13))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err)?;
        for band in &panel.bands {
            let finite = |&&(x, lo, hi): &&(f64, f64, f64)| {
                x.is_finite() && lo.is_finite() && hi.is_finite()
            };
            let outline: Vec<(f64, f64)> = band
                .points
                .iter()
                .filter(finite)
                .map(|&(x, lo, _)| (x, lo))
                .chain(
                    band.points
                        .iter()
                        .rev()
                        .filter(finite)
                        .map(|&(x, _, hi)| (x, hi)),
                )
                .collect();
            if outline.len() >= 3 {
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        outline,
                        band.color.mix(0.2).filled(),
                    )))
                    .map_err(err)?;
            }
        }
        let mut any_label = false;
        for s in &panel.series {
            let width = if s.thin { 1 } else { 2 };
            let color = if s.thin {
                s.color.mix(0.35)
            } else {
                s.color.mix(1.0)
            };
            let line = chart
                .draw_series(LineSeries::new(
                    s.points.iter().copied(),
                    color.stroke_width(width),
                ))
                .map_err(err)?;
            if !s.label.is_empty() {
                any_label = true;
                let c = s.color;
                line.label(s.label.clone()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
            }
            if !s.markers.is_empty() {
                let c = s.color;
                chart
                    .draw_series(
                        s.markers
                            .iter()
                            .map(|&(x, y)| Circle::new((x, y), 5, c.stroke_width(2))),
                    )
                    .map_err(err)?;
            }
        }
        if any_label {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK.mix(0.3))
                .label_font(("sans-serif", 13))
                .position(SeriesLabelPosition::UpperLeft)
                .draw()
                .map_err(err)?;
        }
    }
    Ok(())
}
