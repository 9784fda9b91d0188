//! The server's JSON API as the frontend sees it: request and response types, and (on wasm32) a
//! typed client. Only the members the page uses are declared; the server may send more.

use serde::{Deserialize, Serialize};

/// Multiplicative factors on the model's default parameters (1 = nominal).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Factors {
    /// Leakage conductance factor `Y_rslope` (scales `R_slope`).
    pub r_slope: f64,
    /// Bulk modulus factor of the pump volume.
    pub beta_ps: f64,
    /// Bulk modulus factor of the load volume.
    pub beta_l: f64,
    /// Bulk modulus factor of the control-piston volume.
    pub beta_cp: f64,
}

impl Default for Factors {
    fn default() -> Self {
        Self {
            r_slope: 1.0,
            beta_ps: 1.0,
            beta_l: 1.0,
            beta_cp: 1.0,
        }
    }
}

/// Body of `POST /api/simulate`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimulateRequest {
    pub factors: Factors,
    /// Output grid size.
    pub points: usize,
    /// End of the window (s).
    pub t_end_s: f64,
}

impl SimulateRequest {
    /// The grid and window the page asks for: the server's defaults.
    pub fn new(factors: Factors) -> Self {
        Self {
            factors,
            points: 300,
            t_end_s: 0.4,
        }
    }
}

/// One simulated step test, in SI units, sampled on a uniform grid.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Transient {
    /// Id of the recorded run.
    pub id: i64,
    /// Time (s).
    pub t_s: Vec<f64>,
    /// Pump outlet pressure Ps (Pa).
    pub ps_pa: Vec<f64>,
    /// Control-piston pressure Pcp (Pa).
    pub pcp_pa: Vec<f64>,
    /// Swashplate angle φ (rad).
    pub phi_rad: Vec<f64>,
}

/// An RFC 9457 problem answered by the server, or a failure to reach it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Problem {
    pub title: String,
    #[serde(default)]
    pub status: u16,
    #[serde(default)]
    pub detail: Option<String>,
    #[serde(default)]
    pub field: Option<String>,
}

impl Problem {
    /// A problem that never reached the server or whose answer could not be read.
    pub fn transport(detail: impl Into<String>) -> Self {
        Self {
            title: "Could not reach the server".into(),
            status: 0,
            detail: Some(detail.into()),
            field: None,
        }
    }
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.title)?;
        if let Some(field) = &self.field {
            write!(f, " ({field})")?;
        }
        if let Some(detail) = &self.detail {
            write!(f, ": {detail}")?;
        }
        Ok(())
    }
}

/// `POST /api/simulate`.
#[cfg(target_arch = "wasm32")]
pub async fn simulate(request: &SimulateRequest) -> Result<Transient, Problem> {
    use gloo_net::http::Request;

    let response = Request::post("/api/simulate")
        .json(request)
        .map_err(|e| Problem::transport(e.to_string()))?
        .send()
        .await
        .map_err(|e| Problem::transport(e.to_string()))?;
    if response.ok() {
        response
            .json::<Transient>()
            .await
            .map_err(|e| Problem::transport(e.to_string()))
    } else {
        let status = response.status();
        Err(response
            .json::<Problem>()
            .await
            .unwrap_or_else(|_| Problem {
                title: format!("HTTP {status}"),
                status,
                detail: None,
                field: None,
            }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn request_serialises_as_the_server_expects() {
        let body = serde_json::to_value(SimulateRequest::new(Factors {
            r_slope: 1.5,
            ..Factors::default()
        }))
        .unwrap();
        assert_eq!(
            body,
            serde_json::json!({
                "factors": { "r_slope": 1.5, "beta_ps": 1.0, "beta_l": 1.0, "beta_cp": 1.0 },
                "points": 300,
                "t_end_s": 0.4
            })
        );
    }

    #[test]
    fn transient_ignores_members_the_page_does_not_use() {
        let t: Transient = serde_json::from_str(
            r#"{"id":3,"t_s":[0.0,0.1],"ps_pa":[1.0,2.0],"pcp_pa":[3.0,4.0],"phi_rad":[0.1,0.2],
                "x_ls_m":[0.0,0.0],"stats":{"steps":10}}"#,
        )
        .unwrap();
        assert_eq!(t.id, 3);
        assert_eq!(t.ps_pa, vec![1.0, 2.0]);
    }

    #[test]
    fn problems_read_and_print_with_their_field() {
        let p: Problem = serde_json::from_str(
            r#"{"type":"about:blank","title":"Invalid request","status":422,
                "detail":"must be a number from 0.1 to 10, got -1","field":"factors.r_slope"}"#,
        )
        .unwrap();
        assert_eq!(
            p.to_string(),
            "Invalid request (factors.r_slope): must be a number from 0.1 to 10, got -1"
        );
    }
}
