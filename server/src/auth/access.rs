//! What each action needs: one marker type per kind of action, naming the roles that may take it.

use crate::domain::Role;

/// A kind of action and the roles that may take it.
pub trait Access: Send + Sync + 'static {
    /// What the action is, for the 403's message ("upload tests").
    const ACTION: &'static str;
    /// The roles allowed.
    const ROLES: &'static [Role];
}

macro_rules! access {
    ($(#[$doc:meta])* $name:ident, $action:literal, [$($role:ident),+]) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy)]
        pub struct $name;
        impl Access for $name {
            const ACTION: &'static str = $action;
            const ROLES: &'static [Role] = &[$(Role::$role),+];
        }
    };
}

access!(
    /// Read anything: pumps, tests, estimates, the fleet, models, jobs.
    View, "view", [Technician, Manager, Engineer, Admin]
);
access!(
    /// Upload step-test and leakage-test logs, inspect logs.
    Upload, "upload tests", [Technician, Engineer, Admin]
);
access!(
    /// Register a pump (a technician meets new serials at the bench).
    CreatePumps, "register pumps", [Technician, Engineer, Admin]
);
access!(
    /// Change or archive a pump's data.
    EditPumps, "edit pumps", [Engineer, Admin]
);
access!(
    /// CSV exports of the fleet and of pump histories.
    Export, "export", [Manager, Engineer, Admin]
);
access!(
    /// Pump types, estimators, training, calibration, re-assessment and analysis jobs.
    Engineering, "configure pump types, estimators and jobs", [Engineer, Admin]
);
access!(
    /// Accounts.
    Admin, "manage accounts", [Admin]
);
