//! A stored test's views (channels, steps, spectra) carry an ETag and `Cache-Control: private,
//! no-cache`: the browser keeps them and asks again with `If-None-Match`, answered 304 with no
//! body while nothing they are cut from changed, and 200 with a new tag once something did.

use serde_json::{Value, json};

use crate::helpers::{TestApp, rig_log, spawn_app};

async fn get_with(app: &TestApp, path: &str, if_none_match: Option<&str>) -> reqwest::Response {
    let mut request = app.client.get(app.url(path));
    if let Some(tag) = if_none_match {
        request = request.header("if-none-match", tag);
    }
    request.send().await.unwrap()
}

/// 200 with an ETag and the views' cache header: the tag and the body.
async fn fresh(app: &TestApp, path: &str, if_none_match: Option<&str>) -> (String, Value) {
    let r = get_with(app, path, if_none_match).await;
    let status = r.status().as_u16();
    let tag = r
        .headers()
        .get("etag")
        .map(|v| v.to_str().unwrap().to_owned());
    let cache = r
        .headers()
        .get("cache-control")
        .map(|v| v.to_str().unwrap().to_owned());
    let text = r.text().await.unwrap();
    assert_eq!(status, 200, "{path}: {text:.300}");
    assert_eq!(cache.as_deref(), Some("private, no-cache"), "{path}");
    let tag = tag.unwrap_or_else(|| panic!("{path}: no ETag"));
    assert!(
        tag.starts_with('"') && tag.ends_with('"') && tag.len() > 10,
        "{tag}"
    );
    (tag, serde_json::from_str(&text).unwrap())
}

async fn not_modified(app: &TestApp, path: &str, if_none_match: &str, tag: &str) {
    let r = get_with(app, path, Some(if_none_match)).await;
    assert_eq!(r.status().as_u16(), 304, "{path} with {if_none_match}");
    assert_eq!(r.headers()["etag"], tag, "{path}");
    assert_eq!(r.headers()["cache-control"], "private, no-cache", "{path}");
    assert!(
        r.bytes().await.unwrap().is_empty(),
        "{path}: a 304 has no body"
    );
}

#[tokio::test]
async fn a_tests_views_are_revalidated_by_etag_and_change_with_the_pump_type() {
    let app = spawn_app().await;
    let type_id = app.pump_type("LS-45 cache").await;
    app.pump("CACHE-001", type_id, "Plant").await;
    let uploaded = app
        .upload(&app.client, "CACHE-001", "c.csv", rig_log(1.0, 5), &[])
        .await;
    assert_eq!(uploaded.status().as_u16(), 201);
    let uploaded: Value = uploaded.json().await.unwrap();
    // The type has no estimator, so no assessment is queued: nothing changes under the views
    // while the test reads them.
    assert!(uploaded["job_id"].is_null(), "{uploaded}");
    let base = format!("/api/tests/{}", uploaded["test"]["id"].as_i64().unwrap());

    // The test page's one request for its signals: filtered, the raw buckets beside them.
    let signals = format!("{base}/channels?points=200&filtered=true&with_raw=true");
    let (tag, both) = fresh(&app, &signals, None).await;
    let (_, filtered) = fresh(
        &app,
        &format!("{base}/channels?points=200&filtered=true"),
        None,
    )
    .await;
    let (_, raw) = fresh(&app, &format!("{base}/channels?points=200"), None).await;
    assert_eq!(both["filtered"], true, "{both:.300}");
    assert_eq!(both["channels"], filtered["channels"]);
    assert_eq!(both["raw"], raw["channels"]);
    assert!(filtered.get("raw").is_none(), "raw only when asked for");
    assert_ne!(
        both["channels"], both["raw"],
        "the filter changes the signals"
    );

    // Asked again with the tag: 304, in any of If-None-Match's spellings.
    not_modified(&app, &signals, &tag, &tag).await;
    not_modified(&app, &signals, &format!("W/{tag}"), &tag).await;
    not_modified(&app, &signals, &format!("\"0123\", {tag}"), &tag).await;
    not_modified(&app, &signals, "*", &tag).await;
    // Another tag, or another query with this tag: the answer itself.
    let (same, again) = fresh(&app, &signals, Some("\"0123456789abcdef\"")).await;
    assert_eq!((same.as_str(), &again), (tag.as_str(), &both));
    let zoomed =
        format!("{base}/channels?points=200&filtered=true&with_raw=true&from_s=0.5&to_s=1");
    let (zoom_tag, _) = fresh(&app, &zoomed, Some(tag.as_str())).await;
    assert_ne!(zoom_tag, tag);

    let mut tags = Vec::new();
    for view in ["steps", "spectra"] {
        let path = format!("{base}/{view}");
        let (t, _) = fresh(&app, &path, None).await;
        not_modified(&app, &path, &t, &t).await;
        tags.push((path, t));
    }
    assert_ne!(tags[0].1, tags[1].1);

    // The pump type edited: every view is cut afresh, under a new tag.
    let edited = app
        .client
        .put(app.url(&format!("/api/pump-types/{type_id}")))
        .json(&json!({"name": "LS-45 cache, renamed"}))
        .send()
        .await
        .unwrap();
    assert_eq!(
        edited.status().as_u16(),
        200,
        "{}",
        edited.text().await.unwrap()
    );
    let (new_tag, after) = fresh(&app, &signals, Some(tag.as_str())).await;
    assert_ne!(new_tag, tag);
    assert_eq!(
        after["channels"], both["channels"],
        "the same log, the same signals"
    );
    for (path, t) in &tags {
        let (n, _) = fresh(&app, path, Some(t.as_str())).await;
        assert_ne!(&n, t, "{path}");
    }
}
