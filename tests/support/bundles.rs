//! Bundles for tests: a model of CMU subject 07 trained once per test binary, wrapped as a bundle
//! signed with a running server's key (so tests need not train through HTTP), or unsigned.
//! Included by tests with `#[path]`.
#![allow(dead_code)]

use gaitkeeper::model::TrainConfig;
use gaitkeeper::service::{BUNDLE_FORMAT, Service};
use serde_json::{Value, json};
use sha2::{Digest, Sha256};
use std::sync::OnceLock;

#[path = "../common/mod.rs"]
mod common;

/// The model of 07 trained on 07_01..03 (one EM run), as JSON.
pub fn model_07() -> &'static Value {
    static MODEL: OnceLock<Value> = OnceLock::new();
    MODEL.get_or_init(|| {
        let config = TrainConfig {
            restarts: 1,
            max_iter: 30,
            ..TrainConfig::default()
        };
        let model = common::train("07", &["01", "02", "03"], &config);
        serde_json::from_str(&model.to_json()).expect("model json")
    })
}

/// The ASF of 07 as text.
pub fn asf_07() -> String {
    std::fs::read_to_string(common::asf_path("07")).expect("asf")
}

/// The payload of a bundle of subject `id` holding `model` as version 1 (active).
pub fn payload(id: &str, model: &Value) -> Value {
    json!({
        "subject": {"id": id, "display_name": format!("Subject {id}"), "consent_ref": "c-1",
            "retain_until": null},
        "active_version": 1,
        "skeleton_asf": asf_07(),
        "models": [{"version": 1, "created_at": 1_760_000_000_000_i64, "pipeline": "test",
            "sample_ids": [], "model": model}],
    })
}

/// An unsigned bundle of `payload` with a correct checksum.
pub fn unsigned(payload: &Value) -> Value {
    let text = payload.to_string();
    json!({
        "format": BUNDLE_FORMAT,
        "checksum": format!("sha256:{:x}", Sha256::digest(text.as_bytes())),
        "payload": text,
    })
}

/// A bundle of `payload` signed with `service`'s key, as its own export would be.
pub fn signed(service: &Service, payload: &Value) -> Value {
    let mut bundle = unsigned(payload);
    let text = bundle["payload"].as_str().unwrap_or_default().to_string();
    bundle["signature"] = Value::String(service.bundle_keys().sign(BUNDLE_FORMAT, &text));
    bundle
}
