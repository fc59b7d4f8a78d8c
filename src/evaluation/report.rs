//! Writing an evaluation report: Markdown for people, JSON for programs, SVG pictures.

use super::protocols::{MainSplitResult, Report};
use super::rates::Proportion;
use super::svg::{Axes, Series, heat_map, line_chart};
use std::fmt::Write as _;
use std::path::Path;

/// The paper's published counts: (setting, training right of 12, unseen right of 16).
pub const PAPER_RESULTS: [(&str, usize, usize); 2] =
    [("paper spherical", 6, 10), ("paper PPCA", 9, 13)];

/// Writes `report.md`, `report.json`, `cmc.svg`, `det.svg` and `confusion.svg` into `dir`.
pub fn write_report(report: &Report, dir: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    std::fs::write(dir.join("report.md"), markdown(report))?;
    let json = serde_json::to_string_pretty(report).map_err(std::io::Error::other)?;
    std::fs::write(dir.join("report.json"), json)?;
    std::fs::write(dir.join("cmc.svg"), cmc_chart(report))?;
    if let Some(conditions) = &report.probe_conditions {
        std::fs::write(
            dir.join("probe_conditions.svg"),
            super::probe_conditions::probe_conditions_chart(conditions),
        )?;
    }
    if let Some(svg) = det_chart(report) {
        std::fs::write(dir.join("det.svg"), svg)?;
    }
    if let Some(result) = report
        .main_split
        .iter()
        .find(|r| r.name.starts_with("default"))
    {
        let c = &result.confusion;
        let svg = heat_map(
            &format!(
                "Confusion, {} (threshold {})",
                result.name, report.threshold
            ),
            &c.truths,
            &c.predictions,
            &c.counts,
        );
        std::fs::write(dir.join("confusion.svg"), svg)?;
    }
    Ok(())
}

fn count(p: &Proportion) -> String {
    format!("{}/{}", p.successes, p.trials)
}

fn percent(p: &Proportion) -> String {
    format!(
        "{:.1}% [{:.1}, {:.1}]",
        100.0 * p.rate,
        100.0 * p.low,
        100.0 * p.high
    )
}

/// The headline table in the paper's format: our counts beside the published ones.
pub fn paper_table(report: &Report) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "| setting | training walks | unseen walks | paper: training | paper: unseen |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|");
    for result in &report.main_split {
        let published = PAPER_RESULTS
            .iter()
            .find(|(name, _, _)| *name == result.name);
        let is_headline =
            published.is_some() || result.name.starts_with("default") || result.name == "DTW 1-NN";
        if !is_headline {
            continue;
        }
        let (paper_train, paper_unseen) = match published {
            Some((_, train, unseen)) => (format!("{train}/12"), format!("{unseen}/16")),
            None => ("–".into(), "–".into()),
        };
        let _ = writeln!(
            out,
            "| {} | {} | {} | {paper_train} | {paper_unseen} |",
            result.name,
            count(&result.training),
            count(&result.unseen)
        );
    }
    out
}

/// The whole report as Markdown.
pub fn markdown(report: &Report) -> String {
    let mut out = String::new();
    let m = &report.manifest;
    let _ = writeln!(out, "# Evaluation: {}\n\n{}\n", m.name, m.description);
    let _ = writeln!(
        out,
        "Gallery: {} subjects; decision threshold {} (normalised score); chance rank-1 {:.1}%.\n",
        m.enrolled.len(),
        report.threshold,
        100.0 * report.chance
    );
    let _ = writeln!(out, "## Main split\n");
    for s in &m.enrolled {
        let _ = writeln!(
            out,
            "- {}: train {}; test {}",
            s.subject,
            s.train.join(", "),
            s.test.join(", ")
        );
    }
    let impostors: Vec<String> = m.impostors.iter().flat_map(|i| i.walks.clone()).collect();
    let _ = writeln!(out, "- never enrolled: {}\n", impostors.join(", "));
    let _ = writeln!(out, "### In the paper's format\n\n{}", paper_table(report));
    let _ = writeln!(out, "### Every configuration\n");
    let _ = writeln!(
        out,
        "| configuration | training rank-1 | unseen rank-1 (Wilson 95%) | MRR | unseen accepted | never-enrolled rejected | train ms/subject | score ms/probe |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|");
    for r in &report.main_split {
        let _ = writeln!(out, "{}", main_row(r));
    }
    if !report.cross_validation.is_empty() {
        let _ = writeln!(out, "\n## Cross-validation\n");
        let _ = writeln!(
            out,
            "Every way to choose {} training walks per subject; the other walks are probes.\n",
            m.train_walks
        );
        let _ = writeln!(
            out,
            "| configuration | splits | mean unseen rank-1 | std | min | max | pooled (Wilson 95%) |"
        );
        let _ = writeln!(out, "|---|---|---|---|---|---|---|");
        for cv in &report.cross_validation {
            let _ = writeln!(
                out,
                "| {} | {} | {:.1}% | {:.1} | {:.1}% | {:.1}% | {} = {} |",
                cv.name,
                cv.splits,
                100.0 * cv.mean,
                100.0 * cv.std,
                100.0 * cv.min,
                100.0 * cv.max,
                count(&cv.pooled),
                percent(&cv.pooled)
            );
        }
    }
    if let Some(open) = &report.open_set {
        let v = &open.verification;
        let _ = writeln!(out, "\n## Open set ({})\n", open.name);
        let _ = writeln!(
            out,
            "Each enrolled subject is left out of the gallery in turn; its walks and the never-enrolled walks are non-mated probes.\n"
        );
        let _ = writeln!(
            out,
            "- verification: EER {:.2}%, FNMR at FMR 1% {:.2}% ({} genuine, {} impostor comparisons)",
            100.0 * v.eer,
            100.0 * v.fnmr_at_fmr_1pct,
            v.genuine,
            v.impostor
        );
        let dirs: Vec<String> = open
            .dir_at_far
            .iter()
            .map(|(far, dir)| format!("DIR {:.1}% at FAR {:.0}%", 100.0 * dir, 100.0 * far))
            .collect();
        let _ = writeln!(
            out,
            "- open-set identification: {} ({} mated, {} non-mated probes)",
            dirs.join(", "),
            open.open_set.mated,
            open.open_set.non_mated
        );
        let _ = writeln!(
            out,
            "- at the default threshold: mated probes matched {} = {}; non-mated probes unknown {} = {}",
            count(&open.mated_matched),
            percent(&open.mated_matched),
            count(&open.non_mated_unknown),
            percent(&open.non_mated_unknown)
        );
        let _ = writeln!(
            out,
            "- with this few comparisons the EER is coarse: one error moves it by about {:.1} points",
            100.0 / v.genuine.max(1) as f64
        );
    }
    if !report.comparisons.is_empty() {
        let _ = writeln!(out, "\n## Paired comparisons (exact McNemar)\n");
        let _ = writeln!(
            out,
            "| first | second | probes | only first right | only second right | p |"
        );
        let _ = writeln!(out, "|---|---|---|---|---|---|");
        for c in &report.comparisons {
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {:.3} |",
                c.first,
                c.second,
                c.probes,
                c.mcnemar.only_first_right,
                c.mcnemar.only_second_right,
                c.mcnemar.p_value
            );
        }
    }
    if let Some(conditions) = &report.probe_conditions {
        out.push_str(&super::probe_conditions::probe_conditions_markdown(
            conditions,
        ));
    }
    let _ = writeln!(
        out,
        "\nPictures: `cmc.svg`, `det.svg`, `confusion.svg`. Every number: `report.json`."
    );
    out
}

fn main_row(r: &MainSplitResult) -> String {
    let optional = |p: &Option<Proportion>| p.as_ref().map_or("–".to_string(), count);
    format!(
        "| {} | {} | {} = {} | {:.3} | {} | {} | {:.0} | {:.1} |",
        r.name,
        count(&r.training),
        count(&r.unseen),
        percent(&r.unseen),
        r.unseen_closed_set.mean_reciprocal_rank,
        optional(&r.genuine_accepted),
        optional(&r.impostors_rejected),
        r.train_ms_per_subject,
        r.score_ms_per_probe
    )
}

fn cmc_chart(report: &Report) -> String {
    let series: Vec<Series> = report
        .main_split
        .iter()
        .filter(|r| {
            r.name.starts_with("paper") || r.name.starts_with("default") || r.name == "DTW 1-NN"
        })
        .map(|r| Series {
            label: r.name.clone(),
            points: r
                .unseen_closed_set
                .cmc
                .iter()
                .enumerate()
                .map(|(k, rate)| ((k + 1) as f64, *rate))
                .collect(),
        })
        .collect();
    let ranks = report.manifest.enrolled.len() as f64;
    line_chart(
        &Axes {
            title: "CMC, unseen walks (main split)".into(),
            x_label: "rank".into(),
            y_label: "identification rate".into(),
            x_range: (1.0, ranks.max(2.0)),
            y_range: (0.0, 1.0),
            steps: false,
            integer_x: true,
        },
        &series,
    )
}

fn det_chart(report: &Report) -> Option<String> {
    let open = report.open_set.as_ref()?;
    let points = open
        .verification
        .curve
        .iter()
        .map(|p| (p.fmr, p.fnmr))
        .collect();
    Some(line_chart(
        &Axes {
            title: format!("DET, leave-one-subject-out ({})", open.name),
            x_label: "false match rate".into(),
            y_label: "false non-match rate".into(),
            x_range: (0.0, 1.0),
            y_range: (0.0, 1.0),
            steps: false,
            integer_x: false,
        },
        &[Series {
            label: open.name.clone(),
            points,
        }],
    ))
}
