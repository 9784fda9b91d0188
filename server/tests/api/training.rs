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
