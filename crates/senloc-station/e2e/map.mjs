// Drives the station's map in headless Chromium: posts a track and a few reports, sees
// sensor A appear on the map, posts the rest of its reports, sees it move and its 95%
// ellipse shrink, and saves a screenshot.
import { chromium } from "playwright-core";

const station = process.env.STATION;
const out = process.env.OUT;
const post = async (path, body) => {
  const r = await fetch(station + path, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
  if (!r.ok) throw new Error(path + ": " + r.status + " " + (await r.text()));
  return r.json();
};

// A straight track, 50 m/s, 200 m up; sensor A at (500, 300) with a 2 degree bias.
const points = [];
for (let t = -40; t <= 40; t++) points.push({ time: t, x: 50 * t, y: 0, z: 200 });
const reports = [];
for (let k = 0; k < 39; k++) {
  const t = -38 + 2 * k, x = 50 * t;
  const b = Math.atan2(x - 500, 0 - 300) * 180 / Math.PI + 2 + 0.3 * Math.sin(7.3 * k);
  reports.push({ sensor: "A", target: "T1", time: t, bearing: b });
}
await post("/v1/tracks", { target: "T1", points });

const browser = await chromium.launch({
  executablePath: "/usr/bin/chromium",
  args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync"],
});
try {
  const context = await browser.newContext({ viewport: { width: 1200, height: 700 } });
  const page = await context.newPage();
  // The page's own errors and messages, in the test's output: a failed draw says why.
  page.on("pageerror", (e) => console.log("page error:", e.message));
  page.on("console", (m) => console.log("page console:", m.type(), m.text()));
  await page.goto(station + "/");
  // First a few reports near the closest approach, then the rest of the pass.
  await post("/v1/reports", { reports: reports.slice(16, 23) });
  const ellipse = "#ellipse-A";
  try {
    await page.waitForSelector(ellipse, { state: "attached", timeout: 30000 });
  } catch (e) {
    console.log(await (await fetch(station + "/v1/map")).text());
    console.log(await page.content());
    throw e;
  }
  const first = await page.evaluate(() => {
    const s = document.getElementById("sensor-A"), e = document.getElementById("ellipse-A");
    return { x: +s.dataset.x, y: +s.dataset.y, a: +e.dataset.semiMajorM };
  });
  console.log("first estimate", first);
  await post("/v1/reports", { reports: reports.slice(0, 16).concat(reports.slice(23)) });
  // Live: the page follows /v1/events, no reload.
  await page.waitForFunction((a0) => {
    const e = document.getElementById("ellipse-A");
    return e && +e.dataset.semiMajorM < a0 / 2;
  }, first.a, { timeout: 30000 });
  const last = await page.evaluate(() => {
    const s = document.getElementById("sensor-A"), e = document.getElementById("ellipse-A");
    return { x: +s.dataset.x, y: +s.dataset.y, a: +e.dataset.semiMajorM };
  });
  console.log("last estimate", last);
  if (last.x === first.x && last.y === first.y) throw new Error("the sensor did not move");
  if (!(last.a < first.a)) throw new Error("the ellipse did not shrink");
  const rows = await page.locator("#rows tr").count();
  if (rows !== 1) throw new Error("the table has " + rows + " rows");
  await page.screenshot({ path: out + "/map.png" });
} finally {
  await browser.close();
}
