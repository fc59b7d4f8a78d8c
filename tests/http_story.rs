//! End to end over real HTTP: enroll four CMU subjects from three walks each, train, identify their
//! other walks, reject never-enrolled people as `unknown`, restart on the same file, export and
//! import a bundle, erase a subject and find it gone from every answer.

#[path = "http_support.rs"]
mod support;

use serde_json::{Value, json};
use support::*;

const ENROLLED: [(&str, [&str; 3], [&str; 2]); 4] = [
    ("07", ["01", "02", "03"], ["04", "06"]),
    ("16", ["15", "16", "21"], ["22", "31"]),
    ("35", ["01", "02", "05"], ["07", "08"]),
    ("39", ["01", "02", "03"], ["04", "05"]),
];
const STRANGERS: [(&str, &str); 4] = [("02", "01"), ("05", "01"), ("06", "01"), ("10", "04")];

async fn identify(server: &Server, http: &reqwest::Client, ss: &str, tt: &str) -> Value {
    let response = http
        .post(server.url("/v1/identify?top_k=4"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(
            Some(asf(ss)),
            vec![(format!("{ss}_{tt}.amc.gz"), amc(ss, tt))],
        ))
        .send()
        .await
        .expect("identify");
    assert_eq!(response.status(), 200);
    response.json().await.expect("json")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn enroll_identify_restart_export_erase() {
    let dir = temp_dir("story");
    let db = dir.join("gaitkeeper.db");
    let http = client();
    let server = Server::start(Options::new(db.clone()));

    // Enroll: one subject, then all three walks in one upload (the first with its skeleton).
    for (ss, trials, _) in ENROLLED {
        let created = http
            .post(server.url("/v1/subjects"))
            .bearer_auth(ADMIN_KEY)
            .json(&json!({"id": ss, "display_name": format!("Subject {ss}"), "consent_ref": "consent-2026-001", "retain_until": "2099-12-31"}))
            .send()
            .await
            .expect("create");
        assert_eq!(created.status(), 201);
        let walks = trials
            .iter()
            .map(|tt| (format!("{ss}_{tt}.amc.gz"), amc(ss, tt)))
            .collect();
        let upload = http
            .post(server.url(&format!("/v1/subjects/{ss}/samples")))
            .bearer_auth(ADMIN_KEY)
            .multipart(walk_form(Some(asf(ss)), walks))
            .send()
            .await
            .expect("upload");
        assert_eq!(upload.status(), 201);
        let upload: Value = upload.json().await.expect("json");
        assert_eq!(
            upload["samples"].as_array().map(Vec::len),
            Some(3),
            "{upload}"
        );
        assert_eq!(upload["samples"][0]["quality"]["channels"], 56);
        assert_eq!(upload["samples"][0]["quality"]["layout_ok"], true);
    }

    // Train all four: 202 + Location, then poll.
    let mut locations = Vec::new();
    for (ss, _, _) in ENROLLED {
        let started = http
            .post(server.url(&format!("/v1/subjects/{ss}/train")))
            .bearer_auth(ADMIN_KEY)
            .send()
            .await
            .expect("train");
        assert_eq!(started.status(), 202);
        let location = started.headers()["location"]
            .to_str()
            .expect("location")
            .to_string();
        locations.push(location);
    }
    for location in &locations {
        let job = wait_for_job(&server, &http, location).await;
        assert_eq!(job["state"], "succeeded", "{job}");
        assert_eq!(job["model_version"], 1);
    }
    let models: Value = http
        .get(server.url("/v1/subjects/07/models"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("models")
        .json()
        .await
        .expect("json");
    assert_eq!(models["active_version"], 1);
    assert!(models["models"][0]["fit_report"].is_object(), "{models}");

    // Their other walks are recognised.
    for (ss, _, probes) in ENROLLED {
        for tt in probes {
            let answer = identify(&server, &http, ss, tt).await;
            assert_eq!(answer["decision"], "match", "{ss}_{tt}: {answer}");
            assert_eq!(answer["subject_id"], ss, "{ss}_{tt}: {answer}");
            assert_eq!(answer["gallery_size"], 4);
            assert_eq!(answer["candidates"][0]["model_version"], 1);
        }
    }
    // Never-enrolled people are unknown.
    for (ss, tt) in STRANGERS {
        let answer = identify(&server, &http, ss, tt).await;
        assert_eq!(answer["decision"], "unknown", "{ss}_{tt}: {answer}");
        assert!(answer["subject_id"].is_null());
    }
    // A per-request threshold override is applied and reported.
    let lenient = http
        .post(server.url("/v1/identify?threshold=-1000000"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(
            Some(asf("02")),
            vec![("p.amc.gz".into(), amc("02", "01"))],
        ))
        .send()
        .await
        .expect("identify");
    let lenient: Value = lenient.json().await.expect("json");
    assert_eq!(lenient["threshold"], -1000000.0);
    assert_eq!(lenient["decision"], "match");

    // Verify with the stored skeleton (AMC only).
    let verified = verify(
        &server,
        &http,
        "39",
        walk_form(None, vec![("39_06.amc.gz".into(), amc("39", "06"))]),
    )
    .await;
    assert_eq!(verified["accepted"], true, "{verified}");
    let refused = verify(
        &server,
        &http,
        "39",
        walk_form(
            Some(asf("07")),
            vec![("07_07.amc.gz".into(), amc("07", "07"))],
        ),
    )
    .await;
    assert_eq!(refused["accepted"], false, "{refused}");

    // Generate: the walk streams in chunks and reads back with the subject's skeleton.
    let generated = http
        .post(server.url("/v1/subjects/39/generate"))
        .bearer_auth(ADMIN_KEY)
        .json(&serde_json::json!({"cycles": 3, "seed": 5}))
        .send()
        .await
        .expect("generate");
    assert_eq!(generated.status(), 200);
    let frames: usize = generated.headers()["x-frame-count"]
        .to_str()
        .unwrap()
        .parse()
        .unwrap();
    let text = generated.text().await.expect("body");
    let skeleton =
        gaitkeeper::mocap::parse_asf_str(&String::from_utf8(asf("39")).unwrap()).unwrap();
    let motion = gaitkeeper::mocap::parse_amc_str(&text, &skeleton).expect("generated AMC parses");
    assert_eq!(motion.frames(), frames);
    assert!(frames > 150, "{frames} frames for 3 cycles");
    let generate_text = |body: Value| {
        let request = http
            .post(server.url("/v1/subjects/39/generate"))
            .bearer_auth(ADMIN_KEY)
            .json(&body);
        async move {
            let answer = request.send().await.expect("generate");
            answer.text().await.expect("body")
        }
    };
    let again = generate_text(serde_json::json!({"cycles": 3, "seed": 5})).await;
    assert_eq!(again, text, "the same seed gives the same walk");
    let smooth = generate_text(serde_json::json!({"cycles": 3, "seed": 5, "smooth": true})).await;
    let smooth = gaitkeeper::mocap::parse_amc_str(&smooth, &skeleton).expect("smooth AMC parses");
    assert_eq!(smooth.frames(), frames, "smooth changes no timing");
    assert_ne!(
        smooth.values(),
        motion.values(),
        "smooth leaves the jitter out"
    );
    let ndjson = http
        .post(server.url("/v1/subjects/39/generate"))
        .bearer_auth(ADMIN_KEY)
        .json(&serde_json::json!({"cycles": 2, "seed": 1, "format": "ndjson", "method": "paper"}))
        .send()
        .await
        .expect("generate");
    assert_eq!(ndjson.headers()["content-type"], "application/x-ndjson");
    let lines: Vec<Value> = ndjson
        .text()
        .await
        .expect("body")
        .lines()
        .map(|line| serde_json::from_str(line).expect("json line"))
        .collect();
    assert!(
        lines.len() > 2 && lines[0]["joints"].is_array(),
        "{}",
        lines[0]
    );

    // Export a bundle while the server runs.
    let bundle: Value = http
        .get(server.url("/v1/subjects/35/export"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("export")
        .json()
        .await
        .expect("json");
    assert!(
        bundle["checksum"]
            .as_str()
            .is_some_and(|c| c.starts_with("sha256:"))
    );

    // Restart on the same file: same registry.
    server.stop();
    let server = Server::start(Options::new(db.clone()));
    let ready: Value = http
        .get(server.url("/health/ready"))
        .send()
        .await
        .expect("ready")
        .json()
        .await
        .expect("json");
    assert_eq!(ready["registry_models"], 4);
    let again = identify(&server, &http, "16", "22").await;
    assert_eq!(again["subject_id"], "16", "{again}");

    // Erase 35: the answer says what went; it is gone from every answer.
    let erased = http
        .delete(server.url("/v1/subjects/35"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("delete");
    assert_eq!(erased.status(), 200);
    let erased: Value = erased.json().await.expect("json");
    assert_eq!(erased["samples"], 3, "{erased}");
    assert_eq!(erased["model_versions"], 1);
    assert_eq!(erased["registry_entry"], true);
    for path in [
        "/v1/subjects/35",
        "/v1/subjects/35/samples",
        "/v1/subjects/35/models",
        "/v1/subjects/35/models/1",
        "/v1/subjects/35/export",
    ] {
        let response = http
            .get(server.url(path))
            .bearer_auth(ADMIN_KEY)
            .send()
            .await
            .expect("get");
        problem(response, 404, "not-found").await;
    }
    let list: Value = http
        .get(server.url("/v1/subjects"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("list")
        .json()
        .await
        .expect("json");
    let ids: Vec<&str> = list["subjects"]
        .as_array()
        .expect("subjects")
        .iter()
        .filter_map(|s| s["id"].as_str())
        .collect();
    assert_eq!(ids, ["07", "16", "39"]);
    let probe = identify(&server, &http, "35", "09").await;
    assert!(
        probe["candidates"]
            .as_array()
            .expect("candidates")
            .iter()
            .all(|c| c["subject_id"] != "35"),
        "{probe}"
    );
    assert_eq!(probe["gallery_size"], 3);

    // Import the bundle: 35 is back with its model, and identified again.
    let imported = http
        .post(server.url("/v1/subjects/import"))
        .bearer_auth(ADMIN_KEY)
        .json(&bundle)
        .send()
        .await
        .expect("import");
    assert_eq!(imported.status(), 201);
    let probe = identify(&server, &http, "35", "09").await;
    assert_eq!(probe["subject_id"], "35", "{probe}");
    let mut damaged = bundle.clone();
    damaged["payload"] = Value::String(
        bundle["payload"]
            .as_str()
            .unwrap_or_default()
            .replace("Subject 35", "Subject 36"),
    );
    http.delete(server.url("/v1/subjects/35"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("delete");
    let refused = http
        .post(server.url("/v1/subjects/import"))
        .bearer_auth(ADMIN_KEY)
        .json(&damaged)
        .send()
        .await
        .expect("import");
    let body = problem(refused, 422, "invalid-request").await;
    assert_eq!(body["field"], "checksum");

    // The audit trail has enroll, train, identify, export and erasure, and no motion data.
    let audit: Value = http
        .get(server.url("/v1/audit?limit=500"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("audit")
        .json()
        .await
        .expect("json");
    let actions: Vec<&str> = audit["events"]
        .as_array()
        .expect("events")
        .iter()
        .filter_map(|e| e["action"].as_str())
        .collect();
    for action in [
        "subject.create",
        "sample.enroll",
        "model.train",
        "identify",
        "verify",
        "subject.export",
        "subject.erase",
        "subject.import",
    ] {
        assert!(actions.contains(&action), "missing {action} in {actions:?}");
    }
    assert!(
        !audit.to_string().contains("root"),
        "audit must not hold motion data"
    );
    server.stop();
}
