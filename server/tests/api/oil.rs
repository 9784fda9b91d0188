//! A pump type's oil: leakage normalised to its reference temperature, classed and trended on
//! that (issue 13). One pump, its leakage stated at 50 °C, step-tested on the virtual rig with
//! the oil at 30 and at 70 °C: as measured the two tests differ severalfold, normalised they
//! agree, and the pump's history and the fleet carry the normalised values.

use pumpwatch_core::{
    oil::CELSIUS_ZERO_K,
    rig::{self, DaqDialect, Mismatch, OilTemperature, PressureUnit, RigConfig},
};
use pumpwatch_wire::pumps::OilSpec;
use serde_json::{Value, json};

use crate::helpers::{problem, spawn_app};

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn vg68() -> OilSpec {
    OilSpec::grade(68, 100.0, 50.0)
}

/// A rig log of a pump of leakage factor `factor` at 50 °C, tested with the oil at `t_c`
/// (`with_channel`: the log has its temperature column; without it the oil still changes the
/// leakage, but the file does not say so).
fn rig_log_at(factor: f64, t_c: f64, seed: u64, with_channel: bool) -> Vec<u8> {
    let oil = vg68().reference().unwrap();
    let config = RigConfig {
        r_slope_factor: factor,
        seed,
        steps: 2,
        sample_rate_hz: 2500.0,
        mismatch: Mismatch::None,
        oil_temperature: Some(OilTemperature {
            oil: oil.oil,
            reference_temperature_k: oil.reference_temperature_k,
            start_k: t_c + CELSIUS_ZERO_K,
            end_k: t_c + CELSIUS_ZERO_K,
        }),
        ..RigConfig::default()
    };
    let mut log = rig::run(&config).expect("the rig runs");
    if !with_channel {
        log.temperature_k = None;
    }
    log.to_csv(DaqDialect::Comma, PressureUnit::Psi)
        .into_bytes()
}

#[tokio::test]
async fn a_bad_oil_is_refused_naming_its_field() {
    let app = spawn_app().await;
    for (oil, field) in [
        (json!({"iso_vg": 47}), "oil.iso_vg"),
        (
            json!({"iso_vg": 46, "nu40_mm2_s": 46, "nu100_mm2_s": 6.8}),
            "oil.iso_vg",
        ),
        (json!({"nu40_mm2_s": 46}), "oil.nu100_mm2_s"),
        (
            json!({"nu40_mm2_s": 6.8, "nu100_mm2_s": 46}),
            "oil.nu40_mm2_s",
        ),
        (
            json!({"iso_vg": 46, "reference_temperature_c": 400}),
            "oil.reference_temperature_c",
        ),
    ] {
        let response = app
            .client
            .post(app.url("/api/pump-types"))
            .json(&json!({"name": "bad oil", "oil": oil}))
            .send()
            .await
            .unwrap();
        let body = problem(response, 422).await;
        assert_eq!(body["field"], field, "{oil}: {body}");
    }
    assert_eq!(app.count("pump_types").await, 0);
}

#[tokio::test]
async fn leakage_is_classed_and_trended_at_the_reference_temperature() {
    let app = spawn_app().await;
    let created = app
        .post_json(
            "/api/pump-types",
            &json!({"name": "PCLS on VG 68", "oil": serde_json::to_value(vg68()).unwrap()}),
            201,
        )
        .await;
    let type_id = created["id"].as_i64().unwrap();
    assert_eq!(created["oil"]["iso_vg"], 68);
    let nu40 = f(&created["oil_viscosity"]["nu40_mm2_s"]);
    assert!((nu40 - 68.0).abs() < 1e-6, "{created}");
    let vi = f(&created["oil_viscosity"]["viscosity_index"]);
    assert!((vi - 100.0).abs() < 0.5, "{created}");
    // The type as read back, once more through PUT, keeps its oil.
    let put = app
        .client
        .put(app.url(&format!("/api/pump-types/{type_id}")))
        .json(&json!({"name": "PCLS on VG 68", "oil": created["oil"]}))
        .send()
        .await
        .unwrap();
    assert_eq!(put.status(), 200);
    assert_eq!(put.json::<Value>().await.unwrap()["oil"], created["oil"]);

    app.trained_estimator(type_id).await;
    app.pump("OIL-1", type_id, "Plant").await;
    let mut by_temperature = Vec::new();
    for (k, (t_c, with_channel)) in [(30.0, true), (70.0, true), (70.0, false)]
        .into_iter()
        .enumerate()
    {
        let bytes = rig_log_at(0.8, t_c, 40 + k as u64, with_channel);
        let tested_at = format!("2026-0{}-01T08:00:00Z", k + 1);
        let t_text = format!("{t_c}");
        let mut fields = vec![("tested_at", tested_at.as_str())];
        if !with_channel {
            fields.push(("oil_temperature_c", t_text.as_str()));
        }
        let response = app
            .upload(
                &app.client,
                "OIL-1",
                &format!("oil-{k}.csv"),
                bytes,
                &fields,
            )
            .await;
        assert_eq!(response.status(), 201, "{}", response.text().await.unwrap());
        let uploaded: Value = response.json().await.unwrap();
        let done = app.wait_for_job(uploaded["job_id"].as_i64().unwrap()).await;
        assert_eq!(done["state"], "succeeded", "{done}");
        let test = app
            .get_json(&format!("/api/tests/{}", uploaded["test"]["id"]))
            .await;
        let result = &test["assessment"]["result"];
        let n = &result["normalised"];
        assert!(n.is_object(), "no normalised leakage: {result}");
        let t_k = f(&n["temperature_k"]);
        assert!((t_k - CELSIUS_ZERO_K - t_c).abs() < 0.5, "{n}");
        assert_eq!(f(&n["reference_temperature_k"]), 50.0 + CELSIUS_ZERO_K);
        by_temperature.push((
            f(&result["leakage_factor"]),
            f(&n["leakage_factor"]),
            f(&n["case_drain_at_reference_m3_s"]),
        ));
    }
    println!("(measured, normalised, flow at reference) per test: {by_temperature:?}");
    let [
        (cold, cold_n, _),
        (warm, warm_n, _),
        (_, warm_meta_n, warm_meta_flow),
    ] = by_temperature[..]
    else {
        unreachable!()
    };
    // Thin oil leaks more: as measured, the 70 °C test reads several times the 30 °C one.
    assert!(
        warm > 3.0 * cold,
        "measured {cold} at 30 °C, {warm} at 70 °C"
    );
    // Normalised to 50 °C both read the pump's 0.8 (the small test estimator's error, scaled
    // by ν(T)/ν(50 °C) — 2.3 at 30 °C — is what is left).
    for (label, v) in [
        ("30 °C", cold_n),
        ("70 °C", warm_n),
        ("70 °C (form)", warm_meta_n),
    ] {
        assert!((v - 0.8).abs() < 0.2, "{label}: normalised {v}");
    }
    assert!((warm_n - warm_meta_n).abs() < 0.2);

    // The pump's history and the fleet rest on the normalised values.
    let fleet = app.get_json("/api/fleet").await;
    let pump = fleet["pumps"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["serial"] == "OIL-1")
        .unwrap();
    assert_eq!(f(&pump["leakage_factor"]), warm_meta_n, "{pump}");
    assert_eq!(f(&pump["case_drain_ref_m3_s"]), warm_meta_flow, "{pump}");
}
