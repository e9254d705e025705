// The browser build of the workbench, end to end in headless Chromium:
// serve app/web/dist (what `trunk build --release` wrote), open the page,
// author a two-action Double Triangle by clicking on the view and save it
// (the archive arrives as a download, and must be an MCAP file), reset,
// load the shipped Double Triangle demonstration and the shipped model,
// click Step, and check that the pick heatmap is drawn (hot pixels where
// the Policy panel shows it); then drop the files of an evaluation run
// (EVAL_RUN) on the window and play its first episode. Writes the
// screenshots to SCREENSHOT (default app/web/dist/step.png) and
// evaluation.png beside it.
//
//   trunk build --release app/web/index.html && EVAL_RUN=DIR node app/web/tests/browser.mjs
//
// The window is drawn on a canvas, so the buttons are clicked at their
// places in a 1300 x 900 window; the places are the egui_kittest harness's
// for the same window size, less the 8 px margin that harness draws around
// the window (tests/layout.json, checked by app/gui/tests/web_layout.rs), and
// the page's title follows the window's last message, which is how the test
// knows that a job is done.

import { createServer } from "node:http";
import { readdir, readFile } from "node:fs/promises";
import { dirname, extname, join, normalize, resolve } from "node:path";
import { chromium } from "playwright-core";

const here = new URL(".", import.meta.url).pathname;
const dist = resolve(process.env.DIST ?? join(here, "../dist"));
const screenshot = process.env.SCREENSHOT ?? join(dist, "step.png");
const chromiumPath = process.env.CHROMIUM ?? "/usr/bin/chromium";
// Where the window draws what is clicked, in a 1300 x 900 window (logical
// px): layout.json, which app/gui/tests/web_layout.rs checks against the
// window (and rewrites with UPDATE_LAYOUT=1).
const layout = JSON.parse(await readFile(join(here, "layout.json"), "utf8"));
const BUTTONS = layout.buttons;
// The view: 224 x 224 camera pixels drawn at layout.view's size.
const view = (u, v) => [
  layout.view.x + ((u + 0.5) * layout.view.width) / 224,
  layout.view.y + ((v + 0.5) * layout.view.height) / 224,
];
// The pick heatmap's image in the Policy panel after a step (x, y, w, h).
const PICK_HEATMAP = layout.pick_heatmap;

const types = {
  ".html": "text/html",
  ".js": "text/javascript",
  ".wasm": "application/wasm",
  ".json": "application/json",
  ".css": "text/css",
};

function serve() {
  const server = createServer(async (req, res) => {
    const path = normalize(decodeURIComponent(new URL(req.url, "http://x").pathname));
    const file = join(dist, path.endsWith("/") ? join(path, "index.html") : path);
    if (!file.startsWith(dist)) {
      res.writeHead(403).end();
      return;
    }
    try {
      const body = await readFile(file);
      res.writeHead(200, { "content-type": types[extname(file)] ?? "application/octet-stream" }).end(body);
    } catch {
      res.writeHead(404).end();
    }
  });
  return new Promise((ok) => server.listen(0, "127.0.0.1", () => ok(server)));
}

function fail(message) {
  console.error(`browser test FAILED: ${message}`);
  process.exitCode = 1;
}

const server = await serve();
const url = `http://127.0.0.1:${server.address().port}/`;
const browser = await chromium.launch({
  executablePath: chromiumPath,
  args: [
    "--no-sandbox",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    // WebGL on the CPU (no GPU here).
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
  ],
});
const logs = [];
try {
  const page = await browser.newPage({ viewport: { width: layout.window[0], height: layout.window[1] }, deviceScaleFactor: 1 });
  page.on("console", (m) => logs.push(`${m.type()}: ${m.text()}`));
  page.on("pageerror", (e) => logs.push(`page error: ${e.message}`));
  const title = async (want, timeout) => {
    try {
      await page.waitForFunction((w) => document.title.includes(w) || document.title.includes("error:"), want, {
        timeout,
      });
    } catch {
      throw new Error(`the title never said "${want}" (it says "${await page.title()}")`);
    }
    const t = await page.title();
    if (t.includes("error:")) throw new Error(`the window reported ${t}`);
    console.log(`  ${t}`);
  };
  const click = async (label, want, timeout = 120000) => {
    const [x, y] = typeof label === "string" ? BUTTONS[label] : label;
    const started = Date.now();
    await page.mouse.click(x, y);
    await title(want, timeout);
    console.log(`  ${label}: ${Date.now() - started} ms from the click to the message`);
  };
  console.log(`browser test: ${url}`);
  const loading = Date.now();
  await page.goto(url);
  await title("click a pick point", 120000);
  console.log(`  page load to the first message: ${Date.now() - loading} ms`);
  // Author: two pick-and-places by clicking, a corner onto the opposite
  // one and back across, then save; the browser gets the archive.
  await click(view(60, 60), "pick at (60, 60); now click the place point");
  await click(view(163, 163), "action 1 done");
  await click(view(163, 60), "pick at (163, 60); now click the place point");
  await click(view(60, 163), "action 2 done");
  const [download] = await Promise.all([
    page.waitForEvent("download", { timeout: 120000 }),
    click("Save demonstration", "downloaded as my-demonstration.mcap"),
  ]);
  const saved = join(dist, "my-demonstration.mcap");
  await download.saveAs(saved);
  const bytes = await readFile(saved);
  const magic = Buffer.from([0x89, 0x4d, 0x43, 0x41, 0x50, 0x30, 0x0d, 0x0a]);
  if (download.suggestedFilename() !== "my-demonstration.mcap" || !bytes.subarray(0, 8).equals(magic)) {
    throw new Error(`the download ${download.suggestedFilename()} (${bytes.length} bytes) is not an MCAP file`);
  }
  console.log(`  saved demonstration downloaded: ${bytes.length} bytes of MCAP`);
  await click("Reset", "laid flat");
  await click("demos/double-triangle", "loaded the double-triangle demonstration");
  await click("Load checkpoint", "loaded demos/model");
  await click("Step", "policy step 1", 300000);
  // Two frames to draw the step's news.
  await page.waitForTimeout(1000);
  await page.screenshot({ path: screenshot });
  console.log(`  screenshot: ${screenshot}`);
  // Hot pixels (the heatmap's red and yellow over the grey depth) in the
  // pick heatmap's image: read back from the screenshot in the page.
  const png = (await page.screenshot({ clip: PICK_HEATMAP })).toString("base64");
  const hot = await page.evaluate(async (data) => {
    const img = new Image();
    img.src = `data:image/png;base64,${data}`;
    await img.decode();
    const c = document.createElement("canvas");
    c.width = img.width;
    c.height = img.height;
    const g = c.getContext("2d");
    g.drawImage(img, 0, 0);
    const px = g.getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 0; i < px.length; i += 4) if (px[i] > 180 && px[i] > px[i + 2] + 80) n += 1;
    return n;
  }, png);
  console.log(`  hot pixels in the pick heatmap: ${hot}`);
  if (hot < 20) throw new Error(`the pick heatmap shows ${hot} hot pixels (at least 20 expected): see ${screenshot}`);
  // An evaluation opened from disk: the files of EVAL_RUN (a run made as
  // `eval --archive DIR --attention --out DIR/report.json` makes one)
  // dropped on the window, as a user drops them from a file manager; then
  // its first episode chosen in the table, which the player reads.
  const evalRun = process.env.EVAL_RUN;
  if (!evalRun) throw new Error("EVAL_RUN is not set: name the folder of an evaluation run to drop");
  const names = (await readdir(evalRun)).sort();
  const files = await Promise.all(names.map(async (n) => [n, (await readFile(join(evalRun, n))).toString("base64")]));
  const transfer = await page.evaluateHandle((files) => {
    const dt = new DataTransfer();
    for (const [name, b64] of files) {
      const bin = atob(b64);
      const bytes = new Uint8Array(bin.length);
      for (let i = 0; i < bin.length; i += 1) bytes[i] = bin.charCodeAt(i);
      dt.items.add(new File([bytes], name));
    }
    return dt;
  }, files);
  const dropped = Date.now();
  await page.dispatchEvent("#workbench", "drop", { dataTransfer: transfer });
  await title("opened the evaluation dropped files", 120000);
  console.log(`  dropped ${names.join(", ")}: ${Date.now() - dropped} ms from the drop to the table`);
  await click(layout.evaluation_first_row, "playing configuration 0");
  await page.waitForTimeout(1000);
  const evaluationShot = join(dirname(screenshot), "evaluation.png");
  await page.screenshot({ path: evaluationShot });
  console.log(`  screenshot: ${evaluationShot}`);
  console.log("browser test passed");
} catch (e) {
  fail(e.message);
} finally {
  if (process.exitCode) {
    // What the page said, printed only on failure.
    console.error("page console:");
    for (const l of logs) console.error(`  ${l}`);
  }
  await browser.close();
  server.close();
}
