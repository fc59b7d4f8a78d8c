//! BVH walks over HTTP: positions of a BVH part without an ASF, its errors with line and column,
//! and a subject enrolled, trained, identified and generated from BVH walks alone.

#[path = "http_support.rs"]
mod support;

use reqwest::multipart::{Form, Part};
use serde_json::{Value, json};
use support::*;

fn bvh_form(part: &str, bytes: Vec<u8>) -> Form {
    Form::new().part(
        part.to_string(),
        Part::bytes(bytes).file_name("walk.bvh.gz"),
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bvh_uploads_carry_their_own_skeleton() {
    let dir = temp_dir("bvh");
    let server = Server::start(Options::new(dir.join("db.sqlite")));
    let http = client();

    // By part name `bvh`, and sniffed in an `amc` part.
    for part in ["bvh", "amc"] {
        let response = http
            .post(server.url("/v1/positions"))
            .bearer_auth(ADMIN_KEY)
            .multipart(bvh_form(part, bvh("07", "01")))
            .send()
            .await
            .expect("send");
        assert_eq!(response.status(), 200, "{part}");
        let text = response.text().await.expect("body");
        let head: Value = serde_json::from_str(text.lines().next().expect("header")).expect("json");
        let joints: Vec<&str> = head["joints"]
            .as_array()
            .expect("joints")
            .iter()
            .filter_map(Value::as_str)
            .collect();
        assert!(joints.contains(&"LeftUpLeg"), "{joints:?}");
        assert_eq!(head["frame_count"], 316, "the T-pose frame is dropped");
    }

    let broken = b"HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Wrotation\n".to_vec();
    let response = http
        .post(server.url("/v1/positions"))
        .bearer_auth(ADMIN_KEY)
        .multipart(bvh_form("bvh", broken))
        .send()
        .await
        .expect("send");
    let body = problem(response, 422, "invalid-upload").await;
    assert_eq!(
        (body["line"].clone(), body["column"].clone()),
        (json!(5), json!(63)),
        "{body}"
    );
    assert_eq!(body["field"], "bvh", "{body}");
    assert_eq!(body["code"], "unknown-channel", "{body}");

    server.stop();
}

async fn create(http: &reqwest::Client, server: &Server, id: &str) {
    let created = http
        .post(server.url("/v1/subjects"))
        .bearer_auth(ADMIN_KEY)
        .json(&json!({"id": id, "display_name": "Someone", "consent_ref": "consent-2026-001"}))
        .send()
        .await
        .expect("create");
    assert_eq!(created.status(), 201);
}

async fn upload(
    http: &reqwest::Client,
    server: &Server,
    id: &str,
    asf: Option<Vec<u8>>,
    walks: Vec<(String, Vec<u8>)>,
) -> reqwest::Response {
    http.post(server.url(&format!("/v1/subjects/{id}/samples")))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(asf, walks))
        .send()
        .await
        .expect("upload")
}

async fn identify(http: &reqwest::Client, server: &Server, walk: Vec<u8>) -> Value {
    let response = http
        .post(server.url("/v1/identify"))
        .bearer_auth(ADMIN_KEY)
        .multipart(bvh_form("bvh", walk))
        .send()
        .await
        .expect("identify");
    assert_eq!(response.status(), 200);
    response.json().await.expect("json")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_subject_enrolled_from_bvh_is_identified_and_walks_on_its_rig() {
    let dir = temp_dir("bvh-enroll");
    let server = Server::start(Options::new(dir.join("db.sqlite")));
    let http = client();
    create(&http, &server, "b07").await;

    // BVH walks carry their rig: no `asf` part, and sending one is refused.
    let refused = upload(
        &http,
        &server,
        "b07",
        Some(asf("07")),
        vec![("07_01.bvh.gz".into(), bvh("07", "01"))],
    )
    .await;
    assert_eq!(
        problem(refused, 422, "invalid-request").await["field"],
        "asf"
    );
    let mixed = upload(
        &http,
        &server,
        "b07",
        None,
        vec![
            ("07_01.bvh.gz".into(), bvh("07", "01")),
            ("07_02.amc.gz".into(), amc("07", "02")),
        ],
    )
    .await;
    assert_eq!(problem(mixed, 422, "invalid-request").await["field"], "amc");

    let walks: Vec<(String, Vec<u8>)> = ["01", "02", "03"]
        .iter()
        .map(|tt| (format!("07_{tt}.bvh.gz"), bvh("07", tt)))
        .collect();
    let stored = upload(&http, &server, "b07", None, walks).await;
    assert_eq!(stored.status(), 201);
    let stored: Value = stored.json().await.expect("json");
    let samples = stored["samples"].as_array().expect("samples");
    assert_eq!(samples.len(), 3, "{stored}");
    assert_eq!(
        samples[0]["frames"], 316,
        "the T-pose frame is dropped: {stored}"
    );

    // The same person's AMC, or an ASF, on a subject whose walks are BVH: another rig.
    let amc_walk = upload(
        &http,
        &server,
        "b07",
        Some(asf("07")),
        vec![("07_04.amc.gz".into(), amc("07", "04"))],
    )
    .await;
    problem(amc_walk, 422, "layout-mismatch").await;
    let skeleton = http
        .put(server.url("/v1/subjects/b07/skeleton"))
        .bearer_auth(ADMIN_KEY)
        .body(asf("07"))
        .send()
        .await
        .expect("skeleton");
    problem(skeleton, 422, "layout-mismatch").await;

    // A stored BVH sample replays as positions.
    let sample = samples[0]["id"].as_str().expect("id");
    let positions = http
        .get(server.url(&format!("/v1/subjects/b07/samples/{sample}/positions")))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("positions");
    assert_eq!(positions.status(), 200);
    let text = positions.text().await.expect("body");
    let head: Value = serde_json::from_str(text.lines().next().expect("header")).expect("json");
    assert_eq!(head["frame_count"], 316, "{head}");

    let job = train(&server, &http, "b07").await;
    assert_eq!(job["state"], "succeeded", "{job}");
    for tt in ["04", "05", "06", "07"] {
        let answer = identify(&http, &server, bvh("07", tt)).await;
        assert_eq!(answer["decision"], "match", "07_{tt}: {answer}");
        assert_eq!(answer["subject_id"], "b07", "07_{tt}: {answer}");
    }
    for (ss, tt) in [("02", "01"), ("02", "02"), ("05", "01"), ("06", "01")] {
        let answer = identify(&http, &server, bvh(ss, tt)).await;
        assert_eq!(answer["decision"], "unknown", "{ss}_{tt}: {answer}");
    }
    // The model is on segment directions, so the same person's AMC walks are recognised too.
    for (ss, tt, expected) in [
        ("07", "04", Some("b07")),
        ("07", "07", Some("b07")),
        ("02", "01", None),
    ] {
        let answer: Value = http
            .post(server.url("/v1/identify"))
            .bearer_auth(ADMIN_KEY)
            .multipart(walk_form(
                Some(asf(ss)),
                vec![(format!("{ss}_{tt}.amc.gz"), amc(ss, tt))],
            ))
            .send()
            .await
            .expect("identify")
            .json()
            .await
            .expect("json");
        let decision = if expected.is_some() {
            "match"
        } else {
            "unknown"
        };
        assert_eq!(answer["decision"], decision, "{ss}_{tt} (AMC): {answer}");
        assert_eq!(
            answer["subject_id"].as_str(),
            expected,
            "{ss}_{tt} (AMC): {answer}"
        );
    }

    // Generated walks are on the subject's own rig.
    let generated = http
        .post(server.url("/v1/subjects/b07/generate"))
        .bearer_auth(ADMIN_KEY)
        .json(&json!({"cycles": 2, "seed": 3, "format": "bvh"}))
        .send()
        .await
        .expect("generate");
    assert_eq!(generated.status(), 200);
    let text = generated.text().await.expect("body");
    assert!(
        text.starts_with("HIERARCHY"),
        "{}",
        &text[..40.min(text.len())]
    );
    assert!(text.contains("JOINT LeftUpLeg"), "the BVH rig's joints");

    // A subject whose walks are AMC refuses BVH walks.
    create(&http, &server, "a07").await;
    let first = upload(
        &http,
        &server,
        "a07",
        Some(asf("07")),
        vec![("07_01.amc.gz".into(), amc("07", "01"))],
    )
    .await;
    assert_eq!(first.status(), 201);
    let bvh_walk = upload(
        &http,
        &server,
        "a07",
        None,
        vec![("07_02.bvh.gz".into(), bvh("07", "02"))],
    )
    .await;
    problem(bvh_walk, 422, "layout-mismatch").await;
    server.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_subject_enrolled_from_amc_is_identified_and_verified_from_bvh() {
    let dir = temp_dir("amc-enroll-bvh");
    let server = Server::start(Options::new(dir.join("db.sqlite")));
    let http = client();
    create(&http, &server, "a07").await;
    let walks: Vec<(String, Vec<u8>)> = ["01", "02", "03"]
        .iter()
        .map(|tt| (format!("07_{tt}.amc.gz"), amc("07", tt)))
        .collect();
    let stored = upload(&http, &server, "a07", Some(asf("07")), walks).await;
    assert_eq!(stored.status(), 201);
    let job = train(&server, &http, "a07").await;
    assert_eq!(job["state"], "succeeded", "{job}");

    // The default model is on the ASF's joint angles, with segment directions kept beside it
    // for walks of other rigs.
    for tt in ["04", "05", "06", "07"] {
        let answer = identify(&http, &server, bvh("07", tt)).await;
        assert_eq!(answer["decision"], "match", "07_{tt}: {answer}");
        assert_eq!(answer["subject_id"], "a07", "07_{tt}: {answer}");
        let pipeline = answer["pipeline"].as_str().expect("pipeline");
        assert!(pipeline.contains("joint-angles+segments"), "{pipeline}");
    }
    for (ss, tt) in [("02", "01"), ("02", "02"), ("05", "01"), ("06", "01")] {
        let answer = identify(&http, &server, bvh(ss, tt)).await;
        assert_eq!(answer["decision"], "unknown", "{ss}_{tt}: {answer}");
    }
    for (ss, tt, accepted) in [("07", "05", true), ("05", "01", false)] {
        let verified = verify(&server, &http, "a07", bvh_form("bvh", bvh(ss, tt))).await;
        assert_eq!(verified["accepted"], accepted, "{ss}_{tt}: {verified}");
    }
    server.stop();
}
