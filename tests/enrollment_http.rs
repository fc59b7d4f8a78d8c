//! Enrollment warnings over real HTTP: a subject whose samples hold another person's walk is
//! trained, and the job and the model version it produced both say which sample does not fit.

#[path = "http_support.rs"]
mod support;

use serde_json::{Value, json};
use support::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_job_and_the_version_report_a_sample_of_another_person() {
    let dir = temp_dir("enrollment");
    let server = Server::start(Options::new(dir.join("db.sqlite")));
    let http = client();
    let created = http
        .post(server.url("/v1/subjects"))
        .bearer_auth(ADMIN_KEY)
        .json(&json!({"id": "s7", "display_name": "Someone", "consent_ref": "c-1"}))
        .send()
        .await
        .expect("create");
    assert_eq!(created.status(), 201);
    let mut ids = Vec::new();
    for (ss, tt) in [("07", "01"), ("07", "02"), ("07", "03"), ("16", "15")] {
        let uploaded: Value = http
            .post(server.url("/v1/subjects/s7/samples"))
            .bearer_auth(ADMIN_KEY)
            .multipart(walk_form(
                Some(asf(ss)),
                vec![(format!("{ss}_{tt}.amc.gz"), amc(ss, tt))],
            ))
            .send()
            .await
            .expect("upload")
            .json()
            .await
            .expect("json");
        ids.push(
            uploaded["samples"][0]["id"]
                .as_str()
                .expect("id")
                .to_string(),
        );
    }
    let job = train(&server, &http, "s7").await;
    assert_eq!(job["state"], "succeeded", "{job}");
    let warnings = job["warnings"].as_array().expect("warnings");
    assert_eq!(warnings.len(), 1, "{job}");
    assert_eq!(warnings[0]["code"], "walk_mismatch");
    assert_eq!(warnings[0]["sample"], ids[3].as_str());
    assert!(
        warnings[0]["message"]
            .as_str()
            .expect("message")
            .contains(&ids[3])
    );

    let version = job["model_version"].as_i64().expect("version");
    let model: Value = http
        .get(server.url(&format!("/v1/subjects/s7/models/{version}")))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("model")
        .json()
        .await
        .expect("json");
    let enrollment = &model["enrollment"];
    assert_eq!(enrollment["warnings"], job["warnings"], "{model}");
    let samples = enrollment["samples"].as_array().expect("samples");
    assert_eq!(samples.len(), 4);
    for (sample, id) in samples.iter().zip(&ids) {
        assert_eq!(sample["name"], id.as_str());
        let kept: u64 = sample["kept"]
            .as_array()
            .expect("kept")
            .iter()
            .map(|r| r["end"].as_u64().expect("end") - r["start"].as_u64().expect("start"))
            .sum();
        assert!(
            kept * 100 >= sample["frames"].as_u64().expect("frames") * 95,
            "{sample}"
        );
    }
    server.stop();
}
