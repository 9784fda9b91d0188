// Alerts in headless Chromium against the real server with the demo fleet: the alerts page lists
// the demo's events per site, those not acknowledged first, and a manager acknowledges one with a
// note; the demo's webhook that points at nothing shows its failed deliveries and sends a test;
// a pump's page marks each status change on its leakage chart (screenshot
// OUT/alerts.pump-markers.png, to be looked at).
//
// Run by `cargo xtask test` (step "browser test"), with the settings of lib.mjs. By hand, after
// `cargo xtask frontend` and a debug build of the server:
//
//   node --test --test-reporter=spec tests/browser/alerts.test.mjs

import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { existsSync, mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { WASM, amend, apiClient, eventually, launchBrowser, outDir, screenshot, signIn, startServer, watchPage } from "./lib.mjs";

const ADMIN_PASSWORD = "alerts test admin password";

let dir, server, browser, base, manager;

before(
  async () => {
    assert.ok(existsSync(WASM), `no ${WASM}: run \`cargo xtask frontend\``);
    dir = mkdtempSync(join(tmpdir(), "pumpwatch-alerts-"));
    server = await startServer({
      dir,
      demo: true,
      adminPassword: ADMIN_PASSWORD,
      logFile: join(outDir(), "alerts.server.log"),
      readyTimeoutMs: 240_000,
    });
    base = server.base;
    manager = { name: "manager", ...server.accounts.manager };
    browser = await launchBrowser();
  },
  { timeout: 300_000 },
);

after(async () => {
  await browser?.close();
  await server?.stop();
  if (dir) rmSync(dir, { recursive: true, force: true });
});

/** A page signed in as the manager, watched, with a screenshot of its last state. */
async function withPage(name, body) {
  const context = await browser.newContext({ baseURL: base, viewport: { width: 1280, height: 900 } });
  try {
    await signIn(context, base, manager.name, manager.password);
    const page = await context.newPage();
    page.setDefaultTimeout(30_000);
    const watch = watchPage(page);
    try {
      await body({ page, watch });
    } catch (e) {
      throw watch.problems.length ? amend(e, "", `\n\nthe page also reported:\n  ${watch.problems.join("\n  ")}`) : e;
    } finally {
      await screenshot(page, `alerts.${name}`);
    }
    watch.assertClean();
  } finally {
    await context.close();
  }
}

test("alerts: the demo's events per site, open first; a manager acknowledges one with a note", { timeout: 90_000 }, async () => {
  const api = await apiClient(base, manager.name, manager.password);
  try {
    const events = await api.get("/api/events?limit=1000");
    const open = events.filter((e) => e.acknowledged_at === null);
    assert.ok(open.length > 0, `the demo has open events: ${JSON.stringify(events).slice(0, 300)}`);
    const sites = [...new Set(events.map((e) => e.site))];
    await withPage("acknowledge", async ({ page }) => {
      await page.goto("/alerts");
      await page.locator("table.events").first().waitFor();
      // One table per site, each row one event.
      for (const site of sites) await page.locator(`h3[data-site="${site}"]`).waitFor();
      const rows = page.locator("table.events tbody tr[data-event-id]");
      assert.equal(await rows.count(), events.length);
      const target = open[0];
      const row = page.locator(`tr[data-event-id="${target.id}"]`);
      assert.equal(await row.getAttribute("data-open"), "true");
      await row.locator('input[aria-label="note"]').fill("bearing checked, replacement ordered");
      await row.locator('button[data-action="acknowledge"]').click();
      await eventually(
        async () => assert.equal(await page.locator(`tr[data-event-id="${target.id}"]`).getAttribute("data-open"), "false"),
        { what: "the acknowledged row" },
      );
      assert.match(await page.locator(`tr[data-event-id="${target.id}"]`).textContent(), /acknowledged .* by manager: bearing checked/);
      // Within its site the acknowledged event now comes after every open one.
      const order = await page
        .locator("table.events")
        .evaluateAll((tables) => tables.map((t) => [...t.querySelectorAll("tr[data-event-id]")].map((r) => r.dataset.open)));
      for (const site of order) {
        const firstAcked = site.indexOf("false");
        if (firstAcked >= 0) assert.ok(!site.slice(firstAcked).includes("true"), `open first: ${site}`);
      }
      // The demo's webhook points at nothing: its deliveries failed, and a test goes the same way.
      const hook = page.locator("li.subscription").first();
      const failed = Number(await hook.locator(".counts").getAttribute("data-failed"));
      assert.ok(failed > 0, `the demo webhook's failed deliveries: ${failed}`);
      await hook.locator('button[data-action="send-test"]').click();
      await hook.locator("[data-test-sent]").waitFor();
      await hook.locator("table.deliveries tr[data-state]").first().waitFor();
    });
    const after = (await api.get("/api/events?limit=1000")).find((e) => e.id === open[0].id);
    assert.equal(after.acknowledged_by, "manager");
    assert.equal(after.ack_note, "bearing checked, replacement ordered");
  } finally {
    await api.dispose();
  }
});

test("pump page: a marker at each status change on the leakage chart", { timeout: 90_000 }, async () => {
  const api = await apiClient(base, manager.name, manager.password);
  try {
    const events = await api.get("/api/events?limit=1000");
    // The pump with the most status changes.
    const counts = new Map();
    for (const e of events.filter((e) => e.kind === "status_changed")) counts.set(e.pump_id, (counts.get(e.pump_id) ?? 0) + 1);
    const [pumpId, changes] = [...counts.entries()].sort((a, b) => b[1] - a[1])[0] ?? [];
    assert.ok(pumpId, "a demo pump whose status changed");
    const expected = events.filter((e) => e.kind === "status_changed" && e.pump_id === pumpId).map((e) => `→ ${e.new_state}`);
    await withPage("pump-markers", async ({ page }) => {
      await page.goto(`/pumps/${pumpId}`);
      const chart = page.locator('figure[data-chart="history"] svg').first();
      await chart.waitFor();
      await eventually(
        async () => {
          const labels = await page.locator('figure[data-chart="history"] svg text').evaluateAll((texts) => texts.map((t) => t.textContent.trim()));
          for (const label of expected) assert.ok(labels.includes(label), `"${label}" on the chart: ${labels.join(" | ")}`);
        },
        { what: `the ${changes} status markers` },
      );
    });
  } finally {
    await api.dispose();
  }
});
