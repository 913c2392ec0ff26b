//! PNG charts of a report (plotters, with the bundled DejaVu Sans font).

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

use super::array::CLASSES;
use super::EvalReport;

static FONT: Once = Once::new();

fn ensure_font() {
    FONT.call_once(|| {
        // A bundled font, so charts have text on machines without fonts.
        let _ = register_font("sans-serif", FontStyle::Normal, include_bytes!("../../../../assets/fonts/DejaVuSans.ttf"));
    });
}

fn err(e: impl std::fmt::Display) -> String {
    format!("cannot draw chart: {e}")
}

/// Writes `f1_by_class.png` (pointing array vs GWR with objects, per class)
/// and `network_size.png` (nodes against a_T per epoch count) into `dir`.
pub fn write_plots(report: &EvalReport, dir: &Path) -> Result<(), PlotError> {
    std::fs::create_dir_all(dir).map_err(|source| PlotError::Folder { path: dir.display().to_string(), source })?;
    ensure_font();
    let drawn =
        |path: std::path::PathBuf, r: Result<(), String>| r.map_err(|reason| PlotError::Draw { path: path.display().to_string(), reason });
    let f1 = dir.join("f1_by_class.png");
    drawn(f1.clone(), f1_chart(report, &f1))?;
    if report.gwr.is_some() {
        let size = dir.join("network_size.png");
        drawn(size.clone(), size_chart(report, &size))?;
    }
    Ok(())
}

/// A chart that could not be written; each names the file or folder.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("{path}: cannot create: {source}")]
    Folder { path: String, source: std::io::Error },
    #[error("{path}: {reason}")]
    Draw { path: String, reason: String },
}

/// The cell shown against the array: a_T 0.90 / 30 epochs when present (the
/// paper's headline), else the first.
fn headline_cell(report: &EvalReport) -> Option<&super::gwr_cv::CellResult> {
    let cells = report.gwr.as_ref()?;
    cells.iter().find(|c| (c.insertion_threshold - 0.9).abs() < 1e-9 && c.epochs == 30).or(cells.first())
}

/// A class's F1 for one method.
type ScoreOf<'a> = Box<dyn Fn(&str) -> Option<f64> + 'a>;

fn f1_chart(report: &EvalReport, path: &Path) -> Result<(), String> {
    let root = BitMapBackend::new(path, (900, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let classes: Vec<&str> = CLASSES.iter().copied().chain(["overall"]).collect();
    let cell = headline_cell(report);
    let title = match cell {
        Some(c) => format!("F1 per class: pointing array vs GWR with objects (a_T {:.2}, {} epochs)", c.insertion_threshold, c.epochs),
        None => "F1 per class: pointing array".into(),
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(16)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(0f64..classes.len() as f64, 0f64..100f64)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(classes.len() * 2 + 1)
        .x_label_formatter(&|x| {
            classes.get(x.floor() as usize).filter(|_| (x.fract() - 0.5).abs() < 0.01).map_or(String::new(), |c| c.to_string())
        })
        .y_desc("F1 %")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(err)?;
    let series: [(&str, RGBColor, ScoreOf); 2] = [
        (
            "pointing array",
            RGBColor(70, 110, 200),
            Box::new(|c: &str| report.array.as_ref().and_then(|a| a.table.scores.get(c)).and_then(|s| s.f1)),
        ),
        ("GWR with objects", RGBColor(220, 120, 40), Box::new(|c: &str| cell.and_then(|x| x.with_objects.get(c)).and_then(|v| v[2].mean))),
    ];
    for (k, (name, color, value)) in series.into_iter().enumerate() {
        let bars: Vec<Rectangle<(f64, f64)>> = classes
            .iter()
            .enumerate()
            .filter_map(|(i, c)| value(c).map(|v| (i, v)))
            .map(|(i, v)| {
                let x0 = i as f64 + 0.12 + 0.38 * k as f64;
                Rectangle::new([(x0, 0.0), (x0 + 0.36, v)], color.filled())
            })
            .collect();
        chart
            .draw_series(bars)
            .map_err(err)?
            .label(name)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled()));
    }
    draw_legend(&mut chart)?;
    root.present().map_err(err)
}

fn draw_legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(chart: &mut ChartContext<'a, DB, CT>) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    chart.configure_series_labels().background_style(WHITE.mix(0.85)).border_style(BLACK).label_font(("sans-serif", 14)).draw().map_err(err)
}

fn size_chart(report: &EvalReport, path: &Path) -> Result<(), String> {
    let cells = report.gwr.as_deref().unwrap_or_default();
    let root = BitMapBackend::new(path, (760, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let max_nodes = cells.iter().filter_map(|c| c.nodes.mean).fold(10.0, f64::max) * 1.1;
    let (lo, hi) = cells.iter().fold((1.0f64, 0.0f64), |(l, h), c| (l.min(c.insertion_threshold), h.max(c.insertion_threshold)));
    let mut chart = ChartBuilder::on(&root)
        .caption("GWR network size (mean over folds)", ("sans-serif", 20))
        .margin(16)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d((lo - 0.01)..(hi + 0.01), 0f64..max_nodes)
        .map_err(err)?;
    chart.configure_mesh().x_desc("a_T").y_desc("nodes").label_style(("sans-serif", 14)).draw().map_err(err)?;
    let mut epochs: Vec<usize> = cells.iter().map(|c| c.epochs).collect();
    epochs.sort_unstable();
    epochs.dedup();
    let palette = [RGBColor(70, 110, 200), RGBColor(220, 120, 40), RGBColor(60, 160, 80), RGBColor(150, 80, 170)];
    for (k, e) in epochs.iter().enumerate() {
        let color = palette[k % palette.len()];
        let points: Vec<(f64, f64)> =
            cells.iter().filter(|c| c.epochs == *e).filter_map(|c| Some((c.insertion_threshold, c.nodes.mean?))).collect();
        chart
            .draw_series(LineSeries::new(points.clone(), color.stroke_width(2)))
            .map_err(err)?
            .label(format!("{e} epochs"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2)));
        chart.draw_series(points.into_iter().map(|p| Circle::new(p, 4, color.filled()))).map_err(err)?;
    }
    draw_legend(&mut chart)?;
    root.present().map_err(err)
}
