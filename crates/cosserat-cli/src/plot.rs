//! SVG figures: a row of panels, each with labelled axes (units in the labels) and several
//! polyline or marker series. Rendering is by `plotters`; its text layout uses the bundled
//! DejaVu Sans font (`assets/`), so no system font library is needed.

use anyhow::{Result, anyhow};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::Once;

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// A solid polyline.
    Line,
    /// A dashed polyline.
    Dashed,
    /// Circles at the points.
    Markers,
}

/// One data series.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text (empty: not in the legend).
    pub label: String,
    /// Points in data units.
    pub points: Vec<(f64, f64)>,
    /// Drawing style.
    pub style: Style,
    /// Palette index (see [`color`]).
    pub color: usize,
}

/// Axis scale.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Scale {
    /// Linear.
    #[default]
    Linear,
    /// Base-10 logarithmic (non-positive values are dropped).
    Log,
}

/// One panel of a figure.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    /// Title above the panel.
    pub title: String,
    /// Horizontal axis label, with its unit.
    pub x_label: String,
    /// Vertical axis label, with its unit.
    pub y_label: String,
    /// Equal scale on both axes (for shapes; linear axes only).
    pub equal_aspect: bool,
    /// Horizontal axis scale.
    pub x_scale: Scale,
    /// Vertical axis scale.
    pub y_scale: Scale,
    /// Put the legend in the upper right corner instead of the upper left.
    pub legend_right: bool,
    /// The data.
    pub series: Vec<Series>,
}

/// A figure: panels side by side.
#[derive(Clone, Debug)]
pub struct Figure {
    /// The panels, left to right.
    pub panels: Vec<Panel>,
    /// Size of each panel in pixels.
    pub panel_size: (u32, u32),
}

const PALETTE: [RGBColor; 9] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(0, 0, 0),
];

/// The palette colour with this index (cycling).
pub fn color(index: usize) -> RGBColor {
    PALETTE[index % PALETTE.len()]
}

static FONT: Once = Once::new();

fn register_font() -> Result<()> {
    let mut result = Ok(());
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../assets/DejaVuSans.ttf");
        result = plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .map_err(|_| anyhow!("the bundled font could not be loaded"));
    });
    result
}

/// Data range of a panel, padded by 5 %, and widened to equal scale when asked.
fn ranges(panel: &Panel, plot_px: (f64, f64)) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) =
        (f64::INFINITY, -f64::INFINITY, f64::INFINITY, -f64::INFINITY);
    for s in &panel.series {
        for &(x, y) in &s.points {
            if visible(panel, x, y) {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
    }
    if !x0.is_finite() {
        return ((1.0, 10.0), (1.0, 10.0));
    }
    let widen = |a: f64, b: f64, scale: Scale| match scale {
        Scale::Linear => {
            let span = (b - a).max(1e-12 * (a.abs() + b.abs()).max(1.0));
            let pad = 0.05 * span;
            (a - pad, b + pad)
        }
        // Whole decades, so the tick labels are powers of ten.
        Scale::Log => {
            let (lo, hi) = (a.log10().floor(), b.log10().ceil());
            (
                10f64.powf(lo),
                10f64.powf(if hi > lo { hi } else { lo + 1.0 }),
            )
        }
    };
    let (mut x0, mut x1) = widen(x0, x1, panel.x_scale);
    let (mut y0, mut y1) = widen(y0, y1, panel.y_scale);
    let linear = panel.x_scale == Scale::Linear && panel.y_scale == Scale::Linear;
    if panel.equal_aspect && linear {
        let sx = (x1 - x0) / plot_px.0;
        let sy = (y1 - y0) / plot_px.1;
        if sx > sy {
            let half = 0.5 * sx * plot_px.1;
            let c = 0.5 * (y0 + y1);
            (y0, y1) = (c - half, c + half);
        } else {
            let half = 0.5 * sy * plot_px.0;
            let c = 0.5 * (x0 + x1);
            (x0, x1) = (c - half, c + half);
        }
    }
    ((x0, x1), (y0, y1))
}

/// Whether a point can be drawn on the panel's axes.
fn visible(panel: &Panel, x: f64, y: f64) -> bool {
    let ok = |v: f64, scale: Scale| v.is_finite() && (scale == Scale::Linear || v > 0.0);
    ok(x, panel.x_scale) && ok(y, panel.y_scale)
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

fn draw_panel<X, Y>(area: &Area<'_>, panel: &Panel, x: X, y: Y) -> Result<()>
where
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let (label_x, label_y, margin) = LAYOUT;
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 17))
        .margin(margin)
        .x_label_area_size(label_x)
        .y_label_area_size(label_y)
        .build_cartesian_2d(x, y)?;
    let x_fmt = tick_format(panel.x_scale);
    let y_fmt = tick_format(panel.y_scale);
    chart
        .configure_mesh()
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style(("sans-serif", 12))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    for s in &panel.series {
        let c = color(s.color);
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|&(x, y)| visible(panel, x, y))
            .collect();
        let drawn = match s.style {
            Style::Line => chart.draw_series(LineSeries::new(pts, c.stroke_width(2)))?,
            Style::Dashed => {
                chart.draw_series(DashedLineSeries::new(pts, 6, 4, c.stroke_width(2)))?
            }
            Style::Markers => chart.draw_series(
                pts.into_iter()
                    .map(move |p| Circle::new(p, 3, c.stroke_width(1)).into_dyn()),
            )?,
        };
        if !s.label.is_empty() {
            let style = s.style;
            drawn.label(&s.label).legend(move |(x, y)| match style {
                Style::Markers => Circle::new((x + 10, y), 3, c.stroke_width(1)).into_dyn(),
                _ => PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)).into_dyn(),
            });
        }
    }
    if panel.series.iter().any(|s| !s.label.is_empty()) {
        chart
            .configure_series_labels()
            .position(if panel.legend_right {
                SeriesLabelPosition::UpperRight
            } else {
                SeriesLabelPosition::UpperLeft
            })
            .label_font(("sans-serif", 11))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .draw()?;
    }
    Ok(())
}

/// Tick labels: powers of ten on log axes (`1e-5`), shortest round-trip decimals otherwise.
fn tick_format(scale: Scale) -> impl Fn(&f64) -> String {
    move |v: &f64| match scale {
        Scale::Log => format!("{v:.0e}"),
        Scale::Linear => {
            let r = (v * 1e6).round() / 1e6;
            if r == 0.0 { "0".into() } else { format!("{r}") }
        }
    }
}

/// Label areas (x, y) and margin of a panel, in pixels.
const LAYOUT: (u32, u32, u32) = (45, 65, 12);

/// Renders the figure to an SVG string.
pub fn render_svg(figure: &Figure) -> Result<String> {
    register_font()?;
    let (w, h) = figure.panel_size;
    let n = figure.panels.len().max(1);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w * n as u32, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let areas = root.split_evenly((1, n));
        for (panel, area) in figure.panels.iter().zip(areas.iter()) {
            let (label_x, label_y, margin) = LAYOUT;
            let caption = 30;
            let plot_px = (
                f64::from(w.saturating_sub(label_y + 2 * margin)).max(1.0),
                f64::from(h.saturating_sub(label_x + 2 * margin + caption)).max(1.0),
            );
            let ((x0, x1), (y0, y1)) = ranges(panel, plot_px);
            match (panel.x_scale, panel.y_scale) {
                (Scale::Linear, Scale::Linear) => draw_panel(area, panel, x0..x1, y0..y1)?,
                (Scale::Log, Scale::Linear) => {
                    draw_panel(area, panel, (x0..x1).log_scale(), y0..y1)?
                }
                (Scale::Linear, Scale::Log) => {
                    draw_panel(area, panel, x0..x1, (y0..y1).log_scale())?
                }
                (Scale::Log, Scale::Log) => {
                    draw_panel(area, panel, (x0..x1).log_scale(), (y0..y1).log_scale())?
                }
            }
        }
        root.present()?;
    }
    Ok(svg)
}

/// Renders the figure and writes it to `path`.
pub fn write_svg(figure: &Figure, path: &Path) -> Result<()> {
    let svg = render_svg(figure)?;
    std::fs::write(path, svg).map_err(|e| anyhow!("cannot write {}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_labels_and_series() {
        let fig = Figure {
            panels: vec![Panel {
                title: "arc".into(),
                x_label: "y (mm)".into(),
                y_label: "z (mm)".into(),
                equal_aspect: true,
                series: vec![Series {
                    label: "quarter circle".into(),
                    points: (0..=20)
                        .map(|i| {
                            let t = i as f64 / 20.0 * std::f64::consts::FRAC_PI_2;
                            (1.0 - t.cos(), t.sin())
                        })
                        .collect(),
                    style: Style::Line,
                    color: 0,
                }],
                ..Panel::default()
            }],
            panel_size: (400, 400),
        };
        let svg = render_svg(&fig).unwrap();
        assert!(svg.starts_with("<svg"));
        for text in ["y (mm)", "z (mm)", "quarter circle", "arc", "<polyline"] {
            assert!(svg.contains(text), "missing {text}");
        }
    }

    #[test]
    fn log_axes_drop_non_positive_points() {
        let fig = Figure {
            panels: vec![Panel {
                title: "work–precision".into(),
                x_label: "time per solve (µs)".into(),
                y_label: "tip error (m)".into(),
                x_scale: Scale::Log,
                y_scale: Scale::Log,
                series: vec![Series {
                    label: "power law".into(),
                    points: vec![
                        (1.0, 1e-3),
                        (10.0, 1e-7),
                        (100.0, 1e-11),
                        (0.0, 1.0),
                        (5.0, -1.0),
                    ],
                    style: Style::Markers,
                    color: 1,
                }],
                ..Panel::default()
            }],
            panel_size: (500, 400),
        };
        let svg = render_svg(&fig).unwrap();
        assert!(svg.contains("tip error (m)") && svg.contains("power law"));
        // Three visible markers plus the legend's.
        assert_eq!(svg.matches("<circle").count(), 4, "{svg}");
    }
}
