// The page in headless Chromium against the real server: load, click Simulate, see three charts.
//
// Run by `cargo xtask test`, which sets:
//   PUMPWATCH_BIN     the `pumpwatch` binary
//   PUMPWATCH_STATIC  the static folder with the built bundle (static/pkg/)
//   CHROMIUM          the browser executable
//   PUMPWATCH_SCREENSHOT  (optional) where to save a PNG of the page with its charts
// The tests share one server, started on a random port with a fresh SQLite file; each page's
// browser context signs in first (the API answers only signed-in users).

import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { spawn } from "node:child_process";
import { mkdtempSync, rmSync, existsSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { chromium } from "playwright-core";

const BIN = process.env.PUMPWATCH_BIN ?? "target/debug/pumpwatch";
const STATIC = process.env.PUMPWATCH_STATIC ?? "static";
const CHROMIUM = process.env.CHROMIUM ?? "/usr/bin/chromium";
const ADMIN_PASSWORD = "browser test admin password";

// Keep Chromium off the (closed) network: no background fetches, updates, sync or QUIC.
const CHROMIUM_ARGS = [
  "--disable-gpu",
  "--disable-quic",
  "--no-first-run",
  "--disable-background-networking",
  "--disable-component-update",
  "--disable-sync",
];

/** Start `pumpwatch serve` on port 0 and resolve with its address once it logs it. */
function startServer(dir) {
  const child = spawn(
    BIN,
    ["serve", "--addr", "127.0.0.1:0", "--database", `sqlite:${join(dir, "pumpwatch.db")}`, "--static-dir", STATIC],
    {
      stdio: ["ignore", "inherit", "pipe"],
      env: { ...process.env, RUST_LOG: "info,tower_http=warn,diffsol=warn", PUMPWATCH_ADMIN_PASSWORD: ADMIN_PASSWORD },
    },
  );
  let log = "";
  const address = new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`server did not start within 30 s:\n${log}`)), 30_000);
    child.stderr.on("data", (chunk) => {
      log += chunk;
      const match = /listening on (http:\/\/[\d.]+:\d+)/.exec(log);
      if (match) {
        clearTimeout(timer);
        resolve(match[1]);
      }
    });
    child.on("exit", (code) => reject(new Error(`server exited with ${code} before listening:\n${log}`)));
  });
  return { child, address, log: () => log };
}

let dir, server, browser, base;

before(async () => {
  assert.ok(existsSync(join(STATIC, "pkg", "frontend_bg.wasm")), "no bundle: run `cargo xtask frontend`");
  dir = mkdtempSync(join(tmpdir(), "pumpwatch-browser-"));
  server = startServer(dir);
  base = await server.address;
  browser = await chromium.launch({ executablePath: CHROMIUM, headless: true, chromiumSandbox: false, args: CHROMIUM_ARGS });
});

/** A page in a fresh context signed in as the admin (the session cookie is the context's). */
async function signedInPage() {
  const context = await browser.newContext();
  const login = await context.request.post(`${base}/api/auth/login`, {
    data: { username: "admin", password: ADMIN_PASSWORD },
  });
  assert.equal(login.status(), 200, await login.text());
  return context.newPage();
}

after(async () => {
  await browser?.close();
  server?.child.kill("SIGTERM");
  if (dir) rmSync(dir, { recursive: true, force: true });
});

test("the page loads with its title, the form and the Simulate button", async () => {
  const page = await signedInPage();
  const errors = [];
  page.on("pageerror", (e) => errors.push(e.message));
  await page.goto(base);
  await page.locator("h1", { hasText: "PumpWatch" }).waitFor({ timeout: 20_000 });
  assert.equal(await page.title(), "PumpWatch");
  for (const id of ["r_slope", "beta_ps", "beta_l", "beta_cp"]) {
    assert.equal(await page.inputValue(`#${id}`), "1.0", id);
  }
  assert.equal(await page.locator("button#simulate").textContent(), "Simulate");
  assert.deepEqual(errors, []);
  if (process.env.PUMPWATCH_SCREENSHOT) await page.screenshot({ path: process.env.PUMPWATCH_SCREENSHOT, fullPage: true });
  await page.context().close();
});

test("Simulate draws Ps, Pcp and swash-angle charts with units", async () => {
  const page = await signedInPage();
  const errors = [];
  page.on("pageerror", (e) => errors.push(e.message));
  page.on("console", (m) => m.type() === "error" && errors.push(m.text()));
  await page.goto(base);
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
  if (process.env.PUMPWATCH_SCREENSHOT) await page.screenshot({ path: process.env.PUMPWATCH_SCREENSHOT, fullPage: true });
  await page.context().close();
});
