// Opens pFoxglove's map page in headless Chromium (Debian's, driven by playwright-core), waits
// until it has drawn the vehicle and the obstacles, counts what it drew through the DOM,
// clicks STOP, and saves a screenshot.
//
//   node map_page.mjs http://127.0.0.1:PORT/ SCREENSHOT.png [CHROMIUM]
//
// Prints one JSON object: the counts, the panel's text, and whether the page drew in time.
import { createRequire } from "node:module";
const require = createRequire(import.meta.url);
const { chromium } = require("playwright-core");

const [url, shot, exe = process.env.MOOS_LITE_CHROMIUM || "/usr/bin/chromium"] = process.argv.slice(2);
const browser = await chromium.launch({
  executablePath: exe,
  args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"],
});
const out = { drawn: false, errors: [] };
try {
  const page = await browser.newPage({ viewport: { width: 1200, height: 760 } });
  page.on("pageerror", (e) => out.errors.push(String(e)));
  await page.goto(url);
  try {
    await page.waitForFunction(
      () => Number(document.body.dataset.obstacles) > 0 && document.body.dataset.vehicle === "yes"
        && document.querySelector("#trail") !== null,
      null, { timeout: 20000 });
    out.drawn = true;
  } catch (e) {
    out.errors.push(`not drawn in 20 s: ${e.message.split("\n")[0]}`);
  }
  // a moment more, so the trail and the contacts are on the picture
  await page.waitForTimeout(1500);
  Object.assign(out, await page.evaluate(() => ({
    obstacles: document.querySelectorAll("#scene .obstacle").length,
    contacts: document.querySelectorAll("#scene .contact").length,
    waypoints: document.querySelectorAll("#scene .waypoint").length,
    vehicle: document.querySelectorAll("#vehicle").length,
    trail_points: (document.querySelector("#trail")?.getAttribute("points") || "").split(" ").filter(Boolean).length,
    command: document.querySelectorAll("#command").length,
    frames: Number(document.body.dataset.frames || 0),
    panel: Object.fromEntries(["conn", "speed", "heading", "desired", "depth", "altitude", "dcf", "navage", "deployed"]
      .map((id) => [id, document.getElementById(id).textContent])),
    // DCF_STATUS one key=value a line
    dcf_lines: document.querySelectorAll("#dcf div").length,
    // whatever in the panel reaches past its right edge (a value cut off)
    overflowing: (() => {
      const panel = document.getElementById("panel"), edge = panel.getBoundingClientRect().right;
      return [...panel.querySelectorAll("*")]
        .filter((e) => e.getBoundingClientRect().right > edge + 0.5)
        .map((e) => e.id || e.tagName.toLowerCase());
    })(),
    panel_scrolls_sideways: document.getElementById("panel").scrollWidth
      > document.getElementById("panel").clientWidth,
  })));
  await page.screenshot({ path: shot });
  await page.click("#stop");
  await page.waitForTimeout(1000);
  out.notes = await page.evaluate(() => [...document.querySelectorAll("#notes li")].map((l) => l.textContent));
} finally {
  await browser.close();
}
console.log(JSON.stringify(out));
