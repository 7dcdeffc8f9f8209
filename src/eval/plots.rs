//! PNG plots of an evaluation: a histogram per measure and support accuracy per class
//! (`plotters`, with egui's Ubuntu Light font, so nothing is read from the system).

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        // The font is a valid TTF compiled into the binary; a failure only loses the labels.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        );
    });
}

fn err(path: &Path, e: impl std::fmt::Display) -> std::io::Error {
    std::io::Error::other(format!("{}: {e}", path.display()))
}

/// Writes a drawn RGB buffer as a PNG, atomically.
fn save(path: &Path, w: u32, h: u32, buf: Vec<u8>) -> std::io::Result<()> {
    let img = image::RgbImage::from_raw(w, h, buf)
        .ok_or_else(|| err(path, "the plot buffer has the wrong size"))?;
    crate::util::output::write_image(path, &image::DynamicImage::ImageRgb8(img))
        .map_err(std::io::Error::other)
}

/// A histogram of `values` in `bins` bins over [0, max].
pub fn histogram(path: &Path, title: &str, values: &[f64], bins: usize) -> std::io::Result<()> {
    register_font();
    let bins = bins.max(1);
    let max = values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0_f64, f64::max)
        .max(1e-9);
    let mut counts = vec![0u32; bins];
    for v in values.iter().filter(|v| v.is_finite()) {
        counts[((v / max * bins as f64) as usize).min(bins - 1)] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(1).max(1);
    let (w, h) = (640, 400);
    let mut buf = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(path, e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(44)
            .build_cartesian_2d(0.0..max, 0u32..top + 1)
            .map_err(|e| err(path, e))?;
        chart
            .configure_mesh()
            .x_desc("value")
            .y_desc("frames")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| err(path, e))?;
        let bw = max / bins as f64;
        chart
            .draw_series(counts.iter().enumerate().map(|(k, &c)| {
                Rectangle::new(
                    [(k as f64 * bw, 0), ((k as f64 + 0.9) * bw, c)],
                    RGBColor(40, 120, 200).filled(),
                )
            }))
            .map_err(|e| err(path, e))?;
        root.present().map_err(|e| err(path, e))?;
    }
    save(path, w, h, buf)
}

/// Two distributions of one feature as overlaid histograms over their common range, each
/// normalised to its own count: the reference (blue) and the real values (orange).
pub fn two_histograms(
    path: &Path,
    title: &str,
    reference: &[f64],
    real: &[f64],
    bins: usize,
) -> std::io::Result<()> {
    register_font();
    let bins = bins.max(1);
    let finite = |v: &[f64]| -> Vec<f64> { v.iter().copied().filter(|x| x.is_finite()).collect() };
    let (a, b) = (finite(reference), finite(real));
    let lo = a.iter().chain(&b).copied().fold(f64::INFINITY, f64::min);
    let hi = a
        .iter()
        .chain(&b)
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo, hi)
    } else if lo.is_finite() {
        (lo - 0.5, lo + 0.5)
    } else {
        (0.0, 1.0)
    };
    let share = |v: &[f64]| -> Vec<f64> {
        let mut c = vec![0.0; bins];
        for x in v {
            c[(((x - lo) / (hi - lo) * bins as f64) as usize).min(bins - 1)] += 1.0;
        }
        let n = v.len().max(1) as f64;
        c.into_iter().map(|k| k / n).collect()
    };
    let (sa, sb) = (share(&a), share(&b));
    let top = sa
        .iter()
        .chain(&sb)
        .copied()
        .fold(0.0_f64, f64::max)
        .max(1e-9)
        * 1.05;
    let (w, h) = (640, 400);
    let mut buf = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(path, e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(52)
            .build_cartesian_2d(lo..hi, 0.0..top)
            .map_err(|e| err(path, e))?;
        chart
            .configure_mesh()
            .x_desc("value")
            .y_desc("share of samples")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| err(path, e))?;
        let bw = (hi - lo) / bins as f64;
        for (shares, colour, label) in [
            (
                &sa,
                RGBColor(40, 120, 200),
                format!("generated ({})", a.len()),
            ),
            (&sb, RGBColor(230, 120, 20), format!("real ({})", b.len())),
        ] {
            let style = colour.mix(0.55).filled();
            chart
                .draw_series(shares.iter().enumerate().map(|(k, &c)| {
                    Rectangle::new(
                        [(lo + k as f64 * bw, 0.0), (lo + (k as f64 + 1.0) * bw, c)],
                        style,
                    )
                }))
                .map_err(|e| err(path, e))?
                .label(label)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], style));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| err(path, e))?;
        root.present().map_err(|e| err(path, e))?;
    }
    save(path, w, h, buf)
}

/// Horizontal bars of values in [0, 1] with their labels (accuracy per class).
pub fn bars(path: &Path, title: &str, items: &[(String, f64)]) -> std::io::Result<()> {
    register_font();
    let h = 80 + 22 * items.len().max(1) as u32;
    let w = 640;
    let mut buf = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(path, e))?;
        let n = items.len().max(1) as u32;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(30)
            .y_label_area_size(130)
            .build_cartesian_2d(0.0..1.0_f64, (0u32..n).into_segmented())
            .map_err(|e| err(path, e))?;
        let labels: Vec<String> = items.iter().map(|(l, _)| l.clone()).collect();
        chart
            .configure_mesh()
            .y_labels(items.len())
            .y_label_formatter(&|v| match v {
                SegmentValue::CenterOf(k) => labels.get(*k as usize).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| err(path, e))?;
        chart
            .draw_series(items.iter().enumerate().map(|(k, (_, v))| {
                let k = k as u32;
                Rectangle::new(
                    [
                        (0.0, SegmentValue::Exact(k)),
                        (v.clamp(0.0, 1.0), SegmentValue::Exact(k + 1)),
                    ],
                    RGBColor(30, 150, 60).filled(),
                )
            }))
            .map_err(|e| err(path, e))?;
        root.present().map_err(|e| err(path, e))?;
    }
    save(path, w, h, buf)
}

/// Curves of (x, y) points, one per named series, with a legend (learning curves).
pub fn curves(
    path: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> std::io::Result<()> {
    register_font();
    let points = || {
        series
            .iter()
            .flat_map(|s| s.1.iter())
            .filter(|p| p.0.is_finite() && p.1.is_finite())
    };
    let x_max = points().map(|p| p.0).fold(1e-9, f64::max);
    let y_lo = points().map(|p| p.1).fold(f64::INFINITY, f64::min);
    let y_hi = points().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    let (y_lo, y_hi) = if y_lo.is_finite() && y_hi.is_finite() {
        let pad = ((y_hi - y_lo) * 0.15).max(0.01);
        (y_lo - pad, y_hi + pad)
    } else {
        (0.0, 1.0)
    };
    let (w, h) = (640, 420);
    let mut buf = vec![0u8; w as usize * h as usize * 3];
    let colours = [
        RGBColor(40, 120, 200),
        RGBColor(220, 100, 30),
        RGBColor(30, 150, 60),
        RGBColor(150, 60, 160),
    ];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(path, e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..x_max * 1.03, y_lo..y_hi)
            .map_err(|e| err(path, e))?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| err(path, e))?;
        for (k, (name, pts)) in series.iter().enumerate() {
            let c = colours[k % colours.len()];
            chart
                .draw_series(std::iter::once(PathElement::new(
                    pts.clone(),
                    c.stroke_width(2),
                )))
                .map_err(|e| err(path, e))?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))
                .map_err(|e| err(path, e))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| err(path, e))?;
        root.present().map_err(|e| err(path, e))?;
    }
    save(path, w, h, buf)
}
