//! Writes docs/convergence.svg and docs/convergence.png: RMSE of per-pixel estimates against
//! the sample count N (log-log), one line per generator, for a smooth and a discontinuous 2D
//! integrand, with an N^(-1/2) reference line.
//!
//! Run: `cargo run --release --example convergence`. Needs the DejaVu Sans font of Debian's
//! `fonts-dejavu-core` (`EMBRACE_FONT` overrides the path); nothing is downloaded.

use embrace::sampling::study::convergence::{
    disk_2d, log_log_slope, rmse_curve, smooth_2d, ConvergencePoint, DISK_2D_INTEGRAL, SMOOTH_2D_INTEGRAL,
};
use embrace::sampling::SamplerKind;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::PathBuf;

const PIXELS: u32 = 64;
const SEED: u64 = 2024;
const W: u32 = 1400;
const H: u32 = 600;

struct Panel {
    title: &'static str,
    curves: Vec<(SamplerKind, Vec<ConvergencePoint>, f64)>,
}

fn color(kind: SamplerKind) -> RGBColor {
    match kind {
        SamplerKind::Random => RGBColor(0x55, 0x55, 0x55),
        SamplerKind::Stratified => RGBColor(0x1f, 0x77, 0xb4),
        SamplerKind::NRooks => RGBColor(0x2c, 0xa0, 0x2c),
        SamplerKind::Halton => RGBColor(0xff, 0x7f, 0x0e),
        SamplerKind::Sobol => RGBColor(0xd6, 0x27, 0x28),
    }
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, panels: &[Panel]) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let areas = root.split_evenly((1, panels.len()));
    for (area, panel) in areas.iter().zip(panels) {
        let all: Vec<f64> = panel.curves.iter().flat_map(|c| c.1.iter().map(|p| p.rmse)).filter(|r| *r > 0.0).collect();
        let lo = all.iter().cloned().fold(f64::INFINITY, f64::min) * 0.5;
        let hi = all.iter().cloned().fold(0.0, f64::max) * 2.0;
        let (n0, n1) = (
            panel.curves[0].1.first().map_or(16, |p| p.n) as f64,
            panel.curves[0].1.last().map_or(65536, |p| p.n) as f64,
        );
        let mut chart = ChartBuilder::on(area)
            .caption(panel.title, ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d((n0..n1).log_scale(), (lo..hi).log_scale())
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        chart
            .configure_mesh()
            .x_desc("samples per pixel N")
            .y_desc(format!("RMSE over {PIXELS} pixels"))
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&|y| format!("{y:.0e}"))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        // N^-1/2 through the random generator's first point.
        let r0 = panel.curves[0].1[0].rmse;
        chart
            .draw_series(LineSeries::new([n0, n1].map(|n| (n, r0 * (n / n0).powf(-0.5))), BLACK.stroke_width(1)))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?
            .label("N^-1/2")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
        for (kind, pts, slope) in &panel.curves {
            let c = color(*kind);
            let series: Vec<(f64, f64)> = pts.iter().map(|p| (p.n as f64, p.rmse)).collect();
            chart
                .draw_series(LineSeries::new(series.clone(), c.stroke_width(2)))
                .map_err(|e| anyhow::anyhow!("{e:?}"))?
                .label(format!("{} (slope {slope:.2})", kind.name()))
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2)));
            chart
                .draw_series(series.into_iter().map(|p| Circle::new(p, 3, c.filled())))
                .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    }
    root.present().map_err(|e| anyhow::anyhow!("{e:?}"))?;
    Ok(())
}

fn main() -> anyhow::Result<()> {
    embrace::plot::load_font()?;
    let ns: Vec<u32> = (4..=16).step_by(2).map(|k| 1u32 << k).collect();
    let mut panels = Vec::new();
    type Integrand = fn(&[f32]) -> f64;
    let cases: [(&'static str, Integrand, f64); 2] = [
        ("smooth: x·exp(xy) on [0,1)²", smooth_2d, SMOOTH_2D_INTEGRAL),
        ("discontinuous: disk x² + y² < 0.75²", disk_2d, DISK_2D_INTEGRAL),
    ];
    for (title, f, exact) in cases {
        let mut curves = Vec::new();
        for &kind in SamplerKind::all() {
            let c = rmse_curve(kind, SEED, 2, &f, exact, &ns, PIXELS);
            let s = log_log_slope(&c);
            println!("{title}: {:<10} slope {s:+.3}", kind.name());
            curves.push((kind, c, s));
        }
        panels.push(Panel { title, curves });
    }
    let docs = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs");
    std::fs::create_dir_all(&docs)?;
    let svg = docs.join("convergence.svg");
    draw(&SVGBackend::new(&svg, (W, H)).into_drawing_area(), &panels)?;
    let mut buf = vec![0u8; (W * H * 3) as usize];
    draw(&BitMapBackend::with_buffer(&mut buf, (W, H)).into_drawing_area(), &panels)?;
    let png = docs.join("convergence.png");
    image::RgbImage::from_raw(W, H, buf)
        .ok_or_else(|| anyhow::anyhow!("chart buffer has the wrong size"))?
        .save(&png)?;
    println!("wrote {} and {}", svg.display(), png.display());
    Ok(())
}
