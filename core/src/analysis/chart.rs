//! A small chart library over plotters for study reports: line, scatter (with fitted
//! lines), log-log, cumulative and Weibull probability plots, and category (bar) charts,
//! each written as an SVG and a PNG.
//!
//! ```no_run
//! use fdem_core::analysis::chart::{Chart, Style};
//! let d = [0.5e-3, 0.75e-3, 1.0e-3];
//! let s = [42e6, 35e6, 30e6];
//! Chart::new("Breakage stress against size", "d [m]", "sigma_f [Pa]")
//!     .log_x()
//!     .log_y()
//!     .series("platens", &d, &s, Style::Markers)
//!     .write(std::path::Path::new("runs/study/sigma_f_vs_d"))?;
//! # Ok::<(), fdem_core::Error>(())
//! ```
//!
//! Layout rules, so that no text overlaps: the title shrinks (then is shortened) to fit
//! the width; tick labels are limited to about 6 per axis and chosen here, not by plotters;
//! the label areas are sized from the measured tick-label and axis-title text; the legend
//! (drawn when there are two or more series) sits in its own column right of the plot, so
//! it never covers data. Text is drawn with the bundled DejaVu Sans (`core/assets`),
//! so a PNG is the same on every machine; the SVG names the font family `sans-serif`.
//!
//! Errors, never panics: no series, empty or mismatched series, non-finite values,
//! non-positive values on a log axis, an invalid explicit range or image size.

mod ticks;

use self::ticks::{linear_axis, log_axis, pad_range, AxisTicks};
use super::err;
use super::stats::{ecdf, weibull_fit, weibull_plot_points, LineFit, PowerLawFit};
use crate::error::{Error, Result};
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// Straight segments between the points, in the order given.
    Line,
    /// One marker per point (the shape cycles with the series index).
    Markers,
    /// Segments and markers.
    LineMarkers,
    /// A staircase: horizontal to each next x, then vertical (for empirical CDFs).
    Step,
    /// Dashed segments (used for fitted lines).
    Dashed,
}

/// A fitted curve drawn over the x-range of the data.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Fit {
    Line(LineFit),
    /// y = slope ln x + intercept (a Weibull-plot line).
    LineLnX(LineFit),
    PowerLaw(PowerLawFit),
}

#[derive(Debug, Clone)]
struct Series {
    name: String,
    x: Vec<f64>,
    y: Vec<f64>,
    style: Style,
    fit: Option<Fit>,
    /// Palette index (a fit of a group shares the group's colour).
    color: usize,
    /// The x range (value space) a fit is drawn over; the data's when None.
    fit_range: Option<(f64, f64)>,
}

/// An x-y chart: build it with the chained methods, then [`Chart::write`] it.
#[derive(Debug, Clone)]
pub struct Chart {
    title: String,
    x_label: String,
    y_label: String,
    log_x: bool,
    log_y: bool,
    x_range: Option<(f64, f64)>,
    y_range: Option<(f64, f64)>,
    size: (u32, u32),
    series: Vec<Series>,
}

/// Smallest and largest image sizes accepted [px].
const MIN_SIZE: (u32, u32) = (320, 240);
const MAX_SIZE: u32 = 8000;
/// Font sizes [px] at the default 900 x 600 image.
const TITLE_PT: f64 = 24.0;
const DESC_PT: f64 = 18.0;
const TICK_PT: f64 = 15.0;
const LEGEND_PT: f64 = 15.0;
/// Labelled ticks per axis, at most.
const MAX_TICKS: usize = 6;
/// Points of a fitted curve.
const FIT_POINTS: usize = 64;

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

fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

impl Chart {
    /// A chart with a title and axis labels; the labels should carry units,
    /// e.g. `"sigma_f [Pa]"`. Default size 900 x 600 px, linear axes.
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Chart {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            log_x: false,
            log_y: false,
            x_range: None,
            y_range: None,
            size: (900, 600),
            series: Vec::new(),
        }
    }

    /// Logarithmic x axis (every x must then be > 0).
    pub fn log_x(mut self) -> Self {
        self.log_x = true;
        self
    }

    /// Logarithmic y axis (every y must then be > 0).
    pub fn log_y(mut self) -> Self {
        self.log_y = true;
        self
    }

    /// Image size in px of the PNG (and the SVG's view box).
    pub fn size(mut self, width: u32, height: u32) -> Self {
        self.size = (width, height);
        self
    }

    /// Fix the x range (in data units) instead of fitting it to the data.
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }

    /// Fix the y range (in data units) instead of fitting it to the data.
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }

    /// Add a data series; the name is shown in the legend.
    pub fn series(mut self, name: &str, xs: &[f64], ys: &[f64], style: Style) -> Self {
        let color = self.series.len();
        self.series.push(Series {
            name: name.to_string(),
            x: xs.to_vec(),
            y: ys.to_vec(),
            style,
            fit: None,
            color,
            fit_range: None,
        });
        self
    }

    /// Add a fitted straight line y = slope x + intercept, drawn dashed over the x range
    /// of the data series.
    pub fn line_fit(mut self, name: &str, fit: &LineFit) -> Self {
        self.push_fit(name, Fit::Line(*fit));
        self
    }

    /// Add a fitted power law y = a x^b, drawn dashed over the x range of the data series
    /// (a straight line on log-log axes).
    pub fn power_law_fit(mut self, name: &str, fit: &PowerLawFit) -> Self {
        self.push_fit(name, Fit::PowerLaw(*fit));
        self
    }

    fn push_fit(&mut self, name: &str, fit: Fit) {
        let color = self.series.len();
        self.series.push(Series {
            name: name.to_string(),
            x: Vec::new(),
            y: Vec::new(),
            style: Style::Dashed,
            fit: Some(fit),
            color,
            fit_range: None,
        });
    }

    /// Empirical cumulative distributions of several groups of values, as staircases,
    /// y = fraction of values <= x in [0, 1].
    ///
    /// Errors: no group, an empty group, a non-finite value.
    pub fn cumulative(title: &str, x_label: &str, groups: &[(&str, &[f64])]) -> Result<Self> {
        if groups.is_empty() {
            return Err(err(&format!("chart `{title}`"), "no group of values"));
        }
        let mut c = Chart::new(title, x_label, "cumulative probability P [-]").y_range(-0.02, 1.02);
        for (name, values) in groups {
            let e = ecdf(values).map_err(|e| err(&format!("chart `{title}`, `{name}`"), e))?;
            // Start the staircase at P = 0 on the smallest value.
            let mut x = vec![e.x[0]];
            x.extend_from_slice(&e.x);
            let mut p = vec![0.0];
            p.extend_from_slice(&e.p);
            c = c.series(name, &x, &p, Style::Step);
        }
        Ok(c)
    }

    /// Weibull probability plots of several groups: ln(-ln(1-P_i)) against x_i on a log x
    /// axis, P_i the median ranks, with each group's rank-regression line dashed and its
    /// modulus m, scale x0 and R^2 in the legend.
    ///
    /// Errors: no group, a group with fewer than 2 values, a value that is not > 0.
    pub fn weibull(title: &str, x_label: &str, groups: &[(&str, &[f64])]) -> Result<Self> {
        if groups.is_empty() {
            return Err(err(&format!("chart `{title}`"), "no group of values"));
        }
        let mut c = Chart::new(title, x_label, "ln(-ln(1 - P)) [-]").log_x();
        for (g, (name, values)) in groups.iter().enumerate() {
            let what = format!("chart `{title}`, `{name}`");
            let fit = weibull_fit(values).map_err(|e| err(&what, e))?;
            let (x, p) = weibull_plot_points(values).map_err(|e| err(&what, e))?;
            let y: Vec<f64> = p.iter().map(|p| (-(-p).ln_1p()).ln()).collect();
            let range = (x[0], x[x.len() - 1]);
            c.series.push(Series {
                name: name.to_string(),
                x,
                y,
                style: Style::Markers,
                fit: None,
                color: g,
                fit_range: None,
            });
            // The fitted line in Weibull-plot coordinates: Y = m ln x - m ln x0.
            let line = LineFit {
                slope: fit.modulus,
                intercept: -fit.modulus * fit.scale.ln(),
                r_squared: fit.r_squared,
                n: fit.n,
            };
            c.series.push(Series {
                name: format!(
                    // Non-breaking spaces keep "m = 3.0" together when the legend wraps.
                    "{name} fit: m\u{a0}=\u{a0}{:.3}, x0\u{a0}=\u{a0}{}, R²\u{a0}=\u{a0}{:.3}",
                    fit.modulus,
                    ticks::format_number(fit.scale, fit.scale * 1e-3),
                    fit.r_squared
                ),
                x: Vec::new(),
                y: Vec::new(),
                style: Style::Dashed,
                fit: Some(Fit::LineLnX(line)),
                color: g,
                fit_range: Some(range),
            });
        }
        Ok(c)
    }

    /// Render the SVG text.
    pub fn render_svg(&self) -> Result<String> {
        let plan = self.plan()?;
        let mut s = String::new();
        {
            let root = SVGBackend::with_string(&mut s, self.size).into_drawing_area();
            draw_xy(&root, &plan).map_err(|e| self.draw_err(e))?;
            root.present().map_err(|e| self.draw_err(e))?;
        }
        Ok(s)
    }

    /// Render the PNG bytes (8-bit RGB).
    pub fn render_png(&self) -> Result<Vec<u8>> {
        let plan = self.plan()?;
        let (w, h) = self.size;
        let mut buf = vec![0u8; w as usize * h as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut buf, self.size).into_drawing_area();
            draw_xy(&root, &plan).map_err(|e| self.draw_err(e))?;
            root.present().map_err(|e| self.draw_err(e))?;
        }
        encode_png(&buf, self.size).map_err(|e| err(&format!("chart `{}`", self.title), e))
    }

    /// Write `<path>.svg` and `<path>.png` (each atomically, after rendering both in
    /// memory) and return their paths.
    pub fn write(&self, path_without_ext: &Path) -> Result<(PathBuf, PathBuf)> {
        let svg = self.render_svg()?;
        let png = self.render_png()?;
        write_pair(path_without_ext, svg.as_bytes(), &png)
    }

    fn draw_err(&self, e: impl std::fmt::Display) -> Error {
        err(
            &format!("chart `{}`", self.title),
            format!("drawing failed: {e}"),
        )
    }

    /// Validate, transform to plot space, choose ranges and ticks.
    fn plan(&self) -> Result<Plan> {
        let what = format!("chart `{}`", self.title);
        check_size(&what, self.size)?;
        if self.series.iter().all(|s| s.fit.is_some()) {
            return Err(err(&what, "no data series"));
        }
        for s in self.series.iter().filter(|s| s.fit.is_none()) {
            let w = format!("{what}, series `{}`", s.name);
            if s.x.len() != s.y.len() {
                return Err(err(
                    &w,
                    format!("{} x values but {} y values", s.x.len(), s.y.len()),
                ));
            }
            if s.x.is_empty() {
                return Err(err(&w, "no points"));
            }
            check_axis_values(&w, "x", &s.x, self.log_x)?;
            check_axis_values(&w, "y", &s.y, self.log_y)?;
        }
        let fx = |v: f64| if self.log_x { v.log10() } else { v };
        let fy = |v: f64| if self.log_y { v.log10() } else { v };
        // Data extent in value space.
        let data = self.series.iter().filter(|s| s.fit.is_none());
        let (mut x0, mut x1) = (f64::INFINITY, f64::NEG_INFINITY);
        for s in data {
            for v in &s.x {
                x0 = x0.min(*v);
                x1 = x1.max(*v);
            }
        }
        if let Some((a, b)) = self.x_range {
            check_range(&what, "x", a, b, self.log_x)?;
            (x0, x1) = (a, b);
        }
        // Evaluate fits over the x extent.
        let mut series = Vec::with_capacity(self.series.len());
        for (i, s) in self.series.iter().enumerate() {
            let (x, y) = match s.fit {
                None => (s.x.clone(), s.y.clone()),
                Some(f) => {
                    let (a, b) = s.fit_range.unwrap_or((x0, x1));
                    fit_points(f, a, b, self.log_x, self.log_y)
                }
            };
            let pts: Vec<(f64, f64)> = x.iter().zip(&y).map(|(a, b)| (fx(*a), fy(*b))).collect();
            series.push(PlanSeries {
                name: s.name.clone(),
                style: s.style,
                color: color(s.color),
                marker: i,
                pts,
            });
        }
        let (mut px0, mut px1, mut py0, mut py1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for s in &series {
            for (x, y) in &s.pts {
                px0 = px0.min(*x);
                px1 = px1.max(*x);
                py0 = py0.min(*y);
                py1 = py1.max(*y);
            }
        }
        let xt = match self.x_range {
            Some((a, b)) => make_axis(fx(a), fx(b), self.log_x),
            None => pad_range(px0, px1, 0.05, 1.0).and_then(|(a, b)| make_axis(a, b, self.log_x)),
        }
        .ok_or_else(|| err(&what, format!("the x range {px0}..{px1} cannot be drawn")))?;
        let yt = match self.y_range {
            Some((a, b)) => {
                check_range(&what, "y", a, b, self.log_y)?;
                make_axis(fy(a), fy(b), self.log_y)
            }
            None => pad_range(py0, py1, 0.05, 1.0).and_then(|(a, b)| make_axis(a, b, self.log_y)),
        }
        .ok_or_else(|| err(&what, format!("the y range {py0}..{py1} cannot be drawn")))?;
        let legend = if series.len() > 1 {
            series
                .iter()
                .map(|s| LegendEntry {
                    name: s.name.clone(),
                    color: s.color,
                    style: Some(s.style),
                    marker: s.marker,
                })
                .collect()
        } else {
            Vec::new()
        };
        Ok(Plan {
            frame: Frame {
                title: self.title.clone(),
                x_desc: self.x_label.clone(),
                y_desc: self.y_label.clone(),
                x: xt,
                y: yt,
                legend,
            },
            content: Content::Xy(series),
        })
    }
}

/// A bar chart over named categories, with one bar per group in each category.
#[derive(Debug, Clone)]
pub struct BarChart {
    title: String,
    x_label: String,
    y_label: String,
    categories: Vec<String>,
    groups: Vec<(String, Vec<f64>)>,
    size: (u32, u32),
}

impl BarChart {
    /// A bar chart over `categories` (e.g. loading directions or pattern classes).
    /// `y_label` should carry the unit.
    pub fn new(title: &str, x_label: &str, y_label: &str, categories: &[&str]) -> Self {
        BarChart {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            categories: categories.iter().map(|c| c.to_string()).collect(),
            groups: Vec::new(),
            size: (900, 600),
        }
    }

    /// Add a group of bars, one value per category; the name is shown in the legend
    /// when there are two or more groups.
    pub fn group(mut self, name: &str, values: &[f64]) -> Self {
        self.groups.push((name.to_string(), values.to_vec()));
        self
    }

    /// Image size in px.
    pub fn size(mut self, width: u32, height: u32) -> Self {
        self.size = (width, height);
        self
    }

    fn plan(&self) -> Result<Plan> {
        let what = format!("bar chart `{}`", self.title);
        check_size(&what, self.size)?;
        if self.categories.is_empty() {
            return Err(err(&what, "no categories"));
        }
        if self.groups.is_empty() {
            return Err(err(&what, "no group of values"));
        }
        let (mut lo, mut hi) = (0.0f64, 0.0f64);
        for (name, v) in &self.groups {
            let w = format!("{what}, group `{name}`");
            if v.len() != self.categories.len() {
                return Err(err(
                    &w,
                    format!(
                        "{} values for {} categories",
                        v.len(),
                        self.categories.len()
                    ),
                ));
            }
            check_axis_values(&w, "value", v, false)?;
            for x in v {
                lo = lo.min(*x);
                hi = hi.max(*x);
            }
        }
        let (a, b) = pad_range(lo, hi, 0.05, 1.0)
            .ok_or_else(|| err(&what, format!("the value range {lo}..{hi} cannot be drawn")))?;
        // Bars start at 0: do not pad below 0 when all values are >= 0 (and vice versa).
        let (a, b) = (
            if lo >= 0.0 { 0.0 } else { a },
            if hi <= 0.0 { 0.0 } else { b },
        );
        let (a, b) = if a == b { (a, a + 1.0) } else { (a, b) };
        let n = self.categories.len();
        let x = AxisTicks {
            lo: -0.5,
            hi: n as f64 - 0.5,
            major: (0..n).map(|i| i as f64).collect(),
            minor: Vec::new(),
            labels: self.categories.clone(),
        };
        let legend = if self.groups.len() > 1 {
            self.groups
                .iter()
                .enumerate()
                .map(|(i, (name, _))| LegendEntry {
                    name: name.clone(),
                    color: color(i),
                    style: None,
                    marker: 0,
                })
                .collect()
        } else {
            Vec::new()
        };
        Ok(Plan {
            frame: Frame {
                title: self.title.clone(),
                x_desc: self.x_label.clone(),
                y_desc: self.y_label.clone(),
                x,
                y: linear_axis(a, b, MAX_TICKS),
                legend,
            },
            content: Content::Bars(self.groups.iter().map(|g| g.1.clone()).collect()),
        })
    }

    /// Render the SVG text.
    pub fn render_svg(&self) -> Result<String> {
        let plan = self.plan()?;
        let mut s = String::new();
        {
            let root = SVGBackend::with_string(&mut s, self.size).into_drawing_area();
            draw_xy(&root, &plan).map_err(|e| self.draw_err(e))?;
            root.present().map_err(|e| self.draw_err(e))?;
        }
        Ok(s)
    }

    /// Render the PNG bytes (8-bit RGB).
    pub fn render_png(&self) -> Result<Vec<u8>> {
        let plan = self.plan()?;
        let (w, h) = self.size;
        let mut buf = vec![0u8; w as usize * h as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut buf, self.size).into_drawing_area();
            draw_xy(&root, &plan).map_err(|e| self.draw_err(e))?;
            root.present().map_err(|e| self.draw_err(e))?;
        }
        encode_png(&buf, self.size).map_err(|e| err(&format!("bar chart `{}`", self.title), e))
    }

    /// Write `<path>.svg` and `<path>.png` atomically and return their paths.
    pub fn write(&self, path_without_ext: &Path) -> Result<(PathBuf, PathBuf)> {
        let svg = self.render_svg()?;
        let png = self.render_png()?;
        write_pair(path_without_ext, svg.as_bytes(), &png)
    }

    fn draw_err(&self, e: impl std::fmt::Display) -> Error {
        err(
            &format!("bar chart `{}`", self.title),
            format!("drawing failed: {e}"),
        )
    }
}

fn write_pair(base: &Path, svg: &[u8], png: &[u8]) -> Result<(PathBuf, PathBuf)> {
    let with = |ext: &str| {
        let mut s = base.as_os_str().to_os_string();
        s.push(ext);
        PathBuf::from(s)
    };
    let (ps, pp) = (with(".svg"), with(".png"));
    crate::io::atomic_write(&ps, svg)?;
    crate::io::atomic_write(&pp, png)?;
    Ok((ps, pp))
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

fn check_size(what: &str, (w, h): (u32, u32)) -> Result<()> {
    if w < MIN_SIZE.0 || h < MIN_SIZE.1 || w > MAX_SIZE || h > MAX_SIZE {
        return Err(err(
            what,
            format!(
                "image size {w} x {h} px: must be from {} x {} to {MAX_SIZE} x {MAX_SIZE}",
                MIN_SIZE.0, MIN_SIZE.1
            ),
        ));
    }
    Ok(())
}

fn check_axis_values(what: &str, axis: &str, v: &[f64], log: bool) -> Result<()> {
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(err(
            what,
            format!("{axis}[{i}] = {} is not a finite number", v[i]),
        ));
    }
    if log {
        if let Some(i) = v.iter().position(|x| *x <= 0.0) {
            return Err(err(
                what,
                format!(
                    "{axis}[{i}] = {} cannot be shown on a log axis (must be > 0)",
                    v[i]
                ),
            ));
        }
    }
    Ok(())
}

fn check_range(what: &str, axis: &str, a: f64, b: f64, log: bool) -> Result<()> {
    if !(a.is_finite() && b.is_finite() && a < b) || (log && a <= 0.0) {
        return Err(err(
            what,
            format!(
                "{axis} range {a}..{b}: must be finite with lo < hi{}",
                if log { " and lo > 0 (log axis)" } else { "" }
            ),
        ));
    }
    Ok(())
}

/// Ticks for a plot-space range, or None if it cannot be drawn.
fn make_axis(lo: f64, hi: f64, log: bool) -> Option<AxisTicks> {
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return None;
    }
    if log && (hi - lo) > 600.0 {
        return None;
    }
    Some(if log {
        log_axis(lo, hi, MAX_TICKS)
    } else {
        linear_axis(lo, hi, MAX_TICKS)
    })
}

/// Points (value space) of a fitted curve over x in [x0, x1]; points the axes cannot show
/// (y <= 0 on a log y axis, non-finite) are dropped.
fn fit_points(f: Fit, x0: f64, x1: f64, log_x: bool, log_y: bool) -> (Vec<f64>, Vec<f64>) {
    let mut xs = Vec::with_capacity(FIT_POINTS);
    let mut ys = Vec::with_capacity(FIT_POINTS);
    if !(x0.is_finite() && x1.is_finite()) {
        return (xs, ys);
    }
    for i in 0..FIT_POINTS {
        let t = i as f64 / (FIT_POINTS - 1) as f64;
        let x = if log_x && x0 > 0.0 {
            (x0.ln() + t * (x1.ln() - x0.ln())).exp()
        } else {
            x0 + t * (x1 - x0)
        };
        let y = match f {
            Fit::LineLnX(l) => {
                if x > 0.0 {
                    l.eval(x.ln())
                } else {
                    f64::NAN
                }
            }
            Fit::Line(l) => l.eval(x),
            Fit::PowerLaw(p) => {
                if x > 0.0 {
                    p.eval(x)
                } else {
                    f64::NAN
                }
            }
        };
        if y.is_finite() && (!log_y || y > 0.0) {
            xs.push(x);
            ys.push(y);
        }
    }
    (xs, ys)
}

// ---------------------------------------------------------------------------------------
// Drawing.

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

struct LegendEntry {
    name: String,
    color: RGBColor,
    /// The series' style; None for a bar group (a filled box).
    style: Option<Style>,
    marker: usize,
}

struct Frame {
    title: String,
    x_desc: String,
    y_desc: String,
    x: AxisTicks,
    y: AxisTicks,
    legend: Vec<LegendEntry>,
}

struct PlanSeries {
    name: String,
    style: Style,
    color: RGBColor,
    marker: usize,
    pts: Vec<(f64, f64)>,
}

enum Content {
    Xy(Vec<PlanSeries>),
    /// Bar heights per group, one per category.
    Bars(Vec<Vec<f64>>),
}

struct Plan {
    frame: Frame,
    content: Content,
}

type DrawResult<DB> =
    std::result::Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn font(size: f64) -> TextStyle<'static> {
    ensure_font();
    TextStyle::from(("sans-serif", size, FontStyle::Normal).into_font()).color(&BLACK)
}

static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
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

fn draw_xy<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, plan: &Plan) -> DrawResult<DB> {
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
        &font(title_pt).pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Center,
            plotters::style::text_anchor::VPos::Top,
        )),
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
                    &st.pos(plotters::style::text_anchor::Pos::new(
                        plotters::style::text_anchor::HPos::Left,
                        plotters::style::text_anchor::VPos::Center,
                    )),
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
                &st.pos(plotters::style::text_anchor::Pos::new(
                    plotters::style::text_anchor::HPos::Left,
                    plotters::style::text_anchor::VPos::Center,
                )),
                (x0, y),
            )?;
        }
    }
    Ok(())
}
