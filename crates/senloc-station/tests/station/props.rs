//! Random bodies to every write endpoint never get a 5xx (through the router in memory).

use crate::common::in_memory;
use proptest::prelude::*;

fn json_value() -> impl Strategy<Value = serde_json::Value> {
    let leaf = prop_oneof![
        Just(serde_json::Value::Null),
        any::<bool>().prop_map(serde_json::Value::from),
        any::<f64>()
            .prop_filter("finite", |v| v.is_finite())
            .prop_map(serde_json::Value::from),
        any::<i64>().prop_map(serde_json::Value::from),
        "[a-z0-9:TZ.-]{0,12}".prop_map(serde_json::Value::from),
    ];
    leaf.prop_recursive(3, 24, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(serde_json::Value::from),
            prop::collection::vec(
                (
                    prop_oneof![
                        Just("reports".to_string()),
                        Just("sensor".to_string()),
                        Just("time".to_string()),
                        Just("bearing".to_string()),
                        Just("target".to_string()),
                        Just("points".to_string()),
                        Just("x".to_string()),
                        Just("y".to_string()),
                        Just("origin".to_string()),
                        Just("method".to_string()),
                        "[a-z_]{1,8}",
                    ],
                    inner
                ),
                0..6
            )
            .prop_map(|kv| serde_json::Value::Object(kv.into_iter().collect())),
        ]
    })
}

fn body() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        prop::collection::vec(any::<u8>(), 0..200),
        json_value().prop_map(|v| v.to_string().into_bytes()),
        json_value().prop_map(|v| serde_json::json!({ "reports": [v] })
            .to_string()
            .into_bytes()),
        json_value().prop_map(|v| serde_json::json!({ "target": "T", "points": [v] })
            .to_string()
            .into_bytes()),
        "[0-9a-z,.\n$<>\"=/ -]{0,200}".prop_map(String::into_bytes),
    ]
}

#[test]
fn random_bodies_get_no_5xx() {
    let st = in_memory(|_| {});
    let config = ProptestConfig {
        cases: 256,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(13),
        ..ProptestConfig::default()
    };
    proptest!(config, |(b in body(), which in 0usize..5)| {
        let (method, path, ctype) = [
            ("POST", "/v1/reports", "application/json"),
            ("POST", "/v1/tracks", "application/json"),
            ("POST", "/v1/tracks", "text/csv"),
            ("POST", "/v1/tracks?target=T", "application/octet-stream"),
            ("PUT", "/v1/config", "application/json"),
        ][which];
        let r = st.request(method, path, &[("Content-Type", ctype)], &b);
        prop_assert!(r.status >= 200 && r.status < 500, "{} {} gave {}: {}", method, path, r.status, String::from_utf8_lossy(&r.body));
    });
    st.stop();
}
