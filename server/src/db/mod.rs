//! The store: SQLite (one file, the default) or PostgreSQL (a database server shared by several
//! processes), one module of named queries per table.
//!
//! [`Db`] is the pool the service holds, [`Tx`] a write transaction, [`Conn`] either of them
//! borrowed for one query. Each query function writes its query once, with `both!`: one text
//! with `$N` parameters, which sqlx checks at compile time against each backend's schema
//! (`.sqlx/` has the offline data of both; `cargo xtask sqlx-prepare` regenerates it) and runs on
//! the backend at hand. The few queries whose SQL must differ are written twice with `on!`, each
//! pair under a `// Dialect:` comment saying why. The tables, columns and values are the same on
//! both (`migrations/` and `migrations/postgres/`, numbered apart: see [`MIGRATOR_POSTGRES`]), so
//! that a store moves from one to the other row for row (`pumpwatch migrate-store`).
//!
//! SQLite settings, and why: WAL, so readers never wait for the writer and a crash loses nothing
//! that was committed; `synchronous = FULL`, because in WAL mode NORMAL may lose the last commits
//! on a power cut, and a test bench that got a 2xx for an upload must find it stored (a commit
//! costs one more fsync, well under a millisecond on the machines we measured); foreign keys on;
//! a 5 s busy timeout, so concurrent writers queue instead of failing.

use std::{path::Path, str::FromStr, time::Duration};

use sqlx::{
    ConnectOptions as _, Connection as _, PgPool, Postgres, Sqlite, SqlitePool, Transaction,
    postgres::{PgConnectOptions, PgConnection, PgPoolOptions},
    sqlite::{
        SqliteConnectOptions, SqliteConnection, SqliteJournalMode, SqlitePoolOptions,
        SqliteSynchronous,
    },
};

/// Which database a URL names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    Sqlite,
    Postgres,
}

impl Backend {
    /// `sqlite:…` or `postgres://…` (`postgresql://…`); `None` for any other scheme.
    pub fn of_url(url: &str) -> Option<Self> {
        let scheme = url.split(':').next().unwrap_or_default();
        match scheme {
            "sqlite" => Some(Self::Sqlite),
            "postgres" | "postgresql" => Some(Self::Postgres),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Sqlite => "sqlite",
            Self::Postgres => "postgres",
        }
    }
}

/// The store's pool (migrated): cheap to clone.
#[derive(Debug, Clone)]
pub enum Db {
    Sqlite(SqlitePool),
    Postgres(PgPool),
}

/// A write transaction on either backend (see [`Db::begin`]).
#[derive(Debug)]
pub enum Tx {
    Sqlite(Transaction<'static, Sqlite>),
    Postgres(Transaction<'static, Postgres>),
}

/// The pool or a transaction's connection, borrowed for one query: what the query functions
/// take (`&db`, `&mut tx`).
#[derive(Debug)]
pub enum Conn<'c> {
    SqlitePool(&'c SqlitePool),
    Sqlite(&'c mut SqliteConnection),
    PostgresPool(&'c PgPool),
    Postgres(&'c mut PgConnection),
}

impl<'c> From<&'c Db> for Conn<'c> {
    fn from(db: &'c Db) -> Self {
        match db {
            Db::Sqlite(pool) => Self::SqlitePool(pool),
            Db::Postgres(pool) => Self::PostgresPool(pool),
        }
    }
}

impl<'c> From<&'c mut Tx> for Conn<'c> {
    fn from(tx: &'c mut Tx) -> Self {
        match tx {
            Tx::Sqlite(tx) => Self::Sqlite(tx),
            Tx::Postgres(tx) => Self::Postgres(tx),
        }
    }
}

impl<'c, 'd> From<&'c mut Conn<'d>> for Conn<'c> {
    fn from(conn: &'c mut Conn<'d>) -> Self {
        match conn {
            Conn::SqlitePool(pool) => Self::SqlitePool(pool),
            Conn::Sqlite(c) => Self::Sqlite(c),
            Conn::PostgresPool(pool) => Self::PostgresPool(pool),
            Conn::Postgres(c) => Self::Postgres(c),
        }
    }
}

/// `on!(db, |c| SQLITE, |c| POSTGRES)`: the expression of `db`'s backend, with `c` its executor
/// (`db` is anything that is `Into<Conn>`); written like two closures so that rustfmt lays it
/// out. For the queries whose SQL differs between the backends (`// Dialect: …`); the others are
/// written once, with `both!`.
macro_rules! on {
    ($db:expr, |$c:ident| $lite:expr, |$c2:ident| $pg:expr $(,)?) => {
        match ::core::convert::Into::<$crate::db::Conn<'_>>::into($db) {
            $crate::db::Conn::SqlitePool($c) => $lite,
            $crate::db::Conn::Sqlite($c) => $lite,
            $crate::db::Conn::PostgresPool($c2) => $pg,
            $crate::db::Conn::Postgres($c2) => $pg,
        }
    };
}

// The query macros of each backend: sqlx's, checked against the offline data (or a live database
// of that backend). `cargo xtask sqlx-prepare` describes the queries of one backend at a time
// against a live database (sqlx reads one database URL per crate), so in each of its two builds
// the other backend's queries are stand-ins ([`prepare::Unchecked`]) that only type-check; those
// builds are never run. The offline data is keyed by the query's text, so the two texts of a
// query must differ: `both!` starts the PostgreSQL one with `/* PostgreSQL */`.
#[cfg(not(feature = "sqlx-prepare-pg"))]
macro_rules! lite_query {
    ($($t:tt)*) => { sqlx::query!($($t)*) };
}
#[cfg(not(feature = "sqlx-prepare-pg"))]
macro_rules! lite_query_as {
    ($($t:tt)*) => { sqlx::query_as!($($t)*) };
}
#[cfg(not(feature = "sqlx-prepare-pg"))]
macro_rules! lite_query_scalar {
    ($($t:tt)*) => { sqlx::query_scalar!($($t)*) };
}
#[cfg(not(feature = "sqlx-prepare-sqlite"))]
macro_rules! pg_query {
    ($($t:tt)*) => { sqlx::query!($($t)*) };
}
#[cfg(not(feature = "sqlx-prepare-sqlite"))]
macro_rules! pg_query_as {
    ($($t:tt)*) => { sqlx::query_as!($($t)*) };
}
#[cfg(not(feature = "sqlx-prepare-sqlite"))]
macro_rules! pg_query_scalar {
    ($($t:tt)*) => { sqlx::query_scalar!($($t)*) };
}
#[cfg(feature = "sqlx-prepare-pg")]
macro_rules! lite_query {
    ($sql:literal $(+ $more:literal)* $(, $arg:expr)* $(,)?) => {{ $(let _ = &$arg;)* $crate::db::prepare::Unchecked::<sqlx::Sqlite, ()>::new() }};
}
#[cfg(feature = "sqlx-prepare-pg")]
macro_rules! lite_query_as {
    ($out:path, $sql:literal $(+ $more:literal)* $(, $arg:expr)* $(,)?) => {{ $(let _ = &$arg;)* $crate::db::prepare::Unchecked::<sqlx::Sqlite, $out>::new() }};
}
#[cfg(feature = "sqlx-prepare-pg")]
macro_rules! lite_query_scalar {
    ($sql:literal $(+ $more:literal)* $(, $arg:expr)* $(,)?) => {{ $(let _ = &$arg;)* $crate::db::prepare::Unchecked::<sqlx::Sqlite, _>::new() }};
}
#[cfg(feature = "sqlx-prepare-sqlite")]
macro_rules! pg_query {
    ($sql:literal $(+ $more:literal)* $(, $arg:expr)* $(,)?) => {{ $(let _ = &$arg;)* $crate::db::prepare::Unchecked::<sqlx::Postgres, ()>::new() }};
}
#[cfg(feature = "sqlx-prepare-sqlite")]
macro_rules! pg_query_as {
    ($out:path, $sql:literal $(+ $more:literal)* $(, $arg:expr)* $(,)?) => {{ $(let _ = &$arg;)* $crate::db::prepare::Unchecked::<sqlx::Postgres, $out>::new() }};
}
#[cfg(feature = "sqlx-prepare-sqlite")]
macro_rules! pg_query_scalar {
    ($sql:literal $(+ $more:literal)* $(, $arg:expr)* $(,)?) => {{ $(let _ = &$arg;)* $crate::db::prepare::Unchecked::<sqlx::Postgres, _>::new() }};
}

/// `both!(db, |c| query!("… $1 …", a).fetch_one(c).await)`: one query for both backends, written
/// once (`query!`, `query_as!` or `query_scalar!`, as sqlx's, then the calls on it), with `c` the
/// executor (`db` is anything that is `Into<Conn>`). SQLite takes `$N` parameters by number as
/// PostgreSQL does, so one text serves both; each backend's query is checked against its own
/// schema, the PostgreSQL one under the text prefixed with `/* PostgreSQL */` (its offline data
/// is keyed apart). A column's type override (`AS "x!: bool"`) applies on both, so it names what
/// both agree on. A query whose SQL must differ is written twice with `on!`, under a comment
/// `// Dialect: …` that says why.
macro_rules! both {
    // The calls after the query, gathered one token at a time up to an optional trailing comma.
    (@chain $db:expr, $c:ident, [$($lite:tt)*], [$($pg:tt)*], [$($chain:tt)*] $(,)?) => {
        on!($db, |$c| $($lite)* $($chain)*, |$c| $($pg)* $($chain)*)
    };
    (@chain $db:expr, $c:ident, $lite:tt, $pg:tt, [$($chain:tt)*] $next:tt $($rest:tt)*) => {
        both!(@chain $db, $c, $lite, $pg, [$($chain)* $next] $($rest)*)
    };
    ($db:expr, |$c:ident| { $($body:tt)* } $(,)?) => {
        both!($db, |$c| $($body)*)
    };
    ($db:expr, |$c:ident| query!($sql:literal $($args:tt)*) $($rest:tt)*) => {
        both!(
            @chain $db, $c,
            [lite_query!($sql $($args)*)],
            [pg_query!("/* PostgreSQL */ " + $sql $($args)*)],
            [] $($rest)*
        )
    };
    ($db:expr, |$c:ident| query_as!($out:path, $sql:literal $($args:tt)*) $($rest:tt)*) => {
        both!(
            @chain $db, $c,
            [lite_query_as!($out, $sql $($args)*)],
            [pg_query_as!($out, "/* PostgreSQL */ " + $sql $($args)*)],
            [] $($rest)*
        )
    };
    ($db:expr, |$c:ident| query_scalar!($sql:literal $($args:tt)*) $($rest:tt)*) => {
        both!(
            @chain $db, $c,
            [lite_query_scalar!($sql $($args)*)],
            [pg_query_scalar!("/* PostgreSQL */ " + $sql $($args)*)],
            [] $($rest)*
        )
    };
}

/// The stand-in for the other backend's queries in the builds of `cargo xtask sqlx-prepare`.
#[cfg(any(feature = "sqlx-prepare-sqlite", feature = "sqlx-prepare-pg"))]
pub mod prepare {
    use std::marker::PhantomData;

    /// Has the methods of a checked query, and panics in each: it is never run.
    #[derive(Debug)]
    pub struct Unchecked<DB, T>(PhantomData<fn() -> (DB, T)>);

    impl<DB: sqlx::Database, T> Unchecked<DB, T> {
        #[allow(clippy::new_without_default)]
        pub fn new() -> Self {
            Self(PhantomData)
        }
        pub async fn fetch_one<E>(self, _: E) -> Result<T, sqlx::Error> {
            unreachable!("a sqlx-prepare build is not run")
        }
        pub async fn fetch_optional<E>(self, _: E) -> Result<Option<T>, sqlx::Error> {
            unreachable!("a sqlx-prepare build is not run")
        }
        pub async fn fetch_all<E>(self, _: E) -> Result<Vec<T>, sqlx::Error> {
            unreachable!("a sqlx-prepare build is not run")
        }
        pub async fn execute<E>(self, _: E) -> Result<DB::QueryResult, sqlx::Error> {
            unreachable!("a sqlx-prepare build is not run")
        }
    }
}

pub mod api_tokens;
pub mod assessments;
pub mod bench_profiles;
pub mod blobs;
pub mod copy;
pub mod datasets;
pub mod deliveries;
pub mod estimators;
pub mod events;
pub mod jobs;
pub mod leakage_tests;
pub mod login_throttle;
pub mod pump_health;
pub mod pump_types;
pub mod pumps;
pub mod sessions;
pub mod simulations;
pub mod step_tests;
pub mod subscriptions;
pub mod users;

/// Open and migrate the store at `url`: `sqlite:pumpwatch.db` (the file and its folder are made
/// when missing) or `postgres://user@host/db` (the database must exist). Several processes may
/// start at once on one PostgreSQL database: sqlx's migrator holds an advisory lock while it
/// migrates.
pub async fn connect(url: &str) -> Result<Db, sqlx::Error> {
    match Backend::of_url(url) {
        Some(Backend::Sqlite) => connect_sqlite(url).await.map(Db::Sqlite),
        Some(Backend::Postgres) => connect_postgres(url).await.map(Db::Postgres),
        None => Err(sqlx::Error::Configuration(
            format!("{url:?}: the database is `sqlite:FILE` or `postgres://USER@HOST/DB`").into(),
        )),
    }
}

async fn connect_sqlite(url: &str) -> Result<SqlitePool, sqlx::Error> {
    let options = SqliteConnectOptions::from_str(url)?
        .create_if_missing(true)
        .journal_mode(SqliteJournalMode::Wal)
        .synchronous(SqliteSynchronous::Full)
        .foreign_keys(true)
        .busy_timeout(Duration::from_secs(5));
    if let Some(folder) = Path::new(options.get_filename()).parent()
        && !folder.as_os_str().is_empty()
    {
        std::fs::create_dir_all(folder).map_err(sqlx::Error::Io)?;
    }
    let lock_file = match options.get_filename().to_str() {
        Some(":memory:") | Some("") | None => None,
        Some(file) => Some(format!("{file}-migrate-lock")),
    };
    // sqlx takes no lock around SQLite migrations: processes starting at once on a new file
    // would each apply the first migration, and all but one fail ("table … already exists").
    // An exclusive transaction on a file beside the database (empty, it holds nothing) makes
    // them open and migrate one after the other; the later ones find the migrations applied.
    // The pool is opened under the lock too: a first connection to a new file switches it to
    // WAL, and connections doing that at once can be refused outright ("database is locked",
    // without waiting out the busy timeout).
    let mut lock = match &lock_file {
        Some(file) => {
            let mut conn = SqliteConnectOptions::new()
                .filename(file)
                .create_if_missing(true)
                .busy_timeout(Duration::from_secs(120))
                .connect()
                .await?;
            sqlx::query("BEGIN EXCLUSIVE").execute(&mut conn).await?;
            Some(conn)
        }
        None => None,
    };
    let pool = SqlitePoolOptions::new()
        .max_connections(8)
        .connect_with(options)
        .await;
    let migrated = match &pool {
        Ok(pool) => MIGRATOR.run(pool).await.map_err(sqlx::Error::from),
        Err(_) => Ok(()),
    };
    if let Some(conn) = lock.as_mut() {
        sqlx::query("COMMIT").execute(&mut *conn).await?;
    }
    if let Some(conn) = lock {
        conn.close().await?;
    }
    let pool = pool?;
    migrated?;
    Ok(pool)
}

async fn connect_postgres(url: &str) -> Result<PgPool, sqlx::Error> {
    let options = PgConnectOptions::from_str(url)?.application_name("pumpwatch");
    let pool = PgPoolOptions::new()
        .max_connections(16)
        .acquire_timeout(Duration::from_secs(10))
        .connect_with(options)
        .await?;
    MIGRATOR_POSTGRES.run(&pool).await?;
    Ok(pool)
}

/// The SQLite migrations in `migrations/`, embedded in the binary.
pub static MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("../migrations");
/// The PostgreSQL migrations in `migrations/postgres/`: the same schema as SQLite's at the end,
/// reached by files numbered apart (PostgreSQL came later, and SQLite has no 0004: its 0005
/// `oil`, 0006 `job_parts` and 0007 `fleet_version` are PostgreSQL's 0005, 0006 and 0004; from
/// there on a SQLite version is PostgreSQL's plus one). A store moves by rows, not versions
/// (`pumpwatch migrate-store`).
pub static MIGRATOR_POSTGRES: sqlx::migrate::Migrator = sqlx::migrate!("../migrations/postgres");

/// The advisory lock every PostgreSQL write transaction takes (see [`Db::begin`]).
const WRITE_LOCK: i64 = 0x5057_5752; // "PWWR"

impl Db {
    pub fn backend(&self) -> Backend {
        match self {
            Self::Sqlite(_) => Backend::Sqlite,
            Self::Postgres(_) => Backend::Postgres,
        }
    }

    /// A write transaction. SQLite: `BEGIN IMMEDIATE` takes the write lock at the start, so a
    /// transaction that reads before it writes waits its turn (busy timeout) instead of failing
    /// with "database is locked" when another writer committed in between. PostgreSQL: the same
    /// one-writer-at-a-time order, across every process on the database, by a transaction-level
    /// advisory lock taken first, so that what a transaction read (a pump's assessments, before
    /// its health is recomputed) is still what is there when it commits; reads, and the job
    /// queue's one-statement claims and heartbeats, take no such lock.
    pub async fn begin(&self) -> Result<Tx, sqlx::Error> {
        match self {
            Self::Sqlite(pool) => Ok(Tx::Sqlite(pool.begin_with("BEGIN IMMEDIATE").await?)),
            Self::Postgres(pool) => {
                let mut tx = pool.begin().await?;
                sqlx::query("SELECT pg_advisory_xact_lock($1)")
                    .bind(WRITE_LOCK)
                    .execute(&mut *tx)
                    .await?;
                Ok(Tx::Postgres(tx))
            }
        }
    }

    /// One round trip (the health check).
    pub async fn ping(&self) -> Result<(), sqlx::Error> {
        match self {
            Self::Sqlite(pool) => sqlx::query("SELECT 1").execute(pool).await.map(drop),
            Self::Postgres(pool) => sqlx::query("SELECT 1").execute(pool).await.map(drop),
        }
    }

    pub async fn close(&self) {
        match self {
            Self::Sqlite(pool) => pool.close().await,
            Self::Postgres(pool) => pool.close().await,
        }
    }
}

impl Tx {
    pub async fn commit(self) -> Result<(), sqlx::Error> {
        match self {
            Self::Sqlite(tx) => tx.commit().await,
            Self::Postgres(tx) => tx.commit().await,
        }
    }

    pub async fn rollback(self) -> Result<(), sqlx::Error> {
        match self {
            Self::Sqlite(tx) => tx.rollback().await,
            Self::Postgres(tx) => tx.rollback().await,
        }
    }
}

/// Whether `err` is a violation of a UNIQUE constraint (a name or serial already taken).
pub fn is_unique_violation(err: &sqlx::Error) -> bool {
    matches!(err, sqlx::Error::Database(e) if e.is_unique_violation())
}
