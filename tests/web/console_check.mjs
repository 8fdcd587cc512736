// Browser checks of the web operator console (issue 19 §3), run by web_console.sh: headless
// Chromium through puppeteer-core. Every wait is on observable state (the page's telemetry, its
// replies, sai-rt's state via `saictl status --json`), never a fixed sleep followed by a count.
// usage: node console_check.mjs --url URL --token T --chromium PATH --shots DIR --status JSON_ARGV
//        --modules NODE_MODULES
import { execFileSync } from 'node:child_process';
import { createRequire } from 'node:module';
import path from 'node:path';

const arg = (name) => {
  const i = process.argv.indexOf(`--${name}`);
  if (i < 0 || i + 1 >= process.argv.length) throw new Error(`--${name} missing`);
  return process.argv[i + 1];
};
const url = arg('url');
const token = arg('token');
const shots = arg('shots');
const statusCmd = JSON.parse(arg('status'));
const require = createRequire(path.join(arg('modules'), 'noop.js'));
const puppeteer = require('puppeteer-core');

const t0 = Date.now();
let stepName = '';
const step = (s) => { stepName = s; console.log(`[${((Date.now() - t0) / 1000).toFixed(1)} s] ${s}`); };
const fail = (msg) => { throw new Error(`${stepName}: ${msg}`); };
// Generous: the development VM runs ~8 engineers' builds on 2 cores (load 20+).
const WAIT = { timeout: 60000, polling: 100 };

// sai-rt's state as another (ZMQ, observer-key) client sees it.
function rtArm() {
  const out = execFileSync(statusCmd[0], statusCmd.slice(1), { encoding: 'utf8', timeout: 10000 });
  const s = JSON.parse(out);
  const a = s.state && s.state.arms && s.state.arms[0];
  if (!a) fail(`saictl status has no arm state: ${out.slice(0, 300)}`);
  return a;
}
const maxDiff = (a, b) => Math.max(...a.map((x, k) => Math.abs(x - b[k])));
const shot = async (page, name) => {
  const p = path.join(shots, name);
  await page.screenshot({ path: p });
  console.log(`    screenshot ${p}`);
};
const domJoint = (page, k) => page.$eval(`#q-arm-${k}`, (e) => Number(e.textContent));
// Holds a key on `page` until `until()` (evaluated in the page) is true.
async function holdKey(page, key, until, ...args) {
  await page.bringToFront();
  await page.keyboard.down(key);
  try {
    await page.waitForFunction(until, WAIT, ...args);
  } finally {
    await page.keyboard.up(key);
  }
}

const browser = await puppeteer.launch({
  executablePath: arg('chromium'),
  headless: true,
  args: ['--no-sandbox', '--disable-dev-shm-usage', '--use-angle=swiftshader',
    '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist', '--window-size=1200,900'],
  defaultViewport: { width: 1200, height: 900 },
});
const pageErrors = [];
const consoleLines = [];
const pages = [];
async function openPage(u) {
  const p = await browser.newPage();
  pages.push(p);
  p.on('console', (m) => consoleLines.push(`${u}: ${m.type()}: ${m.text()}`));
  p.on('pageerror', (e) => pageErrors.push(`${u}: ${e.message}`));
  p.on('requestfailed', (r) => pageErrors.push(`${u}: request failed ${r.url()}`));
  await p.goto(u, { waitUntil: 'load' });
  return p;
}
let ok = false;
try {
  step('observer page (no token) loads and shows the twin');
  const obs = await openPage(`${url}#lite=1`);  // lite: software GL on a loaded machine
  await obs.waitForFunction(() => window.saiConsole && window.saiConsole.welcome &&
    window.saiConsole.state && window.saiConsole.scenes > 0, WAIT);
  const role = await obs.evaluate(() => window.saiConsole.role);
  if (role !== 'observer') fail(`role ${role}`);
  if (!Number.isFinite(await domJoint(obs, 0))) fail('no joint value in the DOM');
  const webgl = await obs.evaluate(() => window.saiConsole.noWebGL || '');
  console.log(`    3-D view: ${webgl ? 'NO WebGL: ' + webgl : 'three.js WebGL renderer'}`);
  await shot(obs, '01-observer.png');

  step('observer: Take lease is refused (NOT_PERMITTED)');
  await obs.bringToFront();
  await obs.click('#lease-take');
  await obs.waitForFunction(() => window.saiConsole.errors.some((e) => e.what === 'lease'), WAIT);
  const leaseErr = await obs.evaluate(() => window.saiConsole.errors.find((e) => e.what === 'lease'));
  if (leaseErr.code !== 'NOT_PERMITTED') fail(`lease refused with ${leaseErr.code}`);
  if (!(await obs.$eval('#last-error', (e) => e.textContent)).includes('NOT_PERMITTED')) fail('refusal not shown');

  step('observer: claiming the operator role is refused (NOT_PERMITTED)');
  const claim = await obs.evaluate(() => window.saiConsole.request(
    { hello: { client_name: 'web-observer', role: 'ROLE_OPERATOR' } }, 'hello-operator'));
  if (!claim.error || claim.error.code !== 'NOT_PERMITTED') fail(JSON.stringify(claim));

  step('observer: a keyboard jog is refused and the arm does not move');
  const before = rtArm().position;
  await obs.keyboard.press('1');
  await holdKey(obs, 'ArrowUp', () => window.saiConsole.errors.filter((e) => e.what === 'jog').length >= 20);
  const jogErrs = await obs.evaluate(() => [...new Set(window.saiConsole.errors.filter((e) => e.what === 'jog').map((e) => e.code))]);
  if (jogErrs.join() !== 'NOT_PERMITTED') fail(`jog refusals ${jogErrs}`);
  const after = rtArm().position;
  if (maxDiff(before, after) > 1e-3) fail(`the arm moved ${maxDiff(before, after)} rad`);
  console.log(`    ${jogErrs} on every jog; sai-rt joint change ${maxDiff(before, after).toExponential(1)} rad`);
  await shot(obs, '02-observer-refused.png');

  step('a forged token observes, with the reason shown');
  const forged = token.slice(0, -1) + (token.endsWith('0') ? '1' : '0');
  const fp = await openPage(`${url}#lite=1&token=${forged}`);
  await fp.waitForFunction(() => window.saiConsole && window.saiConsole.role === 'observer', WAIT);
  const banner = await fp.$eval('#auth-error', (e) => (e.hidden ? '' : e.textContent));
  if (!banner.includes('wrong MAC')) fail(`auth banner '${banner}'`);
  await fp.close();

  step('operator page (token) takes the lease from the keyboard (L)');
  const op = await openPage(`${url}#lite=1&token=${token}`);
  await op.waitForFunction(() => window.saiConsole && window.saiConsole.role === 'operator' &&
    window.saiConsole.welcome && window.saiConsole.state, WAIT);
  await op.bringToFront();
  await op.keyboard.press('l');
  await op.waitForFunction(() => window.saiConsole.holdsLease, WAIT);

  step('operator: a keyboard jog (1, ArrowUp) moves the twin\'s joint 1');
  const rt0 = rtArm().position;
  const dom0 = await domJoint(op, 0);
  const obsDom0 = await domJoint(obs, 0);
  const chain0 = await op.evaluate(() => JSON.stringify(window.saiConsole.chainPoints || []));
  const sphere0 = await op.evaluate(() => JSON.stringify(window.saiConsole.lastScene.entities[0].spheres[2].pose.position));
  await op.keyboard.press('1');
  await holdKey(op, 'ArrowUp', (q0) => Math.abs(window.saiConsole.state.arms[0].position[0] - q0) > 0.1, rt0[0]);
  await op.waitForFunction(() => window.saiConsole.state.arms[0].velocity.every((v) => Math.abs(v) < 1e-3), WAIT);
  const rt1 = rtArm().position;
  const moved = rt1[0] - rt0[0];
  if (!(moved > 0.08)) fail(`sai-rt joint 1 moved ${moved} rad (want > 0.08, in the + direction)`);
  if (maxDiff(rt0.slice(1), rt1.slice(1)) > 1e-3) fail('other joints moved');
  await op.waitForFunction((d0) => Math.abs(Number(document.getElementById('q-arm-0').textContent) - d0) > 0.08, WAIT, dom0);
  await obs.waitForFunction((d0) => Math.abs(Number(document.getElementById('q-arm-0').textContent) - d0) > 0.08, WAIT, obsDom0);
  const chain1 = await op.evaluate(() => JSON.stringify(window.saiConsole.chainPoints || []));
  const sphere1 = await op.evaluate(() => JSON.stringify(window.saiConsole.lastScene.entities[0].spheres[2].pose.position));
  if (chain0 === chain1 || sphere0 === sphere1) fail('the 3-D scene did not change');
  console.log(`    sai-rt joint 1: ${rt0[0].toFixed(4)} -> ${rt1[0].toFixed(4)} rad; operator page ${dom0} -> ${await domJoint(op, 0)}; observer page ${obsDom0} -> ${await domJoint(obs, 0)}; capsule end ${sphere0} -> ${sphere1}`);
  await shot(op, '03-operator-jogged.png');
  await shot(obs, '04-observer-sees-motion.png');

  step('operator: Space latches the e-stop and the page shows it');
  await op.bringToFront();
  await op.keyboard.press('Space');
  await op.waitForFunction(() => document.body.dataset.estop === 'latched' &&
    !document.getElementById('estop-banner').hidden &&
    document.getElementById('estop-arm').textContent.includes('LATCHED'), WAIT);
  // sai-host answers the e-stop only once sai-rt's state shows the latch.
  await op.waitForFunction(() => window.saiConsole.estopReplies.length > 0, WAIT);
  const estopReply = await op.evaluate(() => window.saiConsole.estopReplies[0]);
  if (estopReply !== 'ok') fail(`e-stop reply: ${estopReply}`);
  if (!rtArm().estopLatched) fail('sai-rt does not show the latch');
  await obs.waitForFunction(() => document.body.dataset.estop === 'latched', WAIT);
  await shot(op, '05-estop-latched.png');

  // The gateway drops a lease whose holder is silent for lease_timeout_s (1 s); a page starved of
  // CPU on a loaded machine can miss its renewals, and then takes the lease again (L).
  const ensureLease = async () => {
    if (await op.evaluate(() => window.saiConsole.holdsLease)) return;
    console.log('    (the lease lapsed while the page was starved of CPU: taking it again)');
    for (let i = 0; i < 6; i++) {
      await op.bringToFront();
      await op.keyboard.press('l');
      try {
        await op.waitForFunction(() => window.saiConsole.holdsLease, { timeout: 10000, polling: 50 });
        return;
      } catch { /* pressed again */ }
    }
    fail('could not take the lease again');
  };
  step('operator: a jog while latched does not move the arm');
  await ensureLease();
  // At rest: the twin's measured velocity carries sensor noise of a few 1e-4 rad/s at standstill
  // (seen up to 5e-4), so "stopped" is below 2e-3 rad/s on every joint; a 1e-4 bound waited out
  // the test's timeout in about 1 run in 3.
  await op.waitForFunction(() => window.saiConsole.state.arms[0].velocity.every((v) => Math.abs(v) < 2e-3), WAIT);
  const e0 = rtArm().position;
  const sent0 = await op.evaluate(() => window.saiConsole.jogsSent);
  const err0 = await op.evaluate(() => window.saiConsole.errors.length);
  await holdKey(op, 'ArrowUp', (n) => window.saiConsole.jogsSent >= n + 25, sent0);
  const e1 = rtArm().position;
  const refused = await op.evaluate((n) => window.saiConsole.errors.slice(n).filter((e) => e.what === 'jog').map((e) => e.code), err0);
  console.log(`    ${await op.evaluate((n) => window.saiConsole.jogsSent - n, sent0)} jog samples sent, ${refused.length} refused (${[...new Set(refused)]}); sai-rt joint change ${maxDiff(e0, e1).toExponential(1)} rad`);
  if (maxDiff(e0, e1) > 1e-3) fail(`the latched arm moved ${maxDiff(e0, e1)} rad`);
  if (!rtArm().estopLatched) fail('the latch did not hold');

  step('operator: Reset clears the latch; Release lease');
  await ensureLease();
  await op.click('#reset');
  await op.waitForFunction(() => document.body.dataset.estop === 'clear', WAIT);
  await op.click('#lease-release');
  await op.waitForFunction(() => !window.saiConsole.holdsLease, WAIT);
  await shot(op, '06-reset.png');

  if (pageErrors.length) fail(`page errors: ${pageErrors.join('; ')}`);
  ok = true;
} catch (e) {
  console.log(`FAIL: ${e.message}`);
  if (pageErrors.length) console.log(`page errors: ${pageErrors.join('; ')}`);
  for (const l of consoleLines.slice(-20)) console.log(`  console ${l}`);
  for (const p of pages) {
    if (p.isClosed()) continue;
    const s = await p.evaluate(() => window.saiConsole ? JSON.stringify({ role: window.saiConsole.role,
      session: !!window.saiConsole.session, welcome: !!window.saiConsole.welcome, state: !!window.saiConsole.state,
      scenes: window.saiConsole.scenes, replies: window.saiConsole.replies, errors: window.saiConsole.errors.slice(-5),
      connected: window.saiConsole.connected, holdsLease: window.saiConsole.holdsLease,
      jogsSent: window.saiConsole.jogsSent,
      arm0: window.saiConsole.state ? (({ state, reason, estop_latched, velocity }) => ({ state, reason, estop_latched, velocity }))(window.saiConsole.state.arms[0]) : null })
      : 'no saiConsole').catch((x) => String(x));
    console.log(`  page ${p.url()}: ${s}`);
    await p.screenshot({ path: path.join(shots, `failed-${pages.indexOf(p)}.png`) }).catch(() => {});
  }
} finally {
  await browser.close();
}
console.log(ok ? `all browser checks pass in ${((Date.now() - t0) / 1000).toFixed(1)} s` : 'browser checks FAILED');
process.exit(ok ? 0 : 1);
