//! Signing in, the signed-in user, and the four roles.

use std::{fmt, str::FromStr};

use serde::{Deserialize, Serialize};

/// A user's role. Not a ranking: a manager may export but not upload, a technician the other way
/// round; an admin may do everything.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Uploads tests, views everything a pump's tests show.
    Technician,
    /// Views everything, exports.
    Manager,
    /// Pump types, estimators, training and analysis jobs, and what a technician does.
    Engineer,
    /// Accounts, and everything else.
    Admin,
}

impl Role {
    pub const ALL: [Role; 4] = [Self::Technician, Self::Manager, Self::Engineer, Self::Admin];

    pub fn as_str(self) -> &'static str {
        match self {
            Self::Technician => "technician",
            Self::Manager => "manager",
            Self::Engineer => "engineer",
            Self::Admin => "admin",
        }
    }

    /// Whether this role has `permission`.
    pub fn may(self, permission: Permission) -> bool {
        permission.roles().contains(&self)
    }
}

/// A kind of action and the roles that may take it: the server's access checks and the
/// browser's choice of what to offer read this one table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Permission {
    /// Read anything: pumps, tests, estimates, the fleet, models, jobs.
    View,
    /// Upload step-test and leakage-test logs, inspect logs.
    Upload,
    /// Register a pump (a technician meets new serials at the bench).
    CreatePumps,
    /// Change or archive a pump's data.
    EditPumps,
    /// CSV exports of the fleet and of pump histories.
    Export,
    /// Pump types, estimators, training, calibration, re-assessment and analysis jobs.
    Engineering,
    /// Accounts.
    Admin,
    /// Alert subscriptions (webhooks and e-mail): create, test, pause, delete.
    Alerts,
}

impl Permission {
    pub const fn roles(self) -> &'static [Role] {
        use Role::*;
        match self {
            Self::View => &[Technician, Manager, Engineer, Admin],
            Self::Upload | Self::CreatePumps => &[Technician, Engineer, Admin],
            Self::EditPumps | Self::Engineering => &[Engineer, Admin],
            Self::Export | Self::Alerts => &[Manager, Engineer, Admin],
            Self::Admin => &[Admin],
        }
    }

    /// What the action is, for a refusal ("upload tests").
    pub const fn describe(self) -> &'static str {
        match self {
            Self::View => "view",
            Self::Upload => "upload tests",
            Self::CreatePumps => "register pumps",
            Self::EditPumps => "edit pumps",
            Self::Export => "export",
            Self::Engineering => "configure pump types, estimators and jobs",
            Self::Admin => "manage accounts",
            Self::Alerts => "subscribe to alerts",
        }
    }
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Role {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|r| r.as_str() == s)
            .ok_or_else(|| {
                format!("unknown role {s:?}: expected technician, manager, engineer or admin")
            })
    }
}

/// Body of `POST /api/auth/login`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct LoginRequest {
    pub username: String,
    pub password: String,
}

/// An account.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct User {
    pub id: i64,
    pub username: String,
    pub role: Role,
    pub created_at: String,
    /// Set when the account was disabled; a disabled account cannot sign in or use its tokens.
    pub disabled_at: Option<String>,
}

/// Body of `POST /api/users` (admins).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct NewUser {
    pub username: String,
    pub role: Role,
    /// At least 10 characters.
    pub password: String,
}

/// Body of `PATCH /api/users/{id}` (admins): only the members present change.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct UserChange {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub role: Option<Role>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub password: Option<String>,
    /// Disable (true) or enable (false): a disabled account's sessions end and its tokens stop.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disabled: Option<bool>,
}

/// The signed-in user and what a browser needs besides the cookie.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SessionInfo {
    pub user: User,
    /// Send back in `X-CSRF-Token` on state-changing requests when the browser does not send
    /// `Sec-Fetch-Site`/`Origin` (every current browser does).
    pub csrf_token: Option<String>,
    /// When the session ends.
    pub expires_at: Option<String>,
    /// `session` or `token`.
    pub authenticated_by: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roles_read_back_what_they_write() {
        for role in Role::ALL {
            assert_eq!(role.as_str().parse::<Role>(), Ok(role));
            assert_eq!(serde_json::to_value(role).unwrap(), role.as_str());
        }
        assert!("root".parse::<Role>().unwrap_err().contains("unknown role"));
    }
}
