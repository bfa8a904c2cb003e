//! Pure SVG plotting for the command line: figures of small-multiple line charts, returned as a
//! `String` (the caller writes it). No I/O, no external crates; deterministic output.
//!
//! A [`Figure`] is a grid of [`Panel`]s; a panel draws [`Series`] of values spaced uniformly
//! over its x range, with a legend beside the plot area. [`channel_style`] gives every ARKit
//! lip channel a fixed colour (a left/right pair shares one colour, the right side dashed), so
//! the same channel looks the same in every panel and every figure.

use std::fmt::Write as _;

use lipcore::blendshape::Channel;

/// One line.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text; series with an empty label get no legend entry.
    pub label: String,
    /// Values, spaced uniformly from the panel's `x_range.0` to `x_range.1`.
    pub values: Vec<f64>,
    /// An SVG colour (`#1f77b4`).
    pub color: String,
    /// Dashed instead of solid.
    pub dashed: bool,
}

/// One chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Shown above the chart.
    pub title: String,
    /// The x extent of the series, and the axis.
    pub x_range: (f64, f64),
    /// The y axis.
    pub y_range: (f64, f64),
    /// Under the x axis.
    pub x_label: String,
    /// The lines, drawn in order.
    pub series: Vec<Series>,
    /// x positions of faint vertical marker lines (a viseme's peak, say).
    pub markers: Vec<f64>,
}

/// A grid of panels.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Shown at the top.
    pub title: String,
    /// Under the title, smaller (may be empty).
    pub subtitle: String,
    /// Panels per row (at least 1).
    pub columns: usize,
    /// Width of each panel's plot area, pixels ([`DEFAULT_PLOT_WIDTH`] for small multiples;
    /// wider for long time series).
    pub plot_width: f64,
    /// The panels, row by row.
    pub panels: Vec<Panel>,
}

/// The plot-area width of small multiples, pixels.
pub const DEFAULT_PLOT_WIDTH: f64 = 186.0;

const PANEL_H: f64 = 190.0;
const PLOT_LEFT: f64 = 36.0;
const PLOT_TOP: f64 = 24.0;
const PLOT_H: f64 = 130.0;
const LEGEND_GAP: f64 = 10.0;
const LEGEND_W: f64 = 130.0;
const MARGIN: f64 = 12.0;

/// Width of a whole panel (plot area, axis labels and legend) for a plot area `plot_w` wide.
fn panel_width(plot_w: f64) -> f64 {
    PLOT_LEFT + plot_w + LEGEND_GAP + LEGEND_W
}
const HEADER_H: f64 = 48.0;

/// Escapes text for SVG element content and attribute values.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// A number with at most `decimals` places, without trailing zeros (`0.5`, `1`, `0.25`).
fn num(value: f64, decimals: usize) -> String {
    let s = format!("{value:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" { "0".to_string() } else { s }
}

/// The opening of an SVG document `width` × `height` px: white background, title, subtitle.
fn document_start(width: f64, height: f64, title: &str, subtitle: &str) -> String {
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans, Helvetica, Arial, sans-serif">"#,
        w = num(width, 1),
        h = num(height, 1)
    );
    let _ = writeln!(
        svg,
        r#"<rect x="0" y="0" width="{}" height="{}" fill="white"/>"#,
        num(width, 1),
        num(height, 1)
    );
    let _ = writeln!(
        svg,
        r#"<text x="{MARGIN}" y="22" font-size="16" font-weight="bold">{}</text>"#,
        escape(title)
    );
    if !subtitle.is_empty() {
        let _ = writeln!(
            svg,
            r##"<text x="{MARGIN}" y="40" font-size="11" fill="#444">{}</text>"##,
            escape(subtitle)
        );
    }
    svg
}

/// Renders a figure as a standalone SVG document.
pub fn render(figure: &Figure) -> String {
    let columns = figure.columns.max(1);
    let rows = figure.panels.len().div_ceil(columns).max(1);
    let plot_w = figure.plot_width.max(40.0);
    let panel_w = panel_width(plot_w);
    let width = 2.0 * MARGIN + columns as f64 * panel_w;
    let height = HEADER_H + MARGIN + rows as f64 * PANEL_H;
    let mut svg = document_start(width, height, &figure.title, &figure.subtitle);
    for (i, panel) in figure.panels.iter().enumerate() {
        let x0 = MARGIN + (i % columns) as f64 * panel_w;
        let y0 = HEADER_H + (i / columns) as f64 * PANEL_H;
        render_panel(&mut svg, panel, x0, y0, plot_w);
    }
    svg.push_str("</svg>\n");
    svg
}

/// Where a panel's plot area is on the page and how it maps data to pixels.
struct PlotArea {
    /// Left and top edge of the plot area, px.
    px: f64,
    py: f64,
    plot_w: f64,
    x_range: (f64, f64),
    y_range: (f64, f64),
}

impl PlotArea {
    fn new(panel: &Panel, x0: f64, y0: f64, plot_w: f64) -> PlotArea {
        let widen = |(lo, hi): (f64, f64)| if hi > lo { (lo, hi) } else { (lo, lo + 1.0) };
        PlotArea {
            px: x0 + PLOT_LEFT,
            py: y0 + PLOT_TOP,
            plot_w,
            x_range: widen(panel.x_range),
            y_range: widen(panel.y_range),
        }
    }

    /// Page x of data x.
    fn sx(&self, x: f64) -> f64 {
        let (lo, hi) = self.x_range;
        self.px + (x - lo) / (hi - lo) * self.plot_w
    }

    /// Page y of data y (clamped to the y range).
    fn sy(&self, y: f64) -> f64 {
        let (lo, hi) = self.y_range;
        self.py + PLOT_H - ((y.clamp(lo, hi) - lo) / (hi - lo)) * PLOT_H
    }
}

fn render_panel(svg: &mut String, panel: &Panel, x0: f64, y0: f64, plot_w: f64) {
    let area = PlotArea::new(panel, x0, y0, plot_w);
    let _ = writeln!(svg, "<g>");
    let _ = writeln!(
        svg,
        r#"<text x="{}" y="{}" font-size="12" font-weight="bold">{}</text>"#,
        num(area.px, 1),
        num(y0 + 15.0, 1),
        escape(&panel.title)
    );
    render_axes(svg, &area, &panel.x_label);
    render_markers(svg, &area, &panel.markers);
    for series in &panel.series {
        render_series(svg, &area, series);
    }
    render_legend(
        svg,
        &panel.series,
        x0 + PLOT_LEFT + plot_w + LEGEND_GAP,
        area.py,
    );
    let _ = writeln!(svg, "</g>");
}

/// The grid with round y ticks, the round x ticks, the x label and the frame.
fn render_axes(svg: &mut String, area: &PlotArea, x_label: &str) {
    let (px, py, plot_w) = (area.px, area.py, area.plot_w);
    for y in nice_ticks(area.y_range, 6) {
        let _ = writeln!(
            svg,
            r##"<line x1="{}" y1="{y}" x2="{}" y2="{y}" stroke="#ddd" stroke-width="0.6"/>"##,
            num(px, 1),
            num(px + plot_w, 1),
            y = num(area.sy(y), 1)
        );
        let _ = writeln!(
            svg,
            r##"<text x="{}" y="{}" font-size="9" text-anchor="end" fill="#555">{}</text>"##,
            num(px - 4.0, 1),
            num(area.sy(y) + 3.0, 1),
            num(y, 6)
        );
    }
    let x_ticks = ((plot_w / 45.0).floor() as usize).clamp(3, 12);
    for x in nice_ticks(area.x_range, x_ticks) {
        let _ = writeln!(
            svg,
            r##"<text x="{}" y="{}" font-size="9" text-anchor="middle" fill="#555">{}</text>"##,
            num(area.sx(x), 1),
            num(py + PLOT_H + 11.0, 1),
            num(x, 6)
        );
    }
    let _ = writeln!(
        svg,
        r##"<text x="{}" y="{}" font-size="9" text-anchor="middle" fill="#555">{}</text>"##,
        num(px + plot_w / 2.0, 1),
        num(py + PLOT_H + 23.0, 1),
        escape(x_label)
    );
    let _ = writeln!(
        svg,
        r##"<rect x="{}" y="{}" width="{}" height="{PLOT_H}" fill="none" stroke="#888" stroke-width="0.8"/>"##,
        num(px, 1),
        num(py, 1),
        num(plot_w, 1)
    );
}

/// Faint dashed vertical lines at `markers` (those inside the x range).
fn render_markers(svg: &mut String, area: &PlotArea, markers: &[f64]) {
    let (xmin, xmax) = area.x_range;
    for &m in markers {
        if m.is_finite() && m >= xmin && m <= xmax {
            let _ = writeln!(
                svg,
                r##"<line x1="{x}" y1="{}" x2="{x}" y2="{}" stroke="#999" stroke-width="0.8" stroke-dasharray="2,2"/>"##,
                num(area.py, 1),
                num(area.py + PLOT_H, 1),
                x = num(area.sx(m), 1)
            );
        }
    }
}

/// One series as a polyline, its values spaced uniformly over the x range.
fn render_series(svg: &mut String, area: &PlotArea, series: &Series) {
    let n = series.values.len();
    if n == 0 {
        return;
    }
    let (xmin, xmax) = area.x_range;
    let mut points = String::new();
    for (i, v) in series.values.iter().enumerate() {
        let x = if n > 1 {
            xmin + (xmax - xmin) * i as f64 / (n - 1) as f64
        } else {
            xmin
        };
        let v = if v.is_finite() { *v } else { area.y_range.0 };
        let _ = write!(points, "{},{} ", num(area.sx(x), 2), num(area.sy(v), 2));
    }
    let dash = if series.dashed {
        r#" stroke-dasharray="4,2""#
    } else {
        ""
    };
    let _ = writeln!(
        svg,
        r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="1.4"{dash}/>"#,
        points.trim_end(),
        escape(&series.color)
    );
}

/// The legend at page x `x`, top `y`: one entry per distinct label, in order.
fn render_legend(svg: &mut String, series: &[Series], x: f64, top: f64) {
    let mut labels: Vec<(&str, &str, bool)> = Vec::new();
    for s in series {
        if !s.label.is_empty() && !labels.iter().any(|(l, _, _)| *l == s.label) {
            labels.push((&s.label, &s.color, s.dashed));
        }
    }
    for (i, (label, color, dashed)) in labels.iter().enumerate() {
        let y = top + 6.0 + i as f64 * 14.0;
        let dash = if *dashed {
            r#" stroke-dasharray="4,2""#
        } else {
            ""
        };
        let _ = writeln!(
            svg,
            r#"<line x1="{}" y1="{y}" x2="{}" y2="{y}" stroke="{}" stroke-width="2"{dash}/>"#,
            num(x, 1),
            num(x + 14.0, 1),
            escape(color),
            y = num(y, 1)
        );
        let _ = writeln!(
            svg,
            r#"<text x="{}" y="{}" font-size="9.5">{}</text>"#,
            num(x + 18.0, 1),
            num(y + 3.0, 1),
            escape(label)
        );
    }
}

/// Round tick values inside `range` (ends included when they fall on a tick): a step of 1, 2
/// or 5 × 10ⁿ chosen so that there are at most `max_ticks` ticks and as many as possible —
/// `0, 0.1, 0.2 …` on a 0–0.44 axis, whole or half seconds on a time axis. Ticks are computed
/// as integer multiples of the step, so they print exactly (`0.3`, not `0.30000000000000004`).
pub fn nice_ticks(range: (f64, f64), max_ticks: usize) -> Vec<f64> {
    let (lo, hi) = range;
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo || max_ticks < 2 {
        return if lo.is_finite() { vec![lo] } else { Vec::new() };
    }
    let span = hi - lo;
    let rough = span / (max_ticks - 1) as f64;
    let mut exponent = rough.log10().floor() as i32;
    let step = loop {
        let power = 10f64.powi(exponent);
        let found = [1.0, 2.0, 5.0]
            .into_iter()
            .map(|m| m * power)
            .find(|&step| {
                let first = (lo / step - 1e-9).ceil();
                let last = (hi / step + 1e-9).floor();
                last - first + 1.0 <= max_ticks as f64
            });
        if let Some(step) = found {
            break (step, exponent);
        }
        exponent += 1;
    };
    let (step, exponent) = step;
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    // A tick is k × step; with a negative exponent divide by 10^-exponent instead of
    // multiplying by 10^exponent, which rounds exactly to the printed decimal.
    let mantissa = step / 10f64.powi(exponent);
    (first..=last)
        .map(|k| {
            let units = k as f64 * mantissa;
            if exponent < 0 {
                units / 10f64.powi(-exponent)
            } else {
                units * 10f64.powi(exponent)
            }
        })
        .collect()
}

/// One row of a [`Timeline`]: a label and the spans during which something held.
#[derive(Debug, Clone, PartialEq)]
pub struct TimelineRow {
    /// Shown left of the row.
    pub label: String,
    /// `(start, end, colour)` spans in x units.
    pub spans: Vec<(f64, f64, String)>,
}

/// A chart of labelled rows with coloured spans along x (a saturation timeline, say).
#[derive(Debug, Clone, PartialEq)]
pub struct Timeline {
    /// Shown at the top.
    pub title: String,
    /// Under the title, smaller (may be empty).
    pub subtitle: String,
    /// The x axis.
    pub x_range: (f64, f64),
    /// Under the x axis.
    pub x_label: String,
    /// The rows, top to bottom.
    pub rows: Vec<TimelineRow>,
    /// `(label, colour)` legend entries.
    pub legend: Vec<(String, String)>,
}

/// Renders a timeline as a standalone SVG document. A span narrower than a pixel is drawn a
/// pixel wide, so a brief event stays visible.
pub fn render_timeline(timeline: &Timeline) -> String {
    const LABEL_W: f64 = 170.0;
    const CHART_W: f64 = 720.0;
    const ROW_H: f64 = 16.0;
    let rows = timeline.rows.len().max(1) as f64;
    let chart_top = HEADER_H + 8.0;
    let width = 2.0 * MARGIN + LABEL_W + CHART_W;
    let height = chart_top + rows * ROW_H + 56.0;
    let (xmin, xmax) = timeline.x_range;
    let xspan = if xmax > xmin { xmax - xmin } else { 1.0 };
    let x0 = MARGIN + LABEL_W;
    let sx = |x: f64| x0 + ((x.clamp(xmin, xmax) - xmin) / xspan) * CHART_W;
    let mut svg = document_start(width, height, &timeline.title, &timeline.subtitle);
    for (i, row) in timeline.rows.iter().enumerate() {
        let y = chart_top + i as f64 * ROW_H;
        if i % 2 == 0 {
            let _ = writeln!(
                svg,
                r##"<rect x="{}" y="{}" width="{CHART_W}" height="{ROW_H}" fill="#f4f4f4"/>"##,
                num(x0, 1),
                num(y, 1)
            );
        }
        let _ = writeln!(
            svg,
            r#"<text x="{}" y="{}" font-size="10" text-anchor="end">{}</text>"#,
            num(x0 - 6.0, 1),
            num(y + ROW_H - 4.0, 1),
            escape(&row.label)
        );
        for (start, end, color) in &row.spans {
            if !(start.is_finite() && end.is_finite()) {
                continue;
            }
            let (a, b) = (sx(*start), sx(*end));
            let _ = writeln!(
                svg,
                r#"<rect x="{}" y="{}" width="{}" height="{}" fill="{}"/>"#,
                num(a, 2),
                num(y + 2.0, 1),
                num((b - a).max(1.0), 2),
                num(ROW_H - 4.0, 1),
                escape(color)
            );
        }
    }
    let bottom = chart_top + rows * ROW_H;
    let _ = writeln!(
        svg,
        r##"<rect x="{}" y="{}" width="{CHART_W}" height="{}" fill="none" stroke="#888" stroke-width="0.8"/>"##,
        num(x0, 1),
        num(chart_top, 1),
        num(rows * ROW_H, 1)
    );
    for x in nice_ticks((xmin, xmax), 12) {
        let _ = writeln!(
            svg,
            r##"<text x="{}" y="{}" font-size="9" text-anchor="middle" fill="#555">{}</text>"##,
            num(sx(x), 1),
            num(bottom + 11.0, 1),
            num(x, 6)
        );
    }
    let _ = writeln!(
        svg,
        r##"<text x="{}" y="{}" font-size="9" text-anchor="middle" fill="#555">{}</text>"##,
        num(x0 + CHART_W / 2.0, 1),
        num(bottom + 23.0, 1),
        escape(&timeline.x_label)
    );
    let mut lx = x0;
    for (label, color) in &timeline.legend {
        let _ = writeln!(
            svg,
            r#"<rect x="{}" y="{}" width="12" height="8" fill="{}"/>"#,
            num(lx, 1),
            num(bottom + 33.0, 1),
            escape(color)
        );
        let _ = writeln!(
            svg,
            r#"<text x="{}" y="{}" font-size="9.5">{}</text>"#,
            num(lx + 16.0, 1),
            num(bottom + 41.0, 1),
            escape(label)
        );
        lx += 22.0 + 6.5 * label.chars().count() as f64;
    }
    svg.push_str("</svg>\n");
    svg
}

/// A left/right pair's shared name (`mouthSmile` for mouthSmileLeft and mouthSmileRight), and
/// whether this is the right side. Channels without a side (and the directional jawLeft,
/// jawRight, mouthLeft, mouthRight) are their own family.
pub fn channel_family(channel: Channel) -> (String, bool) {
    let name = channel.arkit_name();
    match channel {
        Channel::JawLeft | Channel::JawRight | Channel::MouthLeft | Channel::MouthRight => {
            (name.to_string(), false)
        }
        _ => {
            if let Some(base) = name.strip_suffix("Left") {
                (base.to_string(), false)
            } else if let Some(base) = name.strip_suffix("Right") {
                (base.to_string(), true)
            } else {
                (name.to_string(), false)
            }
        }
    }
}

/// A fixed colour per channel family, and dashed for the right side of a pair.
pub fn channel_style(channel: Channel) -> (&'static str, bool) {
    let (family, right) = channel_family(channel);
    let color = match family.as_str() {
        "jawOpen" => "#1f4e9c",
        "jawForward" => "#6b8fd6",
        "jawLeft" => "#9aa9c9",
        "jawRight" => "#7c8db0",
        "mouthClose" => "#111111",
        "mouthFunnel" => "#e07b00",
        "mouthPucker" => "#c0262d",
        "mouthLeft" => "#b0a070",
        "mouthRight" => "#8f7f50",
        "mouthSmile" => "#2a9d3a",
        "mouthFrown" => "#7d5a3c",
        "mouthDimple" => "#17becf",
        "mouthStretch" => "#0f8a80",
        "mouthRollLower" => "#8c3bbf",
        "mouthRollUpper" => "#c38be0",
        "mouthShrugLower" => "#9c9a1a",
        "mouthShrugUpper" => "#c9c65a",
        "mouthPress" => "#7f7f7f",
        "mouthLowerDown" => "#a0522d",
        "mouthUpperUp" => "#e377c2",
        _ => "#333333",
    };
    (color, right)
}

/// The legend label of a channel family: `mouthSmile L/R` for a pair, the name otherwise.
pub fn family_label(channel: Channel) -> String {
    let (family, _) = channel_family(channel);
    if family != channel.arkit_name() {
        format!("{family} L/R")
    } else {
        family
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn figure() -> Figure {
        Figure {
            title: "Test <&>".into(),
            subtitle: "sub".into(),
            columns: 2,
            plot_width: DEFAULT_PLOT_WIDTH,
            panels: vec![
                Panel {
                    title: "one".into(),
                    x_range: (0.0, 1.0),
                    y_range: (0.0, 1.0),
                    x_label: "τ".into(),
                    series: vec![Series {
                        label: "a".into(),
                        values: vec![0.0, 0.5, 1.0],
                        color: "#000".into(),
                        dashed: false,
                    }],
                    markers: vec![0.5, 7.0],
                },
                Panel {
                    title: "two".into(),
                    x_range: (0.0, 2.0),
                    y_range: (0.0, 1.0),
                    x_label: "s".into(),
                    series: vec![Series {
                        label: String::new(),
                        values: vec![f64::NAN, 2.0],
                        color: "#f00".into(),
                        dashed: true,
                    }],
                    markers: Vec::new(),
                },
            ],
        }
    }

    #[test]
    fn renders_a_well_formed_document() {
        let svg = render(&figure());
        assert!(svg.starts_with("<svg "));
        assert!(svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("Test &lt;&amp;&gt;"));
        assert_eq!(svg.matches("<polyline").count(), 2);
        assert_eq!(svg.matches("<g>").count(), svg.matches("</g>").count());
        assert!(!svg.contains("NaN"));
        assert_eq!(render(&figure()), svg, "deterministic");
    }

    #[test]
    fn timelines_draw_every_span_and_stay_well_formed() {
        let timeline = Timeline {
            title: "Saturation".into(),
            subtitle: String::new(),
            x_range: (0.0, 10.0),
            x_label: "time, s".into(),
            rows: vec![
                TimelineRow {
                    label: "jaw <torque>".into(),
                    spans: vec![
                        (1.0, 2.0, "#d62728".into()),
                        (5.0, 5.0001, "#d62728".into()),
                    ],
                },
                TimelineRow {
                    label: "lip".into(),
                    spans: vec![(f64::NAN, 1.0, "#000".into())],
                },
            ],
            legend: vec![("torque".into(), "#d62728".into())],
        };
        let svg = render_timeline(&timeline);
        assert!(svg.starts_with("<svg ") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("jaw &lt;torque&gt;"));
        assert_eq!(
            svg.matches(r##"fill="#d62728""##).count(),
            3,
            "two spans and a legend key"
        );
        assert!(!svg.contains("NaN"));
        assert_eq!(render_timeline(&timeline), svg, "deterministic");
    }

    #[test]
    fn pairs_share_a_colour_and_the_right_side_is_dashed() {
        assert_eq!(
            channel_style(Channel::MouthSmileLeft).0,
            channel_style(Channel::MouthSmileRight).0
        );
        assert!(channel_style(Channel::MouthSmileRight).1);
        assert!(!channel_style(Channel::MouthLeft).1);
        assert_eq!(family_label(Channel::MouthStretchRight), "mouthStretch L/R");
        assert_eq!(family_label(Channel::JawOpen), "jawOpen");
        for c in Channel::ALL {
            assert_ne!(channel_style(c).0, "#333333", "{c} has no colour");
        }
    }

    #[test]
    fn ticks_are_round_and_inside_the_range() {
        assert_eq!(nice_ticks((0.0, 0.44), 6), vec![0.0, 0.1, 0.2, 0.3, 0.4]);
        assert_eq!(
            nice_ticks((0.0, 1.1), 6),
            vec![0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
        );
        assert_eq!(
            nice_ticks((0.0, 3.52), 8),
            vec![0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5]
        );
        assert_eq!(nice_ticks((0.88, 4.4), 5), vec![1.0, 2.0, 3.0, 4.0]);
        assert_eq!(
            nice_ticks((0.0, 47.0), 12),
            vec![0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0]
        );
        assert_eq!(nice_ticks((-1.0, 1.0), 5), vec![-1.0, -0.5, 0.0, 0.5, 1.0]);
        for (lo, hi, n) in [
            (0.0, 0.13, 5),
            (0.3, 0.9, 4),
            (2.0, 1234.5, 7),
            (0.0, 1e-3, 6),
        ] {
            let ticks = nice_ticks((lo, hi), n);
            assert!(ticks.len() >= 2 && ticks.len() <= n, "{lo}–{hi}: {ticks:?}");
            assert!(ticks.iter().all(|t| *t >= lo - 1e-12 && *t <= hi + 1e-12));
            for t in &ticks {
                let printed = num(*t, 6);
                assert!(printed.len() <= 6, "{t} prints as {printed}");
            }
        }
        assert_eq!(nice_ticks((1.0, 1.0), 5), vec![1.0]);
        assert!(nice_ticks((f64::NAN, 1.0), 5).is_empty());
    }

    #[test]
    fn numbers_are_compact() {
        assert_eq!(num(0.5, 2), "0.5");
        assert_eq!(num(1.0, 2), "1");
        assert_eq!(num(-0.0001, 2), "0");
        assert_eq!(num(12.345, 1), "12.3");
    }
}
