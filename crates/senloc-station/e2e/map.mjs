// Drives the station's map in headless Chromium, each requirement of the map asserted on
// the page: (1) a local field: first contact, zoom and the scale bar, north, the cursor,
// the grid, ellipses true to scale or dots, labels that give way, the table (natural
// order, sorting, filters, counts, keyboard), a sensor's detail, live updates, tracks,
// "resolving" and "silent", axe-core's checks, screenshots at 1400x900 and 390x844, and
// the greyed view once the station stops; (2) a token station on the earth with an
// MBTiles base layer: the token form, lat/lon, GeoJSON links, the tiles; (3) 1,000 sensors
// and 100,000 reports: the first render and an update timed and printed (not asserted);
// (4) a station that refines its field from traffic: each sensor's move drawn and
// labelled, listed, in its detail, toggled, nearer the truth than the pass alone.
import { spawn } from "node:child_process";
import { createServer } from "node:net";
import { readFileSync } from "node:fs";
import { createRequire } from "node:module";
import { chromium } from "playwright-core";

const SENLOC = process.env.SENLOC, WORK = process.env.WORK, OUT = process.env.OUT, MBTILES = process.env.MBTILES;
const require = createRequire(import.meta.url);
const AXE = readFileSync(require.resolve("axe-core/axe.min.js"), "utf8");
let passed = 0, failed = 0;
function check(what, ok, detail) {
  if (ok) { passed++; console.log("ok   " + what); }
  else { failed++; console.log("FAIL " + what + (detail === undefined ? "" : ": " + JSON.stringify(detail))); }
}
const freePort = () => new Promise((res) => { const s = createServer(); s.listen(0, "127.0.0.1", () => { const p = s.address().port; s.close(() => res(p)); }); });

// A station on a free loopback port with a new database.
async function station(name, args = []) {
  const port = await freePort(), url = "http://127.0.0.1:" + port;
  const proc = spawn(SENLOC, ["station", "--db", WORK + "/" + name + ".sqlite", "--listen", "127.0.0.1:" + port, ...args],
    { env: { ...process.env, RUST_LOG: "warn" }, stdio: ["ignore", "pipe", "pipe"] });
  let out = "";
  proc.stdout.on("data", (d) => { out += d; });
  proc.stderr.on("data", (d) => { out += d; });
  const exited = new Promise((res) => proc.on("exit", res));
  for (let i = 0; i < 200 && !out.includes("listening"); i++) await new Promise((r) => setTimeout(r, 100));
  if (!out.includes("listening")) throw new Error(name + " did not start: " + out);
  return { url, log: () => out, stop: async () => { proc.kill("SIGTERM"); await Promise.race([exited, new Promise((r) => setTimeout(r, 15000))]); } };
}
async function post(st, path, body, token) {
  const h = { "Content-Type": "application/json" };
  if (token) h.Authorization = "Bearer " + token;
  const r = await fetch(st.url + path, { method: "POST", headers: h, body: JSON.stringify(body) });
  if (!r.ok) throw new Error(path + ": " + r.status + " " + (await r.text()));
  return r.json();
}
async function until(what, f, ms = 30000) {
  const t0 = Date.now();
  for (;;) {
    const v = await f();
    if (v) return v;
    if (Date.now() - t0 > ms) throw new Error("waited " + ms + " ms for " + what);
    await new Promise((r) => setTimeout(r, 100));
  }
}
const bearing = (sx, sy, tx, ty) => Math.atan2(tx - sx, ty - sy) * 180 / Math.PI;
// The test's own natural order: a name's letters, then its number.
const naturalKey = (id) => { const m = /^([A-Za-z]*)(\d*)$/.exec(id); return [m[1], m[2] === "" ? -1 : +m[2]]; };
const naturalCmp = (a, b) => { const x = naturalKey(a), y = naturalKey(b); return x[0] < y[0] ? -1 : x[0] > y[0] ? 1 : x[1] - y[1]; };

const browser = await chromium.launch({
  executablePath: "/usr/bin/chromium",
  args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync"],
});
const stations = [];
async function open(url, viewport = { width: 1400, height: 900 }) {
  const context = await browser.newContext({ viewport });
  const page = await context.newPage();
  // The page's own errors, in the test's output: a failed draw says why.
  page.on("pageerror", (e) => { console.log("page error:", e.message); failed++; });
  page.on("console", (m) => { if (m.type() === "error" && !/401|Failed to load resource/.test(m.text())) console.log("page console:", m.text()); });
  await page.goto(url);
  return { context, page };
}
const rowIds = (page) => page.$$eval("#rows tr", (trs) => trs.map((t) => t.dataset.id));
const cellOf = (page, col) => page.$$eval("#rows tr", (trs, c) => {
  const i = [...document.querySelectorAll("#heads th")].findIndex((th) => th.dataset.key === c);
  return trs.map((t) => t.children[i].textContent);
}, col);

try {
  // ---- (1) a field in local metres ---------------------------------------------------
  const st = await station("local");
  stations.push(st);
  const { context, page } = await open(st.url + "/");
  await page.waitForSelector("#first:not([hidden])", { timeout: 15000 });
  const firstText = await page.textContent("#first");
  check("an empty station says what to post where", firstText.includes("/v1/tracks") && firstText.includes("/v1/reports"), firstText);
  check("an empty station links the OpenAPI document", (await page.getAttribute("#oaslink", "href")) === "/v1/openapi.json");
  const fav = await fetch(st.url + "/favicon.ico");
  check("a favicon is served", fav.status === 200 && fav.headers.get("content-type").includes("svg"));
  check("the page names its icon", (await page.getAttribute("link[rel=icon]", "href")) === "/favicon.ico");
  check("Leaflet is the station's own", (await page.evaluate(() => window.L && L.version)) === "1.9.4");

  // A straight track, 50 m/s east, 200 m up; sensor A at (500, 300) with a 2 degree bias;
  // sensors S1..S12 along the track, their ids to be ordered naturally.
  const points = [];
  for (let t = -40; t <= 40; t++) points.push({ time: t, x: 50 * t, y: 0, z: 200 });
  await post(st, "/v1/tracks", { target: "T1", points });
  const rep = (id, sx, sy, k, bias) => { const t = -38 + 2 * k; return { sensor: id, target: "T1", time: t, bearing: bearing(sx, sy, 50 * t, 0) + bias + 0.3 * Math.sin(7.3 * k + sx) }; };
  const aReports = [];
  for (let k = 0; k < 39; k++) aReports.push(rep("A", 500, 300, k, 2));
  const others = [];
  const where = {};
  for (let i = 1; i <= 12; i++) {
    const sx = -1800 + 300 * i, sy = (i % 2 ? 1 : -1) * (250 + 40 * i);
    where["S" + i] = [sx, sy];
    for (let k = 0; k < 39; k++) others.push(rep("S" + i, sx, sy, k, i % 3 - 1));
  }
  await post(st, "/v1/reports", { reports: aReports.slice(16, 23).concat(others) });
  await page.waitForFunction(() => document.querySelectorAll("#rows tr").length === 13 && senloc.byId.get("A")?.ellipse95, null, { timeout: 60000 });
  check("the first-contact help goes once data comes", await page.$eval("#first", (e) => e.hidden));
  check("no GeoJSON link for a field in local metres", await page.$eval("#geojson", (e) => e.hidden));
  const a0 = await page.evaluate(() => senloc.byId.get("A").ellipse95.semi_major_m);

  // Natural order by default.
  const ids = await rowIds(page);
  check("the table is in natural id order", JSON.stringify(ids) === JSON.stringify(ids.slice().sort(naturalCmp)) && ids.indexOf("S2") < ids.indexOf("S10"), ids);
  // Sorting by x, both ways.
  await page.click("#sort-x");
  let xs = (await cellOf(page, "x")).map(Number);
  check("sorting by x ascends", xs.every((v, i) => i === 0 || xs[i - 1] <= v), xs);
  check("the sorted column says so", (await page.getAttribute("th[data-key=x]", "aria-sort")) === "ascending");
  await page.click("#sort-x");
  xs = (await cellOf(page, "x")).map(Number);
  check("sorting by x again descends", xs.every((v, i) => i === 0 || xs[i - 1] >= v), xs);
  await page.click("#sort-id");
  for (const col of ["bias", "sd", "ell", "used", "skipped", "last", "age", "state", "y"]) {
    check("column " + col + " is shown", (await page.$$("th[data-key=" + col + "] button")).length === 1);
  }
  const bias = (await cellOf(page, "bias")).map(Number);
  check("the bias column holds the estimates' biases", bias.every(Number.isFinite), bias);
  // Filters and counts.
  await page.fill("#ftext", "S1");
  check("the text filter keeps the matching ids", JSON.stringify(await rowIds(page)) === JSON.stringify(["S1", "S10", "S11", "S12"]), await rowIds(page));
  await page.fill("#ftext", "");
  const counts = await page.$$eval("#counts button", (bs) => bs.map((b) => [b.dataset.status, +b.textContent.split(" ").pop()]));
  check("the counts by status add up to the sensors", counts.reduce((s, c) => s + c[1], 0) === 13, counts);
  const some = counts[0][0];
  await page.selectOption("#fstatus", some);
  const states = await cellOf(page, "state");
  check("the status filter keeps that status only", states.length === counts[0][1] && states.every((s) => s === some), states);
  await page.selectOption("#fstatus", "");

  // Zoom, the scale bar, north, the cursor, the grid.
  const scale0 = await page.textContent(".leaflet-control-scale-line");
  const shown0 = await page.evaluate(() => senloc.drawn.get("A").shown);
  await page.click(".leaflet-control-zoom-in");
  await page.click(".leaflet-control-zoom-in");
  await page.waitForFunction((s) => document.querySelector(".leaflet-control-scale-line").textContent !== s, scale0, { timeout: 5000 }).catch(() => {});
  const scale1 = await page.textContent(".leaflet-control-scale-line");
  check("zooming in changes the scale bar", scale0 !== scale1 && /m$/.test(scale1), [scale0, scale1]);
  check("a north arrow", (await page.textContent("#north")).includes("N"));
  // Pan: a drag moves the view.
  const c0 = await page.evaluate(() => { const c = map.getCenter(); return [c.lat, c.lng]; });
  const mb = await page.$eval("#map", (e) => { const r = e.getBoundingClientRect(); return [r.x + r.width / 2, r.y + r.height / 2]; });
  await page.mouse.move(mb[0], mb[1]);
  await page.mouse.down();
  await page.mouse.move(mb[0] + 60, mb[1] + 40, { steps: 5 });
  await page.mouse.up();
  const c1 = await page.evaluate(() => { const c = map.getCenter(); return [c.lat, c.lng]; });
  check("a drag pans the map (west and north)", c1[1] < c0[1] && c1[0] > c0[0], [c0, c1]);
  const box = await page.$eval("#map", (e) => { const r = e.getBoundingClientRect(); return [r.x, r.y, r.width, r.height]; });
  await page.mouse.move(box[0] + box[2] / 2 + 30, box[1] + box[3] / 2 + 20);
  const cur = await page.textContent("#cursor");
  check("the cursor's position in local metres", /^x -?\d+\.\d m, y -?\d+\.\d m$/.test(cur), cur);
  check("a grid with its labels", (await page.evaluate(() => senloc.gridLines)) >= 2 && (await page.$$(".gridlabel")).length >= 2);
  // Dots at the field's scale, ellipses true to scale once zoomed to a sensor.
  check("an ellipse too small to see is a dot at the field's scale", shown0 === false);

  // Keyboard: into the table, down a row, Enter centres the map on that sensor. The view
  // to come back to is read once the drag's inertia has stopped (a bounded wait).
  const view = () => page.evaluate(() => { const c = map.getCenter(); return [c.lat, c.lng, map.getZoom()]; });
  let before = await view();
  for (let i = 0; i < 50; i++) {
    await page.waitForTimeout(100);
    const now = await view();
    const still = now.every((v, k) => Math.abs(v - before[k]) < 1e-9);
    before = now;
    if (still) break;
  }
  await page.focus("#rows tr:first-child");
  await page.keyboard.press("ArrowDown");
  const focused = await page.evaluate(() => document.activeElement.dataset.id);
  check("arrow keys move along the table's rows", focused === (await rowIds(page))[1], focused);
  await page.keyboard.press("Enter");
  await page.waitForSelector("#detail:not([hidden]) #plot-residuals", { timeout: 10000 });
  const centred = await page.evaluate((id) => { const s = senloc.byId.get(id), c = map.getCenter(); return [c.lng - s.x, c.lat - s.y]; }, focused);
  check("Enter on a row centres the map on its sensor", Math.hypot(centred[0], centred[1]) < 1, centred);
  check("zoomed to a sensor, its ellipse is drawn true to scale", await page.evaluate((id) => senloc.drawn.get(id).shown, focused));
  await page.click("#back");
  const after = await page.evaluate(() => { const c = map.getCenter(); return [c.lat, c.lng, map.getZoom()]; });
  check("back returns to the view before", Math.abs(after[0] - before[0]) < 1e-6 && Math.abs(after[1] - before[1]) < 1e-6 && after[2] === before[2], [before, after]);
  // A click on a row: the detail.
  await page.click("#row-A");
  await page.waitForFunction(() => document.querySelector("#detail h2")?.textContent.includes("Sensor A"), null, { timeout: 10000 });
  const det = await page.textContent("#detail");
  check("the detail gives the estimate, sd, ellipse and bias", /x -?\d+\.\d m ± \d/.test(det) && det.includes("95% ellipse") && /bias-?\d/.test(det.replace(/\s/g, "")), det);
  check("the detail gives the warnings and reasons in words", (await page.$$("#detail #notes")).length === 1);
  const nres = await page.$eval("#plot-residuals", (e) => +e.dataset.points);
  check("the residuals are plotted against time", nres === 7, nres);

  // Live: the rest of A's reports; the page follows /v1/events without a reload.
  await post(st, "/v1/reports", { reports: aReports.slice(0, 16).concat(aReports.slice(23)) });
  await page.waitForFunction((a) => senloc.byId.get("A").ellipse95.semi_major_m < a / 2, a0, { timeout: 30000 });
  check("live: A's ellipse shrinks as its reports come", true);
  await page.waitForFunction(() => +document.querySelector("#plot-residuals")?.dataset.points === senloc.byId.get("A").n_reports && senloc.byId.get("A").n_reports > 30 && document.querySelector("svg#plot-history"), null, { timeout: 15000 }).catch(async () => console.log("detail:", await page.innerHTML("#detail")));
  check("the history of A's estimate is plotted", (await page.$eval("#plot-history", (e) => +e.dataset.points)) >= 4);
  // Labels: none covers another.
  const overlap = await page.evaluate(() => { const b = senloc.labels; for (let i = 0; i < b.length; i++) for (let j = 0; j < i; j++) if (!(b[i][2] < b[j][0] || b[i][0] > b[j][2] || b[i][3] < b[j][1] || b[i][1] > b[j][3])) return [i, j]; return null; });
  check("no label covers another", overlap === null, overlap);
  // Tracks: named, heading east, with the last fix and its time.
  const tr = await page.textContent("#tracks li[data-target=T1]");
  check("the track is named with its direction and last fix", tr.includes("T1") && tr.includes("heading 90° E") && tr.includes("x 2000 m, y 0 m") && tr.includes("t 40.0 s"), tr);
  check("the track is labelled on the map", (await page.textContent(".tracklabel")).includes("T1 → 90° E"));
  // The header: the newest report and estimate, the connection.
  const head = await page.textContent("header");
  check("the header gives the newest report and estimate and the connection", /newest report \d\d:\d\d:\d\d/.test(head) && /newest estimate \d\d:\d\d:\d\d/.test(head) && head.includes("live"), head);
  // Resolving: reports of A past the track's end wait for it: A's estimate is older than
  // its newest report.
  await post(st, "/v1/reports", { reports: [0, 1, 2].map((k) => ({ sensor: "A", target: "T1", time: 60 + k, bearing: 10 })) });
  await page.waitForFunction(() => document.querySelector("#row-A td.resolving"), null, { timeout: 15000 })
    .catch(async (e) => { const m = await (await fetch(st.url + "/v1/map")).json(); const a = m.sensors.find((s) => s.id === "A"); delete a.rays; console.log(JSON.stringify(a)); throw e; });
  const why = await page.getAttribute("#row-A", "title");
  check("a sensor with reports newer than its estimate is resolving, and says why", why.includes("wait for the track"), why);

  // axe-core: the table's keyboard use and the status colours' contrast, and the rest.
  await page.addScriptTag({ content: AXE });
  const axe = await page.evaluate(async () => (await axe.run(document, { runOnly: { type: "tag", values: ["wcag2a", "wcag2aa"] } })).violations.map((v) => ({ id: v.id, n: v.nodes.length, at: v.nodes.slice(0, 3).map((n) => n.target.join(" ")) })));
  check("axe-core finds no WCAG 2 A/AA violation (contrast included)", axe.length === 0, axe);
  // A target nobody logged: reports of "V" (no track) from located sensors are tracked as
  // they come; the map draws its path with ellipses and labels it with its age.
  const at = (t) => [-300 + 10 * t, 150];
  const vReports = [];
  const heardBy = [["A", 500, 300, 2], ["S3", ...where.S3, 3 % 3 - 1], ["S6", ...where.S6, 6 % 3 - 1], ["S9", ...where.S9, 9 % 3 - 1]];
  for (let k = 0; k <= 30; k++) for (const [id, sx, sy, b] of heardBy) {
    const t = 2 * k;
    let tau = t;
    for (let i = 0; i < 30; i++) { const p = at(tau); tau = t - Math.hypot(p[0] - sx, p[1] - sy) / 340.3; }
    const p = at(tau);
    vReports.push({ sensor: id, target: "V", time: t, bearing: bearing(sx, sy, p[0], p[1]) + b });
  }
  await post(st, "/v1/reports", { reports: vReports });
  await page.waitForFunction(() => senloc.paths && senloc.paths.paths.some((p) => p.target === "V" && p.points.length > 5) && document.querySelector(".pathlabel"), null, { timeout: 60000 })
    .catch(async (e) => { console.log(JSON.stringify(await (await fetch(st.url + "/v1/paths")).json()).slice(0, 2000)); throw e; });
  const plabel = await page.textContent(".pathlabel");
  check("an untracked target's path is labelled with its id and age", /^V · \d+ s ago$/.test(plabel.trim()), plabel);
  const drawn = await page.evaluate(() => senloc.pathsDrawn);
  check("its path is drawn as a line with ellipses", drawn.lines >= 1 && drawn.ellipses >= 2 && drawn.labels === 1, drawn);
  const control = await page.textContent(".leaflet-control-layers");
  check("the paths have a layer toggle", control.includes("untracked paths"), control);
  await page.click(".leaflet-control-layers label:has-text('untracked paths') input");
  check("the toggle hides the paths", !(await page.evaluate(() => senloc.pathsShown())) && !(await page.$(".pathlabel")));
  await page.click(".leaflet-control-layers label:has-text('untracked paths') input");
  check("and shows them again", await page.evaluate(() => senloc.pathsShown()));
  check("the side lists the path", (await page.textContent("#paths")).includes("V"));
  await page.screenshot({ path: OUT + "/map-1400x900.png" });
  // A phone.
  const phone = await open(st.url + "/", { width: 390, height: 844 });
  await phone.page.waitForFunction(() => document.querySelectorAll("#rows tr").length === 13, null, { timeout: 15000 });
  await phone.page.screenshot({ path: OUT + "/map-390x844.png" });
  check("the phone's view shows the map and the table", await phone.page.evaluate(() => document.getElementById("map").getBoundingClientRect().height > 200));
  await phone.context.close();
  // Silent: no report for the stated time (the page's ?silent=2 for the test).
  const quiet = await open(st.url + "/?silent=2");
  // All but those that heard V: its reports wait for a GPS track it will never have, so
  // they stay "resolving" (the state that says the estimate cannot use them yet).
  const quietN = 12 - heardBy.length;
  await quiet.page.waitForFunction((n) => document.querySelectorAll("#rows td.silent").length >= n, quietN, { timeout: 15000 });
  check("sensors with no report for the stated time are silent", (await quiet.page.$$("#rows td.silent")).length >= quietN);
  await quiet.context.close();
  // The station stops: the map greys its data and says since when.
  await st.stop();
  await page.waitForFunction(() => document.body.classList.contains("stale"), null, { timeout: 20000 });
  const conn = await page.textContent("#conn");
  check("with the station unreachable the map is greyed and says since when", /unreachable since \d\d:\d\d:\d\d/.test(conn) && (await page.textContent("#stale")).includes("as of"), conn);
  await page.screenshot({ path: OUT + "/map-unreachable.png" });
  await context.close();

  // ---- (4) refined by traffic: --refine-every ------------------------------------------
  // Six sensors located by one GPS pass (bearings with a seeded 1 degree noise), then four
  // vehicles nobody logged crossing the field: the station refines the sensors from them
  // in the background, and the map draws each sensor's move.
  const rs = await station("refine", ["--refine-every", "1"]);
  stations.push(rs);
  const RS = [["A", 500, 300, 2], ["B", -300, -600, -1], ["C", 1000, 800, 0.5], ["D", -900, 500, 3], ["E", 200, -900, -2], ["F", 1200, -300, 1]];
  let seed = 20261225;
  const uni = () => { seed = (seed + 0x6D2B79F5) | 0; let z = Math.imul(seed ^ (seed >>> 15), 1 | seed); z = (z + Math.imul(z ^ (z >>> 7), 61 | z)) ^ z; return (((z ^ (z >>> 14)) >>> 0) + 0.5) / 4294967296; };
  const gauss = () => Math.sqrt(-2 * Math.log(uni())) * Math.cos(2 * Math.PI * uni());
  const heard = (target, at, times) => {
    const out = [];
    for (const t0 of times) RS.forEach(([id, sx, sy, b], i) => {
      const t = t0 + 0.01 * i;
      let tau = t;
      for (let k = 0; k < 40; k++) { const p = at(tau); tau = t - Math.hypot(p[0] - sx, p[1] - sy) / 340.3; }
      const p = at(tau);
      out.push({ sensor: id, target, time: t, bearing: bearing(sx, sy, p[0], p[1]) + b + gauss() });
    });
    return out;
  };
  const rpts = [];
  for (let t = -40; t <= 40; t++) rpts.push({ time: t, x: 50 * t, y: 0, z: 0 });
  await post(rs, "/v1/tracks", { target: "T1", points: rpts });
  const span = (a, b, dt) => { const v = []; for (let t = a; t <= b + 1e-9; t += dt) v.push(t); return v; };
  await post(rs, "/v1/reports", { reports: heard("T1", (t) => [50 * t, 0], span(-38, 38, 1)) });
  const r1 = await open(rs.url + "/");
  await r1.page.waitForFunction(() => document.querySelectorAll("#rows tr").length === 6 && [...senloc.byId.values()].every((s) => s.x != null), null, { timeout: 60000 });
  const vehicles = [["V1", (t) => [-1300 + 12 * (t - 100), 400]], ["V2", (t) => [300, -1300 + 12 * (t - 100)]],
    ["V3", (t) => { const q = 12 * (t - 100) / Math.SQRT2; return [-1000 + q, -1000 + q]; }], ["V4", (t) => [1300 - 12 * (t - 100), -500]]];
  let traffic = [];
  for (const [v, at] of vehicles) traffic = traffic.concat(heard(v, at, span(100, 300, 2)));
  await post(rs, "/v1/reports", { reports: traffic });
  await r1.page.waitForFunction(() => senloc.refinement && senloc.refinement.sensors.length === 6 && senloc.refinedDrawn && senloc.refinedDrawn.moves === 6, null, { timeout: 60000 })
    .catch(async (e) => { console.log(JSON.stringify(await (await fetch(rs.url + "/v1/refinement")).json()).slice(0, 2000)); throw e; });
  const rd = await r1.page.evaluate(() => senloc.refinedDrawn);
  check("each refined sensor's move is drawn with its ellipse and a label", rd.moves === 6 && rd.ellipses === 6 && rd.labels === 6, rd);
  const rlabels = await r1.page.$$eval(".refinedlabel", (e) => e.map((x) => x.textContent));
  check("a refined sensor is labelled with how far the traffic moved it", rlabels.length === 6 && rlabels.every((t) => /^[A-F] ↦ \d+\.\d m$/.test(t)), rlabels);
  // The refinement against the truth, as the page holds it: nearer than the pass alone.
  const err = await r1.page.evaluate((truth) => {
    let a = 0, b = 0;
    for (const s of senloc.refinement.sensors) {
      const [, tx, ty] = truth.find((t) => t[0] === s.id), e = senloc.byId.get(s.id);
      a += (e.x - tx) ** 2 + (e.y - ty) ** 2; b += (s.x - tx) ** 2 + (s.y - ty) ** 2;
    }
    return [Math.sqrt(a / 6), Math.sqrt(b / 6)];
  }, RS);
  console.log("refined by traffic: the sensors' RMSE " + err[0].toFixed(2) + " m by the pass alone, " + err[1].toFixed(2) + " m refined");
  check("the refined sensors are nearer the truth than the pass alone put them", err[1] < 0.8 * err[0], err);
  const side = await r1.page.textContent("#refined");
  check("the side lists every refined sensor with its move and its sd before and after", (side.match(/moved \d+\.\d m · sd \d+\.\d → \d+\.\d m/g) || []).length === 6, side);
  check("the side says which refinement it is and what it used", /refinement \d+ at \d\d:\d\d:\d\d .*6 of 6 sensors, 4 vehicles, 2424 reports/.test(await r1.page.textContent("#refined-head")), await r1.page.textContent("#refined-head"));
  const rctl = await r1.page.textContent(".leaflet-control-layers");
  check("the refinement has a layer toggle", rctl.includes("refined by traffic"), rctl);
  await r1.page.click(".leaflet-control-layers label:has-text('refined by traffic') input");
  check("the toggle hides the refinement", !(await r1.page.evaluate(() => senloc.refinedShown())) && !(await r1.page.$(".refinedlabel")));
  await r1.page.click(".leaflet-control-layers label:has-text('refined by traffic') input");
  check("and shows it again", await r1.page.evaluate(() => senloc.refinedShown()) && (await r1.page.$$(".refinedlabel")).length === 6);
  await r1.page.click("#row-C");
  await r1.page.waitForSelector("#refined-detail", { timeout: 15000 });
  const rdet = await r1.page.textContent("#refined-detail");
  check("a sensor's detail gives its refinement", /^by traffic at \d\d:\d\d:\d\d: x [-\d.]+ m, y [-\d.]+ m; moved \d+\.\d m/.test(rdet), rdet);
  // The history: every refinement kept, the latest with its sensors.
  const kept = await (await fetch(rs.url + "/v1/refinements")).json();
  check("the refinements are kept, newest first", kept.refine_every_s === 1 && kept.refinements.length >= 1 && kept.refinements[0].n_refined === 6, kept);
  await r1.page.addScriptTag({ content: AXE });
  const raxe = await r1.page.evaluate(async () => (await axe.run(document, { runOnly: { type: "tag", values: ["wcag2a", "wcag2aa"] } })).violations.map((v) => ({ id: v.id, n: v.nodes.length, at: v.nodes.slice(0, 3).map((n) => n.target.join(" ")) })));
  check("axe-core finds no WCAG 2 A/AA violation with the refinement shown", raxe.length === 0, raxe);
  await r1.page.screenshot({ path: OUT + "/map-refined.png" });
  await r1.context.close();
  await rs.stop();

  // ---- (2) a token station on the earth, its base layer from MBTiles -------------------
  const TOKEN = "e2e-token-123";
  const geo = await station("geo", ["--token", TOKEN, "--mbtiles", MBTILES]);
  stations.push(geo);
  const R = 6371008.8, lat0 = 47.0, lon0 = 8.0;
  const ll = (x, y) => [lat0 + y / R * 180 / Math.PI, lon0 + x / (R * Math.cos(lat0 * Math.PI / 180)) * 180 / Math.PI];
  const gpts = [];
  for (let t = -40; t <= 40; t++) { const [la, lo] = ll(50 * t, 0); gpts.push({ time: t, lat: la, lon: lo, alt: 200 }); }
  await post(geo, "/v1/tracks", { target: "G1", points: gpts }, TOKEN);
  const greps = [];
  for (let k = 0; k < 39; k++) { const t = -38 + 2 * k; greps.push({ sensor: "P1", target: "G1", time: t, bearing: bearing(400, 350, 50 * t, 0) }); }
  await post(geo, "/v1/reports", { reports: greps }, TOKEN);
  const g = await open(geo.url + "/");
  await g.page.waitForSelector("#login:not([hidden])", { timeout: 15000 });
  const body = await g.page.textContent("body");
  check("a token station asks for its token in a form, not with 401 JSON", !body.includes("\"code\"") && (await g.page.$$("#login input[type=password]")).length === 1);
  await g.page.fill("#token", TOKEN);
  await g.page.click("#login button[type=submit]");
  await g.page.waitForFunction(() => document.querySelectorAll("#rows tr").length === 1 && senloc.byId.get("P1")?.lat != null, null, { timeout: 60000 });
  check("the token is kept for the tab (sessionStorage)", (await g.page.evaluate(() => sessionStorage.getItem("senloc-token"))) === TOKEN);
  await g.page.reload();
  await g.page.waitForFunction(() => document.querySelectorAll("#rows tr").length === 1, null, { timeout: 15000 });
  check("a reload needs no new token", await g.page.$eval("#login", (e) => e.hidden));
  const gbox = await g.page.$eval("#map", (e) => { const r = e.getBoundingClientRect(); return [r.x, r.y, r.width, r.height]; });
  await g.page.mouse.move(gbox[0] + gbox[2] / 2, gbox[1] + gbox[3] / 2);
  const gcur = await g.page.textContent("#cursor");
  check("the cursor's position in latitude and longitude", /^lat 4[67]\.\d{6}°, lon [78]\.\d{6}°/.test(gcur), gcur);
  await g.page.waitForFunction(() => !document.getElementById("geojson").hidden, null, { timeout: 15000 });
  const gj = await fetch(geo.url + (await g.page.getAttribute("#geojson", "href")));
  check("the GeoJSON link is offered and served on the earth", gj.status === 200, gj.status);
  // The base layer: the page's tiles are the station's, from the MBTiles file.
  await g.page.waitForFunction(() => [...document.querySelectorAll("img.leaflet-tile-loaded")].some((i) => i.src.includes("/v1/tiles/12/") && i.naturalWidth === 256), null, { timeout: 15000 });
  const tiles = await g.page.$$eval("img.leaflet-tile-loaded", (is) => is.filter((i) => i.src.includes("/v1/tiles/12/")).length);
  check("the MBTiles base layer is drawn", tiles >= 1, tiles);
  const t404 = await fetch(geo.url + "/v1/tiles/12/0/0?token=" + TOKEN);
  check("a tile the file lacks is a JSON 404", t404.status === 404 && (await t404.json()).code === "not_found");
  await g.page.screenshot({ path: OUT + "/map-geodetic.png" });
  await g.context.close();
  await geo.stop();

  // ---- (3) 1,000 sensors, 100,000 reports ----------------------------------------------
  const big = await station("big");
  stations.push(big);
  // A target circling the 7 km field at 50 m/s for 1,000 s; sensors on a 32 x 32 grid.
  const bpts = [], rad = 4000;
  for (let t = 0; t <= 1000; t++) { const a = 50 * t / rad; bpts.push({ time: t, x: rad * Math.cos(a), y: rad * Math.sin(a), z: 300 }); }
  await post(big, "/v1/tracks", { target: "C", points: bpts });
  const sensors = [];
  for (let i = 0; i < 1000; i++) sensors.push(["P" + i, -3400 + 220 * (i % 32), -3400 + 220 * Math.floor(i / 32)]);
  const pos = (t) => { const a = 50 * t / rad; return [rad * Math.cos(a), rad * Math.sin(a)]; };
  let batch = [];
  const t0 = Date.now();
  for (const [id, sx, sy] of sensors) {
    for (let k = 0; k < 100; k++) {
      const t = 5 + 9.9 * k + (sx + sy) % 3, [tx, ty] = pos(t);
      batch.push({ sensor: id, target: "C", time: +t.toFixed(3), bearing: bearing(sx, sy, tx, ty) + 0.5 * Math.sin(k * 1.7 + sx) });
    }
    if (batch.length >= 25000) { await post(big, "/v1/reports", { reports: batch }); batch = []; }
  }
  if (batch.length) await post(big, "/v1/reports", { reports: batch });
  const posted = Date.now() - t0;
  await until("1,000 estimates", async () => (await (await fetch(big.url + "/healthz")).json()).sensors === 1000, 180000);
  const solved = Date.now() - t0;
  const b = await open(big.url + "/");
  await b.page.waitForFunction(() => senloc.timings.first && senloc.timings.first.sensors === 1000, null, { timeout: 30000 });
  const firstT = await b.page.evaluate(() => senloc.timings.first);
  check("1,000 sensors drawn, their labels giving way", await b.page.evaluate(() => { const n = document.querySelectorAll(".label").length; return n > 10 && n < 1000; }));
  check("1,000 rows in the table", (await b.page.$$("#rows tr")).length === 1000);
  // An update: ten new reports of one sensor, its new estimate heard and drawn.
  const v0 = await b.page.evaluate(() => senloc.version);
  await post(big, "/v1/reports", { reports: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9].map((k) => { const t = 2 + 0.1 * k, [tx, ty] = pos(t); return { sensor: "P0", target: "C", time: t, bearing: bearing(-3400, -3400, tx, ty) }; }) });
  await b.page.waitForFunction((v) => senloc.version > v && senloc.lastEvent, v0, { timeout: 30000 });
  const upd = await b.page.evaluate(() => senloc.timings.updates[senloc.timings.updates.length - 1]);
  const zoomMs = await b.page.evaluate(() => { const t = performance.now(); map.setZoom(map.getZoom() + 1, { animate: false }); return performance.now() - t; });
  await b.page.screenshot({ path: OUT + "/map-1000.png" });
  console.log("1,000 sensors / 100,000 reports: posted in " + posted + " ms, all estimated " + solved + " ms after the first post");
  console.log("  first render: " + firstT.since_load_ms.toFixed(0) + " ms after the page's script started (fetch " + firstT.fetch_ms.toFixed(0) + " ms, draw " + firstT.render_ms.toFixed(0) + " ms)");
  console.log("  an update applied: fetch " + upd.fetch_ms.toFixed(0) + " ms, draw " + upd.render_ms.toFixed(0) + " ms (map " + upd.map_ms.toFixed(0) + ", table " + upd.table_ms.toFixed(0) + "); a zoom step redrawn in " + zoomMs.toFixed(0) + " ms");
  console.log("  (first draw: map " + firstT.map_ms.toFixed(0) + " ms, table " + firstT.table_ms.toFixed(0) + " ms)");
  await b.context.close();
  await big.stop();
} catch (e) {
  failed++;
  console.log("FAIL " + (e.stack || e));
  for (const s of stations) console.log("station log:\n" + s.log().slice(-3000));
} finally {
  await browser.close();
  for (const s of stations) await s.stop();
}
console.log("screenshots: " + OUT);
console.log("e2e: " + passed + " passed, " + failed + " failed");
process.exit(failed ? 1 : 0);
