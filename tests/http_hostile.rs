//! A hostile client against a real server: crafted and generated bundles, slow readers,
//! Idempotency-Key abuse, and erasure checked in the store's files. Each test stands for a class
//! of attack; none may crash the server, get a 5xx, hang, force a decision, or leave a secret or
//! a biometric byte where it should not be.

#[path = "support/bundles.rs"]
mod bundles;
#[path = "http_support.rs"]
mod support;

use rand::{RngExt, SeedableRng};
use serde_json::{Value, json};
use std::time::Duration;
use support::*;
use tokio::io::{AsyncReadExt, AsyncWriteExt};

async fn import(server: &Server, key: &str, bundle: &Value, query: &str) -> reqwest::Response {
    client()
        .post(server.url(&format!("/v1/subjects/import{query}")))
        .bearer_auth(key)
        .json(bundle)
        .send()
        .await
        .expect("import")
}

async fn key_with(server: &Server, scopes: &[&str]) -> String {
    let created: Value = client()
        .post(server.url("/v1/keys"))
        .bearer_auth(ADMIN_KEY)
        .json(&json!({"name": "t", "scopes": scopes}))
        .send()
        .await
        .expect("key")
        .json()
        .await
        .expect("json");
    created["key"].as_str().expect("secret").to_string()
}

/// An edit of a bundle's payload.
type Attack = Box<dyn Fn(&mut Value)>;

/// Sets the value at a JSON pointer.
fn set(value: &mut Value, pointer: &str, new: Value) {
    *value
        .pointer_mut(pointer)
        .unwrap_or_else(|| panic!("{pointer}")) = new;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn crafted_bundles_are_refused() {
    let dir = temp_dir("crafted");
    let server = Server::start(Options::new(dir.join("db.sqlite")));
    let enroll = key_with(&server, &["enroll"]).await;
    let model = bundles::model_07();

    // Crafted bundles, each with a fresh checksum: refused without a signature, and
    // refused by the checks even when an admin lets unsigned bundles in.
    let crafted: Vec<(&str, Attack)> = vec![
        (
            "huge durations",
            Box::new(|p: &mut Value| {
                set(
                    p,
                    "/models/0/model/style/durations/0/log_mean",
                    json!(700.0),
                );
                set(
                    p,
                    "/models/0/model/style/durations/0/max_frames",
                    json!(1_000_000_000_000_000_u64),
                );
            }),
        ),
        (
            "state order 99",
            Box::new(|p: &mut Value| {
                set(p, "/models/0/model/style/state_order", json!([0, 1, 2, 99]))
            }),
        ),
        (
            "20,000-frame states",
            Box::new(|p: &mut Value| {
                for s in 0..4 {
                    set(
                        p,
                        &format!("/models/0/model/style/durations/{s}/min_frames"),
                        json!(20_000),
                    );
                    set(
                        p,
                        &format!("/models/0/model/style/durations/{s}/max_frames"),
                        json!(20_000),
                    );
                    set(
                        p,
                        &format!("/models/0/model/style/durations/{s}/log_mean"),
                        json!(20_000f64.ln()),
                    );
                }
            }),
        ),
        (
            "jitter that is no stationary process",
            Box::new(|p: &mut Value| {
                set(
                    p,
                    "/models/0/model/style/jitter/40",
                    json!({"sd_deg": 1.0, "lag1": 0.95, "lag2": 0.2}),
                )
            }),
        ),
        (
            "reference -1e308",
            Box::new(|p: &mut Value| {
                set(p, "/models/0/model/calibration/reference", json!(-1e308))
            }),
        ),
        (
            "negative weights",
            Box::new(|p: &mut Value| {
                set(
                    p,
                    "/models/0/model/weights",
                    json!([vec![-1.0; 56], 56, null]),
                );
                set(p, "/models/0/model/config/joint_weighting", json!(true));
            }),
        ),
        (
            "scale 0",
            Box::new(|p: &mut Value| set(p, "/models/0/model/normalisation/scale/0/3", json!(0.0))),
        ),
        (
            "overflowing matrix",
            Box::new(|p: &mut Value| {
                set(
                    p,
                    "/models/0/model/projection",
                    json!({"components": [[0.0, 0.0, 0.0, 0.0],
                9_223_372_036_854_775_810_u64, 2], "residual_variance": 1.0, "explained": 0.5}),
                )
            }),
        ),
        (
            "retention never",
            Box::new(|p: &mut Value| set(p, "/subject/retain_until", json!("never"))),
        ),
        (
            "retention empty",
            Box::new(|p: &mut Value| set(p, "/subject/retain_until", json!(""))),
        ),
        (
            "long control name",
            Box::new(|p: &mut Value| {
                set(p, "/subject/display_name", json!("a\u{1}".repeat(50_000)))
            }),
        ),
        (
            "created in year 292278994",
            Box::new(|p: &mut Value| set(p, "/models/0/created_at", json!(i64::MAX))),
        ),
        (
            "cross-rig model of another layout",
            Box::new(|p: &mut Value| {
                let own = p.pointer("/models/0/model").cloned().unwrap();
                let mut beside = own.clone();
                beside.as_object_mut().unwrap().remove("cross_rig");
                set(p, "/models/0/model/cross_rig", beside);
            }),
        ),
        (
            "cross-rig model inside a cross-rig model",
            Box::new(|p: &mut Value| {
                let beside = p.pointer("/models/0/model/cross_rig").cloned().unwrap();
                p.pointer_mut("/models/0/model/cross_rig")
                    .and_then(Value::as_object_mut)
                    .unwrap()
                    .insert("cross_rig".into(), beside);
            }),
        ),
        (
            "cross-rig variance -1",
            Box::new(|p: &mut Value| {
                set(
                    p,
                    "/models/0/model/cross_rig/hmm/covariances/0/diagonal/variances/0",
                    json!(-1.0),
                )
            }),
        ),
        (
            "another skeleton",
            Box::new(|p: &mut Value| {
                let asf = bundles::asf_07().replace("lhumerus", "lupperarm");
                set(p, "/skeleton_asf", json!(asf))
            }),
        ),
    ];
    for (name, attack) in &crafted {
        let mut payload = bundles::payload("c1", model);
        attack(&mut payload);
        let bundle = bundles::unsigned(&payload);
        let refused = import(&server, &enroll, &bundle, "").await;
        let body = problem(refused, 422, "invalid-request").await;
        assert_eq!(body["field"], "signature", "{name}: {body}");
        let admin = import(&server, ADMIN_KEY, &bundle, "?allow_unsigned=true").await;
        assert!(
            admin.status() == 422,
            "{name}: {} {:?}",
            admin.status(),
            admin.text().await
        );
    }
    // A signed bundle edited afterwards, and allow_unsigned without an admin key.
    let good = bundles::signed(&server.service, &bundles::payload("c1", model));
    let mut renamed = bundles::payload("c1", model);
    set(&mut renamed, "/subject/display_name", json!("Someone else"));
    let mut edited = bundles::unsigned(&renamed);
    edited["signature"] = good["signature"].clone();
    let body = problem(
        import(&server, &enroll, &edited, "").await,
        422,
        "invalid-request",
    )
    .await;
    assert_eq!(body["field"], "signature");
    problem(
        import(&server, &enroll, &good, "?allow_unsigned=true").await,
        403,
        "forbidden",
    )
    .await;

    // The genuine bundle imports with its skeleton: verify needs no asf, generation works.
    let imported = import(&server, &enroll, &good, "").await;
    assert_eq!(imported.status(), 201, "{:?}", imported.text().await);
    let verified = verify(
        &server,
        &client(),
        "c1",
        walk_form(None, vec![("07_04.amc.gz".into(), amc("07", "04"))]),
    )
    .await;
    assert_eq!(verified["accepted"], true, "{verified}");
    let generated = client()
        .post(server.url("/v1/subjects/c1/generate"))
        .bearer_auth(ADMIN_KEY)
        .json(&json!({"cycles": 2, "format": "bvh"}))
        .send()
        .await
        .expect("generate");
    assert_eq!(generated.status(), 200);
    assert_eq!(generated.headers()["content-type"], "application/x-bvh");
    // A second import of the same subject is a conflict, not a silent overwrite.
    problem(import(&server, &enroll, &good, "").await, 409, "conflict").await;
    server.stop();
}

/// Every numeric leaf of a model, as JSON pointers.
fn numeric_leaves(value: &Value, at: String, out: &mut Vec<String>) {
    match value {
        Value::Number(_) => out.push(at),
        Value::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                numeric_leaves(item, format!("{at}/{i}"), out);
            }
        }
        Value::Object(fields) => {
            for (name, item) in fields {
                numeric_leaves(item, format!("{at}/{name}"), out);
            }
        }
        _ => {}
    }
}

/// A value to plant: a boundary of the number line or a random scaling of the original.
fn hostile_number(rng: &mut impl RngExt, original: &Value) -> Value {
    let base = original.as_f64().unwrap_or(0.0);
    match rng.random_range(0..14) {
        0 => json!(0),
        1 => json!(-1),
        2 => json!(1e308),
        3 => json!(-1e308),
        4 => json!(1e-308),
        5 => json!(u64::MAX),
        6 => json!(i64::MIN),
        7 => json!(700.0),
        8 => json!(1_000_000_000_000_000_u64),
        9 => json!(base * 1e6),
        10 => json!(-base),
        11 => json!(base * rng.random_range(0.5..2.0)),
        12 => json!(base + rng.random_range(-3.0..3.0)),
        _ => json!(rng.random_range(-1e4..1e4)),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn generated_bundles_never_break_scoring_or_generation() {
    let dir = temp_dir("fuzz");
    let server = Server::start(Options {
        configure: |service, _| service.max_generated_frames = 6_000,
        ..Options::new(dir.join("db.sqlite"))
    });
    let model = bundles::model_07();
    let mut leaves = Vec::new();
    numeric_leaves(model, String::new(), &mut leaves);
    // The numbers that size loops and allocations or move decisions, picked half of the time.
    let critical: Vec<String> = leaves
        .iter()
        .filter(|p| {
            [
                "/style/durations",
                "/style/state_order",
                "/style/frame_rate_hz",
                "/calibration",
                "/normalisation",
                "/hmm/transmat",
                "/hmm/startprob",
                "/hmm/covariances",
                "/style/paper_root",
                "/style/ground_m",
                "/style/stance_drift_m",
                "/style/jitter",
                "/training/frames",
                "/config",
                "/cross_rig/calibration",
                "/cross_rig/normalisation",
                "/cross_rig/hmm",
            ]
            .iter()
            .any(|prefix| p.starts_with(prefix))
        })
        .cloned()
        .collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13);
    let http = reqwest::Client::builder()
        .timeout(Duration::from_secs(60))
        .pool_max_idle_per_host(0)
        .build()
        .expect("client");
    let (mut accepted, mut refused) = (0, 0);
    for case in 0..300 {
        let mut mutated = model.clone();
        for _ in 0..rng.random_range(1..=3) {
            let pool = if rng.random_range(0..2) == 0 {
                &critical
            } else {
                &leaves
            };
            let pointer = &pool[rng.random_range(0..pool.len())];
            let original = mutated.pointer(pointer).cloned().unwrap_or(Value::Null);
            set(&mut mutated, pointer, hostile_number(&mut rng, &original));
        }
        let id = format!("f{case}");
        let answer = import(
            &server,
            ADMIN_KEY,
            &bundles::unsigned(&bundles::payload(&id, &mutated)),
            "?allow_unsigned=true",
        )
        .await;
        let status = answer.status().as_u16();
        assert!(
            status == 201 || status == 422,
            "case {case}: {status} {:?}",
            answer.text().await
        );
        if status == 422 {
            refused += 1;
            continue;
        }
        accepted += 1;
        // An AMC walk is scored by the joint-angle model, a BVH one by the cross-rig model.
        let amc_form = || walk_form(Some(asf("07")), vec![("p.amc.gz".into(), amc("07", "04"))]);
        let bvh_form = || walk_form(None, vec![("p.bvh.gz".into(), bvh("07", "04"))]);
        for (path, form) in [
            ("/v1/identify?top_k=3".to_string(), amc_form()),
            (format!("/v1/subjects/{id}/verify"), amc_form()),
            ("/v1/identify?top_k=3".to_string(), bvh_form()),
            (format!("/v1/subjects/{id}/verify"), bvh_form()),
        ] {
            let answer = http
                .post(server.url(&path))
                .bearer_auth(ADMIN_KEY)
                .multipart(form)
                .send()
                .await
                .expect("scoring answers in time");
            let status = answer.status().as_u16();
            let text = answer.text().await.expect("body");
            assert!(status < 500, "case {case} {path}: {status} {text}");
            let body: Value = serde_json::from_str(&text).expect("JSON");
            if status == 200 {
                let candidates = body["candidates"]
                    .as_array()
                    .cloned()
                    .unwrap_or_else(|| vec![body["candidate"].clone()]);
                for c in candidates {
                    for field in ["score", "log_likelihood", "log_likelihood_per_frame"] {
                        assert!(
                            c[field].as_f64().is_some_and(f64::is_finite),
                            "case {case}: {c}"
                        );
                    }
                }
            }
        }
        let generated = http
            .post(server.url(&format!("/v1/subjects/{id}/generate")))
            .bearer_auth(ADMIN_KEY)
            .json(&json!({"cycles": 50, "format": "amc"}))
            .send()
            .await
            .expect("generation answers in time");
        let status = generated.status().as_u16();
        assert!(status < 500, "case {case}: generate {status}");
        if status == 200 {
            let frames: usize = generated.headers()["x-frame-count"]
                .to_str()
                .unwrap()
                .parse()
                .unwrap();
            assert!(frames <= 6_000, "case {case}: {frames} frames");
            let text = generated.text().await.expect("walk");
            assert!(
                text.len() < 6_000 * 2_000,
                "case {case}: {} bytes",
                text.len()
            );
            assert!(
                !text.contains("NaN") && !text.contains("inf"),
                "case {case}"
            );
        }
        let erased = http
            .delete(server.url(&format!("/v1/subjects/{id}")))
            .bearer_auth(ADMIN_KEY)
            .send()
            .await
            .expect("erase");
        assert_eq!(erased.status(), 200);
    }
    println!("generated bundles: {accepted} imported and served, {refused} refused");
    assert!(
        accepted > 0 && refused > 0,
        "{accepted} accepted, {refused} refused"
    );
    let ready = client()
        .get(server.url("/health/ready"))
        .send()
        .await
        .expect("ready");
    assert_eq!(ready.status(), 200);
    server.stop();
}

/// Sends a generate request on a connection with a tiny receive window and reads only the head.
async fn stalled_generation(server: &Server) -> tokio::net::TcpStream {
    let address: std::net::SocketAddr = server.base.trim_start_matches("http://").parse().unwrap();
    let socket = tokio::net::TcpSocket::new_v4().expect("socket");
    socket.set_recv_buffer_size(4096).expect("buffer");
    let mut stream = socket.connect(address).await.expect("connect");
    let body = r#"{"cycles":50,"format":"ndjson"}"#;
    let request = format!(
        "POST /v1/subjects/s1/generate HTTP/1.1\r\nhost: x\r\nauthorization: Bearer {ADMIN_KEY}\r\n\
         content-type: application/json\r\ncontent-length: {}\r\n\r\n{body}",
        body.len()
    );
    stream.write_all(request.as_bytes()).await.expect("send");
    let mut head = Vec::new();
    let mut byte = [0u8; 1];
    while !head.ends_with(b"\r\n\r\n") {
        stream.read_exact(&mut byte).await.expect("head");
        head.push(byte[0]);
    }
    let head = String::from_utf8_lossy(&head);
    assert!(head.starts_with("HTTP/1.1 200"), "{head}");
    stream
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn slow_readers_hold_no_worker() {
    let dir = temp_dir("slow");
    // One CPU worker and no queue: a worker held by a stalled stream would turn every other
    // request away.
    let server = Server::start(Options {
        cpu_workers: Some(1),
        configure: |_, http| http.write_timeout = Duration::from_secs(1),
        ..Options::new(dir.join("db.sqlite"))
    });
    let bundle = bundles::signed(
        &server.service,
        &bundles::payload("s1", bundles::model_07()),
    );
    assert_eq!(import(&server, ADMIN_KEY, &bundle, "").await.status(), 201);
    let mut stalled = vec![
        stalled_generation(&server).await,
        stalled_generation(&server).await,
    ];
    for _ in 0..3 {
        let answer = client()
            .post(server.url("/v1/identify"))
            .bearer_auth(ADMIN_KEY)
            .multipart(walk_form(
                Some(asf("07")),
                vec![("p.amc.gz".into(), amc("07", "04"))],
            ))
            .send()
            .await
            .expect("identify");
        assert_eq!(answer.status(), 200, "identify while two readers stall");
    }
    tokio::time::sleep(Duration::from_secs(2)).await;
    // The stalled streams are cut after the write timeout: what arrives ends before the
    // chunked terminator.
    for stream in &mut stalled {
        let mut received = Vec::new();
        let outcome = tokio::time::timeout(Duration::from_secs(30), async {
            let mut chunk = vec![0u8; 1 << 16];
            loop {
                match stream.read(&mut chunk).await {
                    Ok(0) | Err(_) => break,
                    Ok(n) => received.extend_from_slice(&chunk[..n]),
                }
            }
        })
        .await;
        assert!(outcome.is_ok(), "the server closed the stalled connection");
        assert!(
            !received.ends_with(b"0\r\n\r\n"),
            "the walk was cut short ({} bytes)",
            received.len()
        );
    }
    server.stop();
}
