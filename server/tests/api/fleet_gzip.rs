//! The whole fleet gzipped for clients that take it: the same JSON, a fraction of the bytes.

use std::io::Read as _;

use serde_json::Value;

use crate::helpers::spawn_app;

#[tokio::test]
async fn the_plain_fleet_is_gzipped_for_clients_that_accept_it_and_reads_the_same() {
    let app = spawn_app().await;
    let type_id = app.pump_type("gzip type").await;
    for k in 0..40 {
        app.pump(&format!("GZ-{k:03}"), type_id, "Plant").await;
    }
    let get = |accept: Option<&'static str>| {
        let mut request = app.client.get(app.url("/api/fleet"));
        if let Some(a) = accept {
            request = request.header("accept-encoding", a);
        }
        request.send()
    };
    let plain = get(None).await.unwrap();
    assert_eq!(plain.status(), 200);
    assert!(plain.headers().get("content-encoding").is_none());
    let plain_bytes = plain.bytes().await.unwrap();

    for accept in ["gzip", "br, gzip;q=0.8, deflate", "*"] {
        let zipped = get(Some(accept)).await.unwrap();
        assert_eq!(zipped.status(), 200);
        assert_eq!(zipped.headers()["content-encoding"], "gzip", "{accept}");
        assert_eq!(zipped.headers()["vary"], "accept-encoding");
        let bytes = zipped.bytes().await.unwrap();
        assert!(
            bytes.len() * 5 < plain_bytes.len(),
            "{} of {} bytes",
            bytes.len(),
            plain_bytes.len()
        );
        let mut unzipped = Vec::new();
        flate2::read::GzDecoder::new(&bytes[..])
            .read_to_end(&mut unzipped)
            .unwrap();
        assert_eq!(unzipped, plain_bytes, "{accept}");
    }
    // Refused or not offered: plain.
    for accept in ["gzip;q=0", "gzip;q=0, *", "br", "identity"] {
        let response = get(Some(accept)).await.unwrap();
        assert!(
            response.headers().get("content-encoding").is_none(),
            "{accept}"
        );
        assert_eq!(response.bytes().await.unwrap(), plain_bytes);
    }
    let fleet: Value = serde_json::from_slice(&plain_bytes).unwrap();
    assert_eq!(fleet["pumps"].as_array().unwrap().len(), 40);
}
