// Dashboard timings in headless Chromium against a release server with the demo fleet:
//
//   (1) fleet page:     from page.goto("/") (signed in) to figure[data-chart="fleet"] svg visible;
//   (2) upload preview: a 60 s, 10 kHz rig log (19 MB): from setInputFiles on input#log-file to
//                       figure[data-chart="preview"] svg visible;
//   (3) test page:      from page.goto("/tests/<id>") to figure[data-chart="signals"] svg visible,
//                       (a) for a demo test (about 5 s at 2.5 kHz) and (b) for that 60 s, 10 kHz log,
//                       uploaded through the API (its assessment finished before timing starts);
//   (4) the bundle:     static/pkg/frontend_bg.wasm (and frontend.js), bytes and gzip -9 bytes.
//
// With BENCH_FLEET_DB set to a seeded SQLite store (issue 33: `tests/bench/scale.sh seed` makes
// /tmp/bench/scale/fleet10000.db, 10 000 pumps × 20 tests), the server serves a copy of it instead
// of the demo fleet and the timings are those of a large fleet:
//
//   (5) fleet summary:  from page.goto("/") (signed in) to the site tiles [data-site-tiles] and the
//                       histogram figure[data-chart="histogram"] visible;
//   (5a) sign-in:       signed out, on /login with the form filled in: from the click on
//                       button#sign-in to the same tiles and histogram visible;
//   (6) filter change:  on the loaded page, status "warning" chosen in select#filter-status, to
//                       the table of that view ([data-fleet-view="/?status=warning"]) shown;
//   (7) the DOM:        table rows (table.fleet tbody tr) and all elements on the page after (6).
//
// Each timing is repeated BENCH_RUNS times (default 10), each in a new page of one signed-in
// browser context (so run 1 loads the bundle into the HTTP cache; its time is shown as "first");
// the median and the max are printed. Any page error, console error, failed request or HTTP
// status >= 400 on a timed page is printed and makes the exit status 1.
//
// Usage, from the workspace root:
//
//   cargo build --release -p pumpwatch-server
//   cargo xtask frontend
//   node tests/bench/dashboard.mjs
//
// Settings from the environment:
//   PUMPWATCH_BIN          the `pumpwatch` binary (default target/release/pumpwatch; a debug build
//                          works but says so, and is slower in (2) and (3))
//   PUMPWATCH_STATIC       the static folder with the bundle (default static)
//   CHROMIUM               the browser (default /usr/bin/chromium)
//   PUMPWATCH_BROWSER_OUT  where the server's log goes, as bench.server.log (default target/browser-tests)
//   BENCH_RUNS             repetitions of each timing (default 10)
//   BENCH_FLEET_DB         a seeded SQLite store for (5)–(7) instead of (1)–(3) (copied first)
//   BENCH_FLEET_PASSWORD   its admin's password (default scale.sh's: bench-password)
//
// playwright-core comes from tests/browser/node_modules (`cargo xtask setup` installs it).

import assert from "node:assert/strict";
import { existsSync, mkdtempSync, readFileSync, rmSync, statSync } from "node:fs";
import { execFileSync } from "node:child_process";
import { availableParallelism, tmpdir } from "node:os";
import { join } from "node:path";
import { performance } from "node:perf_hooks";
import { gzipSync } from "node:zlib";
import {
  STATIC,
  WASM,
  apiClient,
  eventually,
  launchBrowser,
  outDir,
  rigLog,
  signIn,
  sleep,
  startServer,
  stats,
  watchPage,
} from "../browser/lib.mjs";

const BIN = process.env.PUMPWATCH_BIN ?? "target/release/pumpwatch";
const RUNS = Number(process.env.BENCH_RUNS ?? 10);
const FLEET_DB = process.env.BENCH_FLEET_DB;
const ADMIN_PASSWORD = FLEET_DB ? (process.env.BENCH_FLEET_PASSWORD ?? "bench-password") : "dashboard bench admin password";
const TIMEOUT = 120_000;

assert.ok(Number.isInteger(RUNS) && RUNS >= 1, `BENCH_RUNS must be a positive integer, not ${process.env.BENCH_RUNS}`);
assert.ok(existsSync(BIN), `no ${BIN}: cargo build --release -p pumpwatch-server`);
assert.ok(existsSync(WASM), `no ${WASM}: cargo xtask frontend`);

const ms = (t) => `${t.toFixed(0)} ms`;
const problems = [];

/** Time `act` (after an untimed `prepare`) until `selector` is visible, RUNS times. */
async function measure(context, label, { prepare, act, selector, also = [], after, allow = [] }) {
  const times = [];
  for (let i = 0; i < RUNS; i++) {
    const page = await context.newPage();
    const watch = watchPage(page);
    for (const [path, status] of allow) watch.allow(path, status);
    try {
      if (prepare) await prepare(page);
      const start = performance.now();
      await act(page);
      await page.locator(selector).first().waitFor({ state: "visible", timeout: TIMEOUT });
      for (const other of also) await page.locator(other).first().waitFor({ state: "visible", timeout: TIMEOUT });
      times.push(performance.now() - start);
      if (after) await after(page);
    } finally {
      problems.push(...watch.problems.map((p) => `${label}, run ${i + 1}: ${p}`));
      await page.close();
    }
  }
  const { median, max } = stats(times);
  const line = `${label.padEnd(52)} median ${ms(median).padStart(8)}   max ${ms(max).padStart(8)}   (first ${ms(times[0])}; ${RUNS} runs)`;
  console.log(line);
}

/**
 * (3b) in detail, untimed: the 60 s test's page once more (the bundle and its answers now in the
 * HTTP cache), every channels request it makes with its status and size, and a screenshot. The
 * issue asks for one decimated request per chart, which the browser revalidates (304) once it
 * has it.
 */
async function testPageRequests(context, testId) {
  const page = await context.newPage();
  const signals = [];
  page.on("response", (r) => {
    if (r.url().includes(`/api/tests/${testId}/channels`)) {
      signals.push(`${r.status()}${r.fromServiceWorker() ? " (service worker)" : ""} ${r.headers()["content-length"] ?? "?"} B`);
    }
  });
  try {
    await page.goto(`/tests/${testId}`);
    await page.locator('figure[data-chart="signals"] svg').first().waitFor({ state: "visible", timeout: TIMEOUT });
    await page.waitForLoadState("networkidle");
    const shot = join(outDir(), "bench-test-page.png");
    await page.screenshot({ path: shot, fullPage: true });
    console.log(`    (3b) channels requests of one page: ${signals.length} (${signals.join(", ")}); screenshot ${shot}`);
  } finally {
    await page.close();
  }
}

function bundleSize(path) {
  const bytes = readFileSync(path);
  const gzip = gzipSync(bytes, { level: 9 }).length;
  return `${path}: ${statSync(path).size.toLocaleString("en")} bytes, gzip -9 ${gzip.toLocaleString("en")} bytes (${(gzip / 1024).toFixed(0)} KiB)`;
}

const dir = mkdtempSync(join(tmpdir(), "pumpwatch-bench-"));
let server, browser, admin;
try {
  const release = !/[/\\]debug[/\\]/.test(BIN);
  console.log(`== dashboard bench: ${BIN}${release ? "" : " (a DEBUG build: times are not the release's)"}`);
  console.log(`== ${availableParallelism()} cores, ${new Date().toISOString()}, ${RUNS} runs per timing`);

  if (FLEET_DB) {
    await largeFleet();
  } else {
    await demoFleet();
  }
  console.log(`(4) ${bundleSize(WASM)}`);
  console.log(`    ${bundleSize(join(STATIC, "pkg", "frontend.js"))}`);
} finally {
  await browser?.close();
  await admin?.dispose();
  await server?.stop();
  rmSync(dir, { recursive: true, force: true });
}

/** (5)–(7) on a copy of BENCH_FLEET_DB. */
async function largeFleet() {
  assert.ok(existsSync(FLEET_DB), `no ${FLEET_DB}: tests/bench/scale.sh seed`);
  const copying = performance.now();
  execFileSync("sqlite3", [FLEET_DB, `.backup '${join(dir, "pumpwatch.db")}'`]);
  console.log(`== ${FLEET_DB} copied in ${((performance.now() - copying) / 1000).toFixed(1)} s`);
  server = await startServer({
    dir,
    bin: BIN,
    adminPassword: ADMIN_PASSWORD,
    logFile: join(outDir(), "bench.server.log"),
    rustLog: "warn,pumpwatch_server::startup=info",
  });
  admin = await apiClient(server.base, "admin", ADMIN_PASSWORD);
  const summary = await admin.get("/api/fleet/summary");
  console.log(`== ${summary.all.counts.total} pumps at ${summary.by_site.length} sites at ${server.base}`);
  browser = await launchBrowser();
  console.log(`== Chromium ${browser.version()}`);
  const context = await browser.newContext({ baseURL: server.base, viewport: { width: 1280, height: 900 } });
  const signedOut = await browser.newContext({ baseURL: server.base, viewport: { width: 1280, height: 900 } });
  await measure(signedOut, "(5a) fleet: sign-in clicked → summary", {
    prepare: async (page) => {
      await signedOut.clearCookies();
      await page.goto("/login");
      await page.fill("#username", "admin");
      await page.fill("#password", ADMIN_PASSWORD);
    },
    act: (page) => page.click("button#sign-in"),
    selector: "[data-site-tiles] .site-tile",
    also: ['figure[data-chart="histogram"] .bar'],
    // Signed out, the app asks who is and is told 401.
    allow: [["/api/auth/me", 401]],
  });
  await signedOut.close();
  await signIn(context, server.base, "admin", ADMIN_PASSWORD);
  await measure(context, "(5) fleet: goto / → summary (tiles, histogram)", {
    act: (page) => page.goto("/", { waitUntil: "commit" }),
    selector: "[data-site-tiles] .site-tile",
    also: ['figure[data-chart="histogram"] .bar'],
  });
  let dom;
  await measure(context, "(6) fleet: status warning chosen → its page", {
    prepare: async (page) => {
      await page.goto("/");
      await page.locator("table.fleet tbody tr[data-serial]").first().waitFor({ timeout: TIMEOUT });
    },
    act: (page) => page.selectOption("select#filter-status", "warning"),
    selector: '[data-fleet-view="/?status=warning"] table.fleet tbody tr[data-serial]',
    after: async (page) => {
      dom = await page.evaluate(() => ({
        rows: document.querySelectorAll("table.fleet tbody tr").length,
        elements: document.getElementsByTagName("*").length,
      }));
    },
  });
  console.log(`(7) the DOM after (6): ${dom.rows} table rows, ${dom.elements} elements`);
  await context.close();
}

/** (1)–(3) on the demo fleet. */
async function demoFleet() {
  const seeding = performance.now();
  server = await startServer({
    dir,
    demo: true,
    bin: BIN,
    adminPassword: ADMIN_PASSWORD,
    logFile: join(outDir(), "bench.server.log"),
    rustLog: "warn,pumpwatch_server::startup=info,pumpwatch_server::demo=info",
  });
  console.log(`== demo fleet ready in ${((performance.now() - seeding) / 1000).toFixed(1)} s at ${server.base}`);
  admin = await apiClient(server.base, "admin", ADMIN_PASSWORD);
  const fleet = await admin.get("/api/fleet");
  const pump = fleet.pumps.find((p) => p.serial === "PW-1001") ?? fleet.pumps[0];
  const demoTest = (fleet.pumps.find((p) => p.status === "beyond") ?? pump).latest_test_id;

  // The 60 s, 10 kHz log; uploaded once through the API for (3b), its assessment awaited so that
  // it does not run beside the timings.
  const bigLog = rigLog(
    join(dir, "bench-60s.csv"),
    ["--rate", "10000", "--duration", "60", "--steps", "20", "--r-slope-factor", "1.2", "--serial", pump.serial, "--seed", "11"],
    BIN,
  );
  const uploaded = await admin.post("/api/tests", {
    multipart: {
      file: { name: "bench-60s.csv", mimeType: "text/csv", buffer: readFileSync(bigLog) },
      pump_id: String(pump.id),
    },
  });
  const bigTest = uploaded.test.id;
  await eventually(
    async () => {
      const job = await admin.get(`/api/jobs/${uploaded.job_id}`);
      assert.ok(!["failed", "cancelled"].includes(job.state), `the assessment of the 60 s log ${job.state}: ${job.error}`);
      assert.equal(job.state, "succeeded");
    },
    { timeout: TIMEOUT, interval: 250, what: "assessing the 60 s log" },
  );
  await sleep(500);

  browser = await launchBrowser();
  console.log(`== Chromium ${browser.version()}`);
  const context = await browser.newContext({ baseURL: server.base, viewport: { width: 1280, height: 900 } });
  await signIn(context, server.base, "admin", ADMIN_PASSWORD);

  await measure(context, "(1) fleet: goto / → fleet chart", {
    act: (page) => page.goto("/", { waitUntil: "commit" }),
    selector: 'figure[data-chart="fleet"] svg',
  });
  await measure(context, "(2) upload: 60 s 10 kHz log chosen → preview chart", {
    prepare: async (page) => {
      await page.goto("/upload");
      await page.locator(`select#pump option[value="${pump.id}"]`).waitFor({ state: "attached", timeout: TIMEOUT });
      await page.selectOption("select#pump", String(pump.id));
      await page.locator("input#log-file").waitFor({ state: "attached" });
    },
    act: (page) => page.setInputFiles("input#log-file", bigLog),
    selector: 'figure[data-chart="preview"] svg',
  });
  await measure(context, `(3a) test page: goto /tests/${demoTest} (demo) → signals`, {
    act: (page) => page.goto(`/tests/${demoTest}`, { waitUntil: "commit" }),
    selector: 'figure[data-chart="signals"] svg',
  });
  await measure(context, `(3b) test page: goto /tests/${bigTest} (60 s) → signals`, {
    act: (page) => page.goto(`/tests/${bigTest}`, { waitUntil: "commit" }),
    selector: 'figure[data-chart="signals"] svg',
  });
  await testPageRequests(context, bigTest);
  await context.close();
}

if (problems.length) {
  console.error(`\n${problems.length} problem(s) on the timed pages:\n  ${problems.join("\n  ")}`);
  process.exitCode = 1;
}
