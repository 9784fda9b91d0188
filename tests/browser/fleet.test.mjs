// The fleet page of a fleet too large for one table (issue 33), in headless Chromium against the
// real server: the demo fleet plus 150 registered pumps at three more sites. The page opens on the
// summaries (site tiles with their status counts, the histogram against the limits, the next to
// reach the limit); the table is paged by the server; a filter lives in the address and survives a
// reload (and leaves few enough pumps for the chart); at 768 px the rows are cards.
//
// Run by `cargo xtask test` (step "browser test"), with the settings of lib.mjs. By hand, after
// `cargo xtask frontend` and a debug build of the server:
//
//   node --test --test-reporter=spec tests/browser/fleet.test.mjs
//
// Every expected value is read from the API. Screenshots: OUT/fleet.<test>.png (looked at).

import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { existsSync, mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { WASM, amend, apiClient, eventually, launchBrowser, outDir, screenshot, signIn, startServer, watchPage } from "./lib.mjs";

const ADMIN_PASSWORD = "fleet test admin password";
const EXTRA = 150;
const EXTRA_SITES = ["Bench site A", "Bench site B", "Bench site C"];

let dir, server, browser, base, admin;

before(
  async () => {
    assert.ok(existsSync(WASM), `no ${WASM}: run \`cargo xtask frontend\``);
    dir = mkdtempSync(join(tmpdir(), "pumpwatch-fleet-"));
    server = await startServer({
      dir,
      demo: true,
      adminPassword: ADMIN_PASSWORD,
      logFile: join(outDir(), "fleet.server.log"),
      readyTimeoutMs: 240_000,
    });
    base = server.base;
    admin = await apiClient(base, "admin", ADMIN_PASSWORD);
    const [type] = await admin.get("/api/pump-types");
    for (let k = 0; k < EXTRA; k++) {
      await admin.post("/api/pumps", {
        data: { serial: `XT-${String(k).padStart(4, "0")}`, pump_type_id: type.id, site: EXTRA_SITES[k % EXTRA_SITES.length] },
      });
    }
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

/** A page signed in as the admin at `width` px, watched, with a screenshot of its last state. */
function fleetTest(name, title, { width = 1280 } = {}, body) {
  test(`${name}: ${title}`, { timeout: 90_000 }, async () => {
    const context = await browser.newContext({ baseURL: base, viewport: { width, height: 900 } });
    try {
      await signIn(context, base, "admin", ADMIN_PASSWORD);
      const page = await context.newPage();
      page.setDefaultTimeout(30_000);
      const watch = watchPage(page);
      try {
        await body({ page, watch });
      } catch (e) {
        throw watch.problems.length ? amend(e, "", `\n\nthe page also reported:\n  ${watch.problems.join("\n  ")}`) : e;
      } finally {
        await screenshot(page, `fleet.${name}`);
      }
      watch.assertClean();
    } finally {
      await context.close();
    }
  });
}

const rowSerials = (page) =>
  page.locator("table.fleet tbody tr[data-serial]").evaluateAll((rows) => rows.map((r) => r.dataset.serial));

fleetTest("summary", "the page opens on the sites' tiles with their counts, the histogram and the next to reach the limit", {}, async ({ page }) => {
  const summary = await admin.get("/api/fleet/summary");
  await page.goto("/");
  const tiles = page.locator("[data-site-tiles] .site-tile");
  await tiles.first().waitFor();
  assert.equal(await tiles.count(), summary.by_site.length);
  for (const site of summary.by_site) {
    const tile = page.locator(`.site-tile[data-site="${site.name}"]`);
    const text = await tile.textContent();
    assert.ok(text.includes(`${site.counts.total} pumps`), `${site.name}: "${text}"`);
    if (site.counts.beyond) assert.ok(text.includes(`${site.counts.beyond} beyond`), `${site.name}: "${text}"`);
    if (site.counts.no_data) assert.ok(text.includes(`${site.counts.no_data} no data`), `${site.name}: "${text}"`);
  }
  // One bar per bin, each holding the pumps the API counts there.
  const bars = page.locator('figure[data-chart="histogram"] .bar');
  assert.equal(await bars.count(), summary.all.histogram.length);
  const counts = await bars.evaluateAll((bs) => bs.map((b) => Number(b.dataset.count)));
  assert.deepEqual(counts, summary.all.histogram.map((b) => b.below + b.warning + b.beyond));
  assert.ok(counts.reduce((a, b) => a + b, 0) > 0, "the demo's pumps with estimates are in the histogram");
  const next = page.locator("[data-next-to-limit]");
  assert.equal(await next.getAttribute("data-next-to-limit"), String(summary.next_to_limit_total));
  assert.equal(await next.locator("tbody tr").count(), summary.next_to_limit.length);
  for (const p of summary.next_to_limit) await next.locator(`tr[data-serial="${p.serial}"]`).waitFor();
  const counted = await page.locator("[data-counts]").textContent();
  assert.ok(counted.includes(`${summary.all.counts.total} pumps`), counted);
});

fleetTest("paging", "the table shows one page of 50 from the server; next and previous move through the pages; no chart of every pump", {}, async ({ page }) => {
  const first = await admin.get("/api/fleet?sort=status&order=desc&per_page=50&page=1");
  const second = await admin.get("/api/fleet?sort=status&order=desc&per_page=50&page=2");
  assert.ok(first.total > 100, `${first.total} pumps`);
  await page.goto("/");
  await eventually(async () => assert.deepEqual(await rowSerials(page), first.pumps.map((p) => p.serial)), { what: "page 1's rows" });
  const pager = page.locator("nav.pager");
  assert.equal(await pager.getAttribute("data-pages"), String(Math.ceil(first.total / 50)));
  assert.ok((await pager.textContent()).includes(`Page 1 of ${Math.ceil(first.total / 50)}`));
  // Too many pumps for a dot each: the chart waits for a filter.
  assert.equal(await page.locator('figure[data-chart="fleet"]').count(), 0);
  await page.locator("[data-chart-hidden]").waitFor();

  await page.locator('[data-action="next-page"]').click();
  await page.waitForURL((url) => url.searchParams.get("page") === "2");
  await eventually(async () => assert.deepEqual(await rowSerials(page), second.pumps.map((p) => p.serial)), { what: "page 2's rows" });
  assert.ok((await page.locator("table.fleet tbody tr").count()) <= 200);
  // Back in the browser's history: page 1 again.
  await page.goBack();
  await eventually(async () => assert.deepEqual(await rowSerials(page), first.pumps.map((p) => p.serial)), { what: "page 1 after back" });
  // Sorting by serial (a header) starts again at page 1, in the server's order.
  await page.locator('button.sort[data-sort="serial"]').click();
  await page.waitForURL((url) => url.searchParams.get("sort") === "serial");
  const bySerial = await admin.get("/api/fleet?sort=serial&order=asc&per_page=50&page=1");
  await eventually(async () => assert.deepEqual(await rowSerials(page), bySerial.pumps.map((p) => p.serial)), { what: "rows by serial" });
});

fleetTest("filter-reload", "a status filter and a site tile go into the address, survive a reload, and chart the few pumps left", {}, async ({ page }) => {
  await page.goto("/");
  await page.locator("[data-site-tiles] .site-tile").first().waitFor();
  await page.selectOption("select#filter-status", "beyond");
  await page.waitForURL((url) => url.searchParams.get("status") === "beyond");
  const beyond = await admin.get("/api/fleet?status=beyond&sort=status&order=desc&per_page=50");
  assert.ok(beyond.total > 0 && beyond.total <= 50, `${beyond.total} beyond`);
  const check = async () => {
    await eventually(async () => assert.deepEqual(await rowSerials(page), beyond.pumps.map((p) => p.serial)), { what: "beyond rows" });
    const statuses = await page.locator("table.fleet tbody tr [data-status]").evaluateAll((s) => s.map((e) => e.dataset.status));
    assert.ok(statuses.every((s) => s === "beyond"), statuses.join(", "));
    assert.equal(await page.locator("select#filter-status").inputValue(), "beyond");
    // Few enough for a dot per pump.
    await page.locator('figure[data-chart="fleet"] svg').waitFor();
  };
  await check();
  await page.reload();
  await check();
  assert.equal(new URL(page.url()).searchParams.get("status"), "beyond");

  // A site's tile adds the site; the address holds both filters and so does a reload.
  await page.selectOption("select#filter-status", "");
  await page.waitForURL((url) => !url.searchParams.has("status"));
  const site = EXTRA_SITES[1];
  await page.locator(`.site-tile[data-site="${site}"]`).click();
  await page.waitForURL((url) => url.searchParams.get("site") === site);
  const atSite = await admin.get(`/api/fleet?site=${encodeURIComponent(site)}&sort=status&order=desc&per_page=50`);
  assert.equal(atSite.total, EXTRA / EXTRA_SITES.length);
  await eventually(async () => assert.deepEqual(await rowSerials(page), atSite.pumps.map((p) => p.serial)), { what: `rows of ${site}` });
  await page.reload();
  await eventually(async () => assert.deepEqual(await rowSerials(page), atSite.pumps.map((p) => p.serial)), { what: `rows of ${site} after reload` });
  assert.equal(await page.locator(`.site-tile[data-site="${site}"]`).getAttribute("aria-pressed"), "true");
  assert.equal(await page.locator("select#filter-site").inputValue(), site);
});

fleetTest("cards", "at 768 px each pump is a card whose status and trend stay on screen", { width: 768 }, async ({ page }) => {
  await page.goto("/?status=beyond");
  const rows = page.locator("table.fleet tbody tr[data-serial]");
  await rows.first().waitFor();
  assert.equal(await page.locator("table.fleet thead").isVisible(), false, "no table header in the card view");
  const display = await rows.first().evaluate((tr) => getComputedStyle(tr).display);
  assert.equal(display, "grid");
  const n = await rows.count();
  for (let i = 0; i < n; i++) {
    for (const cell of ['td[data-label="Status"] [data-status]', 'td[data-label="Trend"]', 'td[data-label="Serial"] a']) {
      const box = await rows.nth(i).locator(cell).boundingBox();
      assert.ok(box, `row ${i}: ${cell} is shown`);
      assert.ok(box.x >= 0 && box.x + box.width <= 768, `row ${i}: ${cell} at x ${box.x}–${box.x + box.width} is off screen`);
    }
  }
  // The page itself does not scroll sideways.
  const scrollWidth = await page.evaluate(() => document.documentElement.scrollWidth);
  assert.ok(scrollWidth <= 768, `the page is ${scrollWidth} px wide`);
});
