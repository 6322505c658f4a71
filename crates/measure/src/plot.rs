//! PNG charts for reports: drawn with plotters into an RGB buffer (its
//! bitmap backend, no second image crate) and saved with the `image` crate.
//! Text uses egui's bundled Ubuntu Light font (registered once), so plots
//! look the same on every machine and need no system font.
//!
//! Four kinds, all 900 × 480 pixels: grouped bar charts ([`bar_chart`]:
//! a measured figure beside the paper's, optionally on a log axis when they
//! differ by orders of magnitude), labelled scatter plots ([`scatter`]:
//! error against frame time), curves with 95% error bars on a log x axis
//! ([`curves`]: error against cost) and stacked bars ([`stacked_bars`]:
//! e.g. noise² on bias²).

use std::path::Path;
use std::sync::Once;

use plotters::coord::CoordTranslate;
use plotters::element::ErrorBar;
use plotters::prelude::*;

use crate::error::{MeasureError, Result};

/// A [`MeasureError::Plot`] with a formatted message.
macro_rules! plot_error {
    ($($message:tt)*) => {
        MeasureError::Plot(format!($($message)*))
    };
}

const SIZE: (u32, u32) = (900, 480);
const FONT: &str = "sans-serif";

/// One bar series (e.g. "ivg, measured" or "paper (2008)").
pub struct Series {
    /// Legend text.
    pub name: String,
    /// One value per group; `None` where the series has no figure.
    pub values: Vec<Option<f64>>,
}

/// A grouped bar chart.
pub struct BarChart<'a> {
    /// Title above the plot.
    pub title: &'a str,
    /// Label of the value axis, with its unit.
    pub y_label: &'a str,
    /// Group labels along the x axis.
    pub groups: Vec<String>,
    /// The series, drawn side by side within each group.
    pub series: Vec<Series>,
    /// Log-scaled value axis.
    pub log: bool,
}

const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(214, 39, 40),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // A bundled, valid TTF: failure would be a build defect, and the plot
        // then shows no text rather than failing the report.
        let _ = plotters::style::register_font(
            FONT,
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        );
    });
}

/// The legend box of every plot, at `position`.
fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    ctx: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Result<()> {
    ctx.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 15))
        .position(position)
        .draw()
        .map_err(|x| plot_error!("drawing a legend: {x}"))
}

/// A chart builder with the plots' caption, margin and label areas
/// (`x_label_area` pixels below the x axis).
fn captioned<'a, 'b, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x_label_area: u32,
) -> ChartBuilder<'a, 'b, DB> {
    let mut builder = ChartBuilder::on(root);
    builder
        .caption(title, (FONT, 22))
        .margin(12)
        .x_label_area_size(x_label_area)
        .y_label_area_size(70);
    builder
}

/// The mesh and the axis labels of a scatter or curve plot titled `title`.
fn axes<'a, DB, X, Y>(
    ctx: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    title: &str,
    x_label: &str,
    y_label: &str,
) -> Result<()>
where
    DB: DrawingBackend + 'a,
    X: Ranged + plotters::coord::ranged1d::ValueFormatter<X::ValueType>,
    Y: Ranged + plotters::coord::ranged1d::ValueFormatter<Y::ValueType>,
{
    ctx.configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style((FONT, 15))
        .draw()
        .map_err(|x| plot_error!("plotting {title}: {x}"))
}

/// The x-axis labels of grouped bars: group `i`'s label at `i + 0.5`.
fn group_labels(labels: Vec<String>) -> impl Fn(&f64) -> String {
    move |x: &f64| {
        let i = x.floor() as usize;
        if (x - x.floor() - 0.5).abs() < 1e-6 {
            labels.get(i).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    }
}

/// Draws into an RGB buffer and writes it as PNG.
fn save(
    path: &Path,
    draw: impl FnOnce(DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<()>,
) -> Result<()> {
    register_font();
    let (w, h) = SIZE;
    let mut buffer = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_error!("{e}"))?;
        draw(root.clone())?;
        root.present().map_err(|e| plot_error!("{e}"))?;
    }
    image::RgbImage::from_raw(w, h, buffer)
        .ok_or_else(|| plot_error!("plot buffer has the wrong size"))?
        .save(path)
        .map_err(|source| MeasureError::WriteImage {
            path: path.to_path_buf(),
            source,
        })
}

/// Writes a grouped bar chart to `path` (PNG).
pub fn bar_chart(path: &Path, chart: &BarChart<'_>) -> Result<()> {
    let values: Vec<f64> = chart
        .series
        .iter()
        .flat_map(|s| s.values.iter().flatten().copied())
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    let max = values.iter().copied().fold(0.0f64, f64::max).max(1e-9);
    let min = values
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
        .min(max);
    let groups = chart.groups.len().max(1);
    let n = chart.series.len().max(1);
    save(path, |root| {
        let e = |e: &dyn std::fmt::Display| plot_error!("plotting {}: {e}", chart.title);
        let mut builder = captioned(&root, chart.title, 40);
        let x_labels = group_labels(chart.groups.clone());
        // One bar per series within [i + 0.1, i + 0.9].
        let bar = |g: usize, s: usize| {
            let width = 0.8 / n as f64;
            let x0 = g as f64 + 0.1 + width * s as f64;
            (x0, x0 + width * 0.92)
        };
        macro_rules! draw {
            ($ctx:expr, $floor:expr) => {{
                let mut ctx = $ctx;
                ctx.configure_mesh()
                    .disable_x_mesh()
                    .x_labels(groups * 2 + 1)
                    .x_label_formatter(&x_labels)
                    .y_desc(chart.y_label)
                    .label_style((FONT, 15))
                    .draw()
                    .map_err(|x| e(&x))?;
                for (s, series) in chart.series.iter().enumerate() {
                    let colour = COLOURS[s % COLOURS.len()];
                    let bars = series.values.iter().enumerate().filter_map(|(g, v)| {
                        let v = (*v)?;
                        let (x0, x1) = bar(g, s);
                        Some(Rectangle::new([(x0, $floor), (x1, v)], colour.filled()))
                    });
                    ctx.draw_series(bars)
                        .map_err(|x| e(&x))?
                        .label(series.name.as_str())
                        .legend(move |(x, y)| {
                            Rectangle::new([(x, y - 6), (x + 14, y + 6)], colour.filled())
                        });
                }
                legend(&mut ctx, SeriesLabelPosition::UpperLeft)?;
            }};
        }
        if chart.log {
            let floor = (min / 2.0).max(max * 1e-6);
            let ctx = builder
                .build_cartesian_2d(0f64..groups as f64, (floor..max * 3.0).log_scale())
                .map_err(|x| e(&x))?;
            draw!(ctx, floor);
        } else {
            let ctx = builder
                .build_cartesian_2d(0f64..groups as f64, 0f64..max * 1.15)
                .map_err(|x| e(&x))?;
            draw!(ctx, 0.0);
        }
        Ok(())
    })
}

/// One labelled point of a scatter plot.
pub struct Point {
    /// Text beside the point.
    pub label: String,
    /// x value.
    pub x: f64,
    /// y value.
    pub y: f64,
}

/// Writes a labelled scatter plot to `path` (PNG).
pub fn scatter(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    points: &[Point],
) -> Result<()> {
    let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
    let x_max = points
        .iter()
        .map(|p| finite(p.x))
        .fold(0.0, f64::max)
        .max(1e-9)
        * 1.25;
    let y_max = points
        .iter()
        .map(|p| finite(p.y))
        .fold(0.0, f64::max)
        .max(1e-9)
        * 1.25;
    save(path, |root| {
        let e = |e: &dyn std::fmt::Display| plot_error!("plotting {title}: {e}");
        let mut ctx = captioned(&root, title, 44)
            .build_cartesian_2d(0f64..x_max, 0f64..y_max)
            .map_err(|x| e(&x))?;
        axes(&mut ctx, title, x_label, y_label)?;
        ctx.draw_series(points.iter().enumerate().map(|(i, p)| {
            let colour = COLOURS[i % COLOURS.len()];
            EmptyElement::at((p.x, p.y))
                + Circle::new((0, 0), 6, colour.filled())
                + Text::new(p.label.clone(), (9, -7), (FONT, 16))
        }))
        .map_err(|x| e(&x))?;
        Ok(())
    })
}

/// One point of a curve, with its 95% interval.
pub struct CurvePoint {
    /// x value (> 0: the axis is logarithmic).
    pub x: f64,
    /// y value.
    pub y: f64,
    /// Lower end of its interval.
    pub lo: f64,
    /// Upper end of its interval.
    pub hi: f64,
}

/// One named curve.
pub struct Curve {
    /// Legend text.
    pub name: String,
    /// Its points, drawn in order.
    pub points: Vec<CurvePoint>,
}

/// Writes curves with error bars on a logarithmic x axis to `path` (PNG);
/// each curve's points are joined in order of x.
pub fn curves(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[Curve],
) -> Result<()> {
    let all = || curves.iter().flat_map(|c| c.points.iter());
    let xs = all().map(|p| p.x).filter(|x| x.is_finite() && *x > 0.0);
    let x_min = xs.clone().fold(f64::INFINITY, f64::min);
    let x_max = xs.fold(0.0, f64::max);
    let (x_min, x_max) = if x_max > 0.0 {
        (x_min / 1.5, x_max * 1.5)
    } else {
        (0.1, 10.0)
    };
    let y_max = all()
        .map(|p| p.hi.max(p.y))
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max)
        .max(1e-9)
        * 1.1;
    save(path, |root| {
        let e = |e: &dyn std::fmt::Display| plot_error!("plotting {title}: {e}");
        let mut ctx = captioned(&root, title, 44)
            .build_cartesian_2d((x_min..x_max).log_scale(), 0f64..y_max)
            .map_err(|x| e(&x))?;
        axes(&mut ctx, title, x_label, y_label)?;
        for (i, c) in curves.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            let mut line: Vec<(f64, f64)> = c.points.iter().map(|p| (p.x, p.y)).collect();
            line.sort_by(|a, b| a.0.total_cmp(&b.0));
            ctx.draw_series(LineSeries::new(line, colour.stroke_width(2)))
                .map_err(|x| e(&x))?
                .label(c.name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2))
                });
            ctx.draw_series(
                c.points
                    .iter()
                    .map(|p| ErrorBar::new_vertical(p.x, p.lo, p.y, p.hi, colour.filled(), 8)),
            )
            .map_err(|x| e(&x))?;
        }
        legend(&mut ctx, SeriesLabelPosition::UpperRight)?;
        Ok(())
    })
}

/// Writes bars of stacked series (one bar per group, series on top of each
/// other in order) to `path` (PNG); group labels are drawn slanted.
pub fn stacked_bars(
    path: &Path,
    title: &str,
    y_label: &str,
    groups: Vec<String>,
    series: Vec<Series>,
) -> Result<()> {
    let n = groups.len().max(1);
    let totals: Vec<f64> = (0..n)
        .map(|g| {
            series
                .iter()
                .filter_map(|s| s.values.get(g).copied().flatten())
                .sum()
        })
        .collect();
    let y_max = totals
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max)
        .max(1e-9)
        * 1.15;
    save(path, |root| {
        let e = |e: &dyn std::fmt::Display| plot_error!("plotting {title}: {e}");
        let x_labels = group_labels(groups.clone());
        let mut ctx = captioned(&root, title, 90)
            .build_cartesian_2d(0f64..n as f64, 0f64..y_max)
            .map_err(|x| e(&x))?;
        ctx.configure_mesh()
            .disable_x_mesh()
            .x_labels(n * 2 + 1)
            .x_label_formatter(&x_labels)
            .x_label_style(TextStyle::from((FONT, 12)).transform(FontTransform::Rotate90))
            .y_desc(y_label)
            .label_style((FONT, 15))
            .draw()
            .map_err(|x| e(&x))?;
        let mut base = vec![0.0; n];
        for (s, part) in series.iter().enumerate() {
            let colour = COLOURS[s % COLOURS.len()];
            let mut bars = Vec::new();
            for (g, b) in base.iter_mut().enumerate() {
                let v = part
                    .values
                    .get(g)
                    .copied()
                    .flatten()
                    .filter(|v| v.is_finite())
                    .unwrap_or(0.0);
                bars.push(Rectangle::new(
                    [(g as f64 + 0.15, *b), (g as f64 + 0.85, *b + v)],
                    colour.filled(),
                ));
                *b += v;
            }
            ctx.draw_series(bars)
                .map_err(|x| e(&x))?
                .label(part.name.as_str())
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 14, y + 6)], colour.filled())
                });
        }
        legend(&mut ctx, SeriesLabelPosition::UpperRight)?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plots are real pictures: bars of the chosen colours and dark text
    /// pixels, at the stated size.
    #[test]
    fn plots_draw_bars_and_text() {
        let dir = std::env::temp_dir().join(format!("ivg-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bars.png");
        for log in [false, true] {
            bar_chart(
                &path,
                &BarChart {
                    title: "build time",
                    y_label: "seconds",
                    groups: vec!["APO".into(), "atlas".into()],
                    series: vec![
                        Series {
                            name: "ivg".into(),
                            values: vec![Some(11.0), Some(15.0)],
                        },
                        Series {
                            name: "paper".into(),
                            values: vec![Some(330.0), None],
                        },
                    ],
                    log,
                },
            )
            .unwrap();
            let image = image::open(&path).unwrap().to_rgb8();
            assert_eq!(image.dimensions(), SIZE);
            let count = |c: RGBColor| image.pixels().filter(|p| p.0 == [c.0, c.1, c.2]).count();
            assert!(count(COLOURS[0]) > 2000, "ivg bars");
            assert!(count(COLOURS[1]) > 2000, "paper bars");
            let dark = image
                .pixels()
                .filter(|p| p.0.iter().all(|&c| c < 60))
                .count();
            assert!(dark > 500, "axes and text: {dark} dark pixels");
        }
        let path = dir.join("scatter.png");
        scatter(
            &path,
            "error against time",
            "ms",
            "FLIP",
            &[
                Point {
                    label: "APO".into(),
                    x: 30.0,
                    y: 0.1,
                },
                Point {
                    label: "atlas".into(),
                    x: 20.0,
                    y: 0.08,
                },
            ],
        )
        .unwrap();
        let image = image::open(&path).unwrap().to_rgb8();
        assert!(image.pixels().filter(|p| p.0 == [31, 119, 180]).count() > 50);
        let point = |x: f64, y: f64| CurvePoint {
            x,
            y,
            lo: y - 1.0,
            hi: y + 1.0,
        };
        let path = dir.join("curves.png");
        curves(
            &path,
            "error against time",
            "s",
            "%",
            &[
                Curve {
                    name: "paths".into(),
                    points: vec![point(10.0, 40.0), point(1.0, 80.0), point(100.0, 20.0)],
                },
                Curve {
                    name: "grid".into(),
                    points: vec![point(2.0, 60.0), point(20.0, 30.0)],
                },
            ],
        )
        .unwrap();
        let image = image::open(&path).unwrap().to_rgb8();
        let count = |c: RGBColor| image.pixels().filter(|p| p.0 == [c.0, c.1, c.2]).count();
        assert!(
            count(COLOURS[0]) > 200 && count(COLOURS[1]) > 100,
            "both curves drawn"
        );
        let path = dir.join("stacked.png");
        stacked_bars(
            &path,
            "noise and bias",
            "%²",
            vec!["a".into(), "b".into()],
            vec![
                Series {
                    name: "bias²".into(),
                    values: vec![Some(3.0), Some(1.0)],
                },
                Series {
                    name: "noise²".into(),
                    values: vec![Some(1.0), None],
                },
            ],
        )
        .unwrap();
        let image = image::open(&path).unwrap().to_rgb8();
        let count = |c: RGBColor| image.pixels().filter(|p| p.0 == [c.0, c.1, c.2]).count();
        // Bias below, noise on top of the first bar only: bias covers 4× noise's area.
        let (bias, noise) = (count(COLOURS[0]), count(COLOURS[1]));
        assert!(
            noise > 1000 && bias > 3 * noise,
            "bias {bias} noise {noise}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
