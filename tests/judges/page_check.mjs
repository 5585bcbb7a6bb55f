// Outside judge: Debian's chromium, headless, driven by npm's playwright-core, loads the page of
// `stylecast view`, waits until it draws the 3-D scene, and takes two screenshots a second
// apart. The screenshots are decoded by the browser itself (an <img> on a blank page) and
// measured: the share of pixels unlike the background (the commonest colour), the number of distinct colours, the
// share of pixels that changed between the two. Usage:
//   node page_check.mjs http://127.0.0.1:PORT/ OUT-DIR [SUBJECT...]
// Prints one JSON object; exits 0 when the page drew every SUBJECT's skeleton, 1 otherwise
// (30 s bound). The screenshots stay in OUT-DIR (page-1.png, page-2.png).
import fs from "fs";
import path from "path";
import { chromium } from "playwright-core";

const [url, outDir, ...subjects] = process.argv.slice(2);
const out = { url, console: [], errors: [] };
const bail = (message) => {
  out.failure = message;
  console.log(JSON.stringify(out));
  process.exit(1);
};
setTimeout(() => bail("not done in 30 s"), 30000).unref();

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
  // No GPU here: WebGL on SwiftShader, Chromium's software renderer.
  args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"],
});
try {
  const page = await browser.newPage({ viewport: { width: 960, height: 600 } });
  page.on("console", (m) => out.console.push(`${m.type()}: ${m.text()}`));
  page.on("pageerror", (e) => out.errors.push(String(e)));
  await page.goto(url);
  // Every subject's skeleton on the scene, and frames drawn since.
  await page.waitForFunction(
    (names) => {
      const v = window.stylecastView;
      return v && v.scenes >= 30 && v.framesDrawn >= 10 && names.every((n) => v.subjects[n]?.label);
    },
    subjects, { timeout: 20000, polling: 100 });
  const first = await page.screenshot();
  await page.waitForTimeout(1000);
  const second = await page.screenshot();
  fs.writeFileSync(path.join(outDir, "page-1.png"), first);
  fs.writeFileSync(path.join(outDir, "page-2.png"), second);
  out.view = await page.evaluate(() => ({ ...window.stylecastView }));

  // The browser decodes the PNGs; Node only compares numbers.
  const probe = await browser.newPage();
  out.pixels = await probe.evaluate(async ([a, b]) => {
    const load = async (b64) => {
      const img = new Image();
      img.src = `data:image/png;base64,${b64}`;
      await img.decode();
      const c = document.createElement("canvas");
      c.width = img.width;
      c.height = img.height;
      const g = c.getContext("2d");
      g.drawImage(img, 0, 0);
      return g.getImageData(0, 0, c.width, c.height).data;
    };
    const p = await load(a), q = await load(b);
    const counts = new Map();
    for (let i = 0; i < p.length; i += 4) {
      const key = (p[i] << 16) | (p[i + 1] << 8) | p[i + 2];
      counts.set(key, (counts.get(key) ?? 0) + 1);
    }
    const mode = [...counts].reduce((x, y) => (y[1] > x[1] ? y : x))[0];  // the background: the commonest colour
    const background = [mode >> 16, (mode >> 8) & 255, mode & 255];
    let unlike = 0, changed = 0;
    for (let i = 0; i < p.length; i += 4) {
      if (Math.abs(p[i] - background[0]) + Math.abs(p[i + 1] - background[1]) + Math.abs(p[i + 2] - background[2]) > 30) unlike++;
      if (p[i] !== q[i] || p[i + 1] !== q[i + 1] || p[i + 2] !== q[i + 2]) changed++;
    }
    const n = p.length / 4;
    return { unlike_background: unlike / n, changed: changed / n, distinct_colours: counts.size };
  }, [first.toString("base64"), second.toString("base64")]);
} catch (e) {
  await browser.close();
  bail(String(e));
}
await browser.close();
console.log(JSON.stringify(out));
process.exit(0);
