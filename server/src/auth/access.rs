//! What each action needs: one marker type per kind of action, naming the roles that may take it
//! (the table is [`Permission`]'s, shared with the browser).

use pumpwatch_wire::auth::Permission;

use crate::domain::Role;

/// A kind of action and the roles that may take it.
pub trait Access: Send + Sync + 'static {
    /// What the action is, for the 403's message ("upload tests").
    const ACTION: &'static str;
    /// The roles allowed.
    const ROLES: &'static [Role];
}

macro_rules! access {
    ($(#[$doc:meta])* $name:ident => $action:ident) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy)]
        pub struct $name;
        impl Access for $name {
            const ACTION: &'static str = Permission::$action.describe();
            const ROLES: &'static [Role] = Permission::$action.roles();
        }
    };
}

access!(
    /// Read anything: pumps, tests, estimates, the fleet, models, jobs.
    View => View
);
access!(
    /// Upload step-test and leakage-test logs, inspect logs.
    Upload => Upload
);
access!(
    /// Register a pump (a technician meets new serials at the bench).
    CreatePumps => CreatePumps
);
access!(
    /// Change or archive a pump's data.
    EditPumps => EditPumps
);
access!(
    /// CSV exports of the fleet and of pump histories.
    Export => Export
);
access!(
    /// Pump types, estimators, training, calibration, re-assessment and analysis jobs.
    Engineering => Engineering
);
access!(
    /// Accounts.
    Admin => Admin
);
access!(
    /// Alert subscriptions.
    Alerts => Alerts
);
