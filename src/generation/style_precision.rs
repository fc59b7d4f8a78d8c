//! The precision a generation style is stored with: every number is kept to the shortest decimal
//! that reads back as the same `f32` (at most nine significant digits). Joint angles, lengths and
//! durations need no more, and a style's JSON, most of a model's, is then 40% smaller. A learnt
//! style is rounded before it is stored and a read one as it is read, so a model generates the
//! same walks from memory as from its file, and rounding a rounded style changes nothing.

use super::style::GaitStyle;
use serde_json::{Number, Value};

/// Rounds every fractional number in `value` (a style, or any part of one) in place. Integers
/// are left alone; a number beyond `f32`'s range becomes infinite and is refused by validation.
pub fn round_style_numbers(value: &mut Value) {
    match value {
        Value::Number(number) if number.is_f64() => {
            let rounded = number.as_f64().map(round).and_then(Number::from_f64);
            *value = rounded.map_or(Value::Null, Value::Number);
        }
        Value::Array(items) => items.iter_mut().for_each(round_style_numbers),
        Value::Object(fields) => fields.values_mut().for_each(round_style_numbers),
        _ => {}
    }
}

/// The `f64` of the shortest decimal that reads back as `x`'s nearest `f32`.
fn round(x: f64) -> f64 {
    // `Display` of an `f32` prints the shortest digits that round-trip.
    (x as f32).to_string().parse().unwrap_or(f64::NAN)
}

impl GaitStyle {
    /// The style at the precision it is stored with.
    pub fn at_stored_precision(self) -> Result<GaitStyle, String> {
        let mut value = serde_json::to_value(&self).map_err(|e| e.to_string())?;
        round_style_numbers(&mut value);
        serde_json::from_value(value).map_err(|e| e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounds_to_the_shortest_single_precision_decimal() {
        let mut value = serde_json::json!({
            "a": [0.1234567890123, 120.0, 0.99, -1.0e-30, 3],
            "b": {"c": 2.345678901234},
        });
        round_style_numbers(&mut value);
        assert_eq!(
            value.to_string(),
            r#"{"a":[0.12345679,120.0,0.99,-1e-30,3],"b":{"c":2.3456788}}"#
        );
        let again = value.clone();
        round_style_numbers(&mut value);
        assert_eq!(value, again);
    }

    #[test]
    fn out_of_range_numbers_do_not_survive() {
        let mut value = serde_json::json!([1.0e300]);
        round_style_numbers(&mut value);
        assert_eq!(value, serde_json::json!([null]));
    }
}
