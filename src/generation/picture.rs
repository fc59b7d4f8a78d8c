//! SVG pictures of walks: rows of stick figures (side view) at several phases of a cycle.

use nalgebra::Vector3;
use std::fmt::Write as _;

/// One row of the picture: a label and the poses (joint positions, metres) to draw left to right.
#[derive(Debug, Clone)]
pub struct FigureRow {
    /// Text at the left of the row.
    pub label: String,
    /// Poses to draw.
    pub poses: Vec<Vec<Vector3<f64>>>,
}

/// A side view: each pose is drawn with its root at the centre of its cell, looking along
/// `forward` (a horizontal unit direction), Y up. `parents[j]` links joint `j` to its parent.
pub fn stick_figures_svg(
    rows: &[FigureRow],
    parents: &[Option<usize>],
    forward: Vector3<f64>,
    title: &str,
) -> String {
    let cell_w = 140.0;
    let cell_h = 230.0;
    let scale = 110.0; // pixels per metre
    let label_w = 110.0;
    let columns = rows.iter().map(|r| r.poses.len()).max().unwrap_or(0);
    let width = label_w + cell_w * columns as f64 + 10.0;
    let height = 30.0 + cell_h * rows.len() as f64;
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(svg, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        svg,
        r#"<text x="8" y="18" font-size="14">{}</text>"#,
        escape(title)
    );
    for (r, row) in rows.iter().enumerate() {
        let top = 30.0 + cell_h * r as f64;
        let ground_y = top + cell_h - 20.0;
        let _ = writeln!(
            svg,
            r#"<text x="8" y="{:.1}">{}</text>"#,
            top + cell_h / 2.0,
            escape(&row.label)
        );
        let _ = writeln!(
            svg,
            r##"<line x1="{label_w}" y1="{ground_y:.1}" x2="{:.1}" y2="{ground_y:.1}" stroke="#bbb"/>"##,
            width - 10.0
        );
        for (c, pose) in row.poses.iter().enumerate() {
            let Some(root) = pose.first() else { continue };
            let centre = label_w + cell_w * (c as f64 + 0.5);
            let ground_m = pose
                .iter()
                .map(|p| p.y)
                .fold(f64::INFINITY, f64::min)
                .min(root.y - 0.9);
            let point = |p: &Vector3<f64>| {
                let along = (p - root).dot(&forward);
                (centre + scale * along, ground_y - scale * (p.y - ground_m))
            };
            for (j, parent) in parents.iter().enumerate() {
                let (Some(parent), Some(a)) = (parent, pose.get(j)) else {
                    continue;
                };
                let Some(b) = pose.get(*parent) else { continue };
                let (x1, y1) = point(b);
                let (x2, y2) = point(a);
                let _ = writeln!(
                    svg,
                    r##"<line x1="{x1:.1}" y1="{y1:.1}" x2="{x2:.1}" y2="{y2:.1}" stroke="{}" stroke-width="2" stroke-linecap="round"/>"##,
                    if r == 0 { "#1f4e9c" } else { "#b2401e" }
                );
            }
        }
    }
    svg.push_str("</svg>\n");
    svg
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
