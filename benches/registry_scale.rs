//! The service with a large registry: `cargo bench --bench registry_scale`.
//!
//! For 1,000, 10,000 and 100,000 subjects (`GK_REGISTRY_SIZES` overrides), each in its own child
//! process: a fresh SQLite file with that many subjects, one model version each (the real models
//! of 07, 16, 35, 39 and synthetic subjects around them, stored as the service stores them: the
//! model JSON with its generation style in `models`, the compact form in `active_models`), the
//! file's pages dropped from the page cache (`posix_fadvise(DONTNEED)` through `dd
//! iflag=nocache`), then `Service::open` timed (migrations and registry load from a cold file),
//! the process's resident memory once open, and identify of a 410-frame walk (39_04, ASF + gzip
//! AMC bytes) through `Service::identify` (parse, screen, fetch and exactly re-score the
//! shortlist): p50 and p99 over repeated requests, and the first (cold cache) request.
//! `GK_REGISTRY_STRIPPED=1` stores the models without their generation style, as before.
//!
//! `GK_BUNDLES=N GK_BUNDLES_OUT=FILE` instead writes N signed bundles of such subjects, one per
//! line (`-` for standard output), for `POST /v1/gallery/import` (`scripts/gallery_import.sh`),
//! signed with the key `GK_BUNDLE_KEY` (`<id>:<hex>`, as `GAITKEEPER_BUNDLE_KEY` takes it).

#[path = "support/mod.rs"]
mod support;

use gaitkeeper::recognition::{CompactModel, Decision, Layouts};
use gaitkeeper::service::{IdentifyRequest, Service, ServiceConfig};
use std::time::Instant;

const KEY: &str = "gk_benchadmin_0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef";
const BATCH: usize = 2000;

fn main() {
    if let (Ok(count), Ok(out)) = (std::env::var("GK_BUNDLES"), std::env::var("GK_BUNDLES_OUT")) {
        write_bundles(count.parse().expect("count"), &out);
        return;
    }
    if let Ok(size) = std::env::var("GK_REGISTRY_ONE") {
        let size: usize = size.parse().expect("size");
        tokio::runtime::Builder::new_multi_thread()
            .enable_all()
            .build()
            .expect("runtime")
            .block_on(one(size));
        return;
    }
    println!(
        "| subjects | database MiB | start-up s | RSS MiB | first identify ms | identify p50 ms | p99 ms | top-1 |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|:---:|");
    for size in support::sizes("GK_REGISTRY_SIZES", &[1_000, 10_000, 100_000]) {
        let exe = std::env::current_exe().expect("exe");
        let status = std::process::Command::new(exe)
            .env("GK_REGISTRY_ONE", size.to_string())
            .status()
            .expect("child");
        assert!(status.success(), "size {size} failed");
    }
}

async fn one(size: usize) {
    let dir = std::env::temp_dir().join(format!("gk-registry-{}-{size}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let db = dir.join("gaitkeeper.db");
    let url = format!("sqlite://{}?mode=rwc", db.display());
    populate(&url, size).await;
    let db_mib = std::fs::metadata(&db).map_or(0.0, |m| m.len() as f64 / 1048576.0);
    support::drop_from_page_cache(&db);
    let mut mirror = db.as_os_str().to_os_string();
    mirror.push("-scoring");
    support::drop_from_page_cache(std::path::Path::new(&mirror));

    let mut config = ServiceConfig::new(url);
    config.bootstrap_admin_key = Some(KEY.to_string());
    config.rate_per_s = 0.0;
    let opened = Instant::now();
    let service = Service::open(config).await.expect("open");
    let startup_s = opened.elapsed().as_secs_f64();
    assert_eq!(service.registry().len(), size);
    let rss = support::rss_mib();

    let (asf, amc) = support::paths("39", "04");
    let request = IdentifyRequest {
        asf: Some(std::fs::read(asf).expect("asf")),
        amc: std::fs::read(amc).expect("amc"),
        top_k: 5,
        threshold: None,
        min_speed_m_s: None,
        normalisation: None,
    };
    let who = service.authenticate(KEY, None).await.expect("key");
    let runs = if size >= 100_000 { 20 } else { 50 };
    let mut times = Vec::new();
    let mut top = String::new();
    let mut first = 0.0;
    for run in 0..=runs {
        let t = Instant::now();
        let answer = service
            .identify(&who, request.clone(), None)
            .await
            .expect("identify");
        let ms = t.elapsed().as_secs_f64() * 1e3;
        if run == 0 {
            first = ms;
        } else {
            times.push(ms);
        }
        top = format!(
            "{} ({:?})",
            answer.candidates[0].subject_id,
            answer.decision == Decision::Match
        );
    }
    times.sort_by(f64::total_cmp);
    println!(
        "| {size} | {db_mib:.0} | {startup_s:.2} | {rss:.0} | {first:.0} | {:.1} | {:.1} | {top} |",
        support::percentile(&times, 0.5),
        support::percentile(&times, 0.99)
    );
    service.close().await;
    std::fs::remove_dir_all(&dir).ok();
}

/// Writes `size` subjects with one active model each, in large transactions (setup only).
async fn populate(url: &str, size: usize) {
    let store = gaitkeeper::store::Store::connect(url).await.expect("store");
    store.migrate().await.expect("migrate");
    store.close().await;
    let pool = sqlx::SqlitePool::connect(url).await.expect("pool");
    sqlx::query("PRAGMA synchronous = OFF")
        .execute(&pool)
        .await
        .expect("pragma");
    let real = if std::env::var("GK_REGISTRY_STRIPPED").is_ok() {
        support::real_models()
    } else {
        support::trained_models()
    };
    let layouts = Layouts::default();
    for start in (0..size).step_by(BATCH) {
        let mut tx = pool.begin().await.expect("tx");
        for index in start..(start + BATCH).min(size) {
            let model = support::member(&real, index);
            let id = model.subject.clone();
            let compact = CompactModel::of_model(&model, &layouts)
                .expect("diagonal")
                .to_bytes();
            sqlx::query(
                "INSERT INTO subjects (id, display_name, consent_ref, created_at, active_version) \
                 VALUES (?1, ?1, 'bench', 0, 1)",
            )
            .bind(&id)
            .execute(&mut *tx)
            .await
            .expect("subject");
            sqlx::query(
                "INSERT INTO models (subject_id, version, created_at, pipeline, sample_ids, \
                 model_json, fit_report_json) VALUES (?1, 1, 0, 'bench', '[]', ?2, '{}')",
            )
            .bind(&id)
            .bind(serde_json::to_string(&model).expect("json"))
            .execute(&mut *tx)
            .await
            .expect("model");
            // One subject at a time, as training and single imports write them.
            sqlx::query(
                "INSERT INTO active_models (subject_id, version, pipeline, compact) \
                 VALUES (?1, 1, 'bench', ?2)",
            )
            .bind(&id)
            .bind(compact)
            .execute(&mut *tx)
            .await
            .expect("entry");
        }
        tx.commit().await.expect("commit");
    }
    pool.close().await;
    // Written without the store, so its scoring mirror is rebuilt here, not in the timed open.
    let store = gaitkeeper::store::Store::connect(url).await.expect("store");
    let entries = futures_util::TryStreamExt::try_collect::<Vec<_>>(store.active_scoring())
        .await
        .expect("scoring mirror");
    assert_eq!(entries.len(), size);
    store.close().await;
}

/// Writes `count` signed bundles (one JSON line each) of gallery members to `out`.
fn write_bundles(count: usize, out: &str) {
    use gaitkeeper::service::{BUNDLE_FORMAT, BundleKey};
    use sha2::{Digest, Sha256};
    use std::io::Write;
    let key = BundleKey::parse(&std::env::var("GK_BUNDLE_KEY").expect("GK_BUNDLE_KEY"))
        .expect("bundle key");
    let real = support::trained_models();
    let skeletons: Vec<String> = ["07", "16", "35", "39"]
        .iter()
        .map(|s| std::fs::read_to_string(support::paths(s, "01").0).expect("asf"))
        .collect();
    let mut file: std::io::BufWriter<Box<dyn Write>> = std::io::BufWriter::new(if out == "-" {
        Box::new(std::io::stdout().lock())
    } else {
        Box::new(std::fs::File::create(out).expect("out"))
    });
    let started = Instant::now();
    for index in 0..count {
        let model = support::member(&real, index);
        let payload = serde_json::json!({
            "subject": {
                "id": model.subject,
                "display_name": format!("Subject {}", model.subject),
                "consent_ref": "bench/consent",
                "retain_until": null,
            },
            "active_version": 1,
            "skeleton_asf": skeletons[index % real.len()],
            "models": [{
                "version": 1,
                "created_at": 1_767_225_600_000_i64,
                "pipeline": "bench",
                "sample_ids": [],
                "model": model,
            }],
        })
        .to_string();
        let digest = Sha256::digest(payload.as_bytes());
        let checksum: String = digest.iter().map(|b| format!("{b:02x}")).collect();
        let bundle = serde_json::json!({
            "format": BUNDLE_FORMAT,
            "checksum": format!("sha256:{checksum}"),
            "signature": key.sign(BUNDLE_FORMAT, &payload),
            "payload": payload,
        });
        serde_json::to_writer(&mut file, &bundle).expect("write");
        file.write_all(b"\n").expect("write");
    }
    file.flush().expect("flush");
    eprintln!(
        "{count} bundles written to {out} in {:.1} s",
        started.elapsed().as_secs_f64()
    );
}
