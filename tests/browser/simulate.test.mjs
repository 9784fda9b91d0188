// The simulate page in headless Chromium against the real server: load, click Simulate, see three
// charts.
//
// Run by `cargo xtask test`, which sets PUMPWATCH_BIN, PUMPWATCH_STATIC, CHROMIUM and
// PUMPWATCH_BROWSER_OUT (see lib.mjs; a screenshot of each test's page goes to
// OUT/simulate.<test>.png). The tests share one server, started on a random port with a fresh
// SQLite file; each page's browser context signs in first (the API answers only signed-in users).

import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { mkdtempSync, rmSync, existsSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { WASM, launchBrowser, outDir, screenshot, signIn, startServer } from "./lib.mjs";

const ADMIN_PASSWORD = "browser test admin password";

let dir, server, browser, base;

before(async () => {
  assert.ok(existsSync(WASM), "no bundle: run `cargo xtask frontend`");
  dir = mkdtempSync(join(tmpdir(), "pumpwatch-browser-"));
  server = await startServer({ dir, adminPassword: ADMIN_PASSWORD, logFile: join(outDir(), "simulate.server.log") });
  base = server.base;
  browser = await launchBrowser();
});

/** A page in a fresh context signed in as the admin (the session cookie is the context's). */
async function signedInPage() {
  const context = await browser.newContext();
  await signIn(context, base, "admin", ADMIN_PASSWORD);
  return context.newPage();
}

after(async () => {
  await browser?.close();
  await server?.stop();
  if (dir) rmSync(dir, { recursive: true, force: true });
});

test("the page loads with its title, the form and the Simulate button", async () => {
  const page = await signedInPage();
  const errors = [];
  page.on("pageerror", (e) => errors.push(e.message));
  await page.goto(`${base}/simulate`);
  await page.locator("h1", { hasText: "PumpWatch" }).waitFor({ timeout: 20_000 });
  assert.equal(await page.title(), "PumpWatch");
  for (const id of ["r_slope", "beta_ps", "beta_l", "beta_cp"]) {
    assert.equal(await page.inputValue(`#${id}`), "1.0", id);
  }
  assert.equal(await page.locator("button#simulate").textContent(), "Simulate");
  assert.deepEqual(errors, []);
  await screenshot(page, "simulate.page");
  await page.context().close();
});

test("Simulate draws Ps, Pcp and swash-angle charts with units", async () => {
  const page = await signedInPage();
  const errors = [];
  page.on("pageerror", (e) => errors.push(e.message));
  page.on("console", (m) => m.type() === "error" && errors.push(m.text()));
  await page.goto(`${base}/simulate`);
  await page.fill("#r_slope", "1.5");
  const response = page.waitForResponse((r) => r.url().endsWith("/api/simulate"));
  await page.click("button#simulate");
  assert.equal((await response).status(), 200);

  const charts = page.locator("figure.chart");
  await charts.nth(2).locator("svg polyline").first().waitFor({ state: "attached", timeout: 20_000 });
  assert.deepEqual(await charts.evaluateAll((fs) => fs.map((f) => f.dataset.chart)), ["ps", "pcp", "phi"]);
  for (const [i, unit] of [[0, "MPa"], [1, "MPa"], [2, "°"]]) {
    const chart = charts.nth(i);
    // plotters draws the line series as one long <polyline>; the mesh lines are short ones.
    const longest = await chart
      .locator("svg polyline")
      .evaluateAll((ls) => Math.max(...ls.map((l) => l.getAttribute("points").trim().split(/\s+/).length)));
    assert.ok(longest >= 100, `chart ${i}: longest polyline has ${longest} points`);
    const svgText = await chart.locator("svg").textContent();
    assert.match(svgText, /t \(ms\)/, `chart ${i} x axis`);
    assert.ok(svgText.includes(`(${unit})`), `chart ${i} y axis unit ${unit}: ${svgText.slice(0, 200)}`);
    const numbers = await chart.locator(".numbers").textContent();
    assert.match(numbers, new RegExp(`start -?[\\d.]+ ?${unit} · end -?[\\d.]+ ?${unit} · peak -?[\\d.]+ ?${unit}`));
  }
  assert.match(await page.locator(".run").textContent(), /Run #1: 300 points from 0\.0 ms to 400\.0 ms/);
  assert.deepEqual(errors, []);
  await screenshot(page, "simulate.charts");
  await page.context().close();
});
