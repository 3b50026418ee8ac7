//! The static picture of a plan, with plotters: a top view (x–y), a side view (x–z) and the
//! robustness panel, as one SVG (each panel in its own `<g id=…>`) or one PNG.

use super::{DRONE_COLORS, Scene, role_color};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::sync::Once;
use thiserror::Error;

/// Why a picture could not be drawn.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum RenderError {
    /// plotters failed to draw.
    #[error("drawing failed: {0}")]
    Draw(String),
    /// The PNG encoder failed.
    #[error("PNG encoding failed: {0}")]
    Png(String),
}

/// Picture size, pixels.
pub const WIDTH: u32 = 1200;
/// Picture height, pixels.
pub const HEIGHT: u32 = 900;
const TITLE: u32 = 44;
const VIEWS: u32 = 500;

static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans-subset.ttf");
static REGISTER: Once = Once::new();

/// plotters draws text with the bundled DejaVu Sans subset, so pictures never depend on the
/// fonts a machine happens to have.
fn fonts() {
    REGISTER.call_once(|| {
        for style in [FontStyle::Normal, FontStyle::Bold] {
            // The bytes are a valid TrueType file (checked by the tests); a failure here would
            // only mean text-less pictures, so it is not worth an error path.
            let _ = plotters::style::register_font("sans-serif", style, FONT);
        }
    });
}

fn err<E: std::fmt::Debug>(e: E) -> RenderError {
    RenderError::Draw(format!("{e:?}"))
}

fn rgb(c: (u8, u8, u8)) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// Which two coordinates a view shows.
#[derive(Clone, Copy)]
enum View {
    Top,
    Side,
}

impl View {
    fn axes(self) -> (usize, usize) {
        match self {
            View::Top => (0, 1),
            View::Side => (0, 2),
        }
    }
    fn title(self) -> &'static str {
        match self {
            View::Top => "top view (x–y)",
            View::Side => "side view (x–z)",
        }
    }
}

fn draw_view<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, scene: &Scene, view: View) -> Result<(), RenderError> {
    let (a, b) = view.axes();
    let w = &scene.world;
    let pad = |lo: f64, hi: f64| 0.04 * (hi - lo).max(1e-3);
    let (xr, yr) = (
        (w.lo[a] - pad(w.lo[a], w.hi[a]))..(w.hi[a] + pad(w.lo[a], w.hi[a])),
        (w.lo[b] - pad(w.lo[b], w.hi[b]))..(w.hi[b] + pad(w.lo[b], w.hi[b])),
    );
    let mut chart = ChartBuilder::on(area)
        .caption(view.title(), ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(32)
        .y_label_area_size(44)
        .build_cartesian_2d(xr, yr)
        .map_err(err)?;
    let names = ["x (m)", "y (m)", "z (m)"];
    chart
        .configure_mesh()
        .x_desc(names[a])
        .y_desc(names[b])
        .light_line_style(RGBColor(235, 235, 235))
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(err)?;
    // The world box.
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(w.lo[a], w.lo[b]), (w.hi[a], w.hi[b])],
            ShapeStyle::from(&RGBColor(90, 90, 90)).stroke_width(2),
        )))
        .map_err(err)?;
    // Regions: the outline of each projection, filled by role.
    for r in &scene.regions {
        let outline = super::geometry::hull(r.vertices.iter().map(|v| (v[a], v[b])).collect());
        if outline.len() < 3 {
            continue;
        }
        let c = rgb(role_color(r.role));
        chart
            .draw_series(std::iter::once(Polygon::new(outline.clone(), c.mix(0.25).filled())))
            .map_err(err)?;
        let mut closed = outline.clone();
        closed.push(outline[0]);
        chart
            .draw_series(std::iter::once(PathElement::new(
                closed,
                ShapeStyle::from(&c).stroke_width(1),
            )))
            .map_err(err)?;
        let (lx, ly) = outline
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(x, y), p| (x.min(p.0), y.max(p.1)));
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((lx, ly))
                    + Text::new(r.name.clone(), (4, 4), ("sans-serif", 12).into_font().color(&c)),
            ))
            .map_err(err)?;
    }
    // Drones: trajectory, waypoints, start.
    for (i, d) in scene.drones.iter().enumerate() {
        let c = rgb(DRONE_COLORS[i % DRONE_COLORS.len()]);
        chart
            .draw_series(LineSeries::new(
                d.path.iter().map(|p| (p[a], p[b])),
                ShapeStyle::from(&c).stroke_width(2),
            ))
            .map_err(err)?;
        chart
            .draw_series(
                d.waypoints
                    .iter()
                    .skip(1)
                    .map(|p| Circle::new((p[a], p[b]), 3, c.filled())),
            )
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(TriangleMarker::new(
                (d.start[a], d.start[b]),
                7,
                c.filled(),
            )))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((d.start[a], d.start[b]))
                    + Text::new(d.name.clone(), (8, -16), ("sans-serif", 11).into_font().color(&c)),
            ))
            .map_err(err)?;
    }
    Ok(())
}

fn draw_robustness<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, scene: &Scene) -> Result<(), RenderError> {
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    for s in &scene.series {
        for p in &s.points {
            lo = lo.min(p[1]);
            hi = hi.max(p[1]);
        }
    }
    let pad = 0.08 * (hi - lo).max(1e-3);
    let mut chart = ChartBuilder::on(area)
        .caption(
            "robustness over time of the critical conjuncts (certified lower bound, m)",
            ("sans-serif", 16),
        )
        .margin(12)
        .x_label_area_size(32)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..scene.horizon.max(1e-3), (lo - pad)..(hi + pad))
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc("ρ (m)")
        .light_line_style(RGBColor(235, 235, 235))
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(err)?;
    chart
        .draw_series(DashedLineSeries::new(
            [(0.0, 0.0), (scene.horizon, 0.0)],
            6,
            4,
            ShapeStyle::from(&BLACK).stroke_width(1),
        ))
        .map_err(err)?;
    for (i, s) in scene.series.iter().enumerate() {
        let c = rgb(DRONE_COLORS[(i + 3) % DRONE_COLORS.len()]);
        chart
            .draw_series(LineSeries::new(
                s.points.iter().map(|p| (p[0], p[1])),
                ShapeStyle::from(&c).stroke_width(2),
            ))
            .map_err(err)?
            .label(s.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], ShapeStyle::from(&c).stroke_width(2)));
    }
    if !scene.series.is_empty() {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font(("sans-serif", 11))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

fn draw_title<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, scene: &Scene) -> Result<(), RenderError> {
    area.draw(&Text::new(
        format!("{} — {}", scene.mission, scene.headline),
        (14, 12),
        ("sans-serif", 20).into_font(),
    ))
    .map_err(err)
}

/// The picture as PNG bytes.
pub fn png(scene: &Scene) -> Result<Vec<u8>, RenderError> {
    fonts();
    let mut buf = vec![255u8; (WIDTH * HEIGHT * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (title, rest) = root.split_vertically(TITLE);
        let (views, panel) = rest.split_vertically(VIEWS);
        let (top, side) = views.split_horizontally(WIDTH / 2);
        draw_title(&title, scene)?;
        draw_view(&top, scene, View::Top)?;
        draw_view(&side, scene, View::Side)?;
        draw_robustness(&panel, scene)?;
        root.present().map_err(err)?;
    }
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, WIDTH, HEIGHT);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().map_err(|e| RenderError::Png(e.to_string()))?;
    w.write_image_data(&buf).map_err(|e| RenderError::Png(e.to_string()))?;
    w.finish().map_err(|e| RenderError::Png(e.to_string()))?;
    Ok(out)
}

/// One panel as a standalone SVG document of `size`.
fn panel_svg(
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), RenderError>,
) -> Result<String, RenderError> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, size).into_drawing_area();
        draw(&root)?;
        root.present().map_err(err)?;
    }
    Ok(s)
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The picture as one SVG document: `<g id="title">`, `<g id="top-view">`,
/// `<g id="side-view">` and `<g id="robustness">`, each holding its panel.
pub fn svg(scene: &Scene) -> Result<String, RenderError> {
    fonts();
    let half = WIDTH / 2;
    let panel_h = HEIGHT - TITLE - VIEWS;
    let top = panel_svg((half, VIEWS), |a| draw_view(a, scene, View::Top))?;
    let side = panel_svg((half, VIEWS), |a| draw_view(a, scene, View::Side))?;
    let rob = panel_svg((WIDTH, panel_h), |a| draw_robustness(a, scene))?;
    let strip = |doc: &str| {
        doc.trim_start_matches("<?xml version=\"1.0\" encoding=\"UTF-8\"?>")
            .trim()
            .to_string()
    };
    let mut out = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{WIDTH}\" height=\"{HEIGHT}\" viewBox=\"0 0 {WIDTH} {HEIGHT}\">\n\
         <rect width=\"{WIDTH}\" height=\"{HEIGHT}\" fill=\"#ffffff\"/>\n"
    );
    out += &format!(
        "<g id=\"title\"><text x=\"14\" y=\"30\" font-family=\"sans-serif\" font-size=\"20\">{}</text></g>\n",
        escape(&format!("{} — {}", scene.mission, scene.headline))
    );
    out += &format!(
        "<g id=\"top-view\" transform=\"translate(0,{TITLE})\">{}</g>\n",
        strip(&top)
    );
    out += &format!(
        "<g id=\"side-view\" transform=\"translate({half},{TITLE})\">{}</g>\n",
        strip(&side)
    );
    out += &format!(
        "<g id=\"robustness\" transform=\"translate(0,{})\">{}</g>\n</svg>\n",
        TITLE + VIEWS,
        strip(&rob)
    );
    Ok(out)
}
