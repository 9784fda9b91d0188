//! Who is signed in and their display units, shared by every page through Leptos' context.

use leptos::prelude::*;
use pumpwatch_wire::auth::{Permission, Role, SessionInfo};

use crate::units::Units;

const UNITS_KEY: &str = "pumpwatch.units";

#[derive(Debug, Clone, Copy)]
pub struct Session {
    /// The signed-in user; `None` before the check or when signed out.
    pub info: RwSignal<Option<SessionInfo>>,
    /// The first `/api/auth/me` has answered.
    pub checked: RwSignal<bool>,
    pub units: RwSignal<Units>,
}

impl Session {
    pub fn new() -> Self {
        let stored = storage()
            .and_then(|s| s.get_item(UNITS_KEY).ok().flatten())
            .map(|t| Units::from_storage(&t))
            .unwrap_or_default();
        Self {
            info: RwSignal::new(None),
            checked: RwSignal::new(false),
            units: RwSignal::new(stored),
        }
    }

    pub fn role(&self) -> Option<Role> {
        self.info.with(|i| i.as_ref().map(|i| i.user.role))
    }

    /// The signed-in user may take `permission` (tracked: views re-render when the user changes).
    pub fn may(&self, permission: Permission) -> bool {
        self.role().is_some_and(|r| r.may(permission))
    }

    pub fn set_units(&self, units: Units) {
        self.units.set(units);
        if let Some(s) = storage() {
            let _ = s.set_item(UNITS_KEY, &units.to_storage());
        }
    }
}

fn storage() -> Option<web_sys::Storage> {
    web_sys::window()?.local_storage().ok().flatten()
}

pub fn use_session() -> Session {
    expect_context::<Session>()
}

/// The user's units (tracked).
pub fn units() -> Units {
    use_session().units.get()
}
