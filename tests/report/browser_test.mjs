// The report in a real browser: headless Chromium (Debian's `chromium`, driven by npm playwright-core
// from viewer/node_modules) opens report.html from file:// and checks what a person would see.
//   node browser_test.mjs --fixture report_make_fixture --cli cleanpath --viewer viewer/ --work DIR [--points N]
// 1. report_make_fixture writes plan.json + surface.ply (an ogive, segmented, one target per slice);
//    `cleanpath report DIR/plan.json -o DIR/report.html` builds the page (and preview.png).
// 2. The page loads with no console error, no page error, no failed request and no request other
//    than file:/data:/blob: (it must work offline).
// 3. The 3D canvas is not blank: the screenshot's pixel standard deviation and colour count.
// 4. Colouring by coverage changes the picture and the legend; hiding layer 0 hides its targets and
//    changes the picture; clicking a target shows that target's index in the info panel; orbit,
//    pan and zoom move the picture.
// 5. The unfolded map canvas is drawn; the "</script>" string in the job block is shown as text,
//    not run.
// 6. A calibrated plan (robot poses, tool points, joints on some targets, table angles on some):
//    every target's info panel shows plan.json's numbers within the shown decimals, and the
//    viewer's decoded targets are plan.json's at float32 with the same keys (missing stays missing).
// 7. The verdict banner is at the top, in view without scrolling: PASS for the fixture; REFUSED (in
//    another colour) for the same plan marked refused, with its violations by program target name
//    (12, then "N more in plan.json"), the part turns and the notes.
// Exit 0 all passed, 1 a check failed, 77 skipped (no chromium on this machine).
import { execFileSync } from 'node:child_process';
import { existsSync, mkdirSync, readFileSync, rmSync, statSync, writeFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import { delimiter, join, resolve } from 'node:path';
import { pathToFileURL } from 'node:url';

const arg = (name) => {
  const i = process.argv.indexOf(`--${name}`);
  if (i < 0 || !process.argv[i + 1]) { console.error(`browser_test: --${name} is required`); process.exit(2); }
  return resolve(process.argv[i + 1]);
};
const fixture = arg('fixture'), cli = arg('cli'), viewer = arg('viewer'), work = arg('work');
const pointsAt = process.argv.indexOf('--points');  // optional: surface points of the fixture (default 30000)
const points = pointsAt > 0 ? process.argv[pointsAt + 1] : '30000';

function findChromium() {
  if (process.env.CHROMIUM && existsSync(process.env.CHROMIUM)) return process.env.CHROMIUM;
  for (const dir of (process.env.PATH ?? '').split(delimiter))
    for (const name of ['chromium', 'chromium-browser']) {
      const p = join(dir, name);
      if (existsSync(p)) return p;
    }
  return null;
}
const chromiumPath = findChromium();
if (!chromiumPath) {
  console.log('SKIPPED: no chromium on this machine (scripts/install-deps installs Debian\'s chromium)');
  process.exit(77);
}
const { chromium } = createRequire(join(viewer, 'package.json'))('playwright-core');

let passed = 0, failed = 0;
function check(ok, what, detail = '') {
  if (ok) { passed++; console.log(`ok - ${what}`); } else { failed++; console.log(`FAIL - ${what}${detail ? `: ${detail}` : ''}`); }
  return ok;
}

rmSync(work, { recursive: true, force: true });
mkdirSync(work, { recursive: true });
console.log(execFileSync(fixture, [work, points], { encoding: 'utf8' }).trim());
console.log(execFileSync(cli, ['report', join(work, 'plan.json'), '-o', join(work, 'report.html')], { encoding: 'utf8' }).trim());
const html = join(work, 'report.html');
check(existsSync(join(work, 'preview.png')) && statSync(join(work, 'preview.png')).size > 1000, 'preview.png written');
console.log(`report.html: ${(statSync(html).size / 1024).toFixed(0)} KiB`);

const browser = await chromium.launch({
  executablePath: chromiumPath,
  headless: true,
  // Software WebGL (no GPU here or on CI); --no-sandbox because tests may run as root.
  args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'],
});
const problems = [];
try {
  const page = await browser.newPage({ viewport: { width: 1500, height: 1000 } });
  // In every document the page loads: a screenshot (PNG, base64) decoded to RGBA pixels.
  await page.addInitScript(() => {
    window.pngPixels = async (b64) => {
      const img = new Image();
      img.src = `data:image/png;base64,${b64}`;
      await img.decode();
      const c = document.createElement('canvas');
      c.width = img.width; c.height = img.height;
      const g = c.getContext('2d');
      g.drawImage(img, 0, 0);
      return g.getImageData(0, 0, c.width, c.height).data;
    };
  });
  page.on('console', (m) => { if (m.type() === 'error') problems.push(`console error: ${m.text()}`); });
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('requestfailed', (r) => problems.push(`failed request: ${r.url()} (${r.failure()?.errorText})`));
  page.on('request', (r) => {
    if (!/^(file|data|blob):/.test(r.url())) problems.push(`network request from an offline report: ${r.url()}`);
  });
  const tLoad = Date.now();
  await page.goto(pathToFileURL(html).href);
  await page.waitForSelector('body[data-ready="1"]', { timeout: 120000 });
  console.log(`   page ready in ${((Date.now() - tLoad) / 1000).toFixed(1)} s`);

  // Standard deviation (over R, G, B) and number of distinct colours of a PNG screenshot, decoded in
  // the page itself (a 2D canvas, window.pngPixels from the init script above), so no PNG decoder
  // is needed here.
  const stats = async (png) => page.evaluate(async (b64) => {
    const d = await window.pngPixels(b64);
    let s = 0, s2 = 0, m = 0;
    const colours = new Set();
    for (let i = 0; i < d.length; i += 4) {
      for (let k = 0; k < 3; ++k) { s += d[i + k]; s2 += d[i + k] * d[i + k]; m++; }
      colours.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
    }
    const mean = s / m;
    return { std: Math.sqrt(s2 / m - mean * mean), colours: colours.size };
  }, png.toString('base64'));
  // Fraction of pixels that differ between two screenshots of the same size.
  const diff = async (a, b) => page.evaluate(async ([x, y]) => {
    const p = await window.pngPixels(x), q = await window.pngPixels(y);
    let n = 0;
    for (let i = 0; i < p.length; i += 4) if (p[i] !== q[i] || p[i + 1] !== q[i + 1] || p[i + 2] !== q[i + 2]) n++;
    return n / (p.length / 4);
  }, [a.toString('base64'), b.toString('base64')]);
  const shot = () => page.locator('#view3d').screenshot();

  // The verdict banner opens the page, visible without scrolling: PASS for this plan.
  const banner = async () => {
    const b = page.locator('#verdict');
    const box = await b.boundingBox();
    const vp = page.viewportSize();
    return {
      verdict: await b.getAttribute('data-verdict'),
      word: await page.locator('#verdict .verdict-word').innerText(),
      text: await b.innerText(),
      seen: box !== null && box.y >= 0 && box.y + 40 <= vp.height && (await page.evaluate(() => window.scrollY)) === 0,
      colour: await page.locator('#verdict .verdict-word').evaluate((e) => getComputedStyle(e).backgroundColor),
    };
  };
  const pass = await banner();
  check(pass.verdict === 'pass' && pass.word === 'PASS' && /Programs written: rapid\/, krl\//.test(pass.text),
    'the banner says PASS and names the programs written', `${pass.word}: ${pass.text}`);
  check(pass.seen, 'the banner is in view without scrolling');
  check(pass.text.includes('fixture: one target per slice'), 'the banner lists the plan\'s notes', pass.text);

  const s0 = await shot();
  const st = await stats(s0);
  check(st.std > 8 && st.colours > 100, '3D view is not blank', `std ${st.std.toFixed(1)}, ${st.colours} colours`);
  console.log(`   3D view: pixel std ${st.std.toFixed(1)}, ${st.colours} distinct colours`);

  const map = await stats(await page.locator('#unfolded').screenshot());
  check(map.std > 8 && map.colours > 100, 'unfolded map is drawn', `std ${map.std.toFixed(1)}, ${map.colours} colours`);

  check(await page.evaluate(() => window.__injected === undefined), 'the job block\'s </script> string is not run');
  check((await page.locator('#job').innerText()).includes('</script>'), 'the job block shows </script> as text');
  const metrics = await page.locator('#metrics').innerText();
  check(/2\.94 m²\/h/.test(metrics) && /cycle time/.test(metrics), 'metrics table compares with the paper\'s 2.94 m²/h');

  // Colouring.
  await page.selectOption('#coloring', 'coverage');
  const s1 = await shot();
  const d1 = await diff(s0, s1);
  check(d1 > 0.01, 'colouring by coverage changes the 3D view', `${(100 * d1).toFixed(2)} % of pixels changed`);
  check((await page.locator('#legend').innerText()).includes('passes'), 'legend shows the coverage classes');
  await page.selectOption('#coloring', 'standoff');
  check((await page.locator('#legend').innerText()).includes('standoff error'), 'legend shows the standoff scale');
  await page.selectOption('#coloring', 'slice');

  // Layer toggle: layer 0's first target is drawn, then hidden with its layer.
  const t0 = JSON.parse(readFileSync(join(work, 'plan.json'), 'utf8')).targets.findIndex((t) => t.layer === 0 && t.kind === 'clean');
  check(t0 >= 0 && (await page.evaluate((j) => window.cleanpathViewer.screenOf(j), t0)) !== null, 'layer 0 target is drawn');
  const before = await shot();
  await page.locator('#layers input[data-value="0"]').uncheck();
  const after = await shot();
  check((await page.evaluate((j) => window.cleanpathViewer.screenOf(j), t0)) === null, 'hiding layer 0 hides its targets');
  const d2 = await diff(before, after);
  check(d2 > 0.005, 'hiding layer 0 changes the 3D view', `${(100 * d2).toFixed(2)} % of pixels changed`);
  await page.locator('#layers input[data-value="0"]').check();

  // Click a target that no other target crowds on screen, as a person would.
  const box = await page.locator('#view3d').boundingBox();
  const pick = await page.evaluate(([bx, by, bw, bh]) => {
    const v = window.cleanpathViewer;
    const s = [];
    for (let j = 0; j < v.targets; ++j) s.push(v.screenOf(j));
    const inside = (p) => p && p.x > bx + 20 && p.x < bx + bw - 360 && p.y > by + 20 && p.y < by + bh - 20;
    for (let j = Math.floor(v.targets / 3); j < v.targets; ++j) {
      if (!inside(s[j])) continue;
      if (s.every((q, k) => k === j || !q || Math.hypot(q.x - s[j].x, q.y - s[j].y) > 14)) return { j, ...s[j] };
    }
    return null;
  }, [box.x, box.y, box.width, box.height]);
  if (check(pick !== null, 'a target stands clear on screen to click')) {
    await page.mouse.click(pick.x, pick.y);
    const idx = await page.locator('#info').getAttribute('data-index');
    const title = await page.locator('#info h3').innerText();
    check(idx === String(pick.j) && title === `Target ${pick.j}`, `clicking target ${pick.j} shows it in the info panel`,
      `panel shows ${idx} / "${title}"`);
    const speed = await page.locator('#info td[data-key="speed"]').innerText();
    check(/mm\/s$/.test(speed), 'info panel shows the speed', speed);
  }
  // Orbit (left drag), pan (right drag) and zoom (wheel) each move the picture.
  const cx = box.x + box.width / 2 - 150, cy = box.y + box.height / 2;
  const gesture = async (what, act) => {
    const a = await shot();
    await act();
    const b = await shot();
    const d = await diff(a, b);
    check(d > 0.01, `${what} changes the 3D view`, `${(100 * d).toFixed(2)} % of pixels changed`);
  };
  await gesture('orbit (drag)', async () => {
    await page.mouse.move(cx, cy);
    await page.mouse.down();
    await page.mouse.move(cx + 120, cy + 30, { steps: 8 });
    await page.mouse.up();
  });
  await gesture('pan (right drag)', async () => {
    await page.mouse.move(cx, cy);
    await page.mouse.down({ button: 'right' });
    await page.mouse.move(cx + 80, cy - 40, { steps: 8 });
    await page.mouse.up({ button: 'right' });
  });
  await gesture('zoom (wheel)', async () => {
    await page.mouse.move(cx, cy);
    await page.mouse.wheel(0, -400);
    await page.waitForTimeout(300);
  });
  // The coverage overlay of the unfolded map marks the uncovered points.
  const m0 = await page.locator('#unfolded').screenshot();
  await page.locator('#uncovered').check();
  const m1 = await page.locator('#unfolded').screenshot();
  const dm = await diff(m0, m1);
  check(dm > 0, 'marking uncovered points changes the unfolded map', `${(100 * dm).toFixed(3)} % of pixels changed`);
  await page.screenshot({ path: join(work, 'page.png') });

  // A calibrated plan (robot poses, tool points, joints, table angles, all their digits as the
  // planner writes them; some targets unreachable, without joints, and some without a table angle):
  // the info panel of every target shows plan.json's numbers within the shown decimals (the page
  // carries them as float32 columns), and "not computed" where plan.json has no joints.
  const calDir = join(work, 'calibrated');
  mkdirSync(calDir, { recursive: true });
  const calPlan = JSON.parse(readFileSync(join(work, 'plan.json'), 'utf8'));
  let seed = 1;
  const rnd = () => { seed = (seed * 16807) % 2147483647; return seed / 2147483647; };
  calPlan.targets.forEach((t, i) => {
    t.index = i;
    t.tool_point_part = t.position_part.map((x) => x + 250 * (rnd() - 0.5));
    t.speed_mm_s += rnd() / 3;
    if (i % 7 !== 3) t.joints_deg = Array.from({ length: 6 }, () => 360 * rnd() - 180);
    if (i % 5 !== 0) t.table_deg = 90 * rnd();
    t.region = i % 3;
    t.slice = i;  // not shown
  });
  writeFileSync(join(calDir, 'plan.json'), JSON.stringify(calPlan));
  execFileSync(cli, ['-q', 'report', join(calDir, 'plan.json'), '--cloud', join(work, 'surface.ply'), '--no-preview']);
  await page.goto(pathToFileURL(join(calDir, 'report.html')).href);
  await page.waitForSelector('body[data-ready="1"]', { timeout: 60000 });
  // Every number of a panel row against plan.json's: within half a unit of its last shown decimal
  // (plus float32's rounding, 2^-24 of the value).
  const near = (shown, want) => {
    const parts = shown.split(',').map((x) => x.trim());
    if (!Array.isArray(want)) want = [want];
    return parts.length === want.length && parts.every((x, k) => {
      const d = (x.split('.')[1] ?? '').length;
      return /^-?\d+(\.\d+)?$/.test(x) && Math.abs(Number(x) - want[k]) <= 0.5 * 10 ** -d + Math.abs(want[k]) * 2 ** -23 + 1e-12;
    });
  };
  const panel = async (j) => page.evaluate((k) => {
    window.cleanpathViewer.select(k);
    return Object.fromEntries([...document.querySelectorAll('#info td[data-key]')].map((e) => [e.dataset.key, e.textContent]));
  }, j);
  const bad = [];
  for (let j = 0; j < calPlan.targets.length; ++j) {
    const t = calPlan.targets[j], p = await panel(j);
    const want = [
      ['index', p.index === String(j)], ['kind', p.kind === t.kind], ['layer', p.layer === String(t.layer)],
      ['region', p.region === String(t.region)], ['laser', p.laser === (t.laser ? 'on' : 'off')],
      ['speed', /mm\/s$/.test(p.speed) && near(p.speed.replace(' mm/s', ''), t.speed_mm_s)],
      ['position (robot, mm)', near(p['position (robot, mm)'], t.position)],
      ['quaternion (w, x, y, z)', near(p['quaternion (w, x, y, z)'], t.quaternion)],
      ['TCP / focal point (part, mm)', near(p['TCP / focal point (part, mm)'], t.position_part)],
      ['tool point Q (part, mm)', near(p['tool point Q (part, mm)'], t.tool_point_part)],
      ['tool axis (part)', near(p['tool axis (part)'], t.tool_axis_part)],
      ['joints (deg)', t.joints_deg ? near(p['joints (deg)'], t.joints_deg) : p['joints (deg)'] === 'not computed'],
    ];
    for (const [k, ok] of want) if (!ok) bad.push(`target ${j} ${k}: shows "${p[k]}"`);
  }
  check(bad.length === 0, `the info panel of each of the calibrated plan's ${calPlan.targets.length} targets shows plan.json's numbers`,
    bad.slice(0, 5).join('; '));
  // The viewer's plan.targets (decoded from the page's columns) against plan.json: the same keys
  // but the unshown ones (a missing joints_deg or table_deg stays missing), numbers to float32.
  const unshown = ['slice', 'fine', 'measured', 'standoff_mm', 'reachable', 'roll_deg', 'dwell_s', 'touch_up'];
  const pageTargets = await page.evaluate(() => window.cleanpathViewer.plan.targets);
  const f32 = (x) => Math.fround(x);
  const same = (a, b) => (Array.isArray(b) ? Array.isArray(a) && a.length === b.length && a.every((x, k) => same(x, b[k]))
    : typeof b === 'number' ? a === f32(b) : a === b);
  const wrong = [];
  calPlan.targets.forEach((t, j) => {
    const want = Object.keys(t).filter((k) => !unshown.includes(k)).sort(), got = Object.keys(pageTargets[j] ?? {}).sort();
    if (want.join() !== got.join()) wrong.push(`target ${j} keys ${got} (plan.json ${want})`);
    else for (const k of want) if (!same(pageTargets[j][k], t[k])) wrong.push(`target ${j} ${k}: ${pageTargets[j][k]} (plan.json ${t[k]})`);
  });
  check(wrong.length === 0 && pageTargets.length === calPlan.targets.length,
    'the page\'s targets are plan.json\'s, at float32, missing keys missing', wrong.slice(0, 5).join('; '));
  const joints = await panel(3);
  check(joints['joints (deg)'] === 'not computed', 'a target without joints in plan.json shows none (not zeros)', joints['joints (deg)']);

  // A refused plan (the gate failed, exit 3): a red REFUSED banner, the violations by their program
  // target names, at most 12 with "N more in plan.json", the part turns and the notes.
  const refusedDir = join(work, 'refused');
  mkdirSync(refusedDir, { recursive: true });
  const refusedPlan = JSON.parse(readFileSync(join(work, 'plan.json'), 'utf8'));
  refusedPlan.verdict = 'refused';
  refusedPlan.programs = [];
  refusedPlan.safety = {
    ok: false,
    summary: '15 standoff',
    violations: Array.from({ length: 15 }, (_, k) => ({ target: 540 + k, target_name: `p2_${545 + k}`, check: 'standoff',
      detail: `focal point ${(1.5 + k / 10).toFixed(2)} mm from the surface (limit 1 mm)` })),
  };
  refusedPlan.turns = [{ routine: 'region_1', turn_deg: 0, turntable: false, instruction: 'Run region_1 (no turn).' },
    { routine: 'region_2', turn_deg: 120, turntable: false, instruction: 'Turn the part to 120.00 deg (mark at 0 deg), then run region_2.' }];
  refusedPlan.cell = { description: 'the operator turns the part to 2 absolute angles (mark at 0 deg), the robot at home meanwhile; 3 home moves (8 s), 120 s between regions' };
  refusedPlan.notes = ['2 regions of 180.0 deg: the part is turned between them', 'laser pulse energy capped at 20 mJ'];
  writeFileSync(join(refusedDir, 'plan.json'), JSON.stringify(refusedPlan));
  execFileSync(cli, ['-q', 'report', join(refusedDir, 'plan.json'), '--no-preview']);
  await page.goto(pathToFileURL(join(refusedDir, 'report.html')).href);
  await page.waitForSelector('body[data-ready="1"]', { timeout: 60000 });
  const refused = await banner();
  check(refused.verdict === 'refused' && refused.word === 'REFUSED' && /no robot program written/.test(refused.text),
    'a refused plan\'s banner says REFUSED, no program written', `${refused.word}: ${refused.text}`);
  check(refused.seen, 'the REFUSED banner is in view without scrolling');
  check(refused.colour !== pass.colour, 'REFUSED is not shown in PASS\'s colour', `${refused.colour} vs ${pass.colour}`);
  check(/p2_545 standoff: focal point 1\.50 mm from the surface \(limit 1 mm\)/.test(refused.text) &&
    refused.text.includes('p2_556') && !refused.text.includes('p2_557') && /3 more in plan\.json/.test(refused.text),
    'the banner lists 12 violations by target name, value and limit, then "3 more in plan.json"', refused.text);
  check(refused.text.includes('Turn the part to 120.00 deg (mark at 0 deg), then run region_2.') &&
    refused.text.includes('laser pulse energy capped at 20 mJ'), 'the banner lists the part turns and the notes', refused.text);
  check(refused.text.includes('the operator turns the part to 2 absolute angles (mark at 0 deg), the robot at home meanwhile'),
    'the banner says how the cell runs the program (plan.cell)', refused.text);

  // A plan with nothing optional (no layers, metrics, stages, job, robot; no surface.ply) opens too.
  const bare = join(work, 'bare');
  mkdirSync(bare, { recursive: true });
  writeFileSync(join(bare, 'plan.json'), JSON.stringify({ targets: [{ position_part: [0, 0, 0] }, { position_part: [100, 0, 50], kind: 'clean' }] }));
  execFileSync(cli, ['-q', 'report', join(bare, 'plan.json'), '--no-preview']);
  await page.goto(pathToFileURL(join(bare, 'report.html')).href);
  await page.waitForSelector('body[data-ready="1"]', { timeout: 60000 });
  check(await page.evaluate(() => window.cleanpathViewer.targets === 2 && window.cleanpathViewer.points === 0),
    'a plan without optional blocks and without a cloud opens');
  check(await page.locator('#coloring option[value="coverage"]').isDisabled(), 'coverage colouring is offered only with coverage data');
  check((await banner()).word === 'NO VERDICT', 'a plan without a safety result says it has no verdict');
} finally {
  await browser.close();
}
for (const p of problems) check(false, p);
if (!problems.length) check(true, 'no console error, failed or outside request');
console.log(`${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
