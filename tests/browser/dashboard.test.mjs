// The dashboard in headless Chromium against the real server with the demo fleet: sign in and
// out, the fleet table and chart, a pump's history, uploading a rig log (preview, upload,
// assessment), a test's signals and spectra, a training job, what a technician is not shown, and
// a file of two sessions uploaded as one test per block, and a real catman export mapped by column
// name, saved as a bench profile and the bench's next export uploaded with it.
//
// Run by `cargo xtask test` (step "browser test"), which sets PUMPWATCH_BIN, PUMPWATCH_STATIC,
// CHROMIUM and PUMPWATCH_BROWSER_OUT (see lib.mjs). By hand, from the workspace root, after
// `cargo xtask frontend` and a debug build of the server:
//
//   node --test --test-reporter=spec tests/browser/dashboard.test.mjs
//
// One server for the whole file, started with `--demo` on a fresh SQLite file (a debug build
// seeds the fleet in 20–40 s). Every expected value (serials, statuses, history lengths) is read
// from the API, not written here. Every test fails on an uncaught exception, a console error, a
// failed request or an HTTP status >= 400 it does not expect, and leaves a full-page screenshot of
// its last state in OUT/dashboard.<test>.png; the server's log is OUT/dashboard.server.log.

import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { existsSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import {
  Stop,
  WASM,
  amend,
  apiClient,
  eventually,
  launchBrowser,
  outDir,
  rigLog,
  screenshot,
  signIn,
  startServer,
  watchPage,
} from "./lib.mjs";

const ADMIN_PASSWORD = "dashboard test admin password";
const STATUS_WORDS = { below: "below", warning: "warning", beyond: "beyond", no_data: "no data" };

let dir, server, browser, base, admin, accounts;
/** The demo fleet as `/api/fleet` answers it before any test changed anything. */
let fleet;
/** The step test the upload test made (the spectra test uses it when there is one). */
let uploadedTestId = null;

before(
  async () => {
    assert.ok(existsSync(WASM), `no ${WASM}: run \`cargo xtask frontend\``);
    dir = mkdtempSync(join(tmpdir(), "pumpwatch-dashboard-"));
    server = await startServer({
      dir,
      demo: true,
      adminPassword: ADMIN_PASSWORD,
      logFile: join(outDir(), "dashboard.server.log"),
      readyTimeoutMs: 240_000,
    });
    base = server.base;
    accounts = { ...server.accounts, admin: { password: ADMIN_PASSWORD, role: "admin" } };
    for (const name of ["technician", "manager", "engineer"]) {
      assert.equal(accounts[name]?.role, name, `demo account ${name}: ${JSON.stringify(server.accounts)}`);
    }
    admin = await apiClient(base, "admin", ADMIN_PASSWORD);
    fleet = await admin.get("/api/fleet");
    assert.ok(fleet.pumps.length >= 12, `the demo fleet has ${fleet.pumps.length} pumps`);
    browser = await launchBrowser();
  },
  { timeout: 300_000 },
);

after(async () => {
  await browser?.close();
  await admin?.dispose();
  await server?.stop();
  if (dir) rmSync(dir, { recursive: true, force: true });
});

/**
 * A test with a fresh browser context (base URL set, signed in as `as` through the API unless
 * `as` is null), its page watched for problems, and a screenshot of its last state whatever
 * happens.
 */
function browserTest(name, title, { as = "admin", timeout = 90_000 } = {}, body) {
  test(`${name}: ${title}`, { timeout }, async () => {
    const context = await browser.newContext({ baseURL: base, viewport: { width: 1280, height: 900 } });
    try {
      if (as) await signIn(context, base, as, accounts[as].password);
      const page = await context.newPage();
      page.setDefaultTimeout(30_000);
      const watch = watchPage(page);
      try {
        await body({ page, context, watch });
      } catch (e) {
        throw watch.problems.length ? amend(e, "", `\n\nthe page also reported:\n  ${watch.problems.join("\n  ")}`) : e;
      } finally {
        await screenshot(page, `dashboard.${name}`);
      }
      watch.assertClean();
    } finally {
      await context.close();
    }
  });
}

const pathIs = (path) => (url) => url.pathname === path;

/** The pathnames of the links in the page's `nav`. */
async function navPaths(page) {
  await page.locator("nav a").first().waitFor();
  return page.locator("nav a").evaluateAll((links) => links.map((a) => new URL(a.href, location.href).pathname));
}

/** The serials of the fleet table's rows, sorted. */
async function fleetSerials(page) {
  const serials = await page.locator("table.fleet tbody tr[data-serial]").evaluateAll((rows) => rows.map((r) => r.dataset.serial));
  return serials.sort();
}

const sorted = (list) => [...list].sort();
const pumpBySerial = (serial) => fleet.pumps.find((p) => p.serial === serial);

/** Wait for `[data-job-state]` to read "succeeded"; fail at once on failed or cancelled. */
async function jobSucceeds(page, timeout) {
  const state = page.locator("[data-job-state]").first();
  await state.waitFor({ state: "attached" });
  await eventually(
    async () => {
      const now = await state.getAttribute("data-job-state");
      if (now === "failed" || now === "cancelled") throw new Stop(`the job ${now}: ${await state.textContent()}`);
      assert.equal(now, "succeeded");
    },
    { timeout, interval: 500, what: "data-job-state" },
  );
}

browserTest("sign-in", "/ sends a visitor to /login; the form signs in to the fleet; sign-out returns to /login", { as: null }, async ({ page, watch }) => {
  // Not signed in, the app asks who is and is told 401: expected here (and after signing out).
  watch.allow("/api/auth/me", 401);
  await page.goto("/");
  await page.waitForURL(/\/login/);
  await page.fill("#username", "admin");
  await page.fill("#password", ADMIN_PASSWORD);
  await page.click("button#sign-in");
  await page.waitForURL(pathIs("/"));
  await page.locator("table.fleet").waitFor();

  const user = page.locator("[data-user]").first();
  await user.waitFor();
  const shown = await user.textContent();
  // The name and the role are both "admin" here; the technician test checks another account.
  assert.match(shown, /admin/i, `[data-user] shows "${shown}"`);
  assert.equal(await page.locator("button#sign-out").count(), 1, "a sign-out button");
  // An admin is shown every part of the dashboard (the technician test checks the opposite).
  const nav = await navPaths(page);
  for (const path of ["/", "/upload", "/estimators", "/analysis", "/users"]) {
    assert.ok(nav.includes(path), `the admin's nav links to ${path}: ${nav.join(", ")}`);
  }

  await page.click("button#sign-out");
  await page.waitForURL(/\/login/);
  await page.locator("#username").waitFor();
  // The session is gone: the dashboard sends the visitor back to the form.
  await page.goto("/");
  await page.waitForURL(/\/login/);
  await page.locator("button#sign-in").waitFor();
});

browserTest("fleet", "one row per demo pump with its status; the fleet chart; search filters; reload stays", {}, async ({ page }) => {
  await page.goto("/");
  const expected = sorted(fleet.pumps.map((p) => p.serial));
  await eventually(async () => assert.deepEqual(await fleetSerials(page), expected), { what: "fleet rows" });

  const rows = await page.locator("table.fleet tbody tr[data-serial]").evaluateAll((trs) =>
    trs.map((tr) => {
      const badge = tr.querySelector("[data-status]");
      return { serial: tr.dataset.serial, status: badge?.dataset.status ?? null, text: badge?.textContent.trim() ?? null };
    }),
  );
  for (const row of rows) {
    const pump = pumpBySerial(row.serial);
    assert.equal(row.status, pump.status, `${row.serial}: data-status`);
    assert.ok(row.text?.toLowerCase().includes(STATUS_WORDS[pump.status]), `${row.serial}: status text "${row.text}" for ${pump.status}`);
  }
  await page.locator('figure[data-chart="fleet"] svg').waitFor();
  // Managers, engineers and admins may export (the technician test checks the opposite).
  assert.ok((await page.locator('[data-action="export-csv"]').count()) >= 1, "an export-csv action for the admin");

  // Typing in the search box keeps the rows whose serial contains it (as the API's `q` does).
  const query = "PW-10";
  const matching = sorted((await admin.get(`/api/fleet?q=${encodeURIComponent(query)}`)).pumps.map((p) => p.serial));
  assert.ok(matching.length > 0 && matching.length < expected.length, `"${query}" matches ${matching.length} pumps`);
  await page.locator("#search").pressSequentially(query, { delay: 30 });
  await eventually(async () => assert.deepEqual(await fleetSerials(page), matching), { what: `rows for "${query}"` });
  await page.locator("#search").fill("");
  await eventually(async () => assert.deepEqual(await fleetSerials(page), expected), { what: "rows after clearing the search" });

  // Reloading keeps the session and the page.
  await page.reload();
  await eventually(async () => assert.deepEqual(await fleetSerials(page), expected), { what: "rows after a reload" });
  assert.equal(new URL(page.url()).pathname, "/");
});

browserTest("pump", "the beyond pump's row opens its page: history chart with limits, one row per estimate; back returns", {}, async ({ page }) => {
  const pump = fleet.pumps.find((p) => p.status === "beyond");
  assert.ok(pump, "the demo has a pump beyond the limit");
  const history = await admin.get(`/api/pumps/${pump.id}/history`);

  await page.goto("/");
  await page.locator(`table.fleet tbody tr[data-serial="${pump.serial}"] a`).first().click();
  await page.waitForURL(pathIs(`/pumps/${pump.id}`));

  const chart = page.locator('figure[data-chart="history"] svg');
  const checkPage = async () => {
    await chart.waitFor();
    await eventually(async () => {
      const text = (await chart.textContent()).toLowerCase();
      assert.ok(text.includes("service limit"), `the history chart's legend names the service limit: ${text.slice(0, 300)}`);
      assert.ok(text.includes("warning"), `the history chart's legend names the warning level: ${text.slice(0, 300)}`);
    });
    await eventually(async () => assert.equal(await page.locator("table.tests tbody tr").count(), history.estimates.length), {
      what: "rows of table.tests",
    });
  };
  await checkPage();
  // Engineers and admins may edit a pump (the technician test checks the opposite).
  assert.ok((await page.locator('[data-action="edit-pump"]').count()) >= 1, "an edit-pump action for the admin");

  // A deep link survives a reload (the session and the route).
  await page.reload();
  assert.equal(new URL(page.url()).pathname, `/pumps/${pump.id}`);
  await checkPage();

  await page.goBack();
  await page.waitForURL(pathIs("/"));
  await page.locator("table.fleet tbody tr[data-serial]").first().waitFor();
});

browserTest("upload", "a rig log: preview, upload, assessment on /tests/<id>; the pump gains a test", { timeout: 240_000 }, async ({ page }) => {
  const serial = "PW-1001";
  const pump = pumpBySerial(serial);
  assert.ok(pump, `${serial} in the demo fleet`);
  const before = (await admin.get(`/api/pumps/${pump.id}/history`)).estimates.length;
  const log = rigLog(join(dir, "rig.csv"), ["--r-slope-factor", "1.3", "--serial", serial, "--steps", "4", "--seed", "7"]);

  await page.goto("/upload");
  const option = page.locator(`select#pump option[value="${pump.id}"]`);
  await option.waitFor({ state: "attached" });
  assert.ok((await option.textContent()).includes(serial), `the option of pump ${pump.id} names ${serial}`);
  await page.selectOption("select#pump", String(pump.id));
  await page.setInputFiles("input#log-file", log);

  await page.locator('figure[data-chart="preview"] svg').waitFor({ timeout: 60_000 });
  await eventually(async () => {
    const steps = await page.locator("table.steps tbody tr").count();
    assert.ok(steps >= 4, `table.steps has ${steps} rows`);
  });
  assert.match(await page.locator("[data-log-summary]").first().textContent(), /Hz/, "the summary gives the sample rate");

  await page.click("button#upload");
  await page.waitForURL((url) => /^\/tests\/\d+$/.test(url.pathname), { timeout: 60_000 });
  const testId = Number(/^\/tests\/(\d+)$/.exec(new URL(page.url()).pathname)[1]);
  const stored = await admin.get(`/api/tests/${testId}`);
  assert.equal(stored.pump_id, pump.id, `test ${testId} belongs to ${serial}`);
  assert.equal(stored.file_name, "rig.csv");

  await jobSucceeds(page, 120_000);
  await eventually(async () => assert.match(await page.locator("[data-estimate]").first().textContent(), /\d/), { what: "[data-estimate]" });
  uploadedTestId = testId;

  await page.goto(`/pumps/${pump.id}`);
  await eventually(async () => assert.equal(await page.locator("table.tests tbody tr").count(), before + 1), {
    what: `rows of table.tests (${before} before the upload)`,
  });
});

browserTest("spectra", "a test page shows the signals and spectra with shaft, piston and cutoff markers", {}, async ({ page }) => {
  const testId = uploadedTestId ?? fleet.pumps.find((p) => p.latest_test_id).latest_test_id;
  await page.goto(`/tests/${testId}`);
  await page.locator('figure[data-chart="signals"] svg').waitFor();
  const spectra = page.locator('figure[data-chart^="spectrum-"]');
  await spectra.first().locator("svg").waitFor();
  const texts = await spectra.evaluateAll((figures) =>
    figures.map((f) => ({ chart: f.dataset.chart, text: (f.querySelector("svg")?.textContent ?? "").toLowerCase() })),
  );
  assert.ok(texts.length >= 1);
  for (const { chart, text } of texts) {
    for (const marker of ["shaft", "piston", "cutoff"]) {
      assert.ok(text.includes(marker), `${chart} marks the ${marker} frequency: ${text.slice(0, 300)}`);
    }
  }
});

browserTest("training", "an engineer starts a training job on /estimators; it runs to 100 % and shows its CV chart", { as: "engineer", timeout: 300_000 }, async ({ page }) => {
  const [dataset] = await admin.get("/api/datasets");
  assert.ok(dataset, "the demo has a training set");
  const estimators = await admin.get("/api/estimators");

  await page.goto("/estimators");
  await eventually(async () => assert.equal(await page.locator("table.estimators tbody tr").count(), estimators.length), {
    what: "rows of table.estimators",
  });
  // An estimator with local experts states the range its test interval moves in, not one width.
  const ranged = estimators.find((e) => e.interval_half_width_narrowest != null);
  assert.ok(ranged, `a demo estimator with local experts: ${JSON.stringify(estimators)}`);
  const cell = page.locator(`tr[data-estimator-id="${ranged.id}"] td[title^="Its local experts"]`);
  const expected = `±${ranged.interval_half_width_narrowest.toFixed(3)}–${ranged.interval_half_width.toFixed(3)}`;
  assert.equal((await cell.textContent()).trim(), expected);
  // The demo's uncalibrated estimator is not active: an engineer may activate it.
  assert.ok((await page.locator('[data-action="activate"]').count()) >= 1, "an activate action for the engineer");

  const form = page.locator("form#train-job");
  await form.waitFor();
  await form.locator(`select#dataset option[value="${dataset.id}"]`).waitFor({ state: "attached" });
  await page.selectOption("select#dataset", String(dataset.id));
  await page.fill("input#folds", "3");
  const created = page.waitForResponse((r) => r.request().method() === "POST" && new URL(r.url()).pathname === "/api/jobs");
  await page.click("button#start-job");
  const response = await created;
  assert.equal(response.status(), 202, await response.text());
  const job = await response.json();
  assert.equal(job.kind, "train");
  assert.equal(job.request.dataset_id, dataset.id, "the job trains on the chosen set");
  assert.equal(job.request.config?.folds, 3, "the job takes the form's folds");
  assert.equal(job.request.config?.plateau_weight, 0.25, "the form starts at the recipe: the plateau baseline blended in");

  await page.locator("progress[data-job-progress]").first().waitFor({ state: "attached" });
  await jobSucceeds(page, 180_000);
  const ratio = await page.locator("progress[data-job-progress]").first().evaluate((p) => p.value / p.max);
  assert.ok(Math.abs(ratio - 1) < 1e-9, `progress at the end: ${ratio}`);
  await page.locator('figure[data-chart="cv"] svg').waitFor({ timeout: 30_000 });
  assert.equal((await admin.get(`/api/jobs/${job.id}`)).state, "succeeded");

  // The calibration form takes the estimator picked and checks its count before it asks the
  // server: too few labelled logs are refused on the page, and no job is queued.
  await page.goto("/estimators");
  const posted = [];
  page.on("request", (r) => r.method() === "POST" && new URL(r.url()).pathname === "/api/jobs" && posted.push(r.url()));
  await page.locator(`select#cal-estimator option[value="${ranged.id}"]`).waitFor({ state: "attached" });
  await page.selectOption("select#cal-estimator", String(ranged.id));
  await page.fill("input#cal-logs", "3");
  await page.click("button#start-calibration");
  const error = page.locator('p.error[role="alert"]');
  await eventually(async () => assert.equal(await error.textContent(), "logs: must be from 9 to 500 for a 90 % interval, got 3"), {
    what: "the calibration form's error",
  });
  assert.deepEqual(posted, [], "no job requested");
});

browserTest("technician", "a technician is not shown exports, pump editing, analysis, users, training or activation", { as: "technician" }, async ({ page }) => {
  const absent = async (selector) => assert.equal(await page.locator(selector).count(), 0, `${selector} is shown to a technician`);

  await page.goto("/");
  await page.locator("table.fleet tbody tr[data-serial]").first().waitFor();
  assert.match(await page.locator("[data-user]").first().textContent(), /technician/i);
  await absent('[data-action="export-csv"]');
  const nav = await navPaths(page);
  assert.ok(nav.includes("/upload"), `the technician's nav links to /upload: ${nav.join(", ")}`);
  for (const path of ["/analysis", "/users"]) {
    assert.ok(!nav.includes(path), `the technician's nav links to ${path}: ${nav.join(", ")}`);
  }

  const pump = fleet.pumps[0];
  await page.goto(`/pumps/${pump.id}`);
  await page.locator('figure[data-chart="history"] svg').waitFor();
  await page.locator("table.tests tbody tr").first().waitFor();
  await absent('[data-action="edit-pump"]');

  await page.goto("/estimators");
  await page.locator("table.estimators tbody tr").first().waitFor();
  await absent("form#train-job");
  await absent('[data-action="activate"]');
});

browserTest("blocks", "a file of two sessions: the page lists 2 blocks, previews block 2, uploads every block as a test of its own", { timeout: 300_000 }, async ({ page }) => {
  // A pump the upload test leaves alone, and its tests before.
  const pump = fleet.pumps.find((p) => p.serial !== "PW-1001");
  assert.ok(pump, "a second pump in the demo fleet");
  const before = new Set((await admin.get(`/api/tests?pump_id=${pump.id}`)).map((t) => t.id));

  // Two rig logs, each under its own header, one after the other: two sessions in one file.
  const first = rigLog(join(dir, "session-1.csv"), ["--r-slope-factor", "1.1", "--serial", pump.serial, "--steps", "3", "--seed", "11"]);
  const second = rigLog(join(dir, "session-2.csv"), ["--r-slope-factor", "1.5", "--serial", pump.serial, "--steps", "4", "--seed", "12"]);
  const bytes = Buffer.concat([readFileSync(first), Buffer.from("\n"), readFileSync(second)]);
  const log = join(dir, "sessions.csv");
  writeFileSync(log, bytes);

  // What the server reads in it, block 1 (the default) and block 2.
  const inspect = (readOptions) =>
    admin.post("/api/logs/inspect", {
      multipart: {
        file: { name: "sessions.csv", mimeType: "text/csv", buffer: bytes },
        ...(readOptions ? { read_options: JSON.stringify(readOptions) } : {}),
      },
    });
  const one = await inspect(null);
  const blocks = one.log.blocks;
  assert.equal(blocks.length, 2, `the server reads two blocks: ${JSON.stringify(blocks)}`);
  assert.equal(one.log.block, 1);
  const two = await inspect({ block: 2 });
  assert.equal(two.log.block, 2);

  await page.goto("/upload");
  await page.locator(`select#pump option[value="${pump.id}"]`).waitFor({ state: "attached" });
  await page.selectOption("select#pump", String(pump.id));
  await page.setInputFiles("input#log-file", log);

  // The page says how many blocks and lists each, as the server listed them (DOM contract:
  // fieldset.blocks[data-blocks], table.block-list tr[data-block], .preview[data-preview-block]).
  const choice = page.locator("fieldset.blocks");
  await choice.waitFor({ timeout: 60_000 });
  assert.equal(await choice.getAttribute("data-blocks"), String(blocks.length));
  assert.match(await choice.locator("legend").textContent(), new RegExp(`holds ${blocks.length} blocks`));
  const rows = choice.locator("table.block-list tbody tr[data-block]");
  assert.equal(await rows.count(), blocks.length);
  for (const b of blocks) {
    const text = await choice.locator(`table.block-list tr[data-block="${b.index}"]`).textContent();
    assert.ok(text.includes(`lines ${b.first_line}–${b.last_line}`), `block ${b.index}'s lines in: ${text}`);
    assert.ok(text.includes(`${b.rows} rows`), `block ${b.index}'s rows in: ${text}`);
    assert.ok(/ s\b/.test(text), `block ${b.index}'s time span has its unit: ${text}`);
  }
  await page.locator('.preview[data-preview-block="1"]').waitFor();
  assert.ok((await page.locator("[data-log-summary]").textContent()).includes(`${one.log.samples} samples`));

  // Choosing block 2 previews it: its samples and steps, as the server reads block 2.
  await page.selectOption("select#block", "2");
  await page.locator('.preview[data-preview-block="2"]').waitFor({ timeout: 60_000 });
  const summary = await page.locator("[data-log-summary]").textContent();
  assert.ok(summary.startsWith(`Block 2 of ${blocks.length} of sessions.csv`), summary);
  assert.ok(summary.includes(`${two.log.samples} samples`), `block 2 has ${two.log.samples} samples: ${summary}`);
  assert.notEqual(two.log.samples, one.log.samples, "the two sessions differ in length, so the preview shows which");
  await eventually(async () => assert.equal(await page.locator("table.steps tbody tr").count(), two.analysis.steps.length), {
    what: "rows of table.steps for block 2",
  });
  assert.equal(await choice.locator("table.block-list tr.shown").getAttribute("data-block"), "2");
  await page.locator('figure[data-chart="preview"] svg').first().waitFor();

  // Every block, one test each.
  await page.check("input#every-block");
  assert.match(await page.locator("button#upload").textContent(), new RegExp(`Upload ${blocks.length} tests`));
  await page.click("button#upload");
  const tally = page.locator("[data-block-tally]");
  await tally.waitFor({ timeout: 120_000 });
  assert.deepEqual(
    { created: await tally.getAttribute("data-created"), duplicates: await tally.getAttribute("data-duplicates"), failed: await tally.getAttribute("data-failed") },
    { created: String(blocks.length), duplicates: "0", failed: "0" },
    await tally.textContent(),
  );
  const linked = await page
    .locator("table.block-runs a")
    .evaluateAll((links) => links.map((a) => Number(/^\/tests\/(\d+)$/.exec(new URL(a.href).pathname)?.[1])));

  // The pump has one new test per block, block 1 and block 2, the ones the page links to.
  const added = (await admin.get(`/api/tests?pump_id=${pump.id}`)).filter((t) => !before.has(t.id));
  assert.equal(added.length, blocks.length, `new tests of ${pump.serial}: ${added.map((t) => t.id).join(", ")}`);
  assert.deepEqual(added.map((t) => t.summary.block).sort(), blocks.map((b) => b.index));
  for (const t of added) {
    assert.equal(t.file_name, "sessions.csv");
    assert.equal(t.summary.samples, t.summary.block === 2 ? two.log.samples : one.log.samples, `test ${t.id}'s samples`);
  }
  assert.deepEqual([...linked].sort((a, b) => a - b), added.map((t) => t.id).sort((a, b) => a - b), "the page links to the new tests");
});

// Two real HBM catman exports of one bench (log/tests/fixtures/real/SOURCES.md: franaudo/compas_testing,
// MIT): the spider rig's cycles 1 and 0.
const REAL = new URL("../../log/tests/fixtures/real/", import.meta.url).pathname;
const CATMAN = join(REAL, "cycle01_2019_12_18_16_15_36_Job1_001_002_001_001_001.txt");
const CATMAN_BEFORE = join(REAL, "cycle00_2019_12_18_16_15_36_Job1_001_002_001_001.txt");

browserTest("profile", "an engineer maps a real catman export by column name from the list, saves a bench profile; the bench's next export uploaded with it is previewed and stored with the profile", { as: "engineer", timeout: 180_000 }, async ({ page, watch }) => {
  // A pump of a type of its own: the demo type's re-assessment (the last test) never meets
  // this 2 Hz bench's tests.
  const type = await admin.post("/api/pump-types", { data: { name: "Spider rig (catman bench)" } });
  const pump = await admin.post("/api/pumps", { data: { serial: "SPIDER-1", pump_type_id: type.id, site: "Spider lab" } });
  const shot = (stage) => screenshot(page, `dashboard.profile.${stage}`);

  await page.goto("/upload");
  await page.locator(`select#pump option[value="${pump.id}"]`).waitFor({ state: "attached" });
  await page.selectOption("select#pump", String(pump.id));
  // Read as it comes, no column says pump pressure: the page says so, with the line of the
  // header and why, and offers the file's columns by name with their units.
  watch.allow("/api/logs/inspect", 422);
  await page.setInputFiles("input#log-file", CATMAN);
  const problem = page.locator('.upload-page [role="alert"][data-problem="422"]');
  await problem.waitFor({ timeout: 60_000 });
  const said = await problem.textContent();
  assert.ok(said.includes("line 9"), `the problem names the header line: ${said}`);
  assert.ok(said.includes("no column for pump pressure Ps"), said);
  await page.locator('select#map-ps option[value="Pressure CH=2"]').waitFor({ state: "attached" });
  const offered = await page.locator("select#map-ps option").allTextContents();
  assert.equal(offered.length, 1 + 14, `"as guessed" and the file's 14 columns: ${offered.join(" | ")}`);
  assert.ok(offered.includes("Pressure CH=2 — bar"), offered.join(" | "));
  assert.ok(offered.includes("Time  1 - default sample rate CH=1 — s — time"), offered.join(" | "));
  assert.ok(await page.locator("details.mapping").evaluate((d) => d.open), "the mapping is open to correct the guess");
  await shot("1-columns-offered");

  // Picked by name from the list. The spider rig has no control-piston pressure nor swash
  // angle: two of its channels stand in for them, read in the units chosen beside them.
  const inspected = () => page.waitForResponse((r) => new URL(r.url()).pathname === "/api/logs/inspect");
  let answer = inspected();
  await page.selectOption("select#map-ps", "Pressure CH=2");
  // The preview needs Ps alone; an upload needs the estimator's signals too.
  assert.equal((await answer).status(), 200);
  await page.locator(".preview [data-log-summary]").waitFor();
  for (const [channel, column, unit] of [["pcp", "Force_south CH=3", "bar"], ["phi", "LVDT_ne CH=7", "deg"]]) {
    answer = inspected();
    await page.selectOption(`select#map-${channel}`, column);
    await answer;
    answer = inspected();
    await page.selectOption(`select#unit-${channel}`, unit);
    assert.equal((await answer).status(), 200);
  }
  const preview = page.locator(".preview");
  await eventually(async () => assert.equal(await preview.locator("table.channels tbody tr").count(), 3), { what: "the channels read" });
  const summary = await preview.locator("[data-log-summary]").textContent();
  assert.ok(summary.startsWith("cycle01_2019_12_18_16_15_36_Job1_001_002_001_001_001.txt (an HBM catman ASCII export): 1808 samples at 2 Hz, 904.00 s"), summary);
  const reason = await preview.locator("[data-header-reason]").textContent();
  assert.ok(reason.startsWith("Header: line 9: the names line after the catman file header"), reason);
  const rows = await preview
    .locator("table.channels tbody tr")
    .evaluateAll((trs) => trs.map((tr) => [...tr.cells].map((c) => c.textContent.trim())));
  assert.deepEqual(
    rows.map((r) => [r[0], r[2], r[3]]),
    [["ps", "Pressure CH=2", "bar"], ["pcp", "Force_south CH=3", "bar"], ["phi", "LVDT_ne CH=7", "deg"]],
  );
  await preview.locator('figure[data-chart="preview"] svg').waitFor();
  await shot("2-mapped-preview");

  // Saved as a profile: the mapping by name, as the engineer picked it.
  await page.fill("input#profile-name", "Spider rig");
  const saved = page.waitForResponse((r) => r.request().method() === "POST" && new URL(r.url()).pathname === "/api/bench-profiles");
  await page.click("button#save-profile");
  assert.equal((await saved).status(), 201);
  await eventually(async () => assert.equal(await page.locator("#profile-saved").textContent(), "Saved as profile “Spider rig”, version 1"));
  const profile = (await admin.get("/api/bench-profiles")).find((p) => p.profile.name === "Spider rig");
  assert.ok(profile, "the profile is stored");
  assert.deepEqual(
    profile.profile.read_options.mapping.map((m) => [m.channel, m.column, m.unit]),
    [["ps", "Pressure CH=2", null], ["pcp", "Force_south CH=3", "bar"], ["phi", "LVDT_ne CH=7", "deg"]],
  );
  // The list of profiles is fetched again after the save: then the new one is chosen.
  await eventually(async () => assert.equal(await page.inputValue("select#profile"), String(profile.id)), {
    timeout: 10_000,
    what: "the page reads with the saved profile",
  });
  await shot("3-profile-saved");

  // The bench's next export, with the profile chosen and nothing mapped: read the same way.
  await page.goto("/upload");
  await page.locator(`select#pump option[value="${pump.id}"]`).waitFor({ state: "attached" });
  await page.selectOption("select#pump", String(pump.id));
  await page.locator(`select#profile option[value="${profile.id}"]`).waitFor({ state: "attached" });
  assert.equal(await page.locator(`select#profile option[value="${profile.id}"]`).textContent(), "Spider rig (version 1)");
  await page.selectOption("select#profile", String(profile.id));
  answer = inspected();
  await page.setInputFiles("input#log-file", CATMAN_BEFORE);
  // Nothing is mapped on this page: the columns read by name are the profile's (Chromium does
  // not show a form that holds a file to the test, so the request's fields are not looked at).
  assert.equal((await answer).status(), 200);
  await page.locator(".preview [data-log-summary]").waitFor();
  const second = await page.locator(".preview [data-log-summary]").textContent();
  assert.ok(second.startsWith("cycle00_2019_12_18_16_15_36_Job1_001_002_001_001.txt (an HBM catman ASCII export): 2776 samples at 2 Hz"), second);
  const warnings = await page.locator(".preview ul.warnings").textContent();
  assert.ok(warnings.includes("2775 rows → 2776 samples"), `the missing row of 444 s is said: ${warnings}`);
  const read = await page
    .locator(".preview table.channels tbody tr")
    .evaluateAll((trs) => trs.map((tr) => [tr.cells[0].textContent.trim(), tr.cells[2].textContent.trim()]));
  assert.deepEqual(read, [["ps", "Pressure CH=2"], ["pcp", "Force_south CH=3"], ["phi", "LVDT_ne CH=7"]]);
  await shot("4-second-file-preview");

  await page.click("button#upload");
  await page.waitForURL((url) => /^\/tests\/\d+$/.test(url.pathname), { timeout: 60_000 });
  const testId = Number(/^\/tests\/(\d+)$/.exec(new URL(page.url()).pathname)[1]);
  const stored = await admin.get(`/api/tests/${testId}`);
  assert.equal(stored.pump_id, pump.id);
  assert.equal(stored.file_name, "cycle00_2019_12_18_16_15_36_Job1_001_002_001_001.txt");
  assert.deepEqual(stored.profile, { id: profile.id, version: 1, name: "Spider rig" });
  assert.equal(stored.summary.samples, 2776);
  assert.deepEqual(
    stored.summary.channels.map((c) => [c.channel, c.header]),
    [["ps", "Pressure CH=2"], ["pcp", "Force_south CH=3"], ["phi", "LVDT_ne CH=7"]],
  );
  const shown = page.locator("[data-profile]");
  await shown.waitFor();
  assert.equal(await shown.getAttribute("data-profile"), String(profile.id));
  assert.equal((await shown.textContent()).trim(), "“Spider rig” (version 1)");
  await page.locator('figure[data-chart="signals"] svg').waitFor({ timeout: 60_000 });
  // 2 Hz: the spectrum ends at 1 Hz, far below the shaft line, and is said so, not drawn.
  const slow = page.locator("[data-spectra-below-shaft]");
  await slow.waitFor();
  assert.match(await slow.textContent(), /^Sampled at 2\.0 Hz, this log's spectrum reaches 1\.00 Hz only: below the shaft line \([\d.]+ Hz\)/);
  assert.equal(await page.locator('figure[data-chart^="spectrum-"]').count(), 0);
  await shot("5-stored-test");
});

// Last: it activates an estimator for the demo type and re-assesses its tests.
browserTest("fleet-intervals", "an engineer gives an estimator intervals by the fleet; a test then states the fleet its interval was read at", { as: "engineer", timeout: 420_000 }, async ({ page }) => {
  const estimators = await admin.get("/api/estimators");
  const base = estimators.find((e) => !e.calibrated && e.method === "pca");
  assert.ok(base, `an uncalibrated PCA estimator in the demo: ${JSON.stringify(estimators)}`);
  const [type] = await admin.get("/api/pump-types");

  await page.goto("/estimators");
  const form = page.locator("form#spread-job");
  await form.locator(`select#spread-estimator option[value="${base.id}"]`).waitFor({ state: "attached" });
  await page.selectOption("select#spread-estimator", String(base.id));
  await page.fill("input#spread-tests", "20");
  await page.fill("input#spread-pumps", "5");
  const created = page.waitForResponse((r) => r.request().method() === "POST" && new URL(r.url()).pathname === "/api/jobs");
  await page.click("button#start-spread");
  const response = await created;
  assert.equal(response.status(), 202, await response.text());
  const job = await response.json();
  assert.equal(job.kind, "calibrate_spread");
  assert.deepEqual(
    [job.request.estimator_id, job.request.family, job.request.tests_per_scale, job.request.min_pumps],
    [base.id, "rig_levels", 20, 5],
  );
  await jobSucceeds(page, 240_000);
  const made = (await admin.get(`/api/jobs/${job.id}`)).result.estimator_id;
  const detail = await admin.get(`/api/estimators/${made}`);
  // Five spreads, fewer points when some could not be told apart and were pooled.
  const points = detail.spread_calibration.points;
  assert.ok(points.length >= 2 && points.length <= 5, JSON.stringify(detail.spread_calibration));

  // The list says where its interval comes from; its detail shows the half-width at each
  // spread, as the API states them.
  await page.goto("/estimators");
  const basisCell = page.locator(`tr[data-estimator-id="${made}"] td`).nth(6);
  await eventually(async () => assert.equal((await basisCell.textContent()).trim(), "the type's fleet, from 5 pumps"), {
    what: "the new estimator's row",
  });
  await page.locator(`tr[data-estimator-id="${made}"] button.link`).click();
  const table = page.locator("[data-spread-points] table tbody tr");
  await eventually(async () => assert.equal(await table.count(), points.length), { what: "rows of the spread table" });
  const cells = await table.evaluateAll((rows) => rows.map((r) => [r.cells[0].textContent.trim(), r.cells[2].textContent.trim()]));
  assert.deepEqual(cells, points.map((p, i) => [detail.spread_calibration.spreads[i], `±${p.half_width.toFixed(3)}`]));

  // Activated with a re-assessment, the demo's tests are read at its 12 pumps' fleet.
  const activated = await admin.post(`/api/pump-types/${type.id}/activate`, { data: { estimator_id: made, reassess: true } });
  await eventually(async () => assert.equal((await admin.get(`/api/jobs/${activated.reassess_job_id}`)).state, "succeeded"), {
    timeout: 240_000,
    interval: 1000,
    what: "the re-assessment",
  });
  const pump = fleet.pumps.find((p) => p.latest_test_id);
  const test = await admin.get(`/api/tests/${pump.latest_test_id}`);
  const result = test.assessment.result;
  assert.equal(result.interval_basis, "fleet_spread", JSON.stringify(result));
  assert.ok(result.fleet_interval.fleet.pumps >= 5, JSON.stringify(result.fleet_interval));
  await page.goto(`/tests/${pump.latest_test_id}`);
  const basis = page.locator("[data-estimate] [data-interval-basis]");
  await eventually(async () => assert.match(await basis.textContent(), /read at how far the type's \d+ pumps are from its model/), {
    what: "the interval's basis",
  });
  assert.ok((await basis.textContent()).includes(`${result.fleet_interval.fleet.pumps} pumps`));
  const estimate = await page.locator("[data-estimate] p.big").textContent();
  assert.ok(estimate.includes(`${result.lower.toFixed(3)}–${result.upper.toFixed(3)}`), estimate);
});
