//! Step tests: storing an uploaded log (read, stored exactly as sent, an assessment queued, in
//! one transaction) and the view of a stored test.

use pumpwatch_wire::{
    profiles::ProfileUsed,
    step_tests::{AssessmentView, LogSummary, StepTest, Uploaded},
};

use crate::{
    auth::secret,
    db::{self, step_tests::StepTestRow},
    error::ApiError,
    jobs::{self, JobRequest, assess::AssessJob},
    pipeline,
    services::logs,
    state::AppState,
};

/// A step-test log to store, checked at the edge.
#[derive(Debug)]
pub struct NewUpload {
    pub file_name: String,
    pub bytes: axum::body::Bytes,
    /// Stored form (UTC text).
    pub tested_at: String,
    pub operator: String,
    pub oil_temperature_c: Option<f64>,
    pub speed_rpm: Option<f64>,
    /// How to read it (the channels required are set here, from the type's estimator).
    pub options: pumpwatch_core::log::ReadOptions,
    /// The bench profile (id, version) the options came from, if any: recorded on the test.
    pub profile: Option<(i64, i64)>,
}

/// Read, store and queue the assessment of an uploaded log for `pump` (the upload route and
/// the demo fleet both come through here). Bytes already stored for the pump answer the stored
/// test with `duplicate` set and nothing queued.
pub async fn store(
    state: &AppState,
    pump: &db::pumps::PumpRow,
    upload: NewUpload,
    user_id: i64,
) -> Result<Uploaded, ApiError> {
    let NewUpload {
        file_name,
        bytes,
        tested_at,
        operator,
        oil_temperature_c: oil,
        speed_rpm: speed,
        mut options,
        profile,
    } = upload;
    let pump_type = db::pump_types::find(&state.db, pump.pump_type_id)
        .await?
        .ok_or_else(|| ApiError::missing("pump type"))?;
    let estimator = match pump_type.active_estimator_id {
        Some(id) => Some(pipeline::estimator(&state.db, &state.estimators, id).await?),
        None => None,
    };
    options.required = pipeline::required_channels(estimator.as_deref());
    let sha = secret::sha256_hex(&bytes);

    // A file of several blocks is one test per block.
    let asked_block = options
        .block
        .map_or(0, |b| i64::try_from(b).unwrap_or(i64::MAX));
    if let Some(existing) =
        db::step_tests::find_by_blob(&state.db, pump.id, &sha, asked_block).await?
    {
        let test = view(state, existing).await?;
        return Ok(Uploaded {
            test,
            job_id: None,
            duplicate: true,
        });
    }
    let log = logs::read_uploaded(state, file_name.clone(), bytes.clone(), options.clone()).await?;
    let summary =
        serde_json::to_string(&LogSummary::of(&log)).map_err(|e| ApiError::Internal(e.into()))?;
    let options_json = serde_json::to_string(&options).map_err(|e| ApiError::Internal(e.into()))?;
    let block = log
        .block
        .map_or(0, |b| i64::try_from(b).unwrap_or(i64::MAX));

    let mut tx = state.db.begin().await?;
    if estimator.is_some() {
        let open = db::jobs::open_for_user(&mut tx, user_id).await?;
        if open >= state.settings.max_jobs_per_user {
            return Err(ApiError::TooMany {
                message: format!("you have {open} unfinished jobs: wait for some to finish"),
                retry_after_s: Some(10),
            });
        }
    }
    db::blobs::put(&mut tx, &sha, &bytes).await?;
    let inserted = db::step_tests::insert(
        &mut tx,
        &db::step_tests::NewStepTest {
            pump_id: pump.id,
            blob_sha256: &sha,
            block,
            file_name: &file_name,
            tested_at: &tested_at,
            operator: &operator,
            oil_temperature_c: oil,
            speed_rpm: speed,
            read_options_json: &options_json,
            summary_json: &summary,
            uploaded_by: Some(user_id),
        },
    )
    .await?;
    let Some(test_id) = inserted else {
        // The same bytes arrived concurrently and won: answer with that test.
        tx.rollback().await?;
        let existing = db::step_tests::find_by_blob(&state.db, pump.id, &sha, block)
            .await?
            .ok_or_else(|| ApiError::missing("test"))?;
        let test = view(state, existing).await?;
        return Ok(Uploaded {
            test,
            job_id: None,
            duplicate: true,
        });
    };
    if let Some((profile_id, version)) = profile {
        db::bench_profiles::record_on_test(&mut tx, test_id, profile_id, version).await?;
    }
    let job_id = match pump_type.active_estimator_id {
        Some(estimator_id) => Some(
            jobs::insert(
                &mut tx,
                &JobRequest::Assess(AssessJob {
                    test_id,
                    estimator_id: Some(estimator_id),
                }),
                Some(user_id),
            )
            .await?,
        ),
        None => None,
    };
    tx.commit().await?;
    state.job_queued.notify_waiters();
    tracing::info!(test_id, pump = %pump.serial, bytes = bytes.len(), "test uploaded");
    let row = db::step_tests::find(&state.db, test_id)
        .await?
        .ok_or_else(|| ApiError::missing("test"))?;
    let test = view(state, row).await?;
    Ok(Uploaded {
        test,
        job_id,
        duplicate: false,
    })
}

/// A stored test as the API shows it, with its newest assessment and the bench profile it was
/// read with.
pub async fn view(state: &AppState, row: StepTestRow) -> Result<StepTest, ApiError> {
    let pump = db::pumps::find(&state.db, row.pump_id)
        .await?
        .ok_or_else(|| ApiError::missing("pump"))?;
    let assessment = db::assessments::list_for_test(&state.db, row.id)
        .await?
        .into_iter()
        .next()
        .map(assessment_view)
        .transpose()?;
    let size = blob_size(state, &row.blob_sha256).await?;
    Ok(StepTest {
        id: row.id,
        pump_id: row.pump_id,
        serial: pump.serial,
        file_name: row.file_name,
        sha256: row.blob_sha256,
        size_bytes: size,
        tested_at: row.tested_at,
        operator: row.operator,
        oil_temperature_c: row.oil_temperature_c,
        speed_rpm: row.speed_rpm,
        read_options: serde_json::from_str(&row.read_options_json).unwrap_or_default(),
        summary: serde_json::from_str(&row.summary_json)
            .map_err(|e| ApiError::Internal(e.into()))?,
        uploaded_by: row.uploaded_by,
        created_at: row.created_at,
        assessment,
        profile: db::bench_profiles::used_by_test(&state.db, row.id)
            .await?
            .map(|u| ProfileUsed {
                id: u.id,
                version: u.version,
                name: u.name,
            }),
    })
}

async fn blob_size(state: &AppState, sha: &str) -> Result<usize, ApiError> {
    let size = db::blobs::size(&state.db, sha).await?.unwrap_or(0);
    Ok(usize::try_from(size).unwrap_or(0))
}

/// An assessment row as the API shows it.
pub fn assessment_view(row: db::assessments::AssessmentRow) -> Result<AssessmentView, ApiError> {
    Ok(AssessmentView {
        id: row.id,
        estimator_id: row.estimator_id,
        job_id: row.job_id,
        created_at: row.created_at,
        result: serde_json::from_str(&row.result_json).map_err(|e| ApiError::Internal(e.into()))?,
    })
}
