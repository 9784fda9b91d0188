use crate::helpers::{INDEX_HTML, problem, spawn_app};

#[tokio::test]
async fn root_and_unknown_pages_serve_the_frontend() {
    let app = spawn_app().await;

    for path in ["/", "/pumps/SN-1"] {
        let response = app.get(path).await;
        assert_eq!(response.status().as_u16(), 200, "{path}");
        assert_eq!(response.text().await.unwrap(), INDEX_HTML, "{path}");
    }
}

#[tokio::test]
async fn unknown_api_path_is_a_problem_404() {
    let app = spawn_app().await;

    problem(app.get("/api/nope").await, 404).await;
}

/// A file of the bundle's kind: JavaScript that compresses well (as the real bundle does).
fn script() -> Vec<u8> {
    (0..2000)
        .map(|i| format!("export function f{i}(x) {{ return x * {i} + 1; }}\n"))
        .collect::<String>()
        .into_bytes()
}

fn decoded(encoding: &str, bytes: &[u8]) -> Vec<u8> {
    use std::io::Read as _;
    let mut out = Vec::new();
    match encoding {
        "gzip" => flate2::read::GzDecoder::new(bytes)
            .read_to_end(&mut out)
            .unwrap(),
        "br" => brotli::Decompressor::new(bytes, 4096)
            .read_to_end(&mut out)
            .unwrap(),
        other => panic!("unexpected content-encoding {other}"),
    };
    out
}

#[tokio::test]
async fn static_files_are_compressed_for_browsers_that_take_it_and_revalidated() {
    let app = spawn_app().await;
    let pkg = app.dir.path().join("static/pkg");
    std::fs::create_dir(&pkg).unwrap();
    let js = script();
    std::fs::write(pkg.join("frontend.js"), &js).unwrap();
    let get = |path: &'static str, accept: Option<&'static str>| {
        let mut request = app.anon.get(app.url(path));
        if let Some(a) = accept {
            request = request.header("accept-encoding", a);
        }
        request.send()
    };

    // Compressed as it is sent, by what the browser takes.
    for (accept, encoding) in [
        ("br", "br"),
        ("gzip", "gzip"),
        ("gzip, deflate, br, zstd", "br"),
    ] {
        let r = get("/pkg/frontend.js", Some(accept)).await.unwrap();
        assert_eq!(r.status().as_u16(), 200, "{accept}");
        assert_eq!(r.headers()["content-encoding"], encoding, "{accept}");
        assert!(
            r.headers()["vary"]
                .to_str()
                .unwrap()
                .contains("accept-encoding"),
            "{accept}"
        );
        assert_eq!(r.headers()["cache-control"], "no-cache", "{accept}");
        let bytes = r.bytes().await.unwrap();
        assert!(
            bytes.len() * 5 < js.len(),
            "{accept}: {} of {} bytes",
            bytes.len(),
            js.len()
        );
        assert_eq!(decoded(encoding, &bytes), js, "{accept}");
    }
    // Not asked for: as it is.
    let plain = get("/pkg/frontend.js", None).await.unwrap();
    assert!(plain.headers().get("content-encoding").is_none());
    let modified = plain.headers()["last-modified"]
        .to_str()
        .unwrap()
        .to_owned();
    assert_eq!(plain.headers()["cache-control"], "no-cache");
    assert_eq!(plain.bytes().await.unwrap(), js);

    // Asked again with the date it had: 304, nothing sent.
    let again = app
        .anon
        .get(app.url("/pkg/frontend.js"))
        .header("accept-encoding", "br")
        .header("if-modified-since", &modified)
        .send()
        .await
        .unwrap();
    assert_eq!(again.status().as_u16(), 304);
    assert!(again.bytes().await.unwrap().is_empty());

    // The bundle step's siblings are sent as they are (not compressed again).
    let wasm = vec![7u8; 50_000];
    std::fs::write(pkg.join("frontend_bg.wasm"), &wasm).unwrap();
    let gz = {
        use std::io::Write as _;
        let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
        e.write_all(&wasm).unwrap();
        e.finish().unwrap()
    };
    std::fs::write(pkg.join("frontend_bg.wasm.gz"), &gz).unwrap();
    let r = get("/pkg/frontend_bg.wasm", Some("gzip")).await.unwrap();
    assert_eq!(r.status().as_u16(), 200);
    assert_eq!(r.headers()["content-encoding"], "gzip");
    assert_eq!(r.headers()["content-type"], "application/wasm");
    assert_eq!(r.headers()["vary"], "accept-encoding");
    assert_eq!(r.headers()["cache-control"], "no-cache");
    assert_eq!(r.bytes().await.unwrap(), gz, "the .gz sibling itself");

    // The page itself (and the client-side routes' fallback) is revalidated too.
    for path in ["/", "/tests/3"] {
        let r = get(path, None).await.unwrap();
        assert_eq!(r.headers()["cache-control"], "no-cache", "{path}");
    }
}
