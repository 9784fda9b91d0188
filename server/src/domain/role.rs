//! The four roles and what each may do.

use serde::{Deserialize, Serialize};
use std::{fmt, str::FromStr};

/// A user's role. Not a ranking: a manager may export but not upload, a technician the other way
/// round; an admin may do everything.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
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
