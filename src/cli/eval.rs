//! `gaitkeeper eval`: run the evaluation protocols over a manifest and write a report folder.

use anyhow::{Result, anyhow};
use clap::Args;
use gaitkeeper::evaluation::{
    EvalOptions, Manifest, cross_format, cross_format_markdown, evaluate, load_bvh_walks,
    paper_table, read_wide_manifest, segment_configuration, wide_gallery, wide_gallery_markdown,
    write_report,
};
use gaitkeeper::model::TrainConfig;
use gaitkeeper::recognition::{Cohort, ScoreNormalisation};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::sync::Mutex;

/// Arguments of `eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// The manifest: which walks train, which test, which are impostors.
    #[arg(long, default_value = "data/manifests/cmu-walks.json")]
    manifest: PathBuf,
    /// Folder holding `subjects/SS/SS.asf` and `subjects/SS/SS_TT.amc[.gz]`.
    #[arg(long, default_value = "data/cmu")]
    data: PathBuf,
    /// Report folder (report.md, report.json, cmc.svg, det.svg, confusion.svg).
    #[arg(long, default_value = "reports/eval")]
    out: PathBuf,
    /// Only the default, the paper's settings and DTW on the main split; 5 cross-validation splits.
    #[arg(long)]
    quick: bool,
    /// Most cross-validation splits (default: all).
    #[arg(long)]
    splits: Option<usize>,
    /// Skip the open-set rotations.
    #[arg(long)]
    no_open_set: bool,
    /// Skip the probe-conditions protocol (short windows, 30 and 60 Hz, frozen joints).
    #[arg(long)]
    no_probe_conditions: bool,
    /// The wide-gallery manifest: every shipped person with enough walks enrolled, the rest never
    /// enrolled; every score normalisation side by side (`wide-gallery.md` in the report folder).
    #[arg(long, default_value = "data/manifests/cmu-wide.json")]
    wide_manifest: PathBuf,
    /// Skip the wide-gallery protocol.
    #[arg(long)]
    no_wide: bool,
    /// BVH conversions of manifest walks (`index.tsv` with subject, trial, file) for the
    /// cross-format protocol (`cross-format.md` in the report folder).
    #[arg(long, default_value = "data/cmu-bvh")]
    bvh_data: PathBuf,
    /// Skip the cross-format protocol.
    #[arg(long)]
    no_cross_format: bool,
    /// The normalisation whose wolf and lamb rates the wide-gallery report details.
    #[arg(long, default_value_t = ScoreNormalisation::default())]
    normalisation: ScoreNormalisation,
}

/// Runs `eval`.
pub fn run(args: &EvalArgs) -> Result<()> {
    let manifest = Manifest::read(&args.manifest).map_err(|e| anyhow!(e))?;
    let corpus = manifest.load(&args.data).map_err(|e| anyhow!(e))?;
    let options = EvalOptions {
        all_configurations: !args.quick,
        max_splits: args
            .splits
            .unwrap_or(if args.quick { 5 } else { usize::MAX }),
        open_set: !args.no_open_set,
        probe_conditions: !args.no_probe_conditions,
    };
    let bar = ProgressBar::new(1);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let last = Mutex::new(String::new());
    let progress = |what: &str, done: usize, total: usize| {
        if let Ok(mut last) = last.lock()
            && *last != what
        {
            *last = what.to_string();
            bar.set_message(what.to_string());
        }
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let report = evaluate(&manifest, &corpus, &options, &progress).map_err(|e| anyhow!(e))?;
    bar.finish_and_clear();
    write_report(&report, &args.out)?;
    println!("{}", paper_table(&report));
    if !args.no_wide {
        let wide = read_wide_manifest(&args.wide_manifest).map_err(|e| anyhow!(e))?;
        let corpus = wide.load(&args.data).map_err(|e| anyhow!(e))?;
        let result = wide_gallery(&wide, &corpus, Cohort::shipped(), &TrainConfig::default())
            .map_err(|e| anyhow!(e))?;
        let table = wide_gallery_markdown(&result, args.normalisation);
        std::fs::write(
            args.out.join("wide-gallery.md"),
            format!(
                "# Wide gallery: {}\n\n{}\n\nEach probe's scores use Z-norm statistics and a \
                 background model computed from the shipped cohort without the probe's person \
                 (leave-person-out), and each model's statistics leave out its own person.\n\n{table}",
                wide.name, wide.description
            ),
        )?;
        std::fs::write(
            args.out.join("wide-gallery.json"),
            serde_json::to_string_pretty(&result)?,
        )?;
        println!("{table}");
    }
    if !args.no_cross_format {
        let mut people = manifest.subjects();
        people.extend(manifest.impostors.iter().map(|i| i.subject.clone()));
        let bvh = load_bvh_walks(&args.bvh_data, &people).map_err(|e| anyhow!(e))?;
        let mut results = Vec::new();
        for (name, config) in [
            (
                "default (joint angles, segments beside)",
                TrainConfig::default(),
            ),
            ("segment directions", segment_configuration()),
        ] {
            results.extend(
                cross_format(&manifest, &corpus, &bvh, name, &config).map_err(|e| anyhow!(e))?,
            );
        }
        let table = cross_format_markdown(&results);
        std::fs::write(
            args.out.join("cross-format.md"),
            format!(
                "# Cross-format: enrolled from one format, identified from the other\n\n\
                 Subjects with a BVH of every walk ({}) are enrolled from their training walks \
                 in one format and probed with their test walks in the other; the other \
                 subjects are enrolled from AMC; never-enrolled people's walks in the probe \
                 format are the impostors. Decisions as `identify` makes them (ubm \
                 normalisation, default threshold, quality gate).\n\n{table}",
                results
                    .first()
                    .map(|r| r.crossed.join(", "))
                    .unwrap_or_default()
            ),
        )?;
        std::fs::write(
            args.out.join("cross-format.json"),
            serde_json::to_string_pretty(&results)?,
        )?;
        println!("{table}");
    }
    println!("report written to {}", args.out.join("report.md").display());
    Ok(())
}
