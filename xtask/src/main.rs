//! `cargo xtask <command>`: the project's build and test automation, in plain Rust (std only).
//!
//! - `setup`        check, and install where missing, everything the other commands need
//! - `frontend`     build the WebAssembly bundle into `static/pkg/`
//! - `serve [ARGS]` setup + frontend + `cargo run --release -p pumpwatch-server -- serve --demo ARGS`
//! - `test`         setup + every check and test: the one command CI runs (its last step, the
//!   API contract, installs Schemathesis from PyPI into `target/` when missing)
//! - `test-postgres` the API tests again, on a throwaway PostgreSQL server
//! - `contract`     the API contract test alone (Schemathesis, both stores)
//! - `lint`         fmt + clippy, native and for wasm32 (the frontend's UI code)
//! - `fuzz [SECONDS]` the log reader's bounded fuzzer (default 60 s)
//! - `sqlx-prepare [--check]`  regenerate (or verify) the committed sqlx offline data in `.sqlx/`
//!
//! Every cargo command it runs sets `SQLX_OFFLINE=true`, so the build never needs a database,
//! except `sqlx-prepare`, which builds against scratch databases made from `migrations/`: a
//! SQLite file and a throwaway PostgreSQL server ([`PgServer`]).

use std::{
    env, fs,
    io::Write as _,
    path::{Path, PathBuf},
    process::{Command, ExitCode, Stdio},
    time::{Instant, SystemTime},
};

type Result<T = ()> = std::result::Result<T, String>;

const WASM_TARGET: &str = "wasm32-unknown-unknown";
const WASM_PROFILE: &str = "wasm-release";
const FRONTEND_CRATE: &str = "pumpwatch-frontend";
const BROWSER_TESTS: &str = "tests/browser";
const CONTRACT_TESTS: &str = "tests/schemathesis";
/// Schemathesis' time budget per store, seconds (`st run --max-time`).
const CONTRACT_SECONDS: u32 = 240;

const HELP: &str = "\
usage: cargo xtask <command>

commands:
  setup                  check and install what the other commands need (wasm target,
                         wasm-bindgen CLI, Chromium, Node packages for the browser test)
  frontend               build the frontend bundle into static/pkg/
  serve [ARGS...]        build everything and run `pumpwatch serve --demo ARGS...` (release)
  test                   run every check and test (what .ci/run does)
  test-postgres          run the API tests against a throwaway PostgreSQL server (started on
                         a free port in a temporary folder; installed with apt-get if missing)
  contract               the API contract test alone (Schemathesis on SQLite and PostgreSQL,
                         against the target/debug/pumpwatch that `cargo test` built)
  lint                   cargo fmt --check, clippy (native and wasm32)
  fuzz [SECONDS]         fuzz the log reader for SECONDS (default 60); crashes go to
                         target/fuzz-crashes/
  sqlx-prepare [--check] regenerate .sqlx/ (or fail if it is stale) for both backends; needs
                         the sqlite3 CLI and starts a scratch PostgreSQL
";

fn main() -> ExitCode {
    let args: Vec<String> = env::args().skip(1).collect();
    let (command, rest) = match args.split_first() {
        Some((command, rest)) => (command.as_str(), rest),
        None => ("help", &[][..]),
    };
    let result = match command {
        "setup" => setup(Needs::Everything),
        "frontend" => setup(Needs::Wasm).and_then(|()| frontend()),
        "serve" => serve(rest),
        "test" => test(),
        "test-postgres" => api_tests_on_postgres(),
        "contract" => contract_test(),
        "lint" => lint(),
        "fuzz" => match rest.first().map(|s| s.parse::<u64>()) {
            None => fuzz(60),
            Some(Ok(seconds)) => fuzz(seconds),
            Some(Err(_)) => Err(format!("fuzz: expected a number of seconds\n\n{HELP}")),
        },
        "sqlx-prepare" => sqlx_prepare(rest.iter().any(|a| a == "--check")),
        "help" | "-h" | "--help" => {
            print!("{HELP}");
            Ok(())
        }
        other => Err(format!("unknown command `{other}`\n\n{HELP}")),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("\nxtask: error: {message}");
            ExitCode::FAILURE
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Commands

fn serve(args: &[String]) -> Result {
    // `cargo xtask serve -- --addr …` and `cargo xtask serve --addr …` both work.
    let args = args.strip_prefix(&["--".to_owned()]).unwrap_or(args);
    setup(Needs::Wasm)?;
    frontend()?;
    let mut cmd = cargo();
    cmd.args(["run", "--release", "-p", "pumpwatch-server", "--", "serve"]);
    // A newcomer's first start shows a living fleet; `--demo` does nothing on a database that
    // already holds data.
    if !args.iter().any(|a| a == "--demo") {
        cmd.arg("--demo");
    }
    cmd.args(args);
    run(&mut cmd)
}

fn test() -> Result {
    let mut timer = Timer::default();
    let result = test_steps(&mut timer);
    timer.report(result.is_ok());
    result
}

/// Clippy's arguments: every warning is an error.
const CLIPPY_NATIVE: [&str; 6] = [
    "clippy",
    "--workspace",
    "--all-targets",
    "--",
    "-D",
    "warnings",
];
const CLIPPY_WASM: [&str; 8] = [
    "clippy",
    "-p",
    FRONTEND_CRATE,
    "--target",
    WASM_TARGET,
    "--",
    "-D",
    "warnings",
];
const FMT_CHECK: [&str; 4] = ["fmt", "--all", "--", "--check"];
/// The API docs of the native crates; with `RUSTDOCFLAGS=-D warnings` a broken or private
/// intra-doc link fails (clippy does not see those).
const DOC_CHECK: [&str; 10] = [
    "doc",
    "--no-deps",
    "-p",
    "pumpwatch-log",
    "-p",
    "pumpwatch-core",
    "-p",
    "pumpwatch-cli",
    "-p",
    "pumpwatch-server",
];

fn doc_check() -> Result {
    run(cargo().args(DOC_CHECK).env("RUSTDOCFLAGS", "-D warnings"))
}
fn test_steps(timer: &mut Timer) -> Result {
    timer.step("setup", || setup(Needs::Everything))?;
    timer.step("fmt", || run(cargo().args(FMT_CHECK)))?;
    timer.step("sqlx offline data", || sqlx_prepare(true))?;
    timer.step("clippy (native)", || run(cargo().args(CLIPPY_NATIVE)))?;
    timer.step("API docs", doc_check)?;
    // `migrate_store` moves the demo fleet SQLite → PostgreSQL → SQLite in the next step; here
    // it would be SQLite → SQLite → SQLite, the same copy code for a minute more.
    timer.step("cargo test", || {
        run(cargo().args(["test", "--workspace", "--", "--skip", "migrate_store::"]))
    })?;
    timer.step("API tests on PostgreSQL", api_tests_on_postgres)?;
    timer.step("fuzz log reader (60 s)", || fuzz(60))?;
    // Clippy on wasm32 would compile Leptos' proc macros once more (4–8 min cold), so here the UI
    // code gets rustc's lints from the bundle build; `cargo xtask lint` runs clippy on it. The
    // bundle builds the core without its solvers and the wire types for wasm32 too (DESIGN: the
    // core compiles to wasm32), warnings in them failing likewise.
    timer.step("frontend bundle", || build_frontend(Warnings::Deny))?;
    timer.step("browser test", browser_test)?;
    timer.step("API contract (Schemathesis)", contract_test)
}

/// Schemathesis against the real server, on SQLite and on PostgreSQL: `tests/schemathesis/
/// contract.py` starts the `pumpwatch` binary `cargo test` built with `serve --demo` on a free
/// port and an empty store, waits for the demo fleet, makes an admin token and runs `st run
/// …/api/openapi.json --checks all` (seeded, [`CONTRACT_SECONDS`] per store, the two stores at once); any 5xx or contract
/// violation fails. Reports and server logs in `target/schemathesis/`.
fn contract_test() -> Result {
    let bin = target_dir().join("debug/pumpwatch");
    if !bin.is_file() {
        return Err(format!(
            "{} is missing: run `cargo test -p pumpwatch-server` first",
            bin.display()
        ));
    }
    let st = schemathesis()?;
    let out = target_dir().join("schemathesis");
    let _ = fs::remove_dir_all(&out);
    let scratch = out.join("sqlite");
    fs::create_dir_all(&scratch).map_err(|e| format!("creating {}: {e}", scratch.display()))?;
    let pg = PgServer::start()?;
    let stores = [
        (
            "sqlite",
            format!("sqlite:{}", scratch.join("pumpwatch.db").display()),
        ),
        ("postgres", pg.url("postgres")),
    ];
    // The two stores run side by side: each run is bounded by time and mostly waits on the
    // server's answers, so together they take one budget instead of two. Their output goes to a
    // file each, shown when both are done.
    let mut runs = Vec::new();
    for (name, url) in stores {
        let dir = out.join(name);
        fs::create_dir_all(&dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;
        let log_path = dir.join("contract.out");
        let log = fs::File::create(&log_path)
            .map_err(|e| format!("creating {}: {e}", log_path.display()))?;
        let err = log.try_clone().map_err(|e| e.to_string())?;
        let mut cmd = Command::new("python3");
        cmd.arg(root().join(CONTRACT_TESTS).join("contract.py"))
            .arg("--bin")
            .arg(&bin)
            .arg("--st")
            .arg(&st)
            .args(["--database", &url])
            .arg("--static")
            .arg(root().join("static"))
            .arg("--out")
            .arg(&dir)
            .args(["--max-time", &CONTRACT_SECONDS.to_string()])
            .stdout(log)
            .stderr(err);
        let shown = show(&cmd);
        println!(
            "xtask: API contract on {name}: $ {shown} (output in {})",
            log_path.display()
        );
        let child = cmd
            .spawn()
            .map_err(|e| format!("could not start `{shown}`: {e}"))?;
        runs.push((name, shown, log_path, child));
    }
    let mut failures = Vec::new();
    for (name, shown, log_path, mut child) in runs {
        let status = child.wait().map_err(|e| e.to_string())?;
        println!("xtask: API contract on {name} ({status}):");
        print!("{}", fs::read_to_string(&log_path).unwrap_or_default());
        if !status.success() {
            failures.push(format!(
                "`{shown}` failed ({status}); its output: {}",
                log_path.display()
            ));
        }
    }
    if failures.is_empty() {
        Ok(())
    } else {
        Err(failures.join("\n"))
    }
}

/// Schemathesis of the version `tests/schemathesis/requirements.txt` pins, in a virtual
/// environment under `target/` (installed there when missing); its `st` command.
fn schemathesis() -> Result<PathBuf> {
    let requirements = root().join(CONTRACT_TESTS).join("requirements.txt");
    let text = fs::read_to_string(&requirements)
        .map_err(|e| format!("reading {}: {e}", requirements.display()))?;
    let pinned = text
        .lines()
        .find_map(|l| l.trim().strip_prefix("schemathesis=="))
        .ok_or("requirements.txt pins no `schemathesis==VERSION`")?
        .trim()
        .to_owned();
    let venv = target_dir().join("schemathesis-venv");
    let st = venv.join("bin/st");
    let have = capture(Command::new(&st).arg("--version"));
    if have.as_deref().is_some_and(|v| v.trim().ends_with(&pinned)) {
        return Ok(st);
    }
    println!(
        "xtask: installing Schemathesis {pinned} into {}",
        venv.display()
    );
    run(Command::new("python3").arg("-m").arg("venv").arg(&venv)).map_err(|e| {
        format!(
            "{e}\nthe API contract test needs Python 3 with venv (apt-get install python3-venv)"
        )
    })?;
    run(Command::new(venv.join("bin/pip"))
        .args(["install", "--quiet", "-r"])
        .arg(&requirements))?;
    Ok(st)
}

/// The API tests that run a server in the test process, again, each on a fresh database of a
/// throwaway PostgreSQL server: the same test binary `cargo test --workspace` built (`--workspace`
/// resolves features as it did, so nothing is compiled again), `PUMPWATCH_TEST_POSTGRES` naming
/// the server. Left out: the modules that start `pumpwatch` processes on a SQLite file of their
/// own (`crash`, `demo`, `readme`) and the command line's (`cli`).
fn api_tests_on_postgres() -> Result {
    const SQLITE_ONLY: [&str; 4] = ["cli::", "crash::", "demo::", "readme::"];
    let pg = PgServer::start()?;
    let mut cmd = cargo();
    cmd.args(["test", "--workspace", "--test", "api", "--"]);
    for module in SQLITE_ONLY {
        cmd.args(["--skip", module]);
    }
    run(cmd.env("PUMPWATCH_TEST_POSTGRES", pg.url("postgres")))
}

/// The log reader's fuzzer (`core/tests/fuzz_log_reader.rs`) for `seconds`. `--workspace`
/// resolves features as `cargo test --workspace` does, so the core it just built is reused (with
/// `-p pumpwatch-core` the feature set differs and the core is compiled again); the dev profile
/// optimises the core already.
fn fuzz(seconds: u64) -> Result {
    run(cargo()
        .args(["test", "--workspace", "--test", "fuzz_log_reader", "--"])
        .args(["--ignored", "--nocapture"])
        .env("PUMPWATCH_FUZZ_SECONDS", seconds.to_string()))
}

/// fmt, clippy (native and wasm32) and the API docs.
fn lint() -> Result {
    setup(Needs::Wasm)?;
    run(cargo().args(FMT_CHECK))?;
    run(cargo().args(CLIPPY_NATIVE))?;
    doc_check()?;
    run(cargo().args(CLIPPY_WASM))
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Warnings {
    Allow,
    /// Fail when rustc warns about the frontend crate or the workspace crates it builds for wasm32.
    Deny,
}

fn frontend() -> Result {
    build_frontend(Warnings::Allow)
}

/// Build the frontend crate for wasm32 and generate the JS glue into `static/pkg/`.
fn build_frontend(warnings: Warnings) -> Result {
    let mut build = cargo();
    build.args(["build", "-p", FRONTEND_CRATE, "--target", WASM_TARGET]);
    build.args(["--profile", WASM_PROFILE]);
    let stderr = run_teeing_stderr(&mut build)?;
    // Cargo repeats a crate's cached warnings on a no-op build, so this holds on warm builds too.
    let ours = [
        FRONTEND_CRATE,
        "pumpwatch-log",
        "pumpwatch-core",
        "pumpwatch-wire",
    ]
    .map(|c| format!("warning: `{c}`"));
    if warnings == Warnings::Deny
        && stderr
            .lines()
            .any(|l| ours.iter().any(|o| l.starts_with(o.as_str())))
    {
        return Err(format!(
            "rustc warned about {FRONTEND_CRATE} or a workspace crate it builds (see above)"
        ));
    }
    let wasm = target_dir()
        .join(WASM_TARGET)
        .join(WASM_PROFILE)
        .join("pumpwatch_frontend.wasm");
    let out_dir = root().join("static/pkg");
    run(Command::new("wasm-bindgen")
        .args([
            "--target",
            "web",
            "--no-typescript",
            "--out-name",
            "frontend",
            // The symbol names were half the bundle (1.9 of 3.7 MB). `strip = true` in the
            // profile would also drop the section wasm-bindgen reads the enabled features from.
            "--remove-name-section",
            "--remove-producers-section",
            "--out-dir",
        ])
        .arg(&out_dir)
        .arg(&wasm))?;
    let bundle = out_dir.join("frontend_bg.wasm");
    let bindgen_size = fs::metadata(&bundle).map_or(0, |m| m.len());
    // Binaryen's size passes on what rustc and wasm-bindgen left (about a sixth smaller).
    let wasm_opt = match find_wasm_opt() {
        Some(w) => w,
        None => {
            npm_ci()?;
            find_wasm_opt().ok_or(
                "wasm-opt not found: `npm ci` in tests/browser installs it (the binaryen package), \
                 or put one on PATH or in WASM_OPT",
            )?
        }
    };
    run(Command::new(&wasm_opt)
        .args(WASM_OPT_ARGS)
        .arg(&bundle)
        .arg("-o")
        .arg(&bundle))?;
    let size = fs::metadata(&bundle).map_or(0, |m| m.len());
    precompress(&out_dir, &["frontend_bg.wasm", "frontend.js"])?;
    println!(
        "xtask: frontend bundle in static/pkg/ ({size} bytes of wasm; {bindgen_size} before wasm-opt)"
    );
    Ok(())
}

/// wasm-opt's settings: for size, with the features rustc enables by default for wasm32 (the
/// bundle's feature section is gone after wasm-bindgen, so they are named).
const WASM_OPT_ARGS: [&str; 8] = [
    "-Oz",
    "--enable-bulk-memory",
    "--enable-bulk-memory-opt",
    "--enable-nontrapping-float-to-int",
    "--enable-sign-ext",
    "--enable-mutable-globals",
    "--enable-reference-types",
    "--enable-multivalue",
];

/// `WASM_OPT`, `wasm-opt` on PATH, or the binaryen package of the browser tests' packages.
fn find_wasm_opt() -> Option<PathBuf> {
    let candidates = env::var_os("WASM_OPT")
        .map(PathBuf::from)
        .into_iter()
        .chain([
            PathBuf::from("wasm-opt"),
            root()
                .join(BROWSER_TESTS)
                .join("node_modules/.bin/wasm-opt"),
        ]);
    candidates
        .into_iter()
        .find(|c| capture(Command::new(c).arg("--version")).is_some())
}

/// The `.gz` (and, with the `brotli` CLI, `.br`) siblings of the bundle's files, which the
/// server sends as they are to browsers that take them. Old siblings go first: a stale one
/// would be served in place of a new bundle.
fn precompress(dir: &Path, files: &[&str]) -> Result {
    let brotli = capture(Command::new("brotli").arg("--version")).is_some();
    for f in files {
        let file = dir.join(f);
        for ext in ["gz", "br"] {
            let sibling = dir.join(format!("{f}.{ext}"));
            if sibling.exists() {
                fs::remove_file(&sibling)
                    .map_err(|e| format!("removing {}: {e}", sibling.display()))?;
            }
        }
        run(Command::new("gzip")
            .args(["-9", "-n", "-k", "-f"])
            .arg(&file))?;
        if brotli {
            run(Command::new("brotli")
                .args(["-q", "11", "-k", "-f"])
                .arg(&file))?;
        }
    }
    Ok(())
}

/// The browser tests: Node's test runner drives headless Chromium (playwright-core) against the
/// real `pumpwatch serve`, which each test file starts on a random port with a scratch database
/// (the dashboard's with the demo fleet). Screenshots and server logs go to target/browser-tests/.
fn browser_test() -> Result {
    // One after the other: each file runs its own server and browser, and the dashboard's seeds
    // the demo fleet, on a 2-core machine.
    const FILES: [&str; 4] = [
        "simulate.test.mjs",
        "dashboard.test.mjs",
        "alerts.test.mjs",
        "fleet.test.mjs",
    ];
    const OUT: &str = "browser-tests";
    // The binary `cargo test` just built (and uplifted to target/debug/). A separate `cargo build
    // --bin` would rebuild half the tree: without dev-dependencies, tokio and hyper get other features.
    let bin = target_dir().join("debug/pumpwatch");
    if !bin.is_file() {
        return Err(format!(
            "{} is missing: run `cargo test -p pumpwatch-server` first",
            bin.display()
        ));
    }
    let chromium = find_chromium().ok_or("Chromium not found (run `cargo xtask setup`)")?;
    let out = target_dir().join(OUT);
    fs::create_dir_all(&out).map_err(|e| format!("creating {}: {e}", out.display()))?;
    let tests = root().join(BROWSER_TESTS);
    let result = run(Command::new("node")
        .args(["--test", "--test-reporter=spec", "--test-concurrency=1"])
        .args(FILES.map(|file| tests.join(file)))
        .env("PUMPWATCH_BIN", &bin)
        .env("PUMPWATCH_STATIC", root().join("static"))
        .env("PUMPWATCH_BROWSER_OUT", &out)
        .env("CHROMIUM", &chromium));
    println!(
        "xtask: browser-test screenshots (one per test) and server logs in {}",
        out.display()
    );
    result
}

/// Regenerate `.sqlx/` (or, with `check`, regenerate into a scratch folder and compare).
///
/// The `query!` macros describe each query against a live database when `DATABASE_URL` is set
/// and write their data to `SQLX_OFFLINE_DIR`. On stable Rust cargo does not notice a changed
/// `DATABASE_URL`, so the files that hold queries are touched first to make them recompile.
fn sqlx_prepare(check: bool) -> Result {
    let root = root();
    let scratch = target_dir().join("sqlx-prepare");
    let _ = fs::remove_dir_all(&scratch);
    let out_dir = if check {
        scratch.join("offline")
    } else {
        root.join(".sqlx")
    };
    for dir in [&scratch, &out_dir] {
        fs::create_dir_all(dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;
    }
    if !check {
        for entry in read_dir(&out_dir)? {
            if entry.extension().is_some_and(|e| e == "json") {
                fs::remove_file(&entry)
                    .map_err(|e| format!("removing {}: {e}", entry.display()))?;
            }
        }
    }

    // A scratch database with the schema of migrations/.
    let db = scratch.join("schema.db");
    let mut sql = String::new();
    for path in &sql_files(&root.join("migrations"))? {
        sql += &fs::read_to_string(path).map_err(|e| format!("reading {}: {e}", path.display()))?;
        sql.push('\n');
    }
    let mut sqlite = Command::new("sqlite3")
        .arg(&db)
        .stdin(Stdio::piped())
        .spawn()
        .map_err(|e| {
            format!("`sqlite3` is needed to build the schema (apt-get install sqlite3): {e}")
        })?;
    sqlite
        .stdin
        .take()
        .expect("piped stdin")
        .write_all(sql.as_bytes())
        .map_err(|e| format!("feeding sqlite3: {e}"))?;
    let status = sqlite.wait().map_err(|e| e.to_string())?;
    if !status.success() {
        return Err("sqlite3 failed to apply migrations/".into());
    }

    // A scratch PostgreSQL with the schema of migrations/postgres/.
    let pg = PgServer::start()?;
    pg.psql_files("postgres", &sql_files(&root.join("migrations/postgres"))?)?;

    // sqlx reads one database URL per crate: one build per backend, each with the other
    // backend's queries stood in (the server's `sqlx-prepare-*` features, `db::prepare`).
    let passes = [
        ("sqlite", format!("sqlite:{}", db.display())),
        ("pg", pg.url("postgres")),
    ];
    for (backend, url) in passes {
        let mut touched = 0;
        for file in rust_files(&root.join("server"))? {
            let text = fs::read_to_string(&file).unwrap_or_default();
            if ["query!(", "query_as!(", "query_scalar!("]
                .iter()
                .any(|m| text.contains(m))
            {
                touch(&file)?;
                touched += 1;
            }
        }
        println!("xtask: describing the {backend} queries of {touched} files against {url}");
        // Every query lives in the library (`server/src/db/`), and the macros describe them while
        // expanding: a check of the library alone writes the same data as a build of every
        // target, in a fraction of the time.
        run(Command::new(cargo_bin())
            .args(["check", "-p", "pumpwatch-server", "--lib"])
            .args(["--features", &format!("sqlx-prepare-{backend}")])
            .env("DATABASE_URL", &url)
            .env("SQLX_OFFLINE", "false")
            .env("SQLX_OFFLINE_DIR", &out_dir))?;
    }
    drop(pg);

    if check {
        let committed = json_files(&root.join(".sqlx"))?;
        let fresh = json_files(&out_dir)?;
        if committed != fresh {
            return Err(".sqlx/ is stale: run `cargo xtask sqlx-prepare` and commit .sqlx/".into());
        }
        println!("xtask: .sqlx/ is up to date ({} queries)", fresh.len());
    } else {
        println!("xtask: wrote {}", out_dir.display());
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// A throwaway PostgreSQL server

/// A PostgreSQL cluster of its own in a temporary folder, on a free loopback port, trusting
/// local connections; stopped and removed when dropped. Debian's server binaries are used
/// (`/usr/lib/postgresql/*/bin`), installed with apt-get when missing; as root the server runs
/// as the `postgres` user (it refuses to run as root).
#[derive(Debug)]
struct PgServer {
    bin: PathBuf,
    dir: PathBuf,
    port: u16,
    as_postgres: bool,
}

impl PgServer {
    fn start() -> Result<Self> {
        let bin = match postgres_bin() {
            Some(bin) => bin,
            None => {
                apt_install(
                    &["postgresql"],
                    "PostgreSQL (the server, for the store's tests)",
                )?;
                postgres_bin().ok_or(
                    "PostgreSQL's initdb is still missing after installing `postgresql` \
                     (looked in /usr/lib/postgresql/*/bin)",
                )?
            }
        };
        let as_postgres = capture(Command::new("id").arg("-u")).is_some_and(|u| u.trim() == "0");
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .map_err(|e| format!("finding a free port: {e}"))?
            .port();
        let dir = env::temp_dir().join(format!("pumpwatch-pg-{}-{port}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;
        let server = Self {
            bin,
            dir,
            port,
            as_postgres,
        };
        if as_postgres {
            run(Command::new("chown").arg("postgres").arg(&server.dir))?;
        }
        let data = server.dir.join("data");
        server.run_pg(
            "initdb",
            &[
                "-D".as_ref(),
                data.as_os_str(),
                "-A".as_ref(),
                "trust".as_ref(),
                "-U".as_ref(),
                "postgres".as_ref(),
                "--no-locale".as_ref(),
                "-E".as_ref(),
                "UTF8".as_ref(),
                "--no-sync".as_ref(),
            ],
        )?;
        let options = format!(
            "-p {port} -k {} -c listen_addresses=127.0.0.1 -c fsync=off -c max_connections=400",
            server.dir.display()
        );
        server.run_pg(
            "pg_ctl",
            &[
                "-D".as_ref(),
                data.as_os_str(),
                "-o".as_ref(),
                options.as_ref(),
                "-l".as_ref(),
                server.dir.join("log").as_os_str(),
                "-w".as_ref(),
                "start".as_ref(),
            ],
        )?;
        println!(
            "xtask: PostgreSQL on 127.0.0.1:{port} (data in {})",
            server.dir.display()
        );
        Ok(server)
    }

    /// Run one of the server's programs, as the `postgres` user when we are root.
    fn run_pg(&self, program: &str, args: &[&std::ffi::OsStr]) -> Result {
        let program = self.bin.join(program);
        let mut cmd = if self.as_postgres {
            let mut cmd = Command::new("runuser");
            cmd.args(["-u", "postgres", "--"]).arg(&program);
            cmd
        } else {
            Command::new(&program)
        };
        cmd.args(args).stdout(Stdio::null());
        run(&mut cmd)
    }

    fn url(&self, database: &str) -> String {
        format!("postgres://postgres@127.0.0.1:{}/{database}", self.port)
    }

    /// Apply SQL files to `database` with psql, stopping at the first error.
    fn psql_files(&self, database: &str, files: &[PathBuf]) -> Result {
        for file in files {
            run(Command::new("psql")
                .args(["-q", "-v", "ON_ERROR_STOP=1", "-d"])
                .arg(self.url(database))
                .arg("-f")
                .arg(file))?;
        }
        Ok(())
    }
}

impl Drop for PgServer {
    fn drop(&mut self) {
        let data = self.dir.join("data");
        let _ = self.run_pg(
            "pg_ctl",
            &[
                "-D".as_ref(),
                data.as_os_str(),
                "-m".as_ref(),
                "fast".as_ref(),
                "-w".as_ref(),
                "stop".as_ref(),
            ],
        );
        let _ = fs::remove_dir_all(&self.dir);
    }
}

/// The newest `/usr/lib/postgresql/VERSION/bin` with an `initdb`.
fn postgres_bin() -> Option<PathBuf> {
    let mut found: Vec<(u32, PathBuf)> = fs::read_dir("/usr/lib/postgresql")
        .ok()?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let version = e.file_name().to_string_lossy().parse::<u32>().ok()?;
            let bin = e.path().join("bin");
            bin.join("initdb").is_file().then_some((version, bin))
        })
        .collect();
    found.sort();
    found.pop().map(|(_, bin)| bin)
}

// ---------------------------------------------------------------------------------------------
// Setup

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Needs {
    /// What building the frontend needs.
    Wasm,
    /// That, and what the browser test needs.
    Everything,
}

fn setup(needs: Needs) -> Result {
    // The wasm32 standard library.
    let installed = capture(Command::new("rustup").args(["target", "list", "--installed"]))
        .ok_or("`rustup` not found: install Rust with rustup (https://rustup.rs)")?;
    if !installed.lines().any(|l| l.trim() == WASM_TARGET) {
        run(Command::new("rustup").args(["target", "add", WASM_TARGET]))
            .map_err(|e| format!("{e}\nthe frontend needs the {WASM_TARGET} target"))?;
    }

    // A wasm-bindgen CLI of exactly the version in Cargo.lock.
    let wanted = locked_version("wasm-bindgen")?;
    let have = capture(Command::new("wasm-bindgen").arg("--version"));
    let have = have.as_deref().and_then(|v| v.split_whitespace().nth(1));
    if have != Some(wanted.as_str()) {
        println!(
            "xtask: wasm-bindgen {} found, {wanted} needed: installing wasm-bindgen-cli {wanted} (about 3 min)",
            have.unwrap_or("not")
        );
        run(Command::new(cargo_bin()).args(["install", "wasm-bindgen-cli", "--version", &wanted]))
            .map_err(|e| {
                format!(
                    "{e}\ninstall it by hand: cargo install wasm-bindgen-cli --version {wanted}"
                )
            })?;
    }

    if needs == Needs::Everything {
        if find_chromium().is_none() {
            apt_install(&["chromium"], "Chromium (for the browser test)")?;
            find_chromium().ok_or(
                "Chromium still not found after installing it; set CHROMIUM=/path/to/chromium",
            )?;
        }
        if capture(Command::new("sqlite3").arg("--version")).is_none() {
            apt_install(&["sqlite3"], "the sqlite3 CLI (to check .sqlx/)")?;
        }
        if capture(Command::new("npm").arg("--version")).is_none() {
            apt_install(&["nodejs", "npm"], "Node.js and npm (for the browser test)")?;
        }
        npm_ci()?;
    }
    Ok(())
}

/// `npm ci` in the browser-test folder, when its packages are missing or older than the lock file.
fn npm_ci() -> Result {
    let dir = root().join(BROWSER_TESTS);
    let lock = modified(&dir.join("package-lock.json"));
    let installed = modified(&dir.join("node_modules/.package-lock.json"));
    if installed.is_some() && installed >= lock {
        return Ok(());
    }
    run(Command::new("npm")
        .args(["ci", "--no-audit", "--no-fund", "--loglevel=error"])
        .current_dir(&dir))
    .map_err(|e| {
        format!("{e}\nthe browser test needs the packages of {BROWSER_TESTS}/package.json")
    })
}

fn apt_install(packages: &[&str], what: &str) -> Result {
    let uid = capture(Command::new("id").arg("-u")).unwrap_or_default();
    let has_apt = capture(Command::new("apt-get").arg("--version")).is_some();
    if uid.trim() != "0" || !has_apt {
        return Err(format!(
            "{what} is missing: install it (Debian: apt-get install -y {})",
            packages.join(" ")
        ));
    }
    println!("xtask: installing {what}");
    let install = || {
        run(Command::new("apt-get")
            .args(["install", "-y"])
            .args(packages)
            .env("DEBIAN_FRONTEND", "noninteractive"))
    };
    install()
        .or_else(|_| {
            run(Command::new("apt-get").args(["update", "-q"]))?;
            install()
        })
        .map_err(|e| format!("{e}\ncould not install {what} ({})", packages.join(" ")))
}

fn find_chromium() -> Option<PathBuf> {
    let candidates = env::var_os("CHROMIUM")
        .map(PathBuf::from)
        .into_iter()
        .chain(["chromium", "chromium-browser", "google-chrome"].map(PathBuf::from));
    for candidate in candidates {
        let path = if candidate.components().count() > 1 {
            candidate
        } else {
            match which(&candidate) {
                Some(path) => path,
                None => continue,
            }
        };
        if path.is_file() {
            return Some(path);
        }
    }
    None
}

fn which(name: &Path) -> Option<PathBuf> {
    env::split_paths(&env::var_os("PATH")?)
        .map(|dir| dir.join(name))
        .find(|p| p.is_file())
}

/// The version of `package` in Cargo.lock.
fn locked_version(package: &str) -> Result<String> {
    let lock = fs::read_to_string(root().join("Cargo.lock"))
        .map_err(|e| format!("reading Cargo.lock: {e}"))?;
    let name_line = format!("name = \"{package}\"");
    let mut lines = lock.lines();
    while let Some(line) = lines.next() {
        if line == name_line
            && let Some(version) = lines.next().and_then(|l| l.strip_prefix("version = \""))
        {
            return Ok(version.trim_end_matches('"').to_owned());
        }
    }
    Err(format!("{package} is not in Cargo.lock"))
}

// ---------------------------------------------------------------------------------------------
// Helpers

/// The workspace root. `cargo run` tells the running xtask where its manifest is; the path baked
/// in at compile time is only the fallback, because a target folder shared by two clones (CI's
/// fresh clone with `CARGO_TARGET_DIR` set) keeps an xtask built in the other clone, and cargo
/// does not rebuild it for a new `CARGO_MANIFEST_DIR`: the tests would run on the other clone.
fn root() -> PathBuf {
    let manifest_dir = env::var_os("CARGO_MANIFEST_DIR")
        .map_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")), PathBuf::from);
    manifest_dir
        .parent()
        .expect("xtask/ sits in the workspace root")
        .to_path_buf()
}

fn target_dir() -> PathBuf {
    env::var_os("CARGO_TARGET_DIR").map_or_else(|| root().join("target"), PathBuf::from)
}

fn cargo_bin() -> String {
    env::var("CARGO").unwrap_or_else(|_| "cargo".into())
}

/// `cargo` at the workspace root, offline for sqlx.
fn cargo() -> Command {
    let mut cmd = Command::new(cargo_bin());
    cmd.current_dir(root()).env("SQLX_OFFLINE", "true");
    cmd
}

/// Run a command, inheriting stdio; an error names it and its exit status.
fn run(cmd: &mut Command) -> Result {
    let shown = show(cmd);
    println!("$ {shown}");
    let status = cmd
        .status()
        .map_err(|e| format!("could not start `{shown}`: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("`{shown}` failed ({status})"))
    }
}

/// Like [`run`], but also return what the command wrote to stderr (still shown as it comes).
fn run_teeing_stderr(cmd: &mut Command) -> Result<String> {
    use std::io::BufRead as _;

    let shown = show(cmd);
    println!("$ {shown}");
    let mut child = cmd
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("could not start `{shown}`: {e}"))?;
    let mut captured = String::new();
    for line in std::io::BufReader::new(child.stderr.take().expect("piped stderr")).lines() {
        let line = line.map_err(|e| format!("reading the output of `{shown}`: {e}"))?;
        eprintln!("{line}");
        captured.push_str(&line);
        captured.push('\n');
    }
    let status = child.wait().map_err(|e| e.to_string())?;
    if status.success() {
        Ok(captured)
    } else {
        Err(format!("`{shown}` failed ({status})"))
    }
}

/// A command's stdout, if it ran and succeeded.
fn capture(cmd: &mut Command) -> Option<String> {
    let output = cmd.stderr(Stdio::null()).output().ok()?;
    output
        .status
        .success()
        .then(|| String::from_utf8_lossy(&output.stdout).into_owned())
}

fn show(cmd: &Command) -> String {
    let mut shown = cmd.get_program().to_string_lossy().into_owned();
    for arg in cmd.get_args() {
        shown.push(' ');
        shown.push_str(&arg.to_string_lossy());
    }
    shown
}

fn read_dir(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = fs::read_dir(dir).map_err(|e| format!("reading {}: {e}", dir.display()))?;
    Ok(entries.filter_map(|e| e.ok().map(|e| e.path())).collect())
}

/// The `*.sql` files of `dir` (not of its folders), sorted.
fn sql_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = read_dir(dir)?
        .into_iter()
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "sql"))
        .collect();
    files.sort();
    Ok(files)
}

fn rust_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for path in read_dir(dir)? {
        if path.is_dir() {
            files.extend(rust_files(&path)?);
        } else if path.extension().is_some_and(|e| e == "rs") {
            files.push(path);
        }
    }
    Ok(files)
}

/// The `*.json` files of `dir` as (name, contents), sorted.
fn json_files(dir: &Path) -> Result<Vec<(String, String)>> {
    let mut files = Vec::new();
    if dir.is_dir() {
        for path in read_dir(dir)? {
            if path.extension().is_some_and(|e| e == "json") {
                let name = path
                    .file_name()
                    .unwrap_or_default()
                    .to_string_lossy()
                    .into_owned();
                let text = fs::read_to_string(&path)
                    .map_err(|e| format!("reading {}: {e}", path.display()))?;
                files.push((name, text));
            }
        }
    }
    files.sort();
    Ok(files)
}

fn touch(path: &Path) -> Result {
    fs::File::options()
        .append(true)
        .open(path)
        .and_then(|f| f.set_modified(SystemTime::now()))
        .map_err(|e| format!("touching {}: {e}", path.display()))
}

fn modified(path: &Path) -> Option<SystemTime> {
    fs::metadata(path).and_then(|m| m.modified()).ok()
}

/// Times each step of `test` and prints them at the end.
#[derive(Debug, Default)]
struct Timer {
    steps: Vec<(&'static str, f64)>,
    start: Option<Instant>,
}

impl Timer {
    fn step(&mut self, name: &'static str, f: impl FnOnce() -> Result) -> Result {
        let start = Instant::now();
        self.start.get_or_insert(start);
        println!("\nxtask: == {name}");
        let result = f();
        self.steps.push((name, start.elapsed().as_secs_f64()));
        result.map_err(|e| format!("{name}: {e}"))
    }

    fn report(&self, passed: bool) {
        if passed {
            println!("\nxtask: all checks passed");
        } else {
            println!("\nxtask: stopped at the first failure; time per step:");
        }
        for (name, secs) in &self.steps {
            println!("  {name:<20} {secs:>7.1} s");
        }
        if let Some(start) = self.start {
            println!("  {:<20} {:>7.1} s", "total", start.elapsed().as_secs_f64());
        }
    }
}
