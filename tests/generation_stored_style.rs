//! A trained model's generation style is stored at single precision: its JSON carries at most
//! nine significant digits a number, reading the file back gives the same style, and the model
//! generates the same walk from memory as from its file.

mod common;

use gaitkeeper::generation::{GenerateOptions, Method, generate};
use gaitkeeper::model::{SubjectModel, TrainConfig};

/// Significant digits of every number in `json`.
fn significant_digits(json: &serde_json::Value, out: &mut Vec<usize>) {
    match json {
        serde_json::Value::Number(n) if n.is_f64() => {
            let text = n.to_string();
            let mantissa = text.split(['e', 'E']).next().unwrap_or_default();
            let digits: String = mantissa.chars().filter(char::is_ascii_digit).collect();
            out.push(digits.trim_start_matches('0').trim_end_matches('0').len());
        }
        serde_json::Value::Array(items) => items.iter().for_each(|v| significant_digits(v, out)),
        serde_json::Value::Object(fields) => {
            fields.values().for_each(|v| significant_digits(v, out))
        }
        _ => {}
    }
}

#[test]
fn the_style_is_stored_at_single_precision_and_generates_the_same_walk() {
    let trained = common::train("35", &["01", "02", "05"], &TrainConfig::default());
    let style = trained.style.as_ref().expect("a style");
    let json = serde_json::to_value(style).unwrap();
    let mut digits = Vec::new();
    significant_digits(&json, &mut digits);
    assert!(digits.len() > 1000, "{} numbers", digits.len());
    assert!(digits.iter().all(|&d| d <= 9), "{:?}", digits.iter().max());

    let read = SubjectModel::from_json(&trained.to_json()).expect("read back");
    assert_eq!(
        read.style, trained.style,
        "the file holds the style as trained"
    );
    let skeleton = common::skeleton("35");
    let options = GenerateOptions::new(2, 7, Method::Default);
    let from_memory = generate(trained.generation_input(&skeleton).unwrap(), &options).unwrap();
    let from_file = generate(read.generation_input(&skeleton).unwrap(), &options).unwrap();
    assert!(
        from_memory.flatten().eq(from_file.flatten()),
        "the same walk from memory and from the file"
    );

    // A style written at double precision (an older file) is read at single precision.
    let mut value: serde_json::Value = serde_json::from_str(&trained.to_json()).unwrap();
    let first = &mut value["style"]["cycle"]["coefficients"][0][0];
    let stored = first.as_f64().unwrap();
    assert!(stored != 0.0);
    *first = serde_json::json!(stored + stored.abs() * 1e-12);
    let older = SubjectModel::from_json(&value.to_string()).expect("an older file");
    assert_eq!(older.style, trained.style);
}
