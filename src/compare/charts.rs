//! The figures of `embrace compare`: error against time and against spp (log-log, SVG and PNG)
//! and the labelled image grid (PNG).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::measure::Outcome;
use super::plan::Budgets;
use crate::error::{Error, Result};
use crate::film::{self, Film};
use crate::plot::{draw_err, FAMILY};

const CHART_W: u32 = 1200;
const CHART_H: u32 = 480;

/// Line colours, one per method in order (cycled).
const PALETTE: [RGBColor; 8] = [
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0xe3, 0x77, 0xc2),
    RGBColor(0x17, 0xbe, 0xcf),
];

#[derive(Clone, Copy)]
enum Axis {
    Seconds,
    Spp,
}

/// Writes `error_vs_time` and `error_vs_spp`, each as SVG and PNG, into `dir`.
pub fn write_charts(o: &Outcome, dir: &Path) -> Result<()> {
    for (axis, name) in [(Axis::Seconds, "error_vs_time"), (Axis::Spp, "error_vs_spp")] {
        let mut svg = String::new();
        draw_chart(&SVGBackend::with_string(&mut svg, (CHART_W, CHART_H)).into_drawing_area(), o, axis)?;
        film::write_bytes(&dir.join(format!("{name}.svg")), svg.as_bytes())?;
        let mut buf = vec![0u8; (CHART_W * CHART_H * 3) as usize];
        draw_chart(&BitMapBackend::with_buffer(&mut buf, (CHART_W, CHART_H)).into_drawing_area(), o, axis)?;
        write_png(&dir.join(format!("{name}.png")), CHART_W, CHART_H, buf)?;
    }
    Ok(())
}

/// Encodes RGB8 pixels as a PNG with the best compression (the figures are committed).
fn write_png(path: &Path, w: u32, h: u32, rgb: Vec<u8>) -> Result<()> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    use image::ImageEncoder;
    let mut bytes = Vec::new();
    PngEncoder::new_with_quality(&mut bytes, CompressionType::Best, FilterType::Adaptive)
        .write_image(&rgb, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| Error::internal(format!("encoding {}: {e}", path.display())))?;
    film::write_bytes(path, &bytes)
}

/// What a chart's x axis measures.
impl Axis {
    fn of_row(self, r: &super::Row) -> f64 {
        match self {
            Axis::Seconds => r.seconds,
            Axis::Spp => r.spp as f64,
        }
    }

    /// The x of a mean point (budget, mean spp, mean seconds, mean errors).
    fn of_mean(self, spp: f64, seconds: f64) -> f64 {
        match self {
            Axis::Seconds => seconds,
            Axis::Spp => spp,
        }
    }
}

/// The two panels of a chart: RMSE, whose ideal slope is N^−1/2, and relative MSE (N^−1).
#[derive(Clone, Copy)]
enum Panel {
    Rmse,
    RelMse,
}

impl Panel {
    fn of(self, e: &super::Errors) -> f64 {
        match self {
            Panel::Rmse => e.rmse,
            Panel::RelMse => e.rel_mse,
        }
    }

    /// (ideal slope, its label, the y axis's name).
    fn labels(self) -> (f64, &'static str, &'static str) {
        match self {
            Panel::Rmse => (-0.5, "ideal N^-1/2", "RMSE"),
            Panel::RelMse => (-1.0, "ideal N^-1 (MSE)", "relative MSE"),
        }
    }
}

type LogChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<LogCoord<f64>, LogCoord<f64>>>;

fn draw_chart<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, o: &Outcome, axis: Axis) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(draw_err)?;
    let (xname, budget_note) = match (axis, &o.budgets) {
        (Axis::Seconds, Budgets::Times(_)) => ("render seconds", "equal-time budgets"),
        (Axis::Seconds, Budgets::Spp(_)) => ("render seconds (mean over seeds)", "fixed-spp budgets"),
        (Axis::Spp, Budgets::Spp(_)) => ("samples per pixel", "fixed-spp budgets"),
        (Axis::Spp, Budgets::Times(_)) => ("samples per pixel reached (mean over seeds)", "equal-time budgets"),
    };
    let title = format!("{}: error against {} ({budget_note}; {})", o.title, xname_short(axis), o.reference_label);
    let root = root.titled(&title, (FAMILY, 18)).map_err(draw_err)?;
    // The legend gets its own column so that it never hides a curve.
    let (plots, legend) = root.split_horizontally(root.dim_in_pixel().0.saturating_sub(LEGEND_W));
    draw_legend(&legend, o)?;
    for (area, panel) in plots.split_evenly((1, 2)).iter().zip([Panel::Rmse, Panel::RelMse]) {
        draw_panel(area, o, axis, panel, xname)?;
    }
    root.present().map_err(draw_err)?;
    Ok(())
}

/// One log-log panel: every seed's point, each method's mean curve and the ideal slope.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    o: &Outcome,
    axis: Axis,
    panel: Panel,
    xname: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let xs: Vec<f64> = o.rows.iter().map(|r| axis.of_row(r)).filter(|v| *v > 0.0).collect();
    let ys: Vec<f64> = o.rows.iter().map(|r| panel.of(&r.errors)).filter(|v| *v > 0.0).collect();
    let (x0, x1) = padded_range(&xs);
    let (y0, y1) = padded_range(&ys);
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc(xname)
        .y_desc(panel.labels().2)
        .x_label_formatter(&|x| short_number(*x))
        .y_label_formatter(&|y| format!("{y:.0e}"))
        .x_labels(8)
        .y_labels(8)
        .light_line_style(RGBColor(0xee, 0xee, 0xee))
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 14))
        .draw()
        .map_err(draw_err)?;
    draw_ideal_slope(&mut chart, o, axis, panel, (x0, x1))?;
    for mi in 0..o.methods.len() {
        draw_method(&mut chart, o, axis, panel, mi)?;
    }
    Ok(())
}

/// The ideal slope through the first method's cheapest mean point: how an unbiased estimator
/// with a constant cost per sample converges.
fn draw_ideal_slope<DB: DrawingBackend>(
    chart: &mut LogChart<'_, DB>,
    o: &Outcome,
    axis: Axis,
    panel: Panel,
    (x0, x1): (f64, f64),
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let Some(&(_, spp, secs, e)) = o.means(0).first() else { return Ok(()) };
    let (slope, slope_name, _) = panel.labels();
    let (xa, ya) = (axis.of_mean(spp, secs), panel.of(&e));
    if !(xa > 0.0 && ya > 0.0) {
        return Ok(());
    }
    chart
        .draw_series(LineSeries::new([x0, x1].map(|x| (x, ya * (x / xa).powf(slope))), BLACK.mix(0.6).stroke_width(1)))
        .map_err(draw_err)?;
    chart
        .draw_series(std::iter::once(Text::new(
            slope_name,
            (x0 * 1.1, ya * (x0 * 1.1 / xa).powf(slope) * 1.15),
            (FAMILY, 12).into_font().color(&BLACK.mix(0.7)),
        )))
        .map_err(draw_err)?;
    Ok(())
}

/// Method `mi`'s single seeds (faint dots) and its mean over seeds (a line with dots).
fn draw_method<DB: DrawingBackend>(
    chart: &mut LogChart<'_, DB>,
    o: &Outcome,
    axis: Axis,
    panel: Panel,
    mi: usize,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let c = PALETTE[mi % PALETTE.len()];
    let seeds = o
        .rows
        .iter()
        .filter(|r| r.method == mi)
        .map(|r| (axis.of_row(r), panel.of(&r.errors)))
        .filter(|p| p.0 > 0.0 && p.1 > 0.0);
    chart.draw_series(seeds.map(|p| Circle::new(p, 2, c.mix(0.45).filled()))).map_err(draw_err)?;
    let line: Vec<(f64, f64)> = o
        .means(mi)
        .iter()
        .map(|&(_, spp, secs, e)| (axis.of_mean(spp, secs), panel.of(&e)))
        .filter(|p| p.0 > 0.0 && p.1 > 0.0)
        .collect();
    chart.draw_series(LineSeries::new(line.clone(), c.stroke_width(2))).map_err(draw_err)?;
    chart.draw_series(line.into_iter().map(|p| Circle::new(p, 3, c.filled()))).map_err(draw_err)?;
    Ok(())
}

/// Width of the legend column at the right of a chart.
const LEGEND_W: u32 = 190;

fn draw_legend<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, o: &Outcome) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let font = (FAMILY, 13).into_font().color(&BLACK);
    let mut y = 60;
    for (mi, m) in o.methods.iter().enumerate() {
        let c = PALETTE[mi % PALETTE.len()];
        area.draw(&PathElement::new([(8, y), (32, y)], c.stroke_width(3))).map_err(draw_err)?;
        area.draw(&Circle::new((20, y), 3, c.filled())).map_err(draw_err)?;
        area.draw(&Text::new(m.to_string(), (40, y - 7), font.clone())).map_err(draw_err)?;
        y += 22;
    }
    let note = (FAMILY, 11).into_font().color(&BLACK.mix(0.7));
    for line in ["lines: mean over seeds", "dots: single seeds", "grey: ideal slope"] {
        y += 16;
        area.draw(&Text::new(line, (8, y), note.clone())).map_err(draw_err)?;
    }
    Ok(())
}

fn xname_short(axis: Axis) -> &'static str {
    match axis {
        Axis::Seconds => "time",
        Axis::Spp => "spp",
    }
}

/// A log-scale range around the values with some room (1, 10 when there are none).
fn padded_range(v: &[f64]) -> (f64, f64) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(0.0, f64::max);
    if !(lo.is_finite() && hi > 0.0) {
        return (1.0, 10.0);
    }
    let (lo, hi) = if hi / lo < 1.5 { (lo / 1.5, hi * 1.5) } else { (lo, hi) };
    (lo / 1.4, hi * 1.4)
}

fn short_number(x: f64) -> String {
    if x >= 10.0 {
        format!("{x:.0}")
    } else if x >= 1.0 {
        format!("{x:.1}")
    } else if x >= 0.01 {
        format!("{x:.2}")
    } else {
        format!("{x:.0e}")
    }
}

/// At most this many budget rows in the grid (evenly spaced, always including the largest).
const GRID_ROWS: usize = 4;
/// Cells are upscaled by an integer factor to at least this size (nearest neighbour).
const CELL_MIN: u32 = 120;
const LABEL_W: u32 = 70;
const HEADER_H: u32 = 22;
const CAPTION_H: u32 = 18;
const GAP: u32 = 6;

/// Writes the image grid: one column per method (plus the reference), one row per budget (all
/// methods at the same budget: equal time with `--times`, equal spp with `--spp`), each cell
/// the same crop, scaled by one exposure taken from the reference (its log-average luminance to
/// mid grey) and then through `display` (so `--exposure` adds stops to that), captioned with its
/// spp or seconds and relative MSE.
pub fn write_grid(o: &Outcome, display: &film::DisplayOptions, path: &Path) -> Result<()> {
    let values = o.budgets.values();
    let rows: Vec<usize> = if values.len() <= GRID_ROWS {
        (0..values.len()).collect()
    } else {
        let n = values.len() - 1;
        let mut r: Vec<usize> = (0..GRID_ROWS).map(|i| i * n / (GRID_ROWS - 1)).collect();
        r.dedup();
        r
    };
    let c = o.crop;
    let scale = CELL_MIN.div_ceil(c.w.max(c.h)).max(1);
    let (cw, ch) = (c.w * scale, c.h * scale);
    let cols = o.methods.len() as u32 + 1;
    let width = LABEL_W + cols * (cw + GAP);
    let height = HEADER_H + rows.len() as u32 * (ch + CAPTION_H + GAP);
    let mut buf = vec![255u8; (width * height * 3) as usize];
    let exposure = exposure(&o.reference, c);
    let mut blit = |film: &Film, col: u32, row: u32| {
        let (ox, oy) = (LABEL_W + col * (cw + GAP), HEADER_H + row * (ch + CAPTION_H + GAP));
        for y in 0..ch {
            for x in 0..cw {
                let p = film.at(c.x + x / scale, c.y + y / scale);
                let i = (((oy + y) * width + ox + x) * 3) as usize;
                buf[i..i + 3].copy_from_slice(&display.encode(p * exposure));
            }
        }
    };
    for (r, &bi) in rows.iter().enumerate() {
        blit(&o.reference, 0, r as u32);
        for mi in 0..o.methods.len() {
            if let Some(f) = o.images.get(&(mi, bi)) {
                blit(f, mi as u32 + 1, r as u32);
            }
        }
    }
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        let font = (FAMILY, 13).into_font().color(&BLACK);
        let small = (FAMILY, 11).into_font().color(&BLACK);
        let col_x = |col: u32| (LABEL_W + col * (cw + GAP)) as i32;
        root.draw(&Text::new("reference", (col_x(0), 4), font.clone())).map_err(draw_err)?;
        for (mi, m) in o.methods.iter().enumerate() {
            root.draw(&Text::new(m.to_string(), (col_x(mi as u32 + 1), 4), font.clone())).map_err(draw_err)?;
        }
        for (r, &bi) in rows.iter().enumerate() {
            let y = (HEADER_H + r as u32 * (ch + CAPTION_H + GAP)) as i32;
            root.draw(&Text::new(o.budgets.label(values[bi]), (4, y + ch as i32 / 2 - 6), font.clone()))
                .map_err(draw_err)?;
            let ref_caption = o.reference_label.trim_start_matches("reference ").to_string();
            root.draw(&Text::new(ref_caption, (col_x(0), y + ch as i32 + 3), small.clone())).map_err(draw_err)?;
            for mi in 0..o.methods.len() {
                let Some(row) = o.rows.iter().find(|x| x.method == mi && x.budget == values[bi] && x.seed == 0) else {
                    continue;
                };
                let caption = match o.budgets {
                    Budgets::Times(_) => format!("{} spp, relMSE {}", row.spp, three_digits(row.errors.rel_mse)),
                    Budgets::Spp(_) => format!("{:.2} s, relMSE {}", row.seconds, three_digits(row.errors.rel_mse)),
                };
                root.draw(&Text::new(caption, (col_x(mi as u32 + 1), y + ch as i32 + 3), small.clone()))
                    .map_err(draw_err)?;
            }
        }
        root.present().map_err(draw_err)?;
    }
    write_png(path, width, height, buf)
}

/// Three significant digits, in scientific notation below 0.01.
fn three_digits(x: f64) -> String {
    if x >= 0.01 {
        format!("{x:.3}")
    } else {
        format!("{x:.2e}")
    }
}

/// Exposure that maps the log-average luminance of the reference crop to middle grey (0.18).
fn exposure(reference: &Film, c: super::Crop) -> f32 {
    let mut sum = 0f64;
    for y in c.y..c.y + c.h {
        for x in c.x..c.x + c.w {
            sum += (crate::luminance(reference.at(x, y)).max(0.0) as f64 + 1e-4).ln();
        }
    }
    let avg = (sum / (c.w * c.h) as f64).exp();
    (0.18 / avg).clamp(1e-4, 1e4) as f32
}
