// Shared helpers of the browser tests (tests/browser/*.test.mjs) and the dashboard benchmark
// (tests/bench/dashboard.mjs): start `pumpwatch serve` (optionally with the demo fleet), sign in,
// talk to the API, launch Chromium, collect what goes wrong on a page, save screenshots.
//
// Settings from the environment (`cargo xtask test` sets the first three and the fourth):
//   PUMPWATCH_BIN          the `pumpwatch` binary (default target/debug/pumpwatch)
//   PUMPWATCH_STATIC       the static folder with the built bundle in pkg/ (default static)
//   CHROMIUM               the browser executable (default /usr/bin/chromium)
//   PUMPWATCH_BROWSER_OUT  where screenshots and server logs go (default target/browser-tests)
//
// playwright-core is resolved from tests/browser/node_modules; scripts outside this folder take
// `chromium` and `request` from here.

import assert from "node:assert/strict";
import { spawn, spawnSync } from "node:child_process";
import { createWriteStream, existsSync, mkdirSync } from "node:fs";
import { join, resolve } from "node:path";
import { setTimeout as sleep } from "node:timers/promises";
import { chromium, request } from "playwright-core";

export { chromium, request, sleep };

export const BIN = process.env.PUMPWATCH_BIN ?? "target/debug/pumpwatch";
export const STATIC = process.env.PUMPWATCH_STATIC ?? "static";
export const CHROMIUM = process.env.CHROMIUM ?? "/usr/bin/chromium";
export const OUT = resolve(process.env.PUMPWATCH_BROWSER_OUT ?? "target/browser-tests");

/** The bundle the server must serve: a test without it would only see the error banner. */
export const WASM = join(STATIC, "pkg", "frontend_bg.wasm");

// Keep Chromium off the (closed) network: no background fetches, updates, sync or QUIC.
export const CHROMIUM_ARGS = [
  "--disable-gpu",
  "--disable-quic",
  "--no-first-run",
  "--disable-background-networking",
  "--disable-component-update",
  "--disable-sync",
];

/** Headless Chromium, as every test and the benchmark run it. */
export function launchBrowser() {
  return chromium.launch({ executablePath: CHROMIUM, headless: true, chromiumSandbox: false, args: CHROMIUM_ARGS });
}

/** The output folder, created. */
export function outDir() {
  mkdirSync(OUT, { recursive: true });
  return OUT;
}

// Server settings a caller's environment could hold (docs/service.md, "Running"); the child
// gets only what the harness sets, so `PUMPWATCH_WORKERS=0` in a shell cannot stall its jobs.
const SERVER_ENV = [
  "ADDR",
  "DATABASE",
  "STATIC_DIR",
  "MAX_UPLOAD_BYTES",
  "WORKERS",
  "REQUEST_TIMEOUT",
  "MAX_JOBS_PER_USER",
  "JOB_LEASE",
  "SESSION_HOURS",
  "ADMIN_USER",
  "ADMIN_PASSWORD",
  "DEMO",
].map((name) => `PUMPWATCH_${name}`);

const DEMO_READY = "the demo fleet is ready";
const DEMO_FAILED = "seeding the demo fleet failed";
const DEMO_ACCOUNTS = "demo accounts (shown once): ";

/**
 * Start `pumpwatch serve` on 127.0.0.1:0 with a SQLite file in `dir`; resolves once it listens
 * (and, with `demo`, once the demo fleet is ready — failing at once on the seeding's failure
 * line or the process's exit).
 *
 * Returns `{ child, base, accounts, lines, find, waitForLine, stop }`: `base` is
 * `http://127.0.0.1:PORT`; `accounts` (demo only) maps each demo user to `{ password, role }`.
 * The log goes to `logFile` too, when given.
 */
export async function startServer({
  dir,
  demo = false,
  adminPassword,
  logFile,
  listenTimeoutMs = 30_000,
  readyTimeoutMs = 240_000,
  rustLog = "info,tower_http=warn,diffsol=warn",
  bin = BIN,
  staticDir = STATIC,
}) {
  assert.ok(adminPassword && adminPassword.length >= 10, "the admin password needs 10 characters or more");
  const env = { ...process.env, RUST_LOG: rustLog, PUMPWATCH_ADMIN_PASSWORD: adminPassword };
  for (const name of SERVER_ENV.filter((n) => n !== "PUMPWATCH_ADMIN_PASSWORD")) delete env[name];
  const args = ["serve", "--addr", "127.0.0.1:0", "--database", `sqlite:${join(dir, "pumpwatch.db")}`, "--static-dir", staticDir];
  if (demo) args.push("--demo");
  const child = spawn(bin, args, { stdio: ["ignore", "inherit", "pipe"], env });
  const killOnExit = () => child.kill("SIGKILL");
  process.on("exit", killOnExit);

  const sink = logFile ? createWriteStream(logFile) : null;
  const lines = [];
  const waiters = new Set();
  let partial = "";
  let exited = null;
  child.stderr.setEncoding("utf8");
  child.stderr.on("data", (chunk) => {
    sink?.write(chunk);
    partial += chunk;
    const parts = partial.split("\n");
    partial = parts.pop();
    for (const line of parts) {
      lines.push(line);
      for (const w of [...waiters]) w.onLine(line);
    }
  });
  const exitPromise = new Promise((res) => {
    child.on("exit", (code, signal) => {
      exited = signal ?? code;
      process.off("exit", killOnExit);
      sink?.end();
      for (const w of [...waiters]) w.onExit();
      res();
    });
  });
  const tail = (n = 40) => lines.slice(-n).join("\n");

  /** Resolve with the first line containing `needle` (already logged or to come). */
  function waitForLine(needle, { unless, timeoutMs = 30_000 } = {}) {
    const seen = lines.find((l) => l.includes(needle));
    if (seen) return Promise.resolve(seen);
    const failedAlready = unless && lines.find((l) => l.includes(unless));
    if (failedAlready) return Promise.reject(new Error(`the server logged "${unless}":\n${tail()}`));
    if (exited !== null) return Promise.reject(new Error(`the server exited (${exited}) before "${needle}":\n${tail()}`));
    return new Promise((res, rej) => {
      const w = {
        onLine(line) {
          if (line.includes(needle)) done(() => res(line));
          else if (unless && line.includes(unless)) done(() => rej(new Error(`the server logged "${unless}":\n${tail()}`)));
        },
        onExit() {
          done(() => rej(new Error(`the server exited (${exited}) before "${needle}":\n${tail()}`)));
        },
      };
      const timer = setTimeout(
        () => done(() => rej(new Error(`no "${needle}" from the server within ${timeoutMs / 1000} s:\n${tail()}`))),
        timeoutMs,
      );
      const done = (f) => {
        clearTimeout(timer);
        waiters.delete(w);
        f();
      };
      waiters.add(w);
    });
  }

  async function stop() {
    if (exited !== null) return;
    child.kill("SIGTERM");
    const timer = setTimeout(() => child.kill("SIGKILL"), 10_000);
    await exitPromise;
    clearTimeout(timer);
  }

  try {
    const listening = await waitForLine("listening on http://", { timeoutMs: listenTimeoutMs });
    const base = /listening on (http:\/\/[\d.]+:\d+)/.exec(listening)[1];
    let accounts;
    if (demo) {
      await waitForLine(DEMO_READY, { unless: DEMO_FAILED, timeoutMs: readyTimeoutMs });
      const line = lines.find((l) => l.includes(DEMO_ACCOUNTS));
      assert.ok(line, `no "${DEMO_ACCOUNTS}" line in the log (was the database empty?):\n${tail()}`);
      accounts = parseDemoAccounts(line);
    }
    return { child, base, accounts, lines, find: (needle) => lines.find((l) => l.includes(needle)), waitForLine, stop };
  } catch (e) {
    await stop();
    throw e;
  }
}

/**
 * The accounts of the log line `… demo accounts (shown once): technician / PASSWORD (technician),
 * manager / PASSWORD (manager), engineer / PASSWORD (engineer)` (as server/tests/api/demo.rs
 * reads it): `{ technician: { password, role }, … }`.
 */
export function parseDemoAccounts(line) {
  const at = line.indexOf(DEMO_ACCOUNTS);
  assert.ok(at >= 0, `not the demo accounts line: ${line}`);
  const accounts = {};
  for (const entry of line.slice(at + DEMO_ACCOUNTS.length).trim().split(", ")) {
    const match = /^(\S+) \/ (\S+) \((\w+)\)$/.exec(entry);
    assert.ok(match, `"name / password (role)" expected, got "${entry}" in: ${line}`);
    accounts[match[1]] = { password: match[2], role: match[3] };
  }
  return accounts;
}

/** Sign a browser context in through the API: its cookie jar then holds the session. */
export async function signIn(context, base, username, password) {
  const response = await context.request.post(`${base}/api/auth/login`, { data: { username, password } });
  assert.equal(response.status(), 200, `signing in as ${username}: ${await response.text()}`);
  return response.json();
}

/**
 * A signed-in API client (no browser): `get(path)` and `post(path, options)` answer the parsed
 * JSON and fail on a status other than 2xx; `raw` is the playwright APIRequestContext. Changes
 * carry the session's X-CSRF-Token.
 */
export async function apiClient(base, username, password) {
  const raw = await request.newContext({ baseURL: base });
  const login = await raw.post("/api/auth/login", { data: { username, password } });
  assert.equal(login.status(), 200, `signing in as ${username}: ${await login.text()}`);
  const { csrf_token: csrf } = await login.json();
  const check = async (what, response) => {
    assert.ok(response.ok(), `${what}: HTTP ${response.status()} ${await response.text()}`);
    return response.json();
  };
  return {
    raw,
    get: async (path) => check(`GET ${path}`, await raw.get(path)),
    post: async (path, options = {}) =>
      check(`POST ${path}`, await raw.post(path, { ...options, headers: { "X-CSRF-Token": csrf, ...options.headers } })),
    dispose: () => raw.dispose(),
  };
}

/** `pumpwatch rig ARGS --out FILE`: a virtual-rig step-test log (and FILE's .truth.json). */
export function rigLog(out, args, bin = BIN) {
  const run = spawnSync(bin, ["rig", ...args, "--out", out], { encoding: "utf8" });
  assert.equal(run.status, 0, `pumpwatch rig ${args.join(" ")}: ${run.stderr}${run.error ?? ""}`);
  assert.ok(existsSync(out), `pumpwatch rig wrote no ${out}`);
  return out;
}

/**
 * Put `before` and `after` around an error's message, in its stack too (which is what Node's
 * test runner prints, and was made with the old message).
 */
export function amend(error, before, after) {
  if (!(error instanceof Error)) return error;
  const old = error.message;
  error.message = `${before}${old}${after}`;
  if (typeof error.stack === "string") {
    error.stack = error.stack.includes(old) ? error.stack.replace(old, () => error.message) : `${error.message}\n${error.stack}`;
  }
  return error;
}

/** Thrown inside `eventually` to stop retrying at once (e.g. a job that failed). */
export class Stop extends Error {}

/** Retry `fn` (an assertion) until it passes or `timeout` ms have passed; its last error then. */
export async function eventually(fn, { timeout = 30_000, interval = 200, what = "" } = {}) {
  const deadline = Date.now() + timeout;
  for (;;) {
    try {
      return await fn();
    } catch (e) {
      if (e instanceof Stop || Date.now() > deadline) {
        throw e instanceof Stop ? e : amend(e, `${what ? `${what}: ` : ""}still so after ${timeout / 1000} s: `, "");
      }
    }
    await sleep(interval);
  }
}

function pathOf(url) {
  try {
    return new URL(url).pathname;
  } catch {
    return url;
  }
}

/**
 * Watch a page for what must not happen: uncaught exceptions (`pageerror`), console messages of
 * type error, requests that failed, and responses with status >= 400 — except the ones declared
 * with `allow(path, status)` (`path` a string equal to the URL's path or a RegExp tested on it).
 *
 * Requests that failed with `net::ERR_ABORTED` are not counted: Chromium aborts in-flight
 * requests (an event stream, a fetch) when a test navigates away or the app drops them.
 * Chromium's own console line for an allowed status ("Failed to load resource: the server
 * responded with a status of 401") is not counted either.
 */
export function watchPage(page) {
  const problems = [];
  const allowed = [];
  const isAllowed = (url, status) =>
    allowed.some(
      (a) => a.status === status && (typeof a.path === "string" ? pathOf(url) === a.path : a.path.test(pathOf(url))),
    );
  page.on("pageerror", (e) => problems.push(`uncaught: ${e.stack ?? e.message}`));
  page.on("console", (m) => {
    if (m.type() !== "error") return;
    const where = m.location()?.url ?? "";
    const status = /^Failed to load resource: the server responded with a status of (\d+)/.exec(m.text());
    if (status && isAllowed(where, Number(status[1]))) return;
    problems.push(`console error: ${m.text()}${where ? ` (at ${where})` : ""}`);
  });
  page.on("requestfailed", (r) => {
    const why = r.failure()?.errorText ?? "failed";
    if (why === "net::ERR_ABORTED") return;
    problems.push(`request failed: ${r.method()} ${r.url()}: ${why}`);
  });
  page.on("response", (r) => {
    if (r.status() >= 400 && !isAllowed(r.url(), r.status())) {
      problems.push(`HTTP ${r.status()} ${r.statusText()}: ${r.request().method()} ${r.url()}`);
    }
  });
  return {
    problems,
    /** Expect this status from this path (it will not fail the test). */
    allow(path, status) {
      allowed.push({ path, status });
    },
    assertClean() {
      assert.deepEqual(problems, [], `the page reported problems:\n  ${problems.join("\n  ")}`);
    },
  };
}

/** A file name from a test's name. */
export function slug(name) {
  return name
    .toLowerCase()
    .replace(/[^a-z0-9]+/g, "-")
    .replace(/^-|-$/g, "");
}

/** Save a full-page screenshot as OUT/NAME.png; answers the path (or null if the page is gone). */
export async function screenshot(page, name) {
  const path = join(outDir(), `${name}.png`);
  try {
    await page.screenshot({ path, fullPage: true, timeout: 15_000 });
    return path;
  } catch (e) {
    console.error(`screenshot ${path}: ${e.message}`);
    return null;
  }
}

/** Median and max of a list of numbers. */
export function stats(values) {
  const sorted = [...values].sort((a, b) => a - b);
  const mid = sorted.length >> 1;
  const median = sorted.length % 2 ? sorted[mid] : (sorted[mid - 1] + sorted[mid]) / 2;
  return { median, max: sorted[sorted.length - 1], min: sorted[0] };
}
