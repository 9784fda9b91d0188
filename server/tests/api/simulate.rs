use serde_json::{Value, json};

use crate::helpers::{problem, spawn_app};

fn series(body: &Value, name: &str) -> Vec<f64> {
    body[name]
        .as_array()
        .unwrap_or_else(|| panic!("`{name}` is not an array"))
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect()
}

#[tokio::test]
async fn default_step_test_returns_300_points_and_pressure_rises_after_the_step() {
    let app = spawn_app().await;

    let response = app.post_simulate(&json!({})).await;

    assert_eq!(response.status().as_u16(), 200);
    let body: Value = response.json().await.unwrap();
    for name in [
        "t_s", "ps_pa", "pcp_pa", "phi_rad", "x_ls_m", "v_ls_m_s", "x_cp_m", "v_cp_m_s", "pload_pa",
    ] {
        assert_eq!(series(&body, name).len(), 300, "{name}");
    }
    let t = series(&body, "t_s");
    assert!(
        t.windows(2).all(|w| w[1] > w[0]),
        "time grid not increasing"
    );
    assert!((t[299] - 0.4).abs() < 1e-9, "window ends at {} s", t[299]);
    let ps = series(&body, "ps_pa");
    // The load pressure steps from about 3.5 to 16 MPa: the pump pressure follows it up.
    assert!(ps[299] > ps[0] + 5e6, "Ps {} -> {} Pa", ps[0], ps[299]);
    assert!(body["stats"].is_object(), "{}", body["stats"]);
    assert!(body["id"].as_i64().unwrap() > 0);
}

#[tokio::test]
async fn factors_and_grid_are_applied() {
    let app = spawn_app().await;

    let nominal: Value = app
        .post_simulate(&json!({ "points": 50, "t_end_s": 0.3 }))
        .await
        .json()
        .await
        .unwrap();
    let leaky: Value = app
        .post_simulate(&json!({ "points": 50, "t_end_s": 0.3, "factors": { "r_slope": 1.5 } }))
        .await
        .json()
        .await
        .unwrap();

    assert_eq!(series(&nominal, "t_s").len(), 50);
    assert!((series(&nominal, "t_s")[49] - 0.3).abs() < 1e-9);
    // More leakage needs a larger swash angle to deliver the same load flow.
    let phi_nominal = *series(&nominal, "phi_rad").last().unwrap();
    let phi_leaky = *series(&leaky, "phi_rad").last().unwrap();
    assert!(phi_leaky > phi_nominal, "{phi_leaky} <= {phi_nominal}");
}

#[tokio::test]
async fn each_run_is_recorded() {
    let app = spawn_app().await;

    let body: Value = app
        .post_simulate(&json!({ "points": 20, "factors": { "beta_l": 0.8 } }))
        .await
        .json()
        .await
        .unwrap();
    let id = body["id"].as_i64().unwrap();

    let (request_json, stats_json, created_at): (String, String, String) = app
        .one(&format!(
            "SELECT request_json, stats_json, created_at FROM simulations WHERE id = {id}"
        ))
        .await;
    let request: Value = serde_json::from_str(&request_json).unwrap();
    assert_eq!(request["points"], 20);
    assert_eq!(request["t_end_s"], 0.4, "defaults are stored filled in");
    assert_eq!(request["factors"]["beta_l"], 0.8);
    assert_eq!(request["factors"]["r_slope"], 1.0);
    let stats: Value = serde_json::from_str(&stats_json).unwrap();
    assert_eq!(stats, body["stats"]);
    assert!(created_at.ends_with('Z'), "{}", created_at);
}

#[tokio::test]
async fn out_of_range_values_are_422_naming_the_field() {
    let app = spawn_app().await;

    for (body, field) in [
        (json!({ "factors": { "r_slope": -1.0 } }), "factors.r_slope"),
        (json!({ "factors": { "beta_cp": 0.0 } }), "factors.beta_cp"),
        (json!({ "points": 1 }), "points"),
        (json!({ "t_end_s": 0.0 }), "t_end_s"),
    ] {
        let problem = problem(app.post_simulate(&body).await, 422).await;
        assert_eq!(problem["field"], field, "{body}");
        assert!(
            problem["detail"].as_str().unwrap().contains("got"),
            "{problem}"
        );
    }
    let stored = app.stored_simulations().await;
    assert_eq!(stored, 0, "rejected requests are not recorded");
}

#[tokio::test]
async fn wrong_shapes_are_422_naming_the_json_path() {
    let app = spawn_app().await;

    for (body, field, mentions) in [
        (
            json!({ "points": "many" }),
            "points",
            "invalid type: string",
        ),
        (
            json!({ "points": -1 }),
            "points",
            "invalid value: integer `-1`",
        ),
        (
            json!({ "points": 2.5 }),
            "points",
            "invalid type: floating point",
        ),
        (json!({ "t_end_s": null }), "t_end_s", "invalid type: null"),
        (
            json!({ "factors": { "r_slop": 1.0 } }),
            "factors.r_slop",
            "unknown field `r_slop`",
        ),
        (
            json!({ "factors": { "beta_ps": "1" } }),
            "factors.beta_ps",
            "invalid type: string",
        ),
        (json!({ "factors": 1 }), "factors", "expected a JSON object"),
        (json!({ "steps": 3 }), "steps", "unknown field `steps`"),
    ] {
        let problem = problem(app.post_simulate(&body).await, 422).await;
        assert_eq!(problem["field"], field, "{body}: {problem}");
        assert!(
            problem["detail"].as_str().unwrap().contains(mentions),
            "{body}: {problem}"
        );
    }
    assert_eq!(app.stored_simulations().await, 0);
}

#[tokio::test]
async fn a_number_beyond_f64_is_422_naming_its_field() {
    let app = spawn_app().await;

    for (body, field) in [
        (r#"{"t_end_s": 1e400}"#, "t_end_s"),
        (r#"{"factors": {"r_slope": -1e400}}"#, "factors.r_slope"),
    ] {
        let problem = problem(app.post_simulate_raw(body).await, 422).await;
        assert_eq!(problem["field"], field, "{body}: {problem}");
        assert!(
            problem["detail"]
                .as_str()
                .unwrap()
                .contains("number out of range"),
            "{problem}"
        );
    }
}

#[tokio::test]
async fn bodies_and_factors_that_are_not_objects_are_422() {
    let app = spawn_app().await;

    // serde would read a struct from an array, member by position: `[]` as all defaults.
    for (body, field) in [
        ("[]", "."),
        ("[{}, 20, 0.3]", "."),
        ("null", "."),
        ("300", "."),
        (r#""points""#, "."),
        (r#"{"factors": []}"#, "factors"),
        (r#"{"factors": [1.5]}"#, "factors"),
    ] {
        let problem = problem(app.post_simulate_raw(body).await, 422).await;
        assert_eq!(problem["field"], field, "{body}: {problem}");
        assert!(
            problem["detail"]
                .as_str()
                .unwrap()
                .contains("expected a JSON object"),
            "{body}: {problem}"
        );
    }
    assert_eq!(app.stored_simulations().await, 0, "nothing was simulated");
}

#[tokio::test]
async fn what_is_not_json_is_400_and_undeclared_json_is_415() {
    let app = spawn_app().await;

    for body in [
        "{\"points\": ",
        "",
        "{\"points\": 20} trailing",
        "points=20",
    ] {
        let problem = problem(app.post_simulate_raw(body).await, 400).await;
        assert!(problem.get("field").is_none(), "{body:?}: {problem}");
        assert!(
            problem["detail"]
                .as_str()
                .unwrap()
                .starts_with("the body is not JSON"),
            "{problem}"
        );
    }

    let response = app
        .client
        .post(format!("{}/api/simulate", app.address))
        .header("content-type", "text/plain")
        .body("{}")
        .send()
        .await
        .unwrap();
    problem(response, 415).await;
}
