//! Every field the station's API writes is named in docs/output.md (the refinement's:
//! `refine.rs`, which makes one).

use crate::common::{in_memory, n_located, reports, reports_json, track, track_json};

fn keys(v: &serde_json::Value, out: &mut std::collections::BTreeSet<String>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                out.insert(k.clone());
                keys(x, out);
            }
        }
        serde_json::Value::Array(a) => a.iter().for_each(|x| keys(x, out)),
        _ => {}
    }
}

#[test]
fn every_field_the_api_writes_is_documented() {
    let st = in_memory(|_| {});
    let mut docs = vec![st.post_json("/v1/tracks", &track_json(&track())).json()];
    docs.push(
        st.post_json("/v1/reports", &reports_json(&reports()))
            .json(),
    );
    st.wait_for(|d| n_located(d) == 3);
    // One sensor that waits, one error.
    docs.push(
        st.post_json("/v1/reports",
            &serde_json::json!({"reports": [{"sensor": "W", "target": "T2", "time": 1, "bearing": 1}]}),
        )
        .json(),
    );
    st.wait_for(|d| d["waiting"].as_array().is_some_and(|w| !w.is_empty()));
    docs.push(
        st.post_json(
            "/v1/reports",
            &serde_json::json!({"reports": [{"sensor": "W", "time": 1, "bearing": 1e3}]}),
        )
        .json(),
    );
    for p in [
        "/v1/sensors",
        "/v1/sensors/A",
        "/v1/sensors/W",
        "/v1/map",
        "/healthz",
        "/v1/config",
    ] {
        docs.push(st.get(p).json());
    }
    assert_documented(&docs);
    st.stop();
}

/// Every key of the documents `docs` is named in docs/output.md.
pub(crate) fn assert_documented(docs: &[serde_json::Value]) {
    let page = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/output.md"),
    )
    .unwrap();
    let mut all = std::collections::BTreeSet::new();
    for d in docs {
        keys(d, &mut all);
    }
    let missing: Vec<&String> = all
        .iter()
        .filter(|k| {
            !(page.contains(&format!("`{k}`"))
                || page.contains(&format!(".{k}`"))
                || page.contains(&format!("`{k}."))
                || page.contains(&format!("`{k},"))
                || page.contains(&format!(", {k}`")))
        })
        .collect();
    assert!(missing.is_empty(), "not in docs/output.md: {missing:?}");
}
