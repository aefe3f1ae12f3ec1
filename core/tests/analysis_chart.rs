//! Charts: files are produced, parse, carry the title and the requested size; bad data is
//! an error, never a panic. The charts are left in CARGO_TARGET_TMPDIR/charts for a look.

use fdem_core::analysis::chart::{BarChart, Chart, Style};
use fdem_core::analysis::stats::{median_ranks, power_law_fit, weibull_quantile};
use std::path::PathBuf;

fn out(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("charts")
        .join(name)
}

/// Width and height from the PNG signature and IHDR chunk.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&bytes[12..16], b"IHDR");
    let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    (w, h)
}

/// All text of the SVG (parsed as XML).
fn svg_texts(svg: &str) -> Vec<String> {
    let doc = roxmltree::Document::parse(svg).expect("SVG is well-formed XML");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    doc.descendants()
        .filter(|n| n.tag_name().name() == "text")
        .filter_map(|n| n.text().map(|t| t.trim().to_string()))
        .collect()
}

fn check_files(base: &std::path::Path, size: (u32, u32), must_contain: &[&str]) {
    let svg = std::fs::read_to_string(base.with_extension("svg")).expect("svg written");
    let texts = svg_texts(&svg);
    for t in must_contain {
        assert!(
            texts.iter().any(|x| x == t),
            "SVG lacks the text {t:?}; has {texts:?}"
        );
    }
    let png = std::fs::read(base.with_extension("png")).expect("png written");
    assert_eq!(png_size(&png), size);
    // It decodes, and it is not blank: some pixels are dark (text, axes).
    let dec = png::Decoder::new(std::io::Cursor::new(&png));
    let mut r = dec.read_info().expect("PNG header");
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    let info = r.next_frame(&mut buf).expect("PNG data");
    let dark = buf[..info.buffer_size()]
        .chunks(3)
        .filter(|p| p.iter().all(|c| *c < 80))
        .count();
    assert!(dark > 500, "only {dark} dark pixels: nothing drawn?");
}

#[test]
fn line_chart_with_legend() {
    let x: Vec<f64> = (0..50).map(|i| i as f64 * 1e-6).collect();
    let e_w: Vec<f64> = x.iter().map(|x| 2e9 * x * x).collect();
    let e_s: Vec<f64> = x.iter().map(|x| 1.2e9 * x * x).collect();
    let e_d: Vec<f64> = x.iter().map(|x| 0.3e9 * x * x).collect();
    let base = out("energies");
    let (svg, png) = Chart::new(
        "Energies against platen displacement",
        "displacement [m]",
        "energy [J]",
    )
    .series("E_W external work", &x, &e_w, Style::Line)
    .series("E_S strain energy", &x, &e_s, Style::LineMarkers)
    .series("E_D damage dissipation", &x, &e_d, Style::Line)
    .write(&base)
    .unwrap();
    assert_eq!(svg, base.with_extension("svg"));
    assert_eq!(png, base.with_extension("png"));
    check_files(
        &base,
        (900, 600),
        &[
            "Energies against platen displacement",
            "displacement [m]",
            "energy [J]",
            "E_S strain energy",
        ],
    );
}

#[test]
fn log_log_scatter_with_power_law_fit() {
    let r: [f64; 6] = [0.1e-3, 0.2e-3, 0.4e-3, 0.8e-3, 1.6e-3, 3.2e-3];
    let s: Vec<f64> = r
        .iter()
        .enumerate()
        .map(|(i, r)| 3e5 * r.powf(-0.45) * (1.0 + 0.05 * ((i as f64) * 1.7).sin()))
        .collect();
    let fit = power_law_fit(&r, &s).unwrap();
    let base = out("sigma_vs_r");
    Chart::new(
        "Breakage stress against relative contact radius",
        "R* [m]",
        "sigma_f [Pa]",
    )
    .log_x()
    .log_y()
    .series("R = 0.5 mm", &r, &s, Style::Markers)
    .power_law_fit(&format!("fit b = {:.3}", fit.b), &fit)
    .size(800, 560)
    .write(&base)
    .unwrap();
    check_files(&base, (800, 560), &["R* [m]", "sigma_f [Pa]"]);
}

#[test]
fn weibull_and_cumulative_plots() {
    let p = median_ranks(30);
    let a: Vec<f64> = p
        .iter()
        .map(|p| weibull_quantile(*p, 3.0, 40e6).unwrap())
        .collect();
    let b: Vec<f64> = p
        .iter()
        .map(|p| weibull_quantile(*p, 6.0, 30e6).unwrap())
        .collect();
    let base = out("weibull");
    Chart::weibull(
        "Weibull plot of breakage stress",
        "sigma_f [Pa]",
        &[("ellipsoid", &a), ("SH grain", &b)],
    )
    .unwrap()
    .write(&base)
    .unwrap();
    check_files(&base, (900, 600), &["ln(-ln(1 - P)) [-]", "ellipsoid"]);

    let base = out("cumulative");
    Chart::cumulative(
        "Cumulative distribution of breakage stress",
        "sigma_f [Pa]",
        &[("ellipsoid", &a), ("SH grain", &b)],
    )
    .unwrap()
    .write(&base)
    .unwrap();
    check_files(&base, (900, 600), &["cumulative probability P [-]"]);
}

#[test]
fn bar_chart_with_many_categories() {
    let names: Vec<String> = (1..=30).map(|i| format!("dir {i:02}")).collect();
    let cats: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
    let v1: Vec<f64> = (0..30)
        .map(|i| 20e6 + 1e6 * ((i as f64) * 0.7).sin())
        .collect();
    let v2: Vec<f64> = (0..30)
        .map(|i| 25e6 + 2e6 * ((i as f64) * 0.4).cos())
        .collect();
    let base = out("bars");
    BarChart::new(
        "Breakage stress per direction",
        "direction",
        "sigma_f [Pa]",
        &cats,
    )
    .group("ellipsoid", &v1)
    .group("SH grain", &v2)
    .write(&base)
    .unwrap();
    check_files(
        &base,
        (900, 600),
        &["Breakage stress per direction", "dir 01"],
    );
}

#[test]
fn degenerate_data_is_an_error_not_a_panic() {
    let base = out("never");
    // No series.
    assert!(Chart::new("t", "x [m]", "y [m]").write(&base).is_err());
    // Empty series.
    assert!(Chart::new("t", "x", "y")
        .series("a", &[], &[], Style::Line)
        .render_png()
        .is_err());
    // Mismatched lengths.
    assert!(Chart::new("t", "x", "y")
        .series("a", &[1.0, 2.0], &[1.0], Style::Line)
        .render_svg()
        .is_err());
    // NaN and infinity.
    let e = Chart::new("t", "x", "y")
        .series("a", &[1.0, f64::NAN], &[1.0, 2.0], Style::Line)
        .render_png()
        .unwrap_err();
    assert!(e.to_string().contains("x[1]"), "{e}");
    assert!(Chart::new("t", "x", "y")
        .series("a", &[1.0, 2.0], &[1.0, f64::INFINITY], Style::Line)
        .render_png()
        .is_err());
    // Non-positive values on log axes.
    let e = Chart::new("t", "x", "y")
        .log_y()
        .series("a", &[1.0, 2.0], &[0.0, 2.0], Style::Markers)
        .render_png()
        .unwrap_err();
    assert!(e.to_string().contains("log axis"), "{e}");
    assert!(Chart::new("t", "x", "y")
        .log_x()
        .series("a", &[-1.0, 2.0], &[1.0, 2.0], Style::Markers)
        .render_svg()
        .is_err());
    // Bad explicit range and size.
    assert!(Chart::new("t", "x", "y")
        .x_range(2.0, 1.0)
        .series("a", &[1.0, 2.0], &[1.0, 2.0], Style::Line)
        .render_png()
        .is_err());
    assert!(Chart::new("t", "x", "y")
        .size(10, 10)
        .series("a", &[1.0, 2.0], &[1.0, 2.0], Style::Line)
        .render_png()
        .is_err());
    // Bars: wrong count, no category.
    assert!(BarChart::new("t", "c", "v", &["a", "b"])
        .group("g", &[1.0])
        .render_png()
        .is_err());
    assert!(BarChart::new("t", "c", "v", &[]).render_svg().is_err());
    assert!(!base.with_extension("svg").exists());
}

#[test]
fn zero_width_and_extreme_ranges_still_draw() {
    // A single point, a constant series, values near the f64 limits, a tiny log range.
    let cases: Vec<Chart> = vec![
        Chart::new("one point", "x [m]", "y [m]").series("a", &[1.0], &[2.0], Style::Markers),
        Chart::new("constant", "x [m]", "y [m]").series(
            "a",
            &[0.0, 1.0, 2.0],
            &[0.0, 0.0, 0.0],
            Style::Line,
        ),
        Chart::new("constant log", "x [m]", "y [m]")
            .log_x()
            .log_y()
            .series("a", &[5.0, 5.0], &[3.0, 3.0], Style::Markers),
        Chart::new("tiny log range", "x [m]", "y [m]")
            .log_x()
            .log_y()
            .series("a", &[1.0, 1.0001], &[1.0, 1.0001], Style::Line),
        Chart::new("huge", "x [m]", "y [m]").series(
            "a",
            &[-1e300, 1e300],
            &[1e-300, 2e-300],
            Style::Line,
        ),
    ];
    for (i, c) in cases.iter().enumerate() {
        let png = c.render_png().unwrap();
        assert_eq!(png_size(&png), (900, 600));
        let texts = svg_texts(&c.render_svg().unwrap());
        c.write(&out(&format!("degenerate_{i}"))).unwrap();
        if i == 4 {
            // Tick labels of tiny and huge values are each their own (1e-300 steps
            // 2e-301 apart, not all printed as "1e-300").
            for t in ["1.2e-300", "1.8e-300", "-5e299", "5e299"] {
                assert!(texts.iter().any(|x| x == t), "{t} missing from {texts:?}");
            }
        }
    }
}

#[test]
fn png_is_reproducible() {
    // Same chart twice: byte-identical (bundled font, deterministic encoder).
    let c = Chart::new("repro", "x [-]", "y [-]").series(
        "a",
        &[1.0, 2.0, 3.0],
        &[3.0, 1.0, 2.0],
        Style::LineMarkers,
    );
    assert_eq!(c.render_png().unwrap(), c.render_png().unwrap());
}

#[test]
fn small_image_many_series_long_texts() {
    // The smallest accepted image, a long title and labels, 25 series: the legend shows
    // what fits and says how many more; nothing panics.
    let x = [1.0, 2.0, 3.0];
    let mut c = Chart::new(
        "A very long title that cannot possibly fit on a small image at its normal size",
        "a long x axis description with its unit [m]",
        "a long y axis description with its unit [Pa]",
    )
    .size(320, 240);
    for i in 0..25 {
        let y: Vec<f64> = x.iter().map(|x| x * (i + 1) as f64).collect();
        c = c.series(&format!("series number {i}"), &x, &y, Style::LineMarkers);
    }
    let base = out("small_many");
    c.write(&base).unwrap();
    let svg = std::fs::read_to_string(base.with_extension("svg")).unwrap();
    let texts = svg_texts(&svg);
    assert!(texts.iter().any(|t| t.ends_with("more")), "{texts:?}");
    assert_eq!(
        png_size(&std::fs::read(base.with_extension("png")).unwrap()),
        (320, 240)
    );
}
