//! The first start of `gaitkeeper serve` on an empty store without a key: one admin key and the
//! console's URL printed once, on one stderr line, never in the structured logs, never again.

#[path = "support/backends.rs"]
mod backends;

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

/// A running `serve` whose output lines arrive on channels.
struct Serve {
    child: Child,
    stdout: Receiver<String>,
    stderr: Receiver<String>,
}

impl Serve {
    fn start(data: &std::path::Path) -> Serve {
        let mut child = Command::new(env!("CARGO_BIN_EXE_gaitkeeper"))
            .env_remove("GAITKEEPER_DATABASE_URL")
            .env_remove("DATABASE_URL")
            .env_remove("GAITKEEPER_ADMIN_KEY")
            .env("GAITKEEPER_LOG", "info")
            .args(["serve", "--bind", "127.0.0.1:0", "--data"])
            .arg(data)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start serve");
        let lines = |stream: Box<dyn std::io::Read + Send>| {
            let (tx, rx) = channel();
            std::thread::spawn(move || {
                for line in BufReader::new(stream).lines().map_while(Result::ok) {
                    if tx.send(line).is_err() {
                        break;
                    }
                }
            });
            rx
        };
        let stdout = lines(Box::new(child.stdout.take().expect("stdout")));
        let stderr = lines(Box::new(child.stderr.take().expect("stderr")));
        Serve {
            child,
            stdout,
            stderr,
        }
    }

    /// Log lines until one contains `needle` (all of them, that one last).
    fn logs_until(&self, needle: &str) -> Vec<String> {
        let deadline = Instant::now() + Duration::from_secs(60);
        let mut seen = Vec::new();
        while Instant::now() < deadline {
            if let Ok(line) = self.stdout.recv_timeout(Duration::from_millis(100)) {
                let done = line.contains(needle);
                seen.push(line);
                if done {
                    return seen;
                }
            }
        }
        panic!("no log line with `{needle}` within 60 s: {seen:?}");
    }

    fn stderr_lines(&self) -> Vec<String> {
        self.stderr.try_iter().collect()
    }

    fn stop(mut self) -> Vec<String> {
        self.child.kill().ok();
        self.child.wait().ok();
        let mut rest: Vec<String> = self.stdout.iter().collect();
        rest.extend(self.stderr.iter());
        rest
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn first_start_prints_one_admin_key_and_the_console_url_once() {
    let data = backends::temp_dir("first-start").join("data");
    let serve = Serve::start(&data);
    let logs = serve.logs_until("listening");
    // The line is written right after the listening event.
    std::thread::sleep(Duration::from_millis(500));
    let stderr = serve.stderr_lines();
    let first: Vec<&String> = stderr
        .iter()
        .filter(|l| l.contains("first start"))
        .collect();
    assert_eq!(first.len(), 1, "{stderr:?}");
    let line = first[0];
    let key = line
        .split_whitespace()
        .find(|w| w.starts_with("gk_"))
        .expect("a key on the line");
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("http://127.0.0.1:"))
        .expect("the console URL on the line");
    assert!(url.ends_with('/'), "{line}");

    // The key works, as an admin's.
    let http = reqwest::Client::new();
    let keys = http
        .get(format!("{url}v1/keys"))
        .bearer_auth(key)
        .send()
        .await
        .expect("list keys");
    assert_eq!(keys.status(), 200);
    let console = http.get(url).send().await.expect("console");
    assert_eq!(console.status(), 200);

    let mut rest = serve.stop();
    rest.extend(logs);
    assert!(
        rest.iter().all(|l| !l.contains(key)),
        "the key appears beyond its one line"
    );

    // A second start finds the key: nothing is made or printed.
    let again = Serve::start(&data);
    again.logs_until("listening");
    std::thread::sleep(Duration::from_millis(500));
    let stderr = again.stderr_lines();
    let rest = again.stop();
    assert!(
        stderr
            .iter()
            .chain(&rest)
            .all(|l| !l.contains("first start") && !l.contains("gk_")),
        "{stderr:?} {rest:?}"
    );
}
