//! `pumpwatch migrate-store`: the demo fleet (seeded by `serve --demo` on a SQLite file) copied
//! to PostgreSQL (the server of `PUMPWATCH_TEST_POSTGRES`; a second SQLite file when it is not
//! set) and from there into a new SQLite file: the same rows and the same bytes in all three,
//! table by table.

use std::{process::Command, time::Duration};

use pumpwatch_server::db;

use crate::{
    helpers,
    process::{BINARY, Server},
};

/// `pumpwatch migrate-store --from … --to …`: its output, asserting success.
fn migrate_store(from: &str, to: &str) -> String {
    let mut command = Command::new(BINARY);
    command.args(["migrate-store", "--from", from, "--to", to]);
    for (name, _) in std::env::vars_os() {
        if name.to_string_lossy().starts_with("PUMPWATCH_") {
            command.env_remove(name);
        }
    }
    let output = command.output().expect("run pumpwatch migrate-store");
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    assert!(
        output.status.success(),
        "migrate-store {from} → {to}: {}\n{stdout}\n{}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    stdout
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_demo_fleet_moves_to_postgres_and_back_with_the_same_rows_and_bytes() {
    let dir = tempfile::tempdir().expect("temp dir");
    let source = format!("sqlite:{}", dir.path().join("demo.db").display());
    let mut server = Server::start_url(&source, dir.path(), &["--demo"], &[]).await;
    server
        .wait_for_line_unless(
            "the demo fleet is ready",
            "seeding the demo fleet failed",
            Duration::from_secs(180),
        )
        .await;
    let status = server.terminate(Duration::from_secs(60)).await;
    assert!(status.success(), "the demo server stopped: {status}");

    let middle = match std::env::var("PUMPWATCH_TEST_POSTGRES") {
        Ok(server) if !server.is_empty() => helpers::fresh_postgres_database(&server).await,
        _ => format!("sqlite:{}", dir.path().join("middle.db").display()),
    };
    let back = format!("sqlite:{}", dir.path().join("back.db").display());
    let there = migrate_store(&source, &middle);
    let and_back = migrate_store(&middle, &back);

    // What each run printed (per table: rows, SHA-256 of the rows) is the same both ways …
    let table = |out: &str| -> Vec<String> {
        out.lines()
            .filter(|l| !l.starts_with("copied "))
            .map(str::to_owned)
            .collect()
    };
    assert_eq!(table(&there), table(&and_back));
    // … and so is what the three stores hold, read here.
    let mut sums = Vec::new();
    for url in [&source, &middle, &back] {
        let store = db::connect(url).await.expect("open a store");
        sums.push(db::copy::summarise(&store).await.expect("summarise"));
        store.close().await;
    }
    assert_eq!(sums[0], sums[1], "{source} and {middle}");
    assert_eq!(sums[0], sums[2], "{source} and {back}");
    let rows = |table: &str| {
        sums[0]
            .iter()
            .find(|s| s.table == table)
            .map_or(0, |s| s.rows)
    };
    // The demo fleet, not an empty store: accounts, files, tests, assessments, jobs.
    assert_eq!(rows("pumps"), 12, "{there}");
    for table in [
        "users",
        "blobs",
        "step_tests",
        "assessments",
        "estimators",
        "jobs",
    ] {
        assert!(rows(table) > 0, "{table}: {there}");
    }
    // The copy keeps going: a new row in the PostgreSQL store gets a new id.
    let store = db::connect(&middle).await.expect("open the copy");
    let id = db::users::insert(
        &store,
        "after-the-move",
        pumpwatch_server::domain::Role::Manager,
        "x",
    )
    .await
    .expect("insert an account")
    .expect("a new name");
    assert!(
        id as u64 > rows("users"),
        "id {id} after {} users",
        rows("users")
    );
    store.close().await;
}
