//! PNG plots (plotters): what a person checks at a glance.
//!
//! Text uses DejaVu Sans from the system (Debian's `fonts-dejavu-core`; `./test.sh` installs
//! it), registered once.

use crate::transfer::Profile;
use knack_core::{Output, SegmentClass, Waypoint};
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

const FONT_FILES: [&str; 2] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];
const STRAIGHT: RGBColor = RGBColor(31, 119, 180);
const CORNER: RGBColor = RGBColor(214, 39, 40);
const SHADE: RGBColor = RGBColor(255, 225, 200);

#[derive(Debug, thiserror::Error)]
#[error("{file}: {what}")]
pub struct PlotError {
    file: String,
    what: String,
}

fn fail(file: &Path, what: impl ToString) -> PlotError {
    PlotError {
        file: file.display().to_string(),
        what: what.to_string(),
    }
}

fn font() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            let bytes = FONT_FILES
                .iter()
                .find_map(|f| std::fs::read(f).ok())
                .ok_or_else(|| {
                    format!("no DejaVu Sans font (looked for {})", FONT_FILES.join(", "))
                })?;
            plotters::style::register_font(
                "sans-serif",
                FontStyle::Normal,
                Box::leak(bytes.into_boxed_slice()),
            )
            .map_err(|_| "DejaVu Sans could not be read".to_string())
        })
        .clone()
}

fn class_color(c: SegmentClass) -> RGBColor {
    match c {
        SegmentClass::Straight => STRAIGHT,
        SegmentClass::Corner => CORNER,
    }
}

/// The path seen from above, each waypoint coloured by its segment class.
pub fn segments(file: &Path, waypoints: &[Waypoint]) -> Result<(), PlotError> {
    font().map_err(|e| fail(file, e))?;
    let xs = waypoints.iter().map(|w| w.position.x);
    let ys = waypoints.iter().map(|w| w.position.y);
    let (x0, x1) = xs.fold((f32::MAX, f32::MIN), |(a, b), x| (a.min(x), b.max(x)));
    let (y0, y1) = ys.fold((f32::MAX, f32::MIN), |(a, b), y| (a.min(y), b.max(y)));
    let pad = 0.05 * (x1 - x0).max(y1 - y0).max(0.01);
    let root = BitMapBackend::new(file, (1000, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(file, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "segments: straight (blue), corner (red)",
            ("sans-serif", 24),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0 - pad..x1 + pad, y0 - pad..y1 + pad)
        .map_err(|e| fail(file, e))?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .draw()
        .map_err(|e| fail(file, e))?;
    chart
        .draw_series(waypoints.iter().map(|w| {
            Circle::new(
                (w.position.x, w.position.y),
                2,
                class_color(w.segment).filled(),
            )
        }))
        .map_err(|e| fail(file, e))?;
    root.present().map_err(|e| fail(file, e))
}

/// Corner spans (start, end) of distance along the path, from the segment class at each tick.
fn corner_spans(profile: &Profile, outputs: &[Output]) -> Vec<(f32, f32)> {
    let mut spans = Vec::new();
    let mut start = None;
    for (o, d) in outputs.iter().zip(&profile.distance) {
        match (o.segment == Some(SegmentClass::Corner), start) {
            (true, None) => start = Some(*d),
            (false, Some(s)) => {
                spans.push((s, *d));
                start = None;
            }
            _ => {}
        }
    }
    if let (Some(s), Some(d)) = (start, profile.distance.last()) {
        spans.push((s, *d));
    }
    spans
}

/// Speed and tilt along the path, corners shaded; `runs` are (label, outputs).
pub fn speed_and_tilt(
    file: &Path,
    title: &str,
    runs: &[(&str, &[Output])],
) -> Result<(), PlotError> {
    font().map_err(|e| fail(file, e))?;
    let profiles: Vec<Profile> = runs
        .iter()
        .map(|(_, o)| crate::transfer::profile(o))
        .collect();
    let end = profiles
        .iter()
        .filter_map(|p| p.distance.last().copied())
        .fold(0.01, f32::max);
    let max_speed = profiles
        .iter()
        .flat_map(|p| p.speed.iter().copied())
        .fold(0.01, f32::max)
        * 1.1;
    let max_tilt = profiles
        .iter()
        .flat_map(|p| p.tilt.iter().copied())
        .fold(0.05, f32::max)
        * 1.1;
    let spans = match (profiles.first(), runs.first()) {
        (Some(p), Some((_, o))) => corner_spans(p, o),
        _ => Vec::new(),
    };
    let root = BitMapBackend::new(file, (1200, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(file, e))?;
    let root = root
        .titled(title, ("sans-serif", 24))
        .map_err(|e| fail(file, e))?;
    let panels = root.split_evenly((2, 1));
    let colors = [BLACK, STRAIGHT, CORNER];
    for (k, (panel, (label, top))) in panels
        .iter()
        .zip([("speed (m/s)", max_speed), ("tilt (rad)", max_tilt)])
        .enumerate()
    {
        let mut chart = ChartBuilder::on(panel)
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(0f32..end, 0f32..top)
            .map_err(|e| fail(file, e))?;
        chart
            .configure_mesh()
            .x_desc("distance along the path (m); corners shaded")
            .y_desc(label)
            .draw()
            .map_err(|e| fail(file, e))?;
        chart
            .draw_series(
                spans
                    .iter()
                    .map(|&(a, b)| Rectangle::new([(a, 0.0), (b, top)], SHADE.filled())),
            )
            .map_err(|e| fail(file, e))?;
        for (i, (p, (name, _))) in profiles.iter().zip(runs).enumerate() {
            let ys = if k == 0 { &p.speed } else { &p.tilt };
            let color = colors[i % colors.len()];
            chart
                .draw_series(LineSeries::new(
                    p.distance
                        .iter()
                        .copied()
                        .zip(ys.iter().copied())
                        .step_by(5),
                    color.stroke_width(2),
                ))
                .map_err(|e| fail(file, e))?
                .label(*name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| fail(file, e))?;
    }
    root.present().map_err(|e| fail(file, e))
}

/// The paper's Fig. 2: predicted against actual rule values, one panel per target class, for
/// samples whose true class is that one. `points` are (rule 0|1, true class, actual, predicted).
pub fn prediction_scatter(
    file: &Path,
    points: &[(usize, usize, f32, f32)],
) -> Result<(), PlotError> {
    font().map_err(|e| fail(file, e))?;
    let root = BitMapBackend::new(file, (1200, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(file, e))?;
    let root = root
        .titled(
            "predicted vs actual: velocity factor (blue circles), tilt rad (orange triangles)",
            ("sans-serif", 22),
        )
        .map_err(|e| fail(file, e))?;
    let orange = RGBColor(255, 127, 14);
    for (panel, (class, name)) in root
        .split_evenly((1, 2))
        .iter()
        .zip([(0usize, "straight"), (1, "corner")])
    {
        let mut chart = ChartBuilder::on(panel)
            .caption(name, ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(-0.7f32..3.1, -0.7f32..3.1)
            .map_err(|e| fail(file, e))?;
        chart
            .configure_mesh()
            .x_desc("actual")
            .y_desc("predicted")
            .draw()
            .map_err(|e| fail(file, e))?;
        chart
            .draw_series(DashedLineSeries::new(
                vec![(-0.7, -0.7), (3.1, 3.1)],
                8,
                6,
                RED.stroke_width(2),
            ))
            .map_err(|e| fail(file, e))?;
        let pick = |rule: usize| {
            points
                .iter()
                .filter(move |p| p.0 == rule && p.1 == class)
                .map(|p| (p.2, p.3))
        };
        chart
            .draw_series(pick(0).map(|p| Circle::new(p, 3, STRAIGHT.filled())))
            .map_err(|e| fail(file, e))?;
        chart
            .draw_series(pick(1).map(|p| TriangleMarker::new(p, 4, orange.filled())))
            .map_err(|e| fail(file, e))?;
    }
    root.present().map_err(|e| fail(file, e))
}
