//! Small self-contained SVG charts: line charts (CMC, DET) and a labelled heat map (confusion).

use std::fmt::Write as _;

/// One line of a chart.
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Points in data coordinates.
    pub points: Vec<(f64, f64)>,
}

/// Axis ranges and labels of a line chart.
pub struct Axes {
    /// Chart title.
    pub title: String,
    /// X axis label.
    pub x_label: String,
    /// Y axis label.
    pub y_label: String,
    /// `(min, max)` of x.
    pub x_range: (f64, f64),
    /// `(min, max)` of y.
    pub y_range: (f64, f64),
    /// Draw the points as steps (for rates over thresholds).
    pub steps: bool,
}

const COLOURS: [&str; 8] = [
    "#1b6ca8", "#d1495b", "#2e933c", "#edae49", "#6a4c93", "#00798c", "#8c564b", "#555555",
];
const WIDTH: f64 = 640.0;
const HEIGHT: f64 = 420.0;
const LEFT: f64 = 64.0;
const RIGHT: f64 = 190.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 56.0;

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// A line chart with a grid, ticks and a legend.
pub fn line_chart(axes: &Axes, series: &[Series]) -> String {
    let plot_w = WIDTH - LEFT - RIGHT;
    let plot_h = HEIGHT - TOP - BOTTOM;
    let (x0, x1) = axes.x_range;
    let (y0, y1) = axes.y_range;
    let sx = |x: f64| LEFT + (x.clamp(x0, x1) - x0) / (x1 - x0).max(1e-12) * plot_w;
    let sy = |y: f64| TOP + plot_h - (y.clamp(y0, y1) - y0) / (y1 - y0).max(1e-12) * plot_h;
    let mut svg = String::new();
    let _ = write!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="sans-serif" font-size="12">"#
    );
    let _ = write!(svg, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = write!(
        svg,
        r#"<text x="{}" y="24" font-size="15" font-weight="bold">{}</text>"#,
        LEFT,
        escape(&axes.title)
    );
    for i in 0..=5 {
        let fx = x0 + (x1 - x0) * i as f64 / 5.0;
        let fy = y0 + (y1 - y0) * i as f64 / 5.0;
        let _ = write!(
            svg,
            r##"<line x1="{0:.1}" y1="{1:.1}" x2="{0:.1}" y2="{2:.1}" stroke="#e4e4e4"/><text x="{0:.1}" y="{3:.1}" text-anchor="middle">{4}</text>"##,
            sx(fx),
            TOP,
            TOP + plot_h,
            TOP + plot_h + 18.0,
            tick(fx)
        );
        let _ = write!(
            svg,
            r##"<line x1="{0:.1}" y1="{1:.1}" x2="{2:.1}" y2="{1:.1}" stroke="#e4e4e4"/><text x="{3:.1}" y="{4:.1}" text-anchor="end">{5}</text>"##,
            LEFT,
            sy(fy),
            LEFT + plot_w,
            LEFT - 6.0,
            sy(fy) + 4.0,
            tick(fy)
        );
    }
    let _ = write!(
        svg,
        r##"<rect x="{LEFT}" y="{TOP}" width="{plot_w}" height="{plot_h}" fill="none" stroke="#444"/>"##
    );
    let _ = write!(
        svg,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
        LEFT + plot_w / 2.0,
        HEIGHT - 14.0,
        escape(&axes.x_label)
    );
    let _ = write!(
        svg,
        r#"<text transform="translate(16 {:.1}) rotate(-90)" text-anchor="middle">{}</text>"#,
        TOP + plot_h / 2.0,
        escape(&axes.y_label)
    );
    for (index, line) in series.iter().enumerate() {
        let colour = COLOURS[index % COLOURS.len()];
        let mut path = String::new();
        let mut previous: Option<(f64, f64)> = None;
        for &(x, y) in &line.points {
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            match previous {
                None => {
                    let _ = write!(path, "M{:.1},{:.1}", sx(x), sy(y));
                }
                Some((_, py)) if axes.steps => {
                    let _ = write!(
                        path,
                        " L{:.1},{:.1} L{:.1},{:.1}",
                        sx(x),
                        sy(py),
                        sx(x),
                        sy(y)
                    );
                }
                Some(_) => {
                    let _ = write!(path, " L{:.1},{:.1}", sx(x), sy(y));
                }
            }
            previous = Some((x, y));
        }
        let _ = write!(
            svg,
            r#"<path d="{path}" fill="none" stroke="{colour}" stroke-width="2"/>"#
        );
        if line.points.len() <= 12 {
            for &(x, y) in line
                .points
                .iter()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
            {
                let _ = write!(
                    svg,
                    r#"<circle cx="{:.1}" cy="{:.1}" r="3" fill="{colour}"/>"#,
                    sx(x),
                    sy(y)
                );
            }
        }
        let ly = TOP + 14.0 + index as f64 * 18.0;
        let lx = WIDTH - RIGHT + 12.0;
        let _ = write!(
            svg,
            r#"<line x1="{lx}" y1="{ly}" x2="{}" y2="{ly}" stroke="{colour}" stroke-width="3"/><text x="{}" y="{}">{}</text>"#,
            lx + 18.0,
            lx + 24.0,
            ly + 4.0,
            escape(&line.label)
        );
    }
    svg.push_str("</svg>\n");
    svg
}

fn tick(value: f64) -> String {
    if value.abs() >= 100.0 || value == value.round() {
        format!("{value:.0}")
    } else {
        format!("{value:.2}")
    }
}

/// A heat map of counts with row and column labels.
pub fn heat_map(title: &str, rows: &[String], columns: &[String], counts: &[Vec<usize>]) -> String {
    let cell = 44.0;
    let left = 110.0;
    let top = 80.0;
    let width = left + cell * columns.len() as f64 + 20.0;
    let height = top + cell * rows.len() as f64 + 40.0;
    let max = counts.iter().flatten().copied().max().unwrap_or(1).max(1) as f64;
    let mut svg = String::new();
    let _ = write!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="12">"#
    );
    let _ = write!(svg, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = write!(
        svg,
        r#"<text x="12" y="22" font-size="15" font-weight="bold">{}</text><text x="{left}" y="{}" >predicted</text><text x="12" y="{}">true</text>"#,
        escape(title),
        top - 34.0,
        top - 8.0
    );
    for (c, label) in columns.iter().enumerate() {
        let _ = write!(
            svg,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            left + cell * (c as f64 + 0.5),
            top - 10.0,
            escape(label)
        );
    }
    for (r, label) in rows.iter().enumerate() {
        let y = top + cell * r as f64;
        let _ = write!(
            svg,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
            left - 8.0,
            y + cell / 2.0 + 4.0,
            escape(label)
        );
        for (c, &count) in counts[r].iter().enumerate() {
            let shade = 255.0 - 200.0 * count as f64 / max;
            let x = left + cell * c as f64;
            let text = if count as f64 > max / 2.0 {
                "white"
            } else {
                "black"
            };
            let _ = write!(
                svg,
                r##"<rect x="{x:.1}" y="{y:.1}" width="{cell}" height="{cell}" fill="rgb({0:.0},{0:.0},255)" stroke="#999"/><text x="{1:.1}" y="{2:.1}" text-anchor="middle" fill="{text}">{count}</text>"##,
                shade,
                x + cell / 2.0,
                y + cell / 2.0 + 4.0
            );
        }
    }
    svg.push_str("</svg>\n");
    svg
}
