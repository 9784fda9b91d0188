//! `GET /api/fleet` paged, filtered and sorted from the kept snapshot, pages of a fleet that
//! changes between them (a snapshot token and cursors), the streamed CSV, and
//! `GET /api/fleet/summary` — on the store `helpers` gives (SQLite, or PostgreSQL when
//! `PUMPWATCH_TEST_POSTGRES` is set).

use serde_json::{Value, json};

use crate::helpers::{TestApp, problem, rig_log, spawn_app};

fn serials(page: &Value) -> Vec<String> {
    page["pumps"]
        .as_array()
        .unwrap_or_else(|| panic!("no pumps in {page}"))
        .iter()
        .map(|p| p["serial"].as_str().unwrap().to_owned())
        .collect()
}

/// A step test of `serial` arrives and is assessed: the pump's health is recomputed (the fleet
/// changes).
async fn step_test(app: &TestApp, serial: &str, seed: u64) {
    let response = app
        .upload(
            &app.client,
            serial,
            "rig.csv",
            rig_log(1.2, seed),
            &[("tested_at", "2026-02-01T10:00:00Z")],
        )
        .await;
    assert_eq!(response.status(), 201, "{}", response.text().await.unwrap());
    let body: Value = response.json().await.unwrap();
    let job = app.wait_for_job(body["job_id"].as_i64().unwrap()).await;
    assert_eq!(job["state"], "succeeded", "{job}");
}

#[tokio::test]
async fn pages_of_a_fleet_that_changes_between_them_come_from_the_first_pages_snapshot() {
    let app = spawn_app().await;
    let type_id = app.pump_type("paging type").await;
    app.trained_estimator(type_id).await;
    for k in 0..25 {
        let site = if k % 2 == 0 { "Even" } else { "Odd" };
        app.pump(&format!("FP-{k:03}"), type_id, site).await;
    }
    let first = app.get_json("/api/fleet?sort=serial&per_page=10").await;
    assert_eq!(first["total"], 25);
    assert_eq!(first["counts"]["all"]["total"], 25);
    let expected: Vec<String> = (0..25).map(|k| format!("FP-{k:03}")).collect();
    assert_eq!(serials(&first), expected[..10]);
    let snapshot = first["snapshot"]
        .as_str()
        .expect("a snapshot token")
        .to_owned();
    let cursor = first["next_cursor"]
        .as_str()
        .expect("a next cursor")
        .to_owned();

    assert_eq!(first["counts"]["all"]["no_data"], 25);

    // The fleet changes: a new test arrives for one pump (assessed, so it has a status now), and
    // a new pump that sorts second.
    step_test(&app, "FP-003", 11).await;
    app.pump("FP-0005", type_id, "Odd").await;

    // Unpinned, the second page has shifted by one (FP-009 again) and the totals moved.
    let now = app
        .get_json("/api/fleet?sort=serial&per_page=10&page=2")
        .await;
    assert_eq!(now["total"], 26);
    assert_eq!(now["counts"]["all"]["total"], 26);
    assert_eq!(now["counts"]["all"]["no_data"], 25, "{}", now["counts"]);
    assert_ne!(now["snapshot"], snapshot.as_str(), "{now}");
    assert_eq!(serials(&now)[0], "FP-009");

    // Followed by its cursor, the second page comes from the first page's snapshot: the same
    // total and counts, the next ten pumps, no pump twice.
    let second = app
        .get_json(&format!(
            "/api/fleet?sort=serial&per_page=10&cursor={cursor}"
        ))
        .await;
    assert_eq!(second["snapshot"], snapshot.as_str());
    assert_eq!(second["total"], 25);
    assert_eq!(second["counts"], first["counts"]);
    assert_eq!(serials(&second), expected[10..20]);
    let third = app
        .get_json(&format!(
            "/api/fleet?sort=serial&per_page=10&cursor={}",
            second["next_cursor"].as_str().unwrap()
        ))
        .await;
    assert_eq!(serials(&third), expected[20..]);
    assert!(third.get("next_cursor").is_none(), "{third}");
    // The same by page number with the snapshot token.
    let pinned = app
        .get_json(&format!(
            "/api/fleet?sort=serial&per_page=10&page=2&snapshot={snapshot}"
        ))
        .await;
    assert_eq!(pinned, second);
    // The CSV of that snapshot: its 25 pumps.
    let csv = app
        .get(&format!("/api/fleet.csv?snapshot={snapshot}"))
        .await;
    assert_eq!(csv.status(), 200);
    assert_eq!(csv.text().await.unwrap().lines().count(), 1 + 25);

    // A cursor with other filters is refused, and so is one with a page.
    let other = app
        .get(&format!(
            "/api/fleet?sort=serial&per_page=10&status=below&cursor={cursor}"
        ))
        .await;
    let p = problem(other, 422).await;
    assert_eq!(p["field"], "cursor", "{p}");
    let both = app
        .get(&format!(
            "/api/fleet?sort=serial&per_page=10&page=2&cursor={cursor}"
        ))
        .await;
    problem(both, 422).await;
    for bad in ["x", "1.2", "1.2.zz", "1.-2.00000000"] {
        let response = app.get(&format!("/api/fleet?cursor={bad}")).await;
        assert_eq!(problem(response, 422).await["field"], "cursor", "{bad}");
    }

    // Several changes later, each read, the first snapshot is no longer kept: its cursor says so.
    for k in 0..4 {
        app.pump(&format!("FP-1{k:02}"), type_id, "Even").await;
        app.get_json("/api/fleet?per_page=1").await;
    }
    let gone = app
        .get(&format!(
            "/api/fleet?sort=serial&per_page=10&cursor={cursor}"
        ))
        .await;
    let p = problem(gone, 409).await;
    assert!(p["detail"].as_str().unwrap().contains("changed"), "{p}");
    let gone = app.get(&format!("/api/fleet?snapshot={snapshot}")).await;
    problem(gone, 409).await;
    let latest = app.get_json("/api/fleet?per_page=100").await;
    assert_eq!(latest["total"], 30);
}

#[tokio::test]
async fn filters_sorts_and_search_agree_with_the_pumps_list_and_the_csv_streams_them() {
    let app = spawn_app().await;
    let type_a = app.pump_type("type A").await;
    let type_b = app.pump_type("type B").await;
    for k in 0..40 {
        let site = ["North", "South", "West"][k % 3];
        let t = if k % 4 == 0 { type_b } else { type_a };
        app.pump(&format!("SR-{:03}", (k * 17) % 40), t, site).await;
    }
    // `/api/pumps` sorts and filters from the store's rows on each request: the same answers.
    for query in [
        "sort=serial",
        "sort=site&order=desc",
        "sort=type&site=South",
        "sort=leakage&order=desc&q=r-0",
        "sort=status&q=SR-01",
        "sort=projected",
        "sort=last_test&order=desc",
    ] {
        for page in [1, 2, 3] {
            let q = format!("{query}&per_page=7&page={page}");
            let fleet = app.get_json(&format!("/api/fleet?{q}")).await;
            let pumps = app.get_json(&format!("/api/pumps?{q}")).await;
            assert_eq!(fleet["pumps"], pumps["pumps"], "{q}");
            assert_eq!(fleet["total"], pumps["total"], "{q}");
        }
    }
    let south = app.get_json("/api/fleet?site=South&per_page=50").await;
    assert_eq!(south["total"], 13);
    assert!(
        south["pumps"]
            .as_array()
            .unwrap()
            .iter()
            .all(|p| p["site"] == "South")
    );
    let typed = app
        .get_json(&format!("/api/fleet?pump_type_id={type_b}&per_page=50"))
        .await;
    assert_eq!(typed["total"], 10);
    let none = app.get_json("/api/fleet?site=Nowhere").await;
    assert_eq!(none["total"], 0);
    assert_eq!(none["counts"]["all"]["total"], 40);
    let searched = app.get_json("/api/fleet?q=sr-00").await;
    assert_eq!(
        serials(&searched),
        (0..10).map(|k| format!("SR-00{k}")).collect::<Vec<_>>()
    );
    // Bad parameters: 422s naming them.
    for (query, field) in [
        ("status=broken", "status"),
        ("sort=colour", "sort"),
        ("order=up", "order"),
        ("per_page=0", "per_page"),
        ("per_page=10001", "per_page"),
        ("page=0", "page"),
    ] {
        let response = app.get(&format!("/api/fleet?{query}")).await;
        assert_eq!(problem(response, 422).await["field"], field, "{query}");
    }

    // The CSV: streamed (chunked, no length), the same rows in the same order.
    let response = app.get("/api/fleet.csv?sort=site&order=desc").await;
    assert_eq!(response.status(), 200);
    assert!(response.headers().get("content-length").is_none());
    assert_eq!(
        response.headers()["content-type"],
        "text/csv; charset=utf-8"
    );
    let text = response.text().await.unwrap();
    let mut lines = text.lines();
    assert!(lines.next().unwrap().starts_with("serial,type,site,"));
    let csv_serials: Vec<String> = lines
        .map(|l| l.split(',').next().unwrap().to_owned())
        .collect();
    let all = app.get_json("/api/fleet?sort=site&order=desc").await;
    assert_eq!(csv_serials, serials(&all));
    let paged = app.get("/api/fleet.csv?site=West&per_page=5&page=2").await;
    let text = paged.text().await.unwrap();
    assert_eq!(text.lines().count(), 1 + 5, "{text}");
}

#[tokio::test]
async fn the_summary_counts_sites_and_types_shows_the_worst_and_the_next_to_reach_the_limit() {
    let app = spawn_app().await;
    let type_id = app.pump_type("summary type").await;
    app.trained_estimator(type_id).await;
    // Three pumps with estimates: one's own limits put it beyond, one's below; one without data.
    let limits = |warning: f64, limit: f64| json!({"reference_pressure_pa": 19.31e6, "warning_m3_s": warning, "limit_m3_s": limit});
    for (serial, site, l) in [
        ("SUM-BEYOND", "Harbour", Some(limits(1e-9, 2e-9))),
        ("SUM-BELOW", "Harbour", Some(limits(0.5, 1.0))),
        ("SUM-RISING", "Mill", None),
        ("SUM-NONE", "Mill", None),
    ] {
        let mut body = json!({"serial": serial, "pump_type_id": type_id, "site": site});
        if let Some(l) = l {
            body["limits"] = l;
        }
        app.post_json("/api/pumps", &body, 201).await;
    }
    // SUM-RISING wears over three tests a month apart, still below its limit: a rising trend,
    // projected to reach it.
    let mut uploads = vec![
        ("SUM-BEYOND", 1.0, "2026-01-10", 1),
        ("SUM-BELOW", 1.0, "2026-01-10", 2),
    ];
    uploads.extend([
        ("SUM-RISING", 1.0, "2026-01-10", 3),
        ("SUM-RISING", 1.1, "2026-02-10", 4),
        ("SUM-RISING", 1.2, "2026-03-10", 5),
    ]);
    for (serial, factor, at, seed) in uploads {
        let response = app
            .upload(
                &app.client,
                serial,
                "rig.csv",
                rig_log(factor, seed),
                &[("tested_at", at)],
            )
            .await;
        assert_eq!(response.status(), 201);
        let body: Value = response.json().await.unwrap();
        let job = app.wait_for_job(body["job_id"].as_i64().unwrap()).await;
        assert_eq!(job["state"], "succeeded", "{job}");
    }

    let fleet = app.get_json("/api/fleet").await;
    let summary = app
        .get_json("/api/fleet/summary?worst=3&horizon_days=3650")
        .await;
    assert_eq!(summary["snapshot"], fleet["snapshot"]);
    assert_eq!(summary["all"]["counts"], fleet["counts"]["all"]);
    let sites: Vec<&str> = summary["by_site"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["name"].as_str().unwrap())
        .collect();
    assert_eq!(sites, ["Harbour", "Mill"]);
    for g in summary["by_site"].as_array().unwrap() {
        let name = g["name"].as_str().unwrap();
        assert_eq!(g["counts"], fleet["counts"]["by_site"][name], "{name}");
    }
    assert_eq!(summary["by_type"][0]["name"], "summary type");
    assert_eq!(summary["by_type"][0]["counts"]["total"], 4);
    // The worst first: beyond its (tiny) limit; the one below its huge limit last.
    let worst = summary["all"]["worst"].as_array().unwrap();
    assert_eq!(worst.len(), 3);
    assert_eq!(worst[0]["serial"], "SUM-BEYOND");
    assert_eq!(worst[0]["status"], "beyond");
    assert_eq!(worst[2]["serial"], "SUM-BELOW");
    let fractions: Vec<f64> = worst
        .iter()
        .map(|w| w["limit_fraction"].as_f64().unwrap())
        .collect();
    assert!(fractions.windows(2).all(|w| w[0] >= w[1]), "{fractions:?}");
    // The histogram holds each pump with an estimate once, in the bin of its fraction.
    let bins = summary["all"]["histogram"].as_array().unwrap();
    let binned: u64 = bins
        .iter()
        .map(|b| {
            b["below"].as_u64().unwrap()
                + b["warning"].as_u64().unwrap()
                + b["beyond"].as_u64().unwrap()
        })
        .sum();
    assert_eq!(binned, 3);
    assert!(bins.last().unwrap()["to"].is_null());
    assert_eq!(bins.last().unwrap()["beyond"], 1, "{bins:?}");
    assert_eq!(bins[0]["below"], 1, "{bins:?}");
    // The next to reach the limit: whatever the fleet projects within ten years, soonest first.
    let projected: Vec<&Value> = fleet["pumps"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| !p["projected_limit_at"].is_null())
        .collect();
    let rising = projected.iter().find(|p| p["serial"] == "SUM-RISING");
    assert!(rising.is_some(), "SUM-RISING has no projection: {fleet}");
    assert_eq!(summary["next_to_limit_total"], projected.len());
    assert_eq!(
        summary["next_to_limit"][0]["serial"],
        projected[0]["serial"]
    );
    assert_eq!(summary["horizon_s"], 3650.0 * 86_400.0);
    // A horizon of one day from now holds none of these (all projected from 2026's tests, so
    // a pump either reaches its limit later, or already did: those are listed too).
    let short = app
        .get_json("/api/fleet/summary?horizon_days=1&next=0")
        .await;
    assert_eq!(short["next_to_limit"].as_array().unwrap().len(), 0);
    assert!(short["next_to_limit_total"].as_u64().unwrap() <= projected.len() as u64);
    for (query, field) in [
        ("horizon_days=0", "horizon_days"),
        ("horizon_days=4000", "horizon_days"),
        ("worst=51", "worst"),
        ("next=201", "next"),
    ] {
        let response = app.get(&format!("/api/fleet/summary?{query}")).await;
        assert_eq!(problem(response, 422).await["field"], field, "{query}");
    }
}
