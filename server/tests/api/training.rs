//! Training sets with the nuisance draws of real pumps, through the job API (issue 13).

use crate::helpers::spawn_app;
use serde_json::json;

#[tokio::test]
async fn a_dataset_job_draws_the_rigs_typical_nuisance_when_asked() {
    let app = spawn_app().await;
    let mut configs = Vec::new();
    for nuisance in [json!(null), json!("typical"), json!("harsh")] {
        let job = app
            .post_json(
                "/api/jobs",
                &json!({"kind": "dataset", "samples": 40, "seed": 3, "nuisance": nuisance}),
                202,
            )
            .await;
        let done = app.wait_for_job(job["id"].as_i64().unwrap()).await;
        assert_eq!(done["state"], "succeeded", "{done}");
        let id = done["result"]["dataset_id"].as_i64().unwrap();
        let list = app.get_json("/api/datasets").await;
        let row = list
            .as_array()
            .unwrap()
            .iter()
            .find(|d| d["id"] == id)
            .unwrap()
            .clone();
        configs.push(row["config"]["nuisance"].clone());
    }
    // Without: the thesis's set, no nuisance ranges stored.
    assert!(configs[0].is_null(), "{:?}", configs[0]);
    // With: the rig's spread at that level, stored with the set (and so with its estimators).
    let sigma = |c: &serde_json::Value| c["parameter_sigma"].as_f64().unwrap();
    assert!(sigma(&configs[1]) > 0.0, "{:?}", configs[1]);
    assert!(sigma(&configs[2]) > sigma(&configs[1]));
    // An unknown level is refused before anything is queued.
    let response = app
        .client
        .post(app.url("/api/jobs"))
        .json(&json!({"kind": "dataset", "samples": 40, "nuisance": "extreme"}))
        .send()
        .await
        .unwrap();
    assert!(response.status().is_client_error(), "{}", response.status());
}

#[tokio::test]
async fn a_dataset_with_nominal_samples_trains_an_estimator_with_a_nominal_branch() {
    let app = spawn_app().await;
    let dataset = app
        .job_result(&json!({"kind": "dataset", "samples": 40, "nominal_samples": 40, "nuisance": "typical"}))
        .await;
    let trained = app
        .job_result(
            &json!({"kind": "train", "dataset_id": dataset["dataset_id"],
                            "config": {"folds": 4, "max_pcs": 10}}),
        )
        .await;
    let estimator_id = trained["estimator_id"].as_i64().unwrap();
    let artifact = app
        .get_json(&format!("/api/estimators/{estimator_id}/artifact"))
        .await;
    assert_eq!(
        artifact["cv"]["samples"], 40,
        "the nuisance draws train the estimator"
    );
    assert_eq!(artifact["nominal"]["estimator"]["cv"]["samples"], 40);
    // The dashboard's description of it.
    let detail = app
        .get_json(&format!("/api/estimators/{estimator_id}"))
        .await;
    assert_eq!(detail["nominal_branch"]["samples"], 40, "{detail}");
    assert!(detail["nominal_branch"]["cv_rmse"].as_f64().unwrap() > 0.0);

    // Nominal samples without a nuisance level, or too many, are refused by name.
    for body in [
        json!({"kind": "dataset", "samples": 40, "nominal_samples": 40}),
        json!({"kind": "dataset", "samples": 40, "nominal_samples": 20_001, "nuisance": "harsh"}),
    ] {
        let problem = app.post_json("/api/jobs", &body, 422).await;
        assert!(problem.to_string().contains("nominal_samples"), "{problem}");
    }
}

#[tokio::test]
async fn local_experts_list_the_range_their_test_interval_moves_in() {
    let app = spawn_app().await;
    let dataset = app
        .job_result(&json!({"kind": "dataset", "samples": 120, "seed": 4}))
        .await["dataset_id"]
        .clone();
    let train = |config: serde_json::Value| {
        let app = &app;
        let body = json!({"kind": "train", "dataset_id": dataset, "config": config});
        async move {
            app.job_result(&body).await["estimator_id"]
                .as_i64()
                .unwrap()
        }
    };
    let plain = train(json!({"folds": 4, "max_pcs": 8})).await;
    let local = train(json!({"folds": 4, "max_pcs": 8,
                             "local": {"experts": 3, "half_width": 0.6, "max_pcs": 8}}))
    .await;
    let list = app.get_json("/api/estimators").await;
    let row = |id: i64| {
        list.as_array()
            .unwrap()
            .iter()
            .find(|e| e["id"] == id)
            .unwrap()
            .clone()
    };
    assert!(
        row(plain).get("interval_half_width_narrowest").is_none(),
        "one width: {}",
        row(plain)
    );
    let (narrowest, widest) = (
        row(local)["interval_half_width_narrowest"].as_f64(),
        row(local)["interval_half_width"].as_f64().unwrap(),
    );
    let narrowest = narrowest.unwrap_or_else(|| panic!("a range: {}", row(local)));
    assert!(0.0 < narrowest && narrowest < widest, "{}", row(local));
    // They are the experts' own, the ends of what a test's interval is blended from.
    let artifact = app
        .get_json(&format!("/api/estimators/{local}/artifact"))
        .await;
    let widths: Vec<f64> = artifact["experts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["estimator"]["interval_half_width"].as_f64().unwrap())
        .collect();
    assert_eq!(widths.len(), 3);
    assert_eq!(
        widths.iter().copied().fold(f64::INFINITY, f64::min),
        narrowest
    );
    assert_eq!(widths.iter().copied().fold(0.0, f64::max), widest);
    let detail = app.get_json(&format!("/api/estimators/{local}")).await;
    assert_eq!(
        detail["interval_half_width_narrowest"], narrowest,
        "{detail}"
    );
}

/// Train one estimator of `method` on `dataset_id` and make it the type's active one.
async fn train_and_activate(
    app: &crate::helpers::TestApp,
    dataset_id: &serde_json::Value,
    method: &str,
    type_id: i64,
) -> i64 {
    let trained = app
        .job_result(
            &json!({"kind": "train", "dataset_id": dataset_id, "method": method,
                            "config": {"folds": 4, "max_pcs": 10, "noise": {}}}),
        )
        .await;
    let id = trained["estimator_id"].as_i64().unwrap();
    app.post_json(
        &format!("/api/pump-types/{type_id}/activate"),
        &json!({"estimator_id": id}),
        200,
    )
    .await;
    id
}

/// The leakage factor the assessment of a fresh upload of `log` to `serial` gives.
async fn assessed_factor(app: &crate::helpers::TestApp, serial: &str, log: Vec<u8>) -> f64 {
    let response = app.upload(&app.client, serial, "t.csv", log, &[]).await;
    let status = response.status();
    let uploaded: serde_json::Value = response.json().await.unwrap();
    assert_eq!(status, 201, "{uploaded}");
    let job = app.wait_for_job(uploaded["job_id"].as_i64().unwrap()).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    let test = app
        .get_json(&format!("/api/tests/{}", uploaded["test"]["id"]))
        .await;
    test["assessment"]["result"]["leakage_factor"]
        .as_f64()
        .unwrap_or_else(|| panic!("an estimate: {test}"))
}

#[tokio::test]
async fn the_model_fit_and_the_plateau_baseline_train_store_and_assess_like_the_pca_estimator() {
    let app = spawn_app().await;
    let type_id = app.pump_type("methods").await;
    app.pump("M-001", type_id, "Plant West").await;
    let dataset = app
        .job_result(
            &json!({"kind": "dataset", "samples": 80, "seed": 5, "nuisance": "typical",
                            "pump_type_id": type_id}),
        )
        .await["dataset_id"]
        .clone();
    let log = crate::helpers::rig_log(1.2, 11);

    // The plateau baseline: no PCA behind it, its line and interval instead.
    let plateau = train_and_activate(&app, &dataset, "plateau", type_id).await;
    let detail = app.get_json(&format!("/api/estimators/{plateau}")).await;
    assert_eq!(detail["method"], "plateau", "{detail}");
    assert_eq!(detail["k"], 0);
    assert!(
        detail["training"].is_null() && detail["cv"].is_null(),
        "{detail}"
    );
    assert!(
        detail["plateau"]["line"][1].as_f64().unwrap() != 0.0,
        "{detail}"
    );
    assert!(
        detail["cv_rmse"].as_f64().unwrap() > 0.0,
        "its RMSE on the set: {detail}"
    );
    let artifact = app
        .get_json(&format!("/api/estimators/{plateau}/artifact"))
        .await;
    assert_eq!(artifact["kind"], "plateau");
    let by_plateau = assessed_factor(&app, "M-001", log).await;
    // Its interval calibrated on labelled rig logs, as a PCA estimator's is: a new estimator
    // of the same kind whose interval rests on the logs.
    let calibrated = app
        .job_result(
            &json!({"kind": "calibrate", "estimator_id": plateau, "logs": 12,
                            "pump_type_id": type_id}),
        )
        .await["estimator_id"]
        .as_i64()
        .unwrap();
    let detail = app.get_json(&format!("/api/estimators/{calibrated}")).await;
    assert_eq!(detail["method"], "plateau", "{detail}");
    assert_eq!(detail["calibrated"], true);
    assert_eq!(detail["calibrated_from_id"], plateau);
    assert_eq!(detail["log_calibration"]["logs"], 12, "{detail}");
    assert_eq!(
        detail["interval_half_width"],
        detail["log_calibration"]["half_width"]
    );
    let artifact = app
        .get_json(&format!("/api/estimators/{calibrated}/artifact"))
        .await;
    assert_eq!(
        artifact["log_calibration"]["logs"], 12,
        "the wrapper keeps it"
    );

    // The model fit: the PCA estimator it starts from, the fit's settings and its simulated
    // interval.
    let fit = train_and_activate(&app, &dataset, "model_fit", type_id).await;
    let detail = app.get_json(&format!("/api/estimators/{fit}")).await;
    assert_eq!(detail["method"], "model_fit", "{detail}");
    assert_eq!(detail["cv"]["samples"], 80, "its start's CV: {detail}");
    let parameters = detail["model_fit"]["parameters"].as_array().unwrap();
    assert!(parameters.len() > 1, "{detail}");
    assert_eq!(parameters[0], "Y_rslope (leakage)", "as a person reads it");
    let (half, level) = (
        detail["model_fit"]["simulated_interval"][0]
            .as_f64()
            .unwrap(),
        detail["model_fit"]["simulated_interval"][1]
            .as_f64()
            .unwrap(),
    );
    assert!(half > 0.0 && level == 0.9, "{detail}");
    assert_eq!(detail["interval_half_width"].as_f64().unwrap(), half);
    let artifact = app
        .get_json(&format!("/api/estimators/{fit}/artifact"))
        .await;
    assert_eq!(artifact["kind"], "model_fit");
    assert_eq!(artifact["estimator"]["inner"]["cv"]["samples"], 80);
    // (Another recording of the same pump: the same file again would be a duplicate.)
    let by_fit = assessed_factor(&app, "M-001", crate::helpers::rig_log(1.2, 12)).await;

    // Both read the rig pump's leakage (1.2 × nominal) roughly, and differently: each test is
    // assessed by the estimator active when it arrives.
    for (name, v) in [("plateau", by_plateau), ("model fit", by_fit)] {
        assert!((0.8..1.6).contains(&v), "{name}: Y_rslope {v}");
    }
    assert_ne!(by_plateau, by_fit);

    // A stored artifact of either kind imports again, as what it is.
    let imported = app
        .client
        .post(app.url("/api/estimators"))
        .body(artifact.to_string())
        .header("content-type", "application/json")
        .send()
        .await
        .unwrap();
    assert_eq!(imported.status(), 201);
    let imported: serde_json::Value = imported.json().await.unwrap();
    assert_eq!(imported["method"], "model_fit", "{imported}");
    assert_eq!(imported["content_hash"], detail["content_hash"]);

    // The plateau baseline reads the pump pressure and the swash angle; without them it is
    // refused by field, before anything is queued.
    let problem = app
        .post_json(
            "/api/jobs",
            &json!({"kind": "train", "dataset_id": dataset, "method": "plateau",
                    "config": {"signals": ["ps", "pcp"]}}),
            422,
        )
        .await;
    assert!(problem.to_string().contains("config.signals"), "{problem}");
    let response = app
        .client
        .post(app.url("/api/jobs"))
        .json(&json!({"kind": "train", "dataset_id": dataset, "method": "neural"}))
        .send()
        .await
        .unwrap();
    assert!(response.status().is_client_error(), "{}", response.status());
    let text = response.text().await.unwrap();
    assert!(text.contains("neural"), "{text}");
}

/// A fresh upload of `log` to `serial`: its assessment job as it ended, and the test as
/// `GET /api/tests/{id}` shows it.
async fn assessed(
    app: &crate::helpers::TestApp,
    serial: &str,
    log: Vec<u8>,
) -> (serde_json::Value, serde_json::Value) {
    let response = app.upload(&app.client, serial, "t.csv", log, &[]).await;
    let uploaded: serde_json::Value = response.json().await.unwrap();
    let job = app.wait_for_job(uploaded["job_id"].as_i64().unwrap()).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    let test = app
        .get_json(&format!("/api/tests/{}", uploaded["test"]["id"]))
        .await;
    (job, test)
}

#[tokio::test]
async fn a_spread_calibration_reads_each_tests_interval_at_its_types_fleet() {
    let app = spawn_app().await;
    let type_id = app.pump_type("A-fleet").await;
    let base = app.trained_estimator(type_id).await;
    // A request the job cannot do names its field.
    for (body, field) in [
        (json!({"scales": [1.0, 0.5]}), "scales[1]"),
        (json!({"scales": [0.5, 9.0]}), "scales[1]"),
        (json!({"tests_per_scale": 5}), "tests_per_scale"),
        (json!({"min_pumps": 0}), "min_pumps"),
    ] {
        let mut request = json!({"kind": "calibrate_spread", "estimator_id": base});
        request
            .as_object_mut()
            .unwrap()
            .extend(body.as_object().unwrap().clone());
        let problem = app.post_json("/api/jobs", &request, 422).await;
        assert_eq!(problem["field"], field, "{problem}");
    }
    // An unknown family is refused before anything is queued, naming it and the known ones.
    let response = app
        .client
        .post(app.url("/api/jobs"))
        .json(&json!({"kind": "calibrate_spread", "estimator_id": base, "family": "wild"}))
        .send()
        .await
        .unwrap();
    assert!(response.status().is_client_error(), "{}", response.status());
    let text = response.text().await.unwrap();
    assert!(
        text.contains("wild") && text.contains("rig_levels"),
        "{text}"
    );

    let made = app
        .job_result(&json!({"kind": "calibrate_spread", "estimator_id": base,
                            "scales": [0.5, 2.0], "tests_per_scale": 10, "min_pumps": 2}))
        .await;
    let id = made["estimator_id"].as_i64().unwrap();
    let detail = app.get_json(&format!("/api/estimators/{id}")).await;
    assert_eq!(detail["calibrated_from_id"], base);
    assert_eq!(detail["fleet_min_pumps"], 2, "{detail}");
    let listed = app.get_json("/api/estimators").await;
    let row = |id: i64| {
        listed
            .as_array()
            .unwrap()
            .iter()
            .find(|e| e["id"] == id)
            .unwrap()
            .clone()
    };
    assert_eq!(row(id)["fleet_min_pumps"], 2);
    assert_eq!(row(base)["fleet_min_pumps"], serde_json::Value::Null);
    let points = detail["spread_calibration"]["points"].as_array().unwrap();
    assert_eq!(points.len(), 2, "{detail}");
    let value = |p: &serde_json::Value, k: &str| p[k].as_f64().unwrap();
    // The harsh spread puts its pumps several times further from the model than half the
    // typical one, and the detail names both spreads.
    assert!(
        value(&points[1], "median_distance") > 3.0 * value(&points[0], "median_distance"),
        "{points:?}"
    );
    assert_eq!(
        detail["spread_calibration"]["spreads"],
        json!(["0.50 × typical", "harsh"]),
        "{detail}"
    );
    app.post_json(
        &format!("/api/pump-types/{type_id}/activate"),
        &json!({"estimator_id": id}),
        200,
    )
    .await;

    for serial in ["F-1", "F-2"] {
        app.pump(serial, type_id, "north").await;
    }
    // One pump is no fleet: the estimator's own interval, the distance kept.
    let (job, first_test) = assessed(&app, "F-1", crate::helpers::rig_log(0.8, 31)).await;
    let first = &first_test["assessment"]["result"];
    assert_eq!(first["interval_basis"], "simulated_only", "{first}");
    assert_eq!(job["result"]["reassess_job_id"], serde_json::Value::Null);
    let d1 = first["spread_distance"].as_f64().expect("a distance");
    // Two pumps are (min_pumps 2): the interval is read at the median of their distances.
    let (job, second_test) = assessed(&app, "F-2", crate::helpers::rig_log(1.1, 32)).await;
    let second = &second_test["assessment"]["result"];
    assert_eq!(second["interval_basis"], "fleet_spread", "{second}");
    let d2 = second["spread_distance"].as_f64().expect("a distance");
    let fleet = &second["fleet_interval"];
    assert_eq!(fleet["fleet"]["pumps"], 2);
    assert!((fleet["fleet"]["median_distance"].as_f64().unwrap() - (d1 + d2) / 2.0).abs() < 1e-9);
    let half = fleet["half_width"].as_f64().unwrap();
    let (lo, hi) = (
        value(&points[0], "half_width"),
        value(&points[1], "half_width"),
    );
    assert!(
        (lo.min(hi)..=lo.max(hi)).contains(&half),
        "{half} outside {lo}…{hi}"
    );
    let (l, u, x) = (
        second["lower"].as_f64().unwrap(),
        second["upper"].as_f64().unwrap(),
        second["leakage_factor"].as_f64().unwrap(),
    );
    assert!((x - l - half).abs() < 1e-9 && (u - x - half).abs() < 1e-9);
    // That test brought the fleet to its size: the type is re-assessed, and the first test is
    // now read at the fleet too.
    let reassess = job["result"]["reassess_job_id"]
        .as_i64()
        .expect("a re-assessment");
    assert_eq!(app.wait_for_job(reassess).await["state"], "succeeded");
    let first_now = app
        .get_json(&format!("/api/tests/{}", first_test["id"]))
        .await["assessment"]["result"]
        .clone();
    assert_eq!(first_now["interval_basis"], "fleet_spread", "{first_now}");
    assert_eq!(first_now["fleet_interval"]["fleet"]["pumps"], 2);
    let (stored,): (i64,) = app
        .one("SELECT count(*) FROM assessments WHERE spread_distance IS NOT NULL")
        .await;
    // Two uploads, two re-assessed.
    assert_eq!(stored, 4);
}
