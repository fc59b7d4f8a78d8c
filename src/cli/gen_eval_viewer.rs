//! The viewer's half of `gen-eval`: the generated-vs-real table of joint and root speeds,
//! per-frame steps, angular speeds, skating, penetration, range of motion and the two-sample test,
//! the acceptance checks, and the speed-profile chart.

use gaitkeeper::evaluation::{Axes, Series, line_chart};
use gaitkeeper::generation::metrics::{
    Paired, ViewerComparison, WalkFrames, joint_speed, watched_joints,
};
use gaitkeeper::mocap::{AngleUnit, Kinematics, MotionLayout, Skeleton};
use std::fmt::Write as _;

fn spread(p: &Paired, scale: f64, digits: usize) -> (String, String) {
    let f = |v: f64| {
        if v.is_finite() {
            format!("{:.digits$}", v * scale)
        } else {
            "–".into()
        }
    };
    let side = |s: &gaitkeeper::generation::metrics::Spread| {
        format!("{} / {} / {}", f(s.min), f(s.median), f(s.max))
    };
    (side(&p.real), side(&p.generated))
}

/// Appends the viewer table and the acceptance line of one subject.
pub fn write_markdown(md: &mut String, subject: &str, c: &ViewerComparison) {
    let _ = writeln!(
        md,
        "### Subject {subject}: what a viewer sees (min / median / max over walks)\n\n\
         | measure | real | ours |\n|---|---|---|"
    );
    let mut line = |name: &str, p: &Paired, scale: f64, digits: usize| {
        let (r, g) = spread(p, scale, digits);
        let _ = writeln!(md, "| {name} | {r} | {g} |");
    };
    for (joint, p) in &c.joint_peak_m_s {
        line(&format!("{joint} peak speed (m/s)"), p, 1.0, 2);
    }
    for (joint, p) in &c.joint_p99_m_s {
        line(&format!("{joint} p99 speed (m/s)"), p, 1.0, 2);
    }
    line("root speed mean (m/s)", &c.root_mean_m_s, 1.0, 2);
    line("root speed min (m/s)", &c.root_min_m_s, 1.0, 2);
    line("root speed max (m/s)", &c.root_max_m_s, 1.0, 2);
    line("root speed CV", &c.root_cv, 1.0, 3);
    line("largest per-frame step (cm)", &c.max_step_m, 100.0, 1);
    line("contact skating fraction", &c.skate_fraction, 1.0, 3);
    line("deepest penetration (cm)", &c.penetration_max_m, 100.0, 2);
    line("floating mean (cm)", &c.floating_mean_m, 100.0, 2);
    let _ = writeln!(
        md,
        "\nAngular speed, worst dof of ours vs the real maximum: peak {:.2}x ({}), p99 {:.2}x ({}). \
         Range of motion per dof: {} dofs of the worst real walk and {} of the worst generated walk \
         beyond 2 SD of the real cycles; furthest: {} {:.1}° vs real {:.1} ± {:.1}° (z = {:.1}). \
         Two-sample nearest-neighbour accuracy: {}.\n",
        c.angular_peak_ratio.1,
        c.angular_peak_ratio.0,
        c.angular_p99_ratio.1,
        c.angular_p99_ratio.0,
        c.rom_dofs_outside.0,
        c.rom_dofs_outside.1,
        c.rom_worst.dof,
        c.rom_worst.generated_deg,
        c.rom_worst.real_deg.0,
        c.rom_worst.real_deg.1,
        c.rom_worst.z,
        c.two_sample_accuracy
            .map_or("–".into(), |a| format!("{a:.3}")),
    );
    let _ = writeln!(
        md,
        "Acceptance: {}\n\n![speed profiles {subject}](speed_{subject}.svg)\n",
        c.checks()
            .iter()
            .map(|k| format!("{}: {}", k.name, if k.met { "met" } else { "**not met**" }))
            .collect::<Vec<_>>()
            .join("; ")
    );
}

/// One line of the acceptance table across subjects.
pub fn acceptance_row(subject: &str, c: &ViewerComparison) -> String {
    let toe = |list: &[(String, Paired)]| {
        let pick = |f: fn(&Paired) -> f64| {
            list.iter()
                .filter(|(j, _)| j.ends_with("toe"))
                .map(|(_, p)| f(p))
                .fold(0.0, f64::max)
        };
        format!(
            "{:.2} / {:.2}",
            pick(|p| p.generated.max),
            pick(|p| p.real.max)
        )
    };
    let mark = |name: &str| {
        c.checks()
            .iter()
            .find(|k| k.name.starts_with(name))
            .map_or("", |k| if k.met { "" } else { " ✗" })
    };
    format!(
        "| {subject} | {}{} | {}{} | {:.2}–{:.2} / {:.2}–{:.2}{} | {:.1} / {:.1}{} | {:.3} / {:.3}{} | {:.2} / {:.2}{} | {} / {}{} | {}{} |",
        toe(&c.joint_peak_m_s),
        mark("toe peak"),
        toe(&c.joint_p99_m_s),
        mark("toe p99"),
        c.root_min_m_s.generated.min,
        c.root_max_m_s.generated.max,
        c.root_min_m_s.real.min,
        c.root_max_m_s.real.max,
        mark("root"),
        100.0 * c.max_step_m.generated.max,
        100.0 * c.max_step_m.real.max,
        mark("per-frame"),
        c.skate_fraction.generated.median,
        c.skate_fraction.real.median,
        mark("skating"),
        100.0 * c.penetration_max_m.generated.max,
        100.0 * c.penetration_max_m.real.max,
        mark("penetration"),
        c.rom_dofs_outside.1,
        c.rom_dofs_outside.0,
        mark("ROM"),
        c.two_sample_accuracy
            .map_or("–".into(), |a| format!("{a:.2}")),
        mark("two-sample"),
    )
}

/// Header of [`acceptance_row`]'s table.
pub const ACCEPTANCE_HEADER: &str = "| subject | toe peak m/s (ours / real max) | toe p99 m/s | root speed range m/s (ours / real) | per-frame step cm | skating (median) | penetration cm | dofs beyond 2 SD (ours / worst real walk) | two-sample accuracy |\n|---|---|---|---|---|---|---|---|---|";

/// Right-toe and root speed over time of a real walk and a generated one (first `seconds`).
pub fn speed_profiles_svg(
    skeleton: &Skeleton,
    subject: &str,
    real: &WalkFrames,
    generated: &WalkFrames,
    seconds: f64,
) -> String {
    let layout = MotionLayout::for_skeleton(skeleton);
    let kinematics = Kinematics::new(skeleton, &layout);
    let toe = watched_joints(skeleton)
        .into_iter()
        .find(|(label, _)| label == "right toe")
        .map_or(0, |(_, j)| j);
    let mut series = Vec::new();
    let mut top: f64 = 1.0;
    for (label, walk) in [("real", real), ("ours", generated)] {
        let positions: Vec<_> = walk
            .frames
            .iter()
            .map(|f| kinematics.pose(f, AngleUnit::Degrees).positions)
            .collect();
        let rate = walk.frame_rate_hz;
        let frames = ((seconds * rate) as usize).min(positions.len());
        for (what, joint) in [("right toe", toe), ("root", 0)] {
            let speed = joint_speed(&positions[..frames], joint, rate);
            top = top.max(speed.iter().copied().fold(0.0, f64::max));
            series.push(Series {
                label: format!("{label}: {what}"),
                points: speed
                    .iter()
                    .enumerate()
                    .map(|(t, v)| (t as f64 / rate, *v))
                    .collect(),
            });
        }
    }
    line_chart(
        &Axes {
            title: format!("Subject {subject}: speed of the right toe and the root"),
            x_label: "time (s)".into(),
            y_label: "speed (m/s)".into(),
            x_range: (0.0, seconds),
            y_range: (0.0, (top * 1.1).ceil()),
            steps: false,
            integer_x: false,
        },
        &series,
    )
}
