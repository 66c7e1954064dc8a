//! Plots (plotters), PNG or SVG by the file's extension: what a person checks at a glance.
//!
//! A figure is drawn in memory and written through knack's output rules, so a failed plot
//! leaves no half-written file. Text uses DejaVu Sans from the system (Debian's
//! `fonts-dejavu-core`; `./test.sh` installs it), registered once.

use knack_core::{Output, SegmentClass, Waypoint};
use knack_formats::{output, Mesh};
use knack_geometry::skeleton::{NodeKind, Skeleton};
use knack_learning::eval::Prediction;
use knack_learning::transfer::{tilt, Along};
use plotters::coord::Shift;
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
#[error("{}: {what}", file.display())]
pub struct PlotError {
    file: std::path::PathBuf,
    what: String,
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

/// Something that draws itself on any plotters backend.
trait Figure {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// The file formats a plot can be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Png,
    Svg,
}

/// The plot format `file` asks for by its extension, or why it cannot be drawn.
pub fn format_of(file: &Path) -> Result<Format, PlotError> {
    let ext = file.extension().map(|e| e.to_string_lossy().to_lowercase());
    match ext.as_deref() {
        Some("png") => Ok(Format::Png),
        Some("svg") => Ok(Format::Svg),
        other => Err(PlotError {
            file: file.to_path_buf(),
            what: format!(
                "plots are drawn as .png or .svg, not {}",
                other.map_or("a file without an extension".to_string(), |e| format!(
                    ".{e}"
                ))
            ),
        }),
    }
}

fn render(file: &Path, figure: &impl Figure) -> Result<(), PlotError> {
    let fail = |what: String| PlotError {
        file: file.to_path_buf(),
        what,
    };
    let format = format_of(file)?;
    font().map_err(fail)?;
    let (w, h) = figure.size();
    let bytes = match format {
        Format::Png => {
            let mut rgb = vec![0u8; w as usize * h as usize * 3];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
                figure.draw(&root).map_err(fail)?;
                root.present().map_err(|e| fail(e.to_string()))?;
            }
            let image = image::RgbImage::from_raw(w, h, rgb)
                .ok_or_else(|| fail("the image buffer has the wrong size".into()))?;
            let mut png = std::io::Cursor::new(Vec::new());
            image
                .write_to(&mut png, image::ImageFormat::Png)
                .map_err(|e| fail(format!("PNG encoding: {e}")))?;
            png.into_inner()
        }
        Format::Svg => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
                figure.draw(&root).map_err(fail)?;
                root.present().map_err(|e| fail(e.to_string()))?;
            }
            svg.into_bytes()
        }
    };
    output::write_to(file, |out| out.write_all(&bytes)).map_err(|e| fail(e.to_string()))
}

/// Speed, tilt and corner flag along a run's path, kept at most every half millimetre of it
/// (and at every change of class), so a run of any length plots from bounded memory.
#[derive(Clone, Debug, Default)]
pub struct Trace {
    along: Along,
    distance: Vec<f32>,
    speed: Vec<f32>,
    tilt: Vec<f32>,
    corner: Vec<bool>,
    /// The tool's position at each kept point, metres.
    position: Vec<[f64; 3]>,
}

/// Distance between kept points of a [`Trace`], metres.
const TRACE_STEP: f32 = 0.0005;

impl Trace {
    /// Takes the run's next output.
    pub fn push(&mut self, o: &Output) {
        let d = self.along.at(o);
        let corner = o.segment == Some(SegmentClass::Corner);
        let due = self.distance.last().is_none_or(|&l| d - l >= TRACE_STEP);
        if due || self.corner.last() != Some(&corner) {
            self.distance.push(d);
            self.speed.push(o.speed);
            self.tilt.push(tilt(o));
            self.corner.push(corner);
            self.position.push(o.pose.position.map(f64::from).into());
        }
    }

    /// The trace of a whole run.
    pub fn of(outputs: &[Output]) -> Self {
        let mut t = Self::default();
        outputs.iter().for_each(|o| t.push(o));
        t
    }

    /// Corner spans (start, end) of distance along the path.
    fn corner_spans(&self) -> Vec<(f32, f32)> {
        let mut spans = Vec::new();
        let mut start = None;
        for (&c, &d) in self.corner.iter().zip(&self.distance) {
            match (c, start) {
                (true, None) => start = Some(d),
                (false, Some(s)) => {
                    spans.push((s, d));
                    start = None;
                }
                _ => {}
            }
        }
        if let (Some(s), Some(&d)) = (start, self.distance.last()) {
            spans.push((s, d));
        }
        spans
    }
}

/// Speed and tilt against distance, one panel each, corners shaded (from the first run).
fn draw_speed_and_tilt<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    runs: &[(&str, &Trace)],
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let traces = || runs.iter().map(|(_, t)| *t);
    let end = traces()
        .filter_map(|t| t.distance.last().copied())
        .fold(0.01, f32::max);
    let max_speed = traces()
        .flat_map(|t| t.speed.iter().copied())
        .fold(0.01, f32::max)
        * 1.1;
    let max_tilt = traces()
        .flat_map(|t| t.tilt.iter().copied())
        .fold(0.05, f32::max)
        * 1.1;
    let spans = traces().next().map(Trace::corner_spans).unwrap_or_default();
    for (k, (panel, (label, top))) in area
        .split_evenly((2, 1))
        .iter()
        .zip([("speed (m/s)", max_speed), ("tilt (rad)", max_tilt)])
        .enumerate()
    {
        let mut chart = ChartBuilder::on(panel)
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(0f32..end, 0f32..top)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("distance along the path (m); corners shaded")
            .y_desc(label)
            .draw()
            .map_err(e)?;
        chart
            .draw_series(
                spans
                    .iter()
                    .map(|&(a, b)| Rectangle::new([(a, 0.0), (b, top)], SHADE.filled())),
            )
            .map_err(e)?;
        for (i, (name, t)) in runs.iter().enumerate() {
            let ys = if k == 0 { &t.speed } else { &t.tilt };
            let color = RUN_COLORS[i % RUN_COLORS.len()];
            chart
                .draw_series(LineSeries::new(
                    t.distance.iter().copied().zip(ys.iter().copied()),
                    color.stroke_width(2),
                ))
                .map_err(e)?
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
            .map_err(e)?;
    }
    Ok(())
}

/// Line colours of the runs, in order.
const RUN_COLORS: [RGBColor; 3] = [BLACK, STRAIGHT, CORNER];

struct SpeedAndTilt<'a> {
    title: &'a str,
    runs: &'a [(&'a str, &'a Trace)],
}

impl Figure for SpeedAndTilt<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 800)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let root = root.titled(self.title, ("sans-serif", 24)).map_err(e)?;
        draw_speed_and_tilt(&root, self.runs)
    }
}

/// Speed and tilt along the path, corners shaded (from the first run); `runs` are
/// (label, trace).
pub fn speed_and_tilt(file: &Path, title: &str, runs: &[(&str, &Trace)]) -> Result<(), PlotError> {
    render(file, &SpeedAndTilt { title, runs })
}

/// The view of a path along its axis of least extent: the two coordinates drawn, their names,
/// and the centre subtracted (so a path far from the origin plots with its own scale).
struct View {
    axes: [usize; 2],
    centre: [f64; 3],
}

impl View {
    fn of(waypoints: &[Waypoint]) -> Self {
        let mut lo = [f64::MAX; 3];
        let mut hi = [f64::MIN; 3];
        for w in waypoints {
            for k in 0..3 {
                lo[k] = lo[k].min(f64::from(w.position[k]));
                hi[k] = hi[k].max(f64::from(w.position[k]));
            }
        }
        let extent = |k: usize| hi[k] - lo[k];
        let flat = (0..3)
            .min_by(|&a, &b| extent(a).total_cmp(&extent(b)).then(b.cmp(&a)))
            .unwrap_or(2);
        let axes = match flat {
            0 => [1, 2],
            1 => [0, 2],
            _ => [0, 1],
        };
        let centre = [0, 1, 2].map(|k| {
            if waypoints.is_empty() {
                0.0
            } else {
                (lo[k] + hi[k]) / 2.0
            }
        });
        Self { axes, centre }
    }

    fn name(&self, i: usize) -> &'static str {
        ["x", "y", "z"][self.axes[i]]
    }

    fn project(&self, p: [f64; 3]) -> (f32, f32) {
        let [a, b] = self.axes;
        (
            (p[a] - self.centre[a]) as f32,
            (p[b] - self.centre[b]) as f32,
        )
    }
}

/// The path's waypoints (coloured by class) and each run's executed trajectory, seen along
/// the path's axis of least extent, to equal scale.
fn draw_top_view<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    waypoints: &[Waypoint],
    runs: &[(&str, &Trace)],
    skeleton: Option<&Skeleton>,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let view = View::of(waypoints);
    let points = waypoints
        .iter()
        .map(|w| view.project(w.position.map(f64::from).into()))
        .chain(
            runs.iter()
                .flat_map(|(_, t)| t.position.iter().map(|p| view.project(*p))),
        );
    let half = points.fold(0.005f32, |m, (x, y)| m.max(x.abs()).max(y.abs())) * 1.05;
    let centre = |i: usize| view.centre[view.axes[i]];
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(-half..half, -half..half)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(format!("{} − {:.3} (m)", view.name(0), centre(0)))
        .y_desc(format!("{} − {:.3} (m)", view.name(1), centre(1)))
        .draw()
        .map_err(e)?;
    chart
        .draw_series(waypoints.iter().map(|w| {
            let (x, y) = view.project(w.position.map(f64::from).into());
            Circle::new((x, y), 2, class_color(w.segment).filled())
        }))
        .map_err(e)?;
    if let Some(s) = skeleton {
        draw_skeleton(&mut chart, s, &view)?;
    }
    for (i, (name, t)) in runs.iter().enumerate() {
        let color = RUN_COLORS[i % RUN_COLORS.len()];
        chart
            .draw_series(LineSeries::new(
                t.position.iter().map(|p| view.project(*p)),
                color.stroke_width(1),
            ))
            .map_err(e)?
            .label(format!("{name}: tool"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    if runs.is_empty() && skeleton.is_none() {
        return Ok(());
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    Ok(())
}

/// The skeleton's edges (grey) and nodes: edge nodes black squares, crossings magenta
/// triangles, in the top view's projection.
fn draw_skeleton<DB: DrawingBackend>(
    chart: &mut ChartContext<
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf32, plotters::coord::types::RangedCoordf32>,
    >,
    skeleton: &Skeleton,
    view: &View,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let at = |k: usize| view.project(skeleton.point(&skeleton.nodes[k]));
    chart
        .draw_series(skeleton.edges.iter().map(|&[a, b]| {
            PathElement::new(vec![at(a), at(b)], RGBColor(120, 120, 120).stroke_width(2))
        }))
        .map_err(e)?;
    let magenta = RGBColor(200, 0, 200);
    let [edges, crossings] = skeleton.counts();
    let nodes = |kind: NodeKind| {
        (0..skeleton.nodes.len()).filter(move |&k| skeleton.nodes[k].kind() == kind)
    };
    chart
        .draw_series(
            nodes(NodeKind::Edge).map(|k| {
                EmptyElement::at(at(k)) + Rectangle::new([(-6, -6), (6, 6)], BLACK.filled())
            }),
        )
        .map_err(e)?
        .label(format!("skeleton: {edges} edge nodes (degree ≤ 2)"))
        .legend(|(x, y)| Rectangle::new([(x + 5, y - 4), (x + 13, y + 4)], BLACK.filled()));
    chart
        .draw_series(
            nodes(NodeKind::Crossing).map(|k| TriangleMarker::new(at(k), 9, magenta.filled())),
        )
        .map_err(e)?
        .label(format!("{crossings} crossings (degree ≥ 3)"))
        .legend(move |(x, y)| TriangleMarker::new((x + 9, y), 6, magenta.filled()));
    Ok(())
}

struct PathAndRuns<'a> {
    title: &'a str,
    waypoints: &'a [Waypoint],
    runs: &'a [(&'a str, &'a Trace)],
}

impl Figure for PathAndRuns<'_> {
    fn size(&self) -> (u32, u32) {
        (1800, 800)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let root = root.titled(self.title, ("sans-serif", 24)).map_err(e)?;
        let (left, right) = root.split_horizontally(800);
        draw_top_view(&left, self.waypoints, self.runs, None)?;
        draw_speed_and_tilt(&right, self.runs)
    }
}

/// The path with each run's trajectory over it (left), and speed and tilt along the path
/// (right); `runs` are (label, trace).
pub fn path_and_runs(
    file: &Path,
    title: &str,
    waypoints: &[Waypoint],
    runs: &[(&str, &Trace)],
) -> Result<(), PlotError> {
    render(
        file,
        &PathAndRuns {
            title,
            waypoints,
            runs,
        },
    )
}

struct Segments<'a> {
    title: &'a str,
    waypoints: &'a [Waypoint],
    mesh: Option<&'a Mesh>,
    skeleton: Option<&'a Skeleton>,
}

fn class_color(c: SegmentClass) -> RGBColor {
    match c {
        SegmentClass::Straight => STRAIGHT,
        SegmentClass::Corner => CORNER,
    }
}

impl Segments<'_> {
    /// True when the path carries node distances: a strip below plots them.
    fn tagged_near(&self) -> bool {
        self.waypoints.iter().any(|w| w.proximity.is_tagged())
    }
}

impl Figure for Segments<'_> {
    fn size(&self) -> (u32, u32) {
        (1800, if self.tagged_near() { 1150 } else { 850 })
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let root = root.titled(self.title, ("sans-serif", 24)).map_err(e)?;
        let (views, strip) = root.split_vertically(if self.tagged_near() { 800 } else { 850 });
        let (left, right) = views.split_horizontally(850);
        draw_top_view(&left, self.waypoints, &[], self.skeleton)?;
        draw_3d(&right, self.waypoints, self.mesh)?;
        if self.tagged_near() {
            draw_node_distances(&strip, self.waypoints)?;
        }
        Ok(())
    }
}

/// Each waypoint's tagged distance to the nearest edge node (black) and crossing (magenta),
/// mm, against its index; infinite distances (no such node) are left out.
fn draw_node_distances<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    waypoints: &[Waypoint],
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let finite = waypoints
        .iter()
        .flat_map(|w| [w.proximity.edge, w.proximity.crossing])
        .filter(|d| d.is_finite());
    let top = finite.fold(0.01f32, f32::max) * 1000.0 * 1.05;
    let mut chart = ChartBuilder::on(area)
        .caption(
            "distance to the nearest skeleton node, as tagged: edge (black), crossing (magenta)",
            ("sans-serif", 20),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(0..waypoints.len().max(1), 0f32..top)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("waypoint")
        .y_desc("mm")
        .draw()
        .map_err(e)?;
    let magenta = RGBColor(200, 0, 200);
    for (crossing, color) in [(false, BLACK), (true, magenta)] {
        chart
            .draw_series(waypoints.iter().enumerate().filter_map(|(i, w)| {
                let p = w.proximity;
                let d = if crossing { p.crossing } else { p.edge };
                d.is_finite()
                    .then(|| Circle::new((i, d * 1000.0), 1, color.filled()))
            }))
            .map_err(e)?;
    }
    Ok(())
}

/// The waypoints (coloured by class) and the mesh's edges in an oblique 3D view, z up, to
/// equal scale.
fn draw_3d<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    waypoints: &[Waypoint],
    mesh: Option<&Mesh>,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let points: Vec<[f64; 3]> = waypoints
        .iter()
        .map(|w| w.position.map(f64::from).into())
        .collect();
    let vertices = mesh.map_or(&[][..], |m| &m.vertices[..]);
    let (lo, hi) =
        points
            .iter()
            .chain(vertices)
            .fold(([f64::MAX; 3], [f64::MIN; 3]), |(lo, hi), p| {
                (
                    std::array::from_fn(|k| lo[k].min(p[k])),
                    std::array::from_fn(|k| hi[k].max(p[k])),
                )
            });
    let half = (0..3).map(|k| hi[k] - lo[k]).fold(0.01, f64::max) * 0.55;
    let centre: [f64; 3] = std::array::from_fn(|k| (lo[k] + hi[k]) / 2.0);
    let range = |k: usize| centre[k] - half..centre[k] + half;
    // plotters draws its second axis upwards: give it z.
    let at = |p: &[f64; 3]| (p[0], p[2], p[1]);
    let mut chart = ChartBuilder::on(area)
        .caption(
            "3D view: x right, y back, z up (grey: the mesh's edges)",
            ("sans-serif", 20),
        )
        .margin(10)
        .build_cartesian_3d(range(0), range(2), range(1))
        .map_err(e)?;
    chart.with_projection(|mut p| {
        p.yaw = 0.6;
        p.pitch = 0.45;
        p.scale = 0.85;
        p.into_matrix()
    });
    chart.configure_axes().draw().map_err(e)?;
    if let Some(mesh) = mesh {
        let grey = RGBColor(150, 150, 150).mix(0.5);
        chart
            .draw_series(mesh.triangles.iter().flat_map(|t| {
                (0..3).map(move |k| {
                    let [a, b] = [t[k], t[(k + 1) % 3]]
                        .map(|v| at(&mesh.vertices.get(v as usize).copied().unwrap_or(centre)));
                    PathElement::new(vec![a, b], grey)
                })
            }))
            .map_err(e)?;
    }
    chart
        .draw_series(
            points
                .iter()
                .zip(waypoints)
                .map(|(p, w)| Circle::new(at(p), 2, class_color(w.segment).filled())),
        )
        .map_err(e)?;
    Ok(())
}

/// Each waypoint coloured by its segment class: seen along the path's axis of least extent
/// (on a flat part, from above) with the part's skeleton when one is given, and in 3D over
/// the mesh when one is given.
pub fn segments(
    file: &Path,
    title: &str,
    waypoints: &[Waypoint],
    part: Option<(&Mesh, &Skeleton)>,
) -> Result<(), PlotError> {
    render(
        file,
        &Segments {
            title,
            waypoints,
            mesh: part.map(|p| p.0),
            skeleton: part.map(|p| p.1).filter(|s| !s.nodes.is_empty()),
        },
    )
}

struct PredictionScatter<'a> {
    predictions: &'a [Prediction],
}

impl PredictionScatter<'_> {
    /// True when the predictions include a proximity head's: a second row shows them.
    fn proximity(&self) -> bool {
        self.predictions.iter().any(|p| p.rule >= 2)
    }
}

impl Figure for PredictionScatter<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, if self.proximity() { 1200 } else { 600 })
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let root = root
            .titled(
                "predicted vs actual: velocity factor (blue circles), tilt rad (orange triangles)",
                ("sans-serif", 22),
            )
            .map_err(e)?;
        let height = root.dim_in_pixel().1;
        let (classes, near) =
            root.split_vertically(if self.proximity() { height / 2 } else { height });
        let orange = RGBColor(255, 127, 14);
        let panels: [(usize, &str, [usize; 2], std::ops::Range<f32>); 2] = [
            (0, "straight", [0, 1], -0.7..3.1),
            (1, "corner", [0, 1], -0.7..3.1),
        ];
        let mut areas = classes.split_evenly((1, 2));
        let near_panels: [(usize, &str, [usize; 2], std::ops::Range<f32>); 3] = [
            (0, "edge: proximity factor", [2, 2], 0.3..1.7),
            (1, "crossing: proximity factor", [2, 2], 0.3..1.7),
            (2, "either: threshold (m)", [3, 3], 0.0..0.1),
        ];
        let mut all: Vec<_> = panels.to_vec();
        if self.proximity() {
            areas.extend(near.split_evenly((1, 3)));
            all.extend(near_panels);
        }
        for (panel, (class, name, rules, range)) in areas.iter().zip(all) {
            let mut chart = ChartBuilder::on(panel)
                .caption(name, ("sans-serif", 20))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(50)
                .build_cartesian_2d(range.clone(), range.clone())
                .map_err(e)?;
            chart
                .configure_mesh()
                .x_desc("actual")
                .y_desc("predicted")
                .draw()
                .map_err(e)?;
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(range.start, range.start), (range.end, range.end)],
                    8,
                    6,
                    RED.stroke_width(2),
                ))
                .map_err(e)?;
            // The threshold panel takes both node types (class 2 there means either).
            let pick = |rule: usize| {
                self.predictions
                    .iter()
                    .filter(move |p| {
                        p.rule == rule && (p.class == class || class == 2 && rule == 3)
                    })
                    .map(|p| (p.truth, p.predicted))
            };
            chart
                .draw_series(pick(rules[0]).map(|p| Circle::new(p, 3, STRAIGHT.filled())))
                .map_err(e)?;
            if rules[1] != rules[0] {
                chart
                    .draw_series(pick(rules[1]).map(|p| TriangleMarker::new(p, 4, orange.filled())))
                    .map_err(e)?;
            }
        }
        Ok(())
    }
}

/// The paper's Fig. 2: predicted against actual rule values, one panel per target class.
pub fn prediction_scatter(file: &Path, predictions: &[Prediction]) -> Result<(), PlotError> {
    render(file, &PredictionScatter { predictions })
}
