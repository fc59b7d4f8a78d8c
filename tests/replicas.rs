//! Real `gaitkeeper serve` processes: several replicas over one PostgreSQL (changes seen
//! everywhere within a second, a training job runs once, a job whose replica is killed finishes
//! on another one), and `kill -9` in the middle of a burst of enrollments on both back ends.

#[path = "support/backends.rs"]
mod backends;
#[path = "support/process.rs"]
mod process;

use process::{ADMIN_KEY, Replica, walks};
use serde_json::{Value, json};
use std::time::{Duration, Instant};

fn http() -> reqwest::Client {
    reqwest::Client::builder()
        .timeout(Duration::from_secs(120))
        .build()
        .expect("client")
}

async fn enroll(http: &reqwest::Client, at: &Replica, ss: &str, trials: &[&str]) {
    let created = http
        .post(at.url("/v1/subjects"))
        .bearer_auth(ADMIN_KEY)
        .json(&json!({"id": ss, "display_name": ss, "consent_ref": "c"}))
        .send()
        .await
        .expect("create");
    assert_eq!(created.status(), 201);
    let uploaded = http
        .post(at.url(&format!("/v1/subjects/{ss}/samples")))
        .bearer_auth(ADMIN_KEY)
        .multipart(walks(ss, trials))
        .send()
        .await
        .expect("upload");
    assert_eq!(uploaded.status(), 201);
}

async fn train(http: &reqwest::Client, at: &Replica, ss: &str) -> Value {
    let answer = http
        .post(at.url(&format!("/v1/subjects/{ss}/train")))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("train");
    assert_eq!(answer.status(), 202);
    answer.json().await.expect("job")
}

async fn job(http: &reqwest::Client, at: &Replica, id: &str) -> Value {
    http.get(at.url(&format!("/v1/jobs/{id}")))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("job")
        .json()
        .await
        .expect("json")
}

async fn finished(http: &reqwest::Client, at: &Replica, id: &str) -> Value {
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let job = job(http, at, id).await;
        if matches!(
            job["state"].as_str(),
            Some("succeeded" | "failed" | "cancelled")
        ) {
            return job;
        }
        assert!(Instant::now() < deadline, "job did not finish: {job}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// The subject ids among the candidates `at` ranks for walk `ss_tt`.
async fn candidates(http: &reqwest::Client, at: &Replica, ss: &str, tt: &str) -> Vec<String> {
    let answer: Value = http
        .post(at.url("/v1/identify?top_k=10&threshold=-1000000"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walks(ss, &[tt]))
        .send()
        .await
        .expect("identify")
        .json()
        .await
        .expect("json");
    answer["candidates"]
        .as_array()
        .map(|c| {
            c.iter()
                .filter_map(|c| c["subject_id"].as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default()
}

/// Waits (at most `within`) until `check` holds; returns how long it took.
async fn eventually<F, Fut>(within: Duration, mut check: F) -> Duration
where
    F: FnMut() -> Fut,
    Fut: std::future::Future<Output = bool>,
{
    let started = Instant::now();
    loop {
        if check().await {
            return started.elapsed();
        }
        assert!(started.elapsed() < within, "not seen within {within:?}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn replicas_share_one_postgres() {
    let Some(url) = backends::postgres_url("replicas").await else {
        return;
    };
    let http = http();
    let lease = [
        ("GAITKEEPER_JOB_LEASE_S", "1.5"),
        ("GAITKEEPER_JOB_POLL_MS", "100"),
    ];
    let a = Replica::start(&url, &lease).await;
    let b = Replica::start(&url, &lease).await;

    // Enroll on A; the same training asked of A and of B is one job, run once.
    enroll(&http, &a, "07", &["01", "02", "03"]).await;
    enroll(&http, &a, "16", &["15", "16", "21"]).await;
    let first = train(&http, &a, "07").await;
    let again = train(&http, &b, "07").await;
    assert_eq!(first["id"], again["id"], "one open job per subject");
    let done = finished(&http, &b, first["id"].as_str().unwrap()).await;
    assert_eq!(
        (done["state"].as_str(), done["model_version"].as_i64()),
        (Some("succeeded"), Some(1))
    );
    let job16 = train(&http, &b, "16").await;
    finished(&http, &a, job16["id"].as_str().unwrap()).await;
    let models: Value = http
        .get(a.url("/v1/subjects/07/models"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(
        models["models"].as_array().map(Vec::len),
        Some(1),
        "{models}"
    );

    // Both replicas identify with both models within a second.
    for replica in [&a, &b] {
        eventually(Duration::from_secs(1), || async {
            let found = candidates(&http, replica, "07", "04").await;
            found.first().map(String::as_str) == Some("07") && found.len() == 2
        })
        .await;
    }

    // Erase on B: gone from A's registry within a second.
    let erased = http
        .delete(b.url("/v1/subjects/07"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .unwrap();
    assert!(erased.status().is_success());
    let took = eventually(Duration::from_secs(1), || async {
        candidates(&http, &a, "07", "04").await == ["16"]
    })
    .await;
    println!("erasure reached the other replica in {took:?}");

    // A replica killed while training: the job finishes on another one after the lease.
    drop(b);
    enroll(&http, &a, "35", &["01", "02", "05"]).await;
    let slow = [("GAITKEEPER_TRAIN_RESTARTS", "6"), lease[0], lease[1]];
    let a_slow = Replica::start(&url, &slow).await;
    drop(a);
    let job35 = train(&http, &a_slow, "35").await;
    let id = job35["id"].as_str().unwrap().to_string();
    eventually(Duration::from_secs(30), || async {
        job(&http, &a_slow, &id).await["state"] == "running"
    })
    .await;
    a_slow.kill();
    let c = Replica::start(&url, &lease).await;
    let done = finished(&http, &c, &id).await;
    assert_eq!(done["state"], "succeeded", "{done}");
    assert_eq!(done["model_version"], 1, "{done}");
    eventually(Duration::from_secs(1), || async {
        candidates(&http, &c, "35", "07")
            .await
            .contains(&"35".to_string())
    })
    .await;
}

/// A burst of concurrent enrollments, `kill -9` in the middle, a restart: every acknowledged
/// subject and sample is there, and no subject is half-written.
async fn enrollments_survive_sigkill(url: &str) {
    let http = http();
    let server = Replica::start(url, &[]).await;
    let base = server.base.clone();
    let (acks, mut acked) = tokio::sync::mpsc::unbounded_channel::<(String, Vec<String>)>();
    let mut tasks = Vec::new();
    for i in 0..40 {
        let http = http.clone();
        let base = base.clone();
        let acks = acks.clone();
        tasks.push(tokio::spawn(async move {
            let id = format!("crash{i:02}");
            let created = http
                .post(format!("{base}/v1/subjects"))
                .bearer_auth(ADMIN_KEY)
                .json(&json!({"id": id, "display_name": id, "consent_ref": "c"}))
                .send()
                .await;
            if !matches!(&created, Ok(r) if r.status() == 201) {
                return;
            }
            acks.send((id.clone(), Vec::new())).ok();
            let uploaded = http
                .post(format!("{base}/v1/subjects/{id}/samples"))
                .bearer_auth(ADMIN_KEY)
                .multipart(walks("07", &["01", "02"]))
                .send()
                .await;
            let Ok(uploaded) = uploaded else { return };
            if uploaded.status() != 201 {
                return;
            }
            let Ok(body) = uploaded.json::<Value>().await else {
                return;
            };
            let samples = body["samples"]
                .as_array()
                .map(|s| {
                    s.iter()
                        .filter_map(|s| s["id"].as_str().map(str::to_string))
                        .collect()
                })
                .unwrap_or_default();
            acks.send((id, samples)).ok();
        }));
    }
    drop(acks);
    // Kill once about a third of the uploads were answered.
    let mut answered = Vec::new();
    while let Some(ack) = acked.recv().await {
        let uploads = answered
            .iter()
            .filter(|(_, s): &&(String, Vec<String>)| !s.is_empty())
            .count();
        answered.push(ack);
        if uploads >= 3 {
            server.kill();
            break;
        }
    }
    for task in tasks {
        task.await.ok();
    }
    while let Ok(ack) = acked.try_recv() {
        answered.push(ack);
    }
    assert!(
        answered.iter().any(|(_, s)| !s.is_empty()),
        "no upload was answered"
    );

    let server = Replica::start(url, &[]).await;
    for (id, samples) in &answered {
        let subject = http
            .get(server.url(&format!("/v1/subjects/{id}")))
            .bearer_auth(ADMIN_KEY)
            .send()
            .await
            .unwrap();
        assert_eq!(subject.status(), 200, "acknowledged subject {id} lost");
        let listed: Value = http
            .get(server.url(&format!("/v1/subjects/{id}/samples")))
            .bearer_auth(ADMIN_KEY)
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        let stored: Vec<String> = listed["samples"]
            .as_array()
            .map(|s| {
                s.iter()
                    .filter_map(|s| s["id"].as_str().map(str::to_string))
                    .collect()
            })
            .unwrap_or_default();
        for sample in samples {
            assert!(
                stored.contains(sample),
                "acknowledged sample {sample} of {id} lost"
            );
        }
        // An upload is all or nothing: both walks or neither.
        assert!(
            stored.is_empty() || stored.len() == 2,
            "{id} half-written: {stored:?}"
        );
    }
    println!(
        "{} answered writes ({} uploads) all survived kill -9",
        answered.len(),
        answered.iter().filter(|(_, s)| !s.is_empty()).count()
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn enrollments_survive_sigkill_on_sqlite() {
    enrollments_survive_sigkill(&backends::sqlite_url("crash")).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn enrollments_survive_sigkill_on_postgres() {
    let Some(url) = backends::postgres_url("crash").await else {
        return;
    };
    enrollments_survive_sigkill(&url).await;
}

/// Replicas started at once on a fresh database with the same bootstrap key all come up, and
/// agree on one bundle signing key.
async fn start_together(
    url: impl Fn(usize) -> std::pin::Pin<Box<dyn std::future::Future<Output = Option<String>>>>,
) {
    for round in 0..5 {
        let Some(url) = url(round).await else { return };
        let opens = (0..3).map(|_| {
            let mut config = gaitkeeper::service::ServiceConfig::new(url.clone());
            config.bootstrap_admin_key = Some(ADMIN_KEY.to_string());
            gaitkeeper::service::Service::open(config)
        });
        let services = futures_util::future::join_all(opens).await;
        let mut signing = Vec::new();
        for service in services {
            let service = service.unwrap_or_else(|e| panic!("round {round}: {e}"));
            signing.push(service.bundle_keys().signing().id.clone());
            assert!(service.authenticate(ADMIN_KEY, None).await.is_ok());
            service.close().await;
        }
        signing.dedup();
        assert_eq!(signing.len(), 1, "round {round}: {signing:?}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn replicas_start_together_on_postgres() {
    start_together(|round| {
        Box::pin(async move { backends::postgres_url(&format!("race{round}")).await })
    })
    .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn replicas_start_together_on_sqlite() {
    start_together(|round| {
        Box::pin(async move { Some(backends::sqlite_url(&format!("race{round}"))) })
    })
    .await;
}

/// SIGTERM while training: the process exits promptly and hands its job back, uncounted; the
/// next server takes it at once (no lease to wait for) and finishes it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_graceful_stop_hands_its_job_back() {
    let url = backends::sqlite_url("handback");
    let http = http();
    let lease = [
        ("GAITKEEPER_JOB_LEASE_S", "600"),
        ("GAITKEEPER_JOB_POLL_MS", "100"),
        ("GAITKEEPER_TRAIN_RESTARTS", "8"),
    ];
    let server = Replica::start(&url, &lease).await;
    enroll(&http, &server, "35", &["01", "02", "05"]).await;
    let job = train(&http, &server, "35").await;
    let id = job["id"].as_str().unwrap().to_string();
    eventually(Duration::from_secs(30), || async {
        job_state(&http, &server, &id).await == "running"
    })
    .await;
    let took = server.terminate();
    println!("SIGTERM during training: exited in {took:?}");
    assert!(took < Duration::from_secs(5), "exit took {took:?}");
    let store = gaitkeeper::store::Store::connect(&url)
        .await
        .expect("store");
    assert_eq!(store.job(&id).await.expect("job").state, "queued");
    assert_eq!(store.job_lease(&id).await.expect("lease"), (None, None, 0));
    store.close().await;
    let next = Replica::start(&url, &[lease[1]]).await;
    let done = finished(&http, &next, &id).await;
    assert_eq!(done["state"], "succeeded", "{done}");
}

async fn job_state(http: &reqwest::Client, at: &Replica, id: &str) -> String {
    job(http, at, id).await["state"]
        .as_str()
        .unwrap_or_default()
        .to_string()
}
