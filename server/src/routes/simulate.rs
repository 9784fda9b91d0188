//! `POST /api/simulate`: run one step-test transient of the pump model and record the run.
//!
//! The body is parsed once, here, into the core's types (`Factors`, `StepTest`, validated
//! `PumpParams`); nothing past [`to_spec`] sees raw numbers from the client.

use anyhow::Context as _;
use axum::{Json, extract::State};
use pumpwatch_core::{
    params::PumpParams,
    scenario::{self, SimulationError, StepTest},
};

use crate::{
    auth::{Authorized, View},
    db::simulations::{self, NewSimulation},
    error::ApiError,
    routes::extract::JsonObject,
    state::AppState,
};

pub use pumpwatch_wire::simulate::{SimulateRequest, SimulateResponse};

/// Largest grid a client may ask for.
pub const MAX_POINTS: usize = 20_000;
/// Longest window a client may ask for, in seconds (the cost grows with it).
pub const MAX_T_END_S: f64 = 5.0;
/// Largest multiplicative factor on a default parameter (Table 4.2's box spans 0.01–1.99).
pub const MAX_FACTOR: f64 = 10.0;

/// A request checked and turned into what the core simulates.
#[derive(Debug, Clone)]
pub struct SimulationSpec {
    pub params: PumpParams,
    pub test: StepTest,
}

/// Check every value of `request` and build the model inputs; errors name the field at fault.
pub fn to_spec(request: &SimulateRequest) -> Result<SimulationSpec, ApiError> {
    let f = &request.factors;
    for (name, value) in [
        ("factors.r_slope", f.r_slope),
        ("factors.beta_ps", f.beta_ps),
        ("factors.beta_l", f.beta_l),
        ("factors.beta_cp", f.beta_cp),
    ] {
        if !(value.is_finite() && value > 0.0 && value <= MAX_FACTOR) {
            return Err(ApiError::validation(
                name,
                format!("must be greater than 0 and at most {MAX_FACTOR}, got {value}"),
            ));
        }
    }
    if !(2..=MAX_POINTS).contains(&request.points) {
        return Err(ApiError::validation(
            "points",
            format!("must be from 2 to {MAX_POINTS}, got {}", request.points),
        ));
    }
    let defaults = StepTest::default();
    if !(request.t_end_s.is_finite()
        && request.t_end_s > defaults.t_step_s
        && request.t_end_s <= MAX_T_END_S)
    {
        return Err(ApiError::validation(
            "t_end_s",
            format!(
                "must be after the step at {} s and at most {MAX_T_END_S} s, got {}",
                defaults.t_step_s, request.t_end_s
            ),
        ));
    }
    // Only the factors move the parameters off their (valid) defaults.
    let params = PumpParams::default().with_factors(f);
    params
        .validate()
        .map_err(|err| ApiError::validation("factors", err.to_string()))?;
    let test = StepTest {
        t_end_s: request.t_end_s,
        points: request.points,
        ..defaults
    };
    test.validate().map_err(simulation_error)?;
    Ok(SimulationSpec { params, test })
}

/// Inputs at fault name their field; a model that cannot be solved is a 422 of its own.
fn simulation_error(err: SimulationError) -> ApiError {
    match err {
        SimulationError::BadScenario { field, .. } => ApiError::validation(field, err.to_string()),
        SimulationError::Params(_) => ApiError::validation("factors", err.to_string()),
        _ => ApiError::Simulation(err.to_string()),
    }
}

/// One step-test transient of the pump model with the given factors; the run is recorded.
#[utoipa::path(post, path = "/simulate", tag = "model", request_body = SimulateRequest,
    responses((status = 200, body = SimulateResponse), (status = "4XX", body = crate::error::Problem)))]
pub async fn simulate(
    State(state): State<AppState>,
    _: Authorized<View>,
    JsonObject(request): JsonObject<SimulateRequest>,
) -> Result<Json<SimulateResponse>, ApiError> {
    let spec = to_spec(&request)?;

    let permit = state.cpu.acquire().await.context("CPU semaphore closed")?;
    let result = tokio::task::spawn_blocking(move || scenario::simulate(&spec.params, &spec.test))
        .await
        .context("simulation task panicked")?;
    drop(permit);
    let transient = result.map_err(simulation_error)?;

    let request_json = serde_json::to_string(&request).context("serialising the request")?;
    let stats_json = serde_json::to_string(&transient.stats).context("serialising the stats")?;
    let id = simulations::insert(
        &state.db,
        &NewSimulation {
            request_json: &request_json,
            stats_json: &stats_json,
        },
    )
    .await?;
    tracing::info!(id, "simulation recorded");
    Ok(Json(SimulateResponse { id, transient }))
}
