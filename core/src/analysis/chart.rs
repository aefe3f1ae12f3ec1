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

mod draw;
mod ticks;

use self::draw::{color, Content, Frame, LegendEntry, Plan, PlanSeries};
use self::ticks::{linear_axis, log_axis, pad_range, AxisTicks};
use super::err;
use super::stats::{ecdf, weibull_fit, weibull_plot_points, LineFit, PowerLawFit};
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// Straight segments between the points, in the order given.
    Line,
    /// One marker per point (the shape cycles with the series index, or its slot, see
    /// [`Chart::series_in_slot`]).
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
    /// Marker shape index.
    marker: usize,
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
/// Labelled ticks per axis, at most.
const MAX_TICKS: usize = 6;
/// Points of a fitted curve.
const FIT_POINTS: usize = 64;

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

    /// Add a data series; the name is shown in the legend. Its colour and marker shape
    /// follow its index among the chart's series.
    pub fn series(self, name: &str, xs: &[f64], ys: &[f64], style: Style) -> Self {
        let slot = self.series.len();
        self.series_in_slot(name, xs, ys, style, slot)
    }

    /// Add a data series drawn with the colour and marker shape of `slot` (rather than
    /// of its index), so that a category keeps its look on every chart it appears on,
    /// whichever other categories are present.
    pub fn series_in_slot(
        mut self,
        name: &str,
        xs: &[f64],
        ys: &[f64],
        style: Style,
        slot: usize,
    ) -> Self {
        self.series.push(Series {
            name: name.to_string(),
            x: xs.to_vec(),
            y: ys.to_vec(),
            style,
            fit: None,
            color: slot,
            marker: slot,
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
            marker: color,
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
            let marker = c.series.len();
            c.series.push(Series {
                name: name.to_string(),
                x,
                y,
                style: Style::Markers,
                fit: None,
                color: g,
                marker,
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
                marker: marker + 1,
                fit_range: Some(range),
            });
        }
        Ok(c)
    }

    /// Render the SVG text.
    pub fn render_svg(&self) -> Result<String> {
        draw::render_svg(&self.plan()?, self.size).map_err(|e| self.draw_err(e))
    }

    /// Render the PNG bytes (8-bit RGB).
    pub fn render_png(&self) -> Result<Vec<u8>> {
        draw::render_png(&self.plan()?, self.size).map_err(|e| self.draw_err(e))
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
        for s in &self.series {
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
                marker: s.marker,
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
        draw::render_svg(&self.plan()?, self.size).map_err(|e| self.draw_err(e))
    }

    /// Render the PNG bytes (8-bit RGB).
    pub fn render_png(&self) -> Result<Vec<u8>> {
        draw::render_png(&self.plan()?, self.size).map_err(|e| self.draw_err(e))
    }

    /// Write `<path>.svg` and `<path>.png` atomically and return their paths.
    pub fn write(&self, path_without_ext: &Path) -> Result<(PathBuf, PathBuf)> {
        let svg = self.render_svg()?;
        let png = self.render_png()?;
        write_pair(path_without_ext, svg.as_bytes(), &png)
    }

    fn draw_err(&self, e: impl std::fmt::Display) -> Error {
        err(&format!("bar chart `{}`", self.title), e)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A series added in a slot takes that slot's colour and marker, whatever its index;
    /// plain series keep following their index.
    #[test]
    fn a_slot_fixes_colour_and_marker() {
        let (x, y) = ([1.0, 2.0], [3.0, 4.0]);
        let c = Chart::new("t", "x [-]", "y [-]")
            .series_in_slot("third class", &x, &y, Style::Markers, 2)
            .series("plain", &x, &y, Style::Markers);
        let plan = c.plan().expect("plan");
        let Content::Xy(series) = plan.content else {
            panic!("an x-y chart");
        };
        assert_eq!((series[0].marker, series[0].color), (2, color(2)));
        assert_eq!((series[1].marker, series[1].color), (1, color(1)));
    }
}
