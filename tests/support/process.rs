//! `gaitkeeper serve` as a child process, for tests that kill it (`SIGKILL`) or run several
//! replicas. Included by tests with `#[path]`.
#![allow(dead_code)]

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The bootstrap admin key every test server starts with.
pub const ADMIN_KEY: &str =
    "gk_testadmin_00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff";

/// A running server process.
pub struct Replica {
    /// `http://127.0.0.1:PORT`.
    pub base: String,
    child: Child,
}

impl Replica {
    /// Starts `gaitkeeper serve` over `database_url` and waits until it is ready.
    pub async fn start(database_url: &str, extra_env: &[(&str, &str)]) -> Replica {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .expect("free port")
            .port();
        let mut command = Command::new(env!("CARGO_BIN_EXE_gaitkeeper"));
        command
            .args(["serve", "--bind", &format!("127.0.0.1:{port}")])
            .args(["--database-url", database_url, "--log-format", "text"])
            .env("GAITKEEPER_ADMIN_KEY", ADMIN_KEY)
            .env("GAITKEEPER_RATE_PER_S", "0")
            .env("GAITKEEPER_TRAIN_RESTARTS", "1")
            .env("GAITKEEPER_LOG", "warn")
            .stdout(Stdio::null())
            .stderr(Stdio::inherit());
        for (name, value) in extra_env {
            command.env(name, value);
        }
        let child = command.spawn().expect("spawn gaitkeeper serve");
        let replica = Replica {
            base: format!("http://127.0.0.1:{port}"),
            child,
        };
        let http = reqwest::Client::new();
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            if let Ok(answer) = http.get(replica.url("/health/ready")).send().await
                && answer.status() == 200
            {
                return replica;
            }
            assert!(Instant::now() < deadline, "server did not become ready");
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    /// A URL on this replica.
    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    /// SIGTERM, then waits for the process to exit; how long it took.
    pub fn terminate(mut self) -> Duration {
        let started = Instant::now();
        Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status()
            .ok();
        self.child.wait().ok();
        started.elapsed()
    }

    /// `kill -9`: no shutdown, no flush, nothing.
    pub fn kill(mut self) {
        self.child.kill().ok();
        self.child.wait().ok();
    }
}

impl Drop for Replica {
    fn drop(&mut self) {
        self.child.kill().ok();
        self.child.wait().ok();
    }
}

/// A CMU file's bytes, e.g. `cmu("07/07.asf")`.
pub fn cmu(relative: &str) -> Vec<u8> {
    std::fs::read(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("data/cmu/subjects")
            .join(relative),
    )
    .expect("CMU file")
}

/// A multipart upload of one subject's skeleton and walks `ss_tt`.
pub fn walks(ss: &str, trials: &[&str]) -> reqwest::multipart::Form {
    use reqwest::multipart::{Form, Part};
    let mut form = Form::new().part(
        "asf",
        Part::bytes(cmu(&format!("{ss}/{ss}.asf"))).file_name("skeleton.asf"),
    );
    for tt in trials {
        form = form.part(
            "amc",
            Part::bytes(cmu(&format!("{ss}/{ss}_{tt}.amc.gz")))
                .file_name(format!("{ss}_{tt}.amc.gz")),
        );
    }
    form
}
