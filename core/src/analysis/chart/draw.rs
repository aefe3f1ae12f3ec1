//! Drawing a planned chart with plotters: axes with our own ticks, title, legend column,
//! series and bars; fonts; text measuring and fitting; PNG encoding.

use super::ticks::AxisTicks;
use super::Style;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontStyle;
use std::ops::Range;

/// Font sizes [px] at the default 900 x 600 image.
pub(super) const TITLE_PT: f64 = 24.0;
pub(super) const DESC_PT: f64 = 18.0;
pub(super) const TICK_PT: f64 = 15.0;
pub(super) const LEGEND_PT: f64 = 15.0;

/// A colour-blind-safe palette (Okabe and Ito, 2008), black first.
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];

pub(super) fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// One plot-space axis with our own ticks (plotters' log ticks vanish on short ranges).
#[derive(Clone)]
struct Axis {
    lo: f64,
    hi: f64,
    major: Vec<f64>,
    minor: Vec<f64>,
}

impl plotters::coord::ranged1d::Ranged for Axis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let t = (v - self.lo) / (self.hi - self.lo);
        let p = limit.0 as f64 + t * (limit.1 - limit.0) as f64;
        p.round().clamp(-1e6, 1e6) as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.minor.clone()
        } else {
            self.major.clone()
        }
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

impl From<&AxisTicks> for Axis {
    fn from(t: &AxisTicks) -> Self {
        Axis {
            lo: t.lo,
            hi: t.hi,
            major: t.major.clone(),
            minor: t.minor.clone(),
        }
    }
}

pub(super) struct LegendEntry {
    pub(super) name: String,
    pub(super) color: RGBColor,
    /// The series' style; None for a bar group (a filled box).
    pub(super) style: Option<Style>,
    pub(super) marker: usize,
}

pub(super) struct Frame {
    pub(super) title: String,
    pub(super) x_desc: String,
    pub(super) y_desc: String,
    pub(super) x: AxisTicks,
    pub(super) y: AxisTicks,
    pub(super) legend: Vec<LegendEntry>,
}

pub(super) struct PlanSeries {
    pub(super) name: String,
    pub(super) style: Style,
    pub(super) color: RGBColor,
    pub(super) marker: usize,
    pub(super) pts: Vec<(f64, f64)>,
}

pub(super) enum Content {
    Xy(Vec<PlanSeries>),
    /// Bar heights per group, one per category.
    Bars(Vec<Vec<f64>>),
}

pub(super) struct Plan {
    pub(super) frame: Frame,
    pub(super) content: Content,
}

type DrawResult<DB> =
    std::result::Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn font(size: f64) -> TextStyle<'static> {
    ensure_font();
    TextStyle::from(("sans-serif", size, FontStyle::Normal).into_font()).color(&BLACK)
}

static FONT_BYTES: &[u8] = include_bytes!("../../../assets/DejaVuSans.ttf");
static FONT_OK: std::sync::OnceLock<bool> = std::sync::OnceLock::new();

/// Register the bundled DejaVu Sans as plotters' "sans-serif" (once per process).
fn ensure_font() -> bool {
    *FONT_OK.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT_BYTES).is_ok()
    })
}

fn text_w<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, s: &str, st: &TextStyle) -> u32 {
    root.estimate_text_size(s, st).map(|(w, _)| w).unwrap_or(0)
}

/// The largest font size <= `size` (down to `min`) at which `s` fits in `avail` pixels,
/// and the text itself, shortened with an ellipsis if even `min` is too wide.
fn fit_text<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &str,
    size: f64,
    min: f64,
    avail: u32,
) -> (String, f64) {
    let mut pt = size;
    while pt > min && text_w(root, s, &font(pt)) > avail {
        pt -= 1.0;
    }
    let st = font(pt);
    if text_w(root, s, &st) <= avail {
        return (s.to_string(), pt);
    }
    let chars: Vec<char> = s.chars().collect();
    let mut n = chars.len();
    while n > 1 {
        n -= 1;
        let t: String = chars[..n].iter().collect::<String>() + "…";
        if text_w(root, &t, &st) <= avail {
            return (t, pt);
        }
    }
    ("…".to_string(), pt)
}

/// Break `s` at spaces into at most `max_lines` lines of at most `avail` pixels each at
/// size `pt`; words or a last line that do not fit are shortened with an ellipsis.
fn wrap_text<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &str,
    pt: f64,
    avail: u32,
    max_lines: usize,
) -> Vec<String> {
    let st = font(pt);
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for word in s.split(' ').filter(|w| !w.is_empty()) {
        let cand = if cur.is_empty() {
            word.to_string()
        } else {
            format!("{cur} {word}")
        };
        if text_w(root, &cand, &st) <= avail || cur.is_empty() {
            cur = cand;
        } else {
            lines.push(std::mem::take(&mut cur));
            cur = word.to_string();
        }
    }
    if !cur.is_empty() || lines.is_empty() {
        lines.push(cur);
    }
    if lines.len() > max_lines {
        let rest = lines[max_lines - 1..].join(" ");
        lines.truncate(max_lines - 1);
        lines.push(rest);
    }
    lines
        .iter()
        .map(|l| fit_text(root, l, pt, pt, avail).0)
        .collect()
}

fn draw_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    kind: usize,
    c: (i32, i32),
    color: RGBColor,
    r: i32,
) -> DrawResult<DB> {
    let st = ShapeStyle::from(&color).filled();
    let outline = ShapeStyle::from(&color).stroke_width(2);
    match kind % 4 {
        0 => area.draw(&Circle::new(c, r, st)),
        1 => area.draw(&TriangleMarker::new(c, r + 1, st)),
        2 => area.draw(&Rectangle::new(
            [(c.0 - r + 1, c.1 - r + 1), (c.0 + r - 1, c.1 + r - 1)],
            st,
        )),
        _ => area.draw(&Cross::new(c, r, outline)),
    }
}

pub(super) fn draw_xy<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plan: &Plan,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let f = &plan.frame;
    let (w, h) = root.dim_in_pixel();
    let scale = (w.min(h * 3 / 2) as f64 / 900.0).clamp(0.5, 3.0);
    let pt = |p: f64| (p * scale).max(10.0);
    let marker_r = (5.0 * scale).round().max(3.0) as i32;

    // Legend column on the right.
    let margin = (12.0 * scale) as u32;
    let legend_pt = pt(LEGEND_PT);
    let swatch = (36.0 * scale) as u32;
    let max_legend_w = w * 35 / 100;
    let mut legend_w = 0u32;
    let mut legend_names = Vec::new();
    if !f.legend.is_empty() {
        let widest = f
            .legend
            .iter()
            .map(|e| text_w(root, &e.name, &font(legend_pt)))
            .max()
            .unwrap_or(0);
        legend_w = (widest + swatch + 3 * margin).min(max_legend_w);
        let avail = legend_w.saturating_sub(swatch + 3 * margin).max(10);
        for e in &f.legend {
            legend_names.push(wrap_text(root, &e.name, legend_pt, avail, 3));
        }
    }
    let (plot_root, legend_area) = root.split_horizontally(w - legend_w);

    // Title.
    // Title, centred on the whole image.
    let (title, title_pt) = fit_text(root, &f.title, pt(TITLE_PT), pt(12.0), w - 2 * margin);
    let title_h = root
        .estimate_text_size(&title, &font(title_pt))
        .map(|(_, h)| h)
        .unwrap_or(title_pt as u32);
    root.draw_text(
        &title,
        &font(title_pt).pos(Pos::new(HPos::Center, VPos::Top)),
        ((w / 2) as i32, margin as i32),
    )?;
    let tick_st = font(pt(TICK_PT));
    // Sizes of the tick labels and axis descriptions.
    let y_tick_w =
        f.y.labels
            .iter()
            .map(|l| text_w(root, l, &tick_st))
            .max()
            .unwrap_or(0);
    let tick_h = root
        .estimate_text_size("0123456789", &tick_st)
        .map(|(_, h)| h)
        .unwrap_or(15);
    let desc_pt = pt(DESC_PT);
    let desc_h = root
        .estimate_text_size("Ag", &font(desc_pt))
        .map(|(_, h)| h)
        .unwrap_or(18);
    let tick_len = 5i32;
    let gap = (8.0 * scale) as u32;
    let y_area = desc_h + gap + y_tick_w + 2 * tick_len as u32 + gap / 2;
    let x_area = 2 * tick_len as u32 + tick_h + gap + desc_h + gap / 2;

    // Fit the axis descriptions to the plot size.
    let plot_w = (w - legend_w).saturating_sub(y_area + 2 * margin);
    let plot_h = h.saturating_sub(x_area + 2 * margin + title_h + gap);
    let (x_desc, x_desc_pt) = fit_text(root, &f.x_desc, desc_pt, pt(11.0), plot_w);
    let (y_desc, y_desc_pt) = fit_text(root, &f.y_desc, desc_pt, pt(11.0), plot_h);

    // Category labels: show every k-th when they would overlap.
    let mut x_labels = f.x.labels.clone();
    let mut x_major = f.x.major.clone();
    if matches!(plan.content, Content::Bars(_)) && !x_major.is_empty() {
        let slot = plot_w as f64 / x_major.len() as f64;
        let widest = x_labels
            .iter()
            .map(|l| text_w(root, l, &tick_st))
            .max()
            .unwrap_or(0) as f64
            + 10.0;
        let every = (widest / slot.max(1.0)).ceil().max(1.0) as usize;
        if every > 1 {
            let keep: Vec<usize> = (0..x_major.len()).step_by(every).collect();
            x_labels = keep.iter().map(|i| x_labels[*i].clone()).collect();
            x_major = keep.iter().map(|i| x_major[*i]).collect();
        }
        // A single category label still wider than the plot: shorten it.
        x_labels = x_labels
            .iter()
            .map(|l| fit_text(root, l, pt(TICK_PT), pt(TICK_PT), plot_w.max(20)).0)
            .collect();
    }

    let x_axis = Axis {
        major: x_major.clone(),
        ..Axis::from(&f.x)
    };
    let y_axis = Axis::from(&f.y);
    let mut chart = ChartBuilder::on(&plot_root)
        .margin(margin)
        .margin_top(margin + title_h + gap)
        .x_label_area_size(x_area)
        .y_label_area_size(y_area)
        .build_cartesian_2d(x_axis, y_axis)?;

    // plotters hands the tick values back: find each one's label (tolerance relative to
    // the axis span, so tiny and huge ranges work alike).
    let x_tol = 1e-9 * (f.x.hi - f.x.lo);
    let y_tol = 1e-9 * (f.y.hi - f.y.lo);
    let x_fmt = |v: &f64| {
        x_major
            .iter()
            .position(|m| (m - v).abs() <= x_tol)
            .map(|i| x_labels[i].clone())
            .unwrap_or_default()
    };
    let y_fmt = |v: &f64| {
        f.y.major
            .iter()
            .position(|m| (m - v).abs() <= y_tol)
            .map(|i| f.y.labels[i].clone())
            .unwrap_or_default()
    };
    let desc_style = font(x_desc_pt.min(y_desc_pt));
    let mut mesh = chart.configure_mesh();
    mesh.x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style(tick_st.clone())
        .axis_desc_style(desc_style)
        .x_desc(x_desc)
        .y_desc(y_desc)
        .set_all_tick_mark_size(tick_len)
        .bold_line_style(RGBColor(0, 0, 0).mix(0.15))
        .light_line_style(RGBColor(0, 0, 0).mix(0.05));
    if matches!(plan.content, Content::Bars(_)) {
        mesh.disable_x_mesh();
    }
    mesh.draw()?;

    match &plan.content {
        Content::Xy(series) => {
            for s in series {
                let line = ShapeStyle::from(&s.color).stroke_width(2);
                match s.style {
                    Style::Line | Style::LineMarkers => {
                        chart.draw_series(LineSeries::new(s.pts.iter().copied(), line))?;
                    }
                    Style::Step => {
                        let mut st = Vec::with_capacity(2 * s.pts.len());
                        for (i, p) in s.pts.iter().enumerate() {
                            if i > 0 {
                                st.push((p.0, s.pts[i - 1].1));
                            }
                            st.push(*p);
                        }
                        chart.draw_series(LineSeries::new(st, line))?;
                    }
                    Style::Dashed => {
                        chart.draw_series(DashedLineSeries::new(
                            s.pts.iter().copied(),
                            10,
                            6,
                            line,
                        ))?;
                    }
                    Style::Markers => {}
                }
                if matches!(s.style, Style::Markers | Style::LineMarkers) {
                    let r = marker_r;
                    let fill = ShapeStyle::from(&s.color).filled();
                    let pts = s.pts.iter().copied();
                    match s.marker % 4 {
                        0 => chart.draw_series(
                            pts.map(|p| EmptyElement::at(p) + Circle::new((0, 0), r, fill)),
                        )?,
                        1 => chart.draw_series(pts.map(|p| {
                            EmptyElement::at(p) + TriangleMarker::new((0, 0), r + 1, fill)
                        }))?,
                        2 => chart.draw_series(pts.map(|p| {
                            EmptyElement::at(p)
                                + Rectangle::new([(1 - r, 1 - r), (r - 1, r - 1)], fill)
                        }))?,
                        _ => chart.draw_series(pts.map(|p| {
                            EmptyElement::at(p) + Cross::new((0, 0), r, s.color.stroke_width(2))
                        }))?,
                    };
                }
            }
        }
        Content::Bars(groups) => {
            let ng = groups.len() as f64;
            let width = 0.8 / ng;
            for (g, vals) in groups.iter().enumerate() {
                let c = color(g);
                chart.draw_series(vals.iter().enumerate().map(|(i, v)| {
                    let x0 = i as f64 - 0.4 + g as f64 * width;
                    Rectangle::new([(x0, 0.0), (x0 + width * 0.92, *v)], c.filled())
                }))?;
            }
        }
    }

    // Legend.
    if !f.legend.is_empty() {
        let line_h = (legend_pt * 1.25) as i32;
        let row_pad = (legend_pt * 0.6) as i32;
        let top = (margin + title_h + gap) as i32;
        let (_, lh) = legend_area.dim_in_pixel();
        let bottom = lh as i32 - margin as i32 - line_h;
        let n = f.legend.len();
        // Entries that fit, keeping one line for "... k more" when some do not.
        let mut ys = Vec::with_capacity(n);
        let mut y = top;
        for lines in &legend_names {
            ys.push(y);
            y += lines.len() as i32 * line_h + row_pad;
        }
        let mut shown = ys
            .iter()
            .zip(&legend_names)
            .take_while(|(y, l)| **y + l.len() as i32 * line_h <= bottom + line_h)
            .count();
        if shown < n {
            shown = ys
                .iter()
                .zip(&legend_names)
                .take_while(|(y, l)| **y + l.len() as i32 * line_h <= bottom)
                .count();
        }
        let st = font(legend_pt);
        let x0 = margin as i32;
        for (k, e) in f.legend.iter().take(shown).enumerate() {
            let y = ys[k] + line_h / 2;
            let line = ShapeStyle::from(&e.color).stroke_width(2);
            let (a, b) = (x0, x0 + swatch as i32 - 6);
            match e.style {
                Some(Style::Markers) => {}
                Some(Style::Dashed) => {
                    legend_area.draw(&PathElement::new(vec![(a, y), (a + 10, y)], line))?;
                    legend_area.draw(&PathElement::new(vec![(a + 16, y), (b, y)], line))?;
                }
                None => {
                    legend_area
                        .draw(&Rectangle::new([(a, y - 6), (b, y + 6)], e.color.filled()))?;
                }
                Some(_) => legend_area.draw(&PathElement::new(vec![(a, y), (b, y)], line))?,
            }
            if matches!(e.style, Some(Style::Markers | Style::LineMarkers)) {
                draw_marker(&legend_area, e.marker, ((a + b) / 2, y), e.color, marker_r)?;
            }
            for (j, l) in legend_names[k].iter().enumerate() {
                legend_area.draw_text(
                    l,
                    &st.pos(Pos::new(HPos::Left, VPos::Center)),
                    (
                        x0 + swatch as i32 + margin as i32 / 2,
                        y + j as i32 * line_h,
                    ),
                )?;
            }
        }
        if shown < n {
            let y = ys[shown] + line_h / 2;
            legend_area.draw_text(
                &format!("… {} more", n - shown),
                &st.pos(Pos::new(HPos::Left, VPos::Center)),
                (x0, y),
            )?;
        }
    }
    Ok(())
}

/// Render a plan to SVG text.
pub(super) fn render_svg(plan: &Plan, size: (u32, u32)) -> Result<String, String> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, size).into_drawing_area();
        draw_xy(&root, plan).map_err(|e| format!("drawing failed: {e}"))?;
        root.present().map_err(|e| format!("drawing failed: {e}"))?;
    }
    Ok(s)
}

/// Render a plan to PNG bytes (8-bit RGB).
pub(super) fn render_png(plan: &Plan, size: (u32, u32)) -> Result<Vec<u8>, String> {
    let (w, h) = size;
    let mut buf = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        draw_xy(&root, plan).map_err(|e| format!("drawing failed: {e}"))?;
        root.present().map_err(|e| format!("drawing failed: {e}"))?;
    }
    encode_png(&buf, size)
}

fn encode_png(rgb: &[u8], (w, h): (u32, u32)) -> std::result::Result<Vec<u8>, String> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc
            .write_header()
            .map_err(|e| format!("PNG encoding: {e}"))?;
        wr.write_image_data(rgb)
            .map_err(|e| format!("PNG encoding: {e}"))?;
        wr.finish().map_err(|e| format!("PNG encoding: {e}"))?;
    }
    Ok(out)
}
