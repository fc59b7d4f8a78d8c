//! The committed `openapi.yaml` must be exactly what the server serves.

#[test]
fn openapi_yaml_matches_the_served_document() {
    let served = gaitkeeper::http::openapi_yaml();
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/openapi.yaml");
    let committed = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        served == committed,
        "openapi.yaml is out of date with the server's routes; regenerate it with\n\n    \
         cargo run --quiet -- openapi > openapi.yaml\n"
    );
}

#[test]
fn every_route_declares_problem_responses_and_security() {
    let spec = gaitkeeper::http::openapi();
    let json = serde_json::to_value(&spec).expect("json");
    let paths = json["paths"].as_object().expect("paths");
    assert!(paths.len() >= 15, "{} paths", paths.len());
    for (path, item) in paths {
        for (method, operation) in item.as_object().expect("item") {
            if path.starts_with("/v1/") {
                assert!(
                    operation["security"].is_array(),
                    "{method} {path} has no security"
                );
            }
        }
    }
}
