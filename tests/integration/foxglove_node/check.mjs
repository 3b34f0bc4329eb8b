// terrain-foxglove-bridge on a running pipeline, checked with Foxglove's official client library
// (@foxglove/ws-protocol over the `ws` package) and then the operator page in headless Chromium
// (puppeteer-core against the system's /usr/bin/chromium). tests/integration/foxglove_operator_test.sh.
//
//   node check.mjs PORT WORKDIR
//
// Phase 1 (client library): lists the channels, subscribes, writes WORKDIR/subscribed (the
// script then streams the frames), decodes a foxglove.RawImage, a foxglove.Grid (/grid and
// /grid_coarse) with the schemas the server advertised (protobufjs from the FileDescriptorSet),
// waits for WORKDIR/ingest_done and a settled map, publishes a goal on /goal and decodes the
// plan that comes back on /plan as a foxglove.SceneUpdate.
// Phase 2 (browser): opens http://127.0.0.1:PORT/, waits for the class map and the plan, counts
// the map canvas's non-background pixels, clicks a goal on the map and waits for its plan;
// screenshots WORKDIR/operator_map.png and WORKDIR/operator_plan.png.
// Prints one JSON line with what it saw; exit 0 when every check held, 1 otherwise.
import fs from 'node:fs';
import wsProtocol from '@foxglove/ws-protocol';
import WebSocket from 'ws';
const { FoxgloveClient } = wsProtocol;
import protobuf from 'protobufjs';
import descriptor from 'protobufjs/ext/descriptor/index.js';
import puppeteer from 'puppeteer-core';

const [port, work] = process.argv.slice(2);
const result = { ok: false, failures: [] };
const t0 = Date.now();
const elapsed = () => ((Date.now() - t0) / 1000).toFixed(1);
const fail = (why) => { result.failures.push(why); };
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
async function until(what, pred, timeoutMs) {
  const deadline = Date.now() + timeoutMs;
  for (;;) {
    const v = await pred();
    if (v) return v;
    if (Date.now() > deadline) throw new Error(`timed out after ${timeoutMs / 1000} s waiting for ${what}`);
    await sleep(100);
  }
}
function log(text) { process.stderr.write(`[check ${elapsed()} s] ${text}\n`); }

// ---- phase 1: the official client library ----
const client = new FoxgloveClient({ ws: new WebSocket(`ws://127.0.0.1:${port}`, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
const channels = new Map();      // topic -> channel
const types = new Map();         // channel id -> protobufjs Type
const bySub = new Map();         // subscription id -> topic
const received = {};             // topic -> [decoded messages]
const statuses = [];
let serverInfo = null;
client.on('serverInfo', (info) => { serverInfo = info; });
client.on('status', (s) => { statuses.push(s); });
client.on('error', (e) => log(`client error: ${e}`));
client.on('advertise', (list) => {
  for (const ch of list) {
    channels.set(ch.topic, ch);
    if (ch.encoding === 'protobuf' && ch.schemaEncoding === 'protobuf') {
      // The advertised schema alone (base64 FileDescriptorSet) defines the message.
      const set = descriptor.FileDescriptorSet.decode(Buffer.from(ch.schema, 'base64'));
      types.set(ch.id, protobuf.Root.fromDescriptor(set).lookupType(ch.schemaName));
    }
  }
});
client.on('message', ({ subscriptionId, data }) => {
  const topic = bySub.get(subscriptionId);
  const ch = channels.get(topic);
  const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
  const type = types.get(ch.id);
  const msg = type ? type.toObject(type.decode(bytes), { longs: Number, bytes: Buffer, defaults: true }) : JSON.parse(Buffer.from(bytes).toString());
  (received[topic] ||= []).push(msg);
});

function gridInfo(g) {
  const fields = Object.fromEntries(g.fields.map((f) => [f.name, f]));
  const rows = g.data.length / g.row_stride;
  let known = 0;
  const alpha = fields.alpha.offset;
  for (let r = 0; r < rows; ++r) for (let c = 0; c < g.column_count; ++c) if (g.data[r * g.row_stride + c * g.cell_stride + alpha] !== 0) ++known;
  return { columns: g.column_count, rows, cell_m: g.cell_size.x, origin: [g.pose.position.x, g.pose.position.y], known, fields: Object.keys(fields) };
}

let browser = null;
try {
  await until('serverInfo and the channels', () => serverInfo && ['/grid', '/grid_coarse', '/plan', '/camera', '/tf', '/log'].every((t) => channels.has(t)), 20000);
  result.server = serverInfo.name;
  result.capabilities = serverInfo.capabilities;
  result.channels = [...channels.keys()].sort();
  for (const topic of ['/grid', '/grid_coarse', '/plan', '/camera', '/tf', '/log', '/plan_progress']) {
    bySub.set(client.subscribe(channels.get(topic).id), topic);
  }
  fs.writeFileSync(`${work}/subscribed`, '');
  log(`${channels.size} channels, subscribed`);

  // A camera image, grid tiles and the coarse map while the frames stream in.
  const image = (await until('a foxglove.RawImage on /camera', () => received['/camera']?.[0], 120000));
  result.image = { width: image.width, height: image.height, encoding: image.encoding, bytes: image.data.length };
  if (image.encoding !== 'rgb8' || image.data.length !== image.step * image.height || image.width === 0) fail(`bad RawImage ${JSON.stringify(result.image)}`);
  const tile = await until('a foxglove.Grid on /grid', () => received['/grid']?.[0], 120000);
  result.tile = gridInfo(tile);
  if (result.tile.cell_m !== 0.015 || result.tile.known === 0) fail(`bad /grid tile ${JSON.stringify(result.tile)}`);
  await until('the frames to be streamed', () => fs.existsSync(`${work}/ingest_done`), 300000);
  log('frames streamed; waiting for the map to settle');
  // Settled: no new tile for 3 s.
  let tiles = -1, since = Date.now();
  await until('a settled map', () => {
    const n = received['/grid']?.length || 0;
    if (n !== tiles) { tiles = n; since = Date.now(); }
    return Date.now() - since > 3000;
  }, 120000);
  const coarse = await until('the coarse map after the last tile', async () => {
    await sleep(1200);  // /grid_coarse is rate limited to 1 Hz
    return received['/grid_coarse']?.at(-1);
  }, 10000);
  result.coarse = gridInfo(coarse);
  result.coarse.messages = received['/grid_coarse'].length;
  result.tiles = tiles;
  if (Math.abs(result.coarse.cell_m - 0.09) > 1e-9 || result.coarse.known < 50) fail(`bad /grid_coarse ${JSON.stringify(result.coarse)}`);
  const tf = received['/tf']?.at(-1);
  if (!tf || tf.parent_frame_id !== 'map' || tf.child_frame_id !== 'camera') fail('no map -> camera transform on /tf');
  const robot = tf ? [tf.translation.x, tf.translation.y] : [0, 0];
  result.robot = robot;

  // A goal: a known coarse cell with known neighbours, about 1 m from the robot.
  const fields = Object.fromEntries(coarse.fields.map((f) => [f.name, f]));
  const at = (c, r) => coarse.data[r * coarse.row_stride + c * coarse.cell_stride + fields.alpha.offset] !== 0;
  let best = null;
  for (let r = 3; r < result.coarse.rows - 3; ++r) {
    for (let c = 3; c < coarse.column_count - 3; ++c) {
      let ok = true;
      for (let dr = -3; dr <= 3 && ok; ++dr) for (let dc = -3; dc <= 3 && ok; ++dc) ok = at(c + dc, r + dr);
      if (!ok) continue;
      const x = result.coarse.origin[0] + (c + 0.5) * result.coarse.cell_m, y = result.coarse.origin[1] + (r + 0.5) * result.coarse.cell_m;
      const score = Math.abs(Math.hypot(x - robot[0], y - robot[1]) - 1.0);
      if (!best || score < best.score) best = { x, y, score };
    }
  }
  if (!best) throw new Error('no known 0.63 m x 0.63 m patch on the coarse map for a goal');
  const goal = [best.x, best.y];
  result.goal = goal;
  const goalChannel = client.advertise({ topic: '/goal', encoding: 'json', schemaName: 'foxglove.PoseInFrame' });
  await sleep(200);
  client.sendMessage(goalChannel, new TextEncoder().encode(JSON.stringify({ frame_id: 'map', pose: { position: { x: goal[0], y: goal[1], z: 0 }, orientation: { x: 0, y: 0, z: 0, w: 1 } } })));
  const sent = await until('the bridge to send the plan request', () => statuses.find((s) => /plan request \S+ sent|goal/.test(s.message)), 10000);
  const m = /^plan request (\S+) sent/.exec(sent.message);
  if (!m) throw new Error(`goal refused: ${sent.message}`);
  const requestId = m[1];
  log(`goal (${goal[0].toFixed(2)}, ${goal[1].toFixed(2)}) sent as ${requestId}`);
  const entity = await until(`the plan of ${requestId} on /plan`, () => {
    for (const u of received['/plan'] || []) for (const e of u.entities) if (e.id === `plan/${requestId}`) return e;
    return null;
  }, 90000);
  const meta = Object.fromEntries(entity.metadata.map((kv) => [kv.key, kv.value]));
  result.plan = { request_id: requestId, status: meta.status, path_points: entity.lines[0]?.points.length || 0, bodies: entity.cubes.length, footholds: entity.spheres.length };
  if (meta.status !== 'ok' || result.plan.path_points < 2 || result.plan.footholds === 0) fail(`plan ${JSON.stringify(result.plan)}`);
  log(`plan ${JSON.stringify(result.plan)}`);

  // ---- phase 2: the operator page in headless Chromium ----
  browser = await puppeteer.launch({ executablePath: process.env.CHROMIUM || '/usr/bin/chromium', headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-dev-shm-usage'] });
  const page = await browser.newPage();
  const consoleErrors = [];
  page.on('console', (msg) => { log(`page console ${msg.type()}: ${msg.text()}`); if (msg.type() === 'error') consoleErrors.push(msg.text()); });
  page.on('pageerror', (e) => consoleErrors.push(String(e)));
  await page.setViewport({ width: 1640, height: 760 });
  await page.goto(`http://127.0.0.1:${port}/`, { waitUntil: 'load' });
  await page.waitForFunction(() => Number(document.getElementById('map-info').dataset.messages || 0) >= 1, { timeout: 20000 });
  await page.waitForFunction(() => document.getElementById('plan-info').dataset.requestId !== '', { timeout: 20000 });
  const pixels = await page.evaluate(() => {
    const c = document.getElementById('classes');
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let map = 0, plan = 0;
    for (let i = 0; i < d.length; i += 4) {
      if (d[i] !== 0x1e || d[i + 1] !== 0x1e || d[i + 2] !== 0x1e) ++map;   // not the background
      if (d[i] === 255 && d[i + 1] === 0 && d[i + 2] === 255) ++plan;         // the path's magenta
    }
    return { map, plan, total: c.width * c.height, services: document.querySelectorAll('#services tbody tr').length };
  });
  result.browser = { map_pixels: pixels.map, path_pixels: pixels.plan, canvas_pixels: pixels.total, service_rows: pixels.services };
  await page.screenshot({ path: `${work}/operator_map.png` });
  if (pixels.map < pixels.total * 0.05) fail(`class map canvas nearly empty: ${pixels.map} of ${pixels.total} pixels`);
  if (pixels.plan < 20) fail(`no plan path drawn on the class map (${pixels.plan} pixels)`);
  if (pixels.services < 5) fail(`service table has ${pixels.services} rows`);

  // A click on the map (at the first goal, mirrored through the robot) sets a goal; its plan comes back.
  const goal2 = [goal[0], goal[1]];
  const box = await page.$eval('#classes', (c) => { const b = c.getBoundingClientRect(); return { left: b.left, top: b.top, sx: b.width / c.width, sy: b.height / c.height }; });
  const [cx, cy] = await page.evaluate((x, y) => view(document.getElementById('classes')).toCanvas(x, y), goal2[0], goal2[1]);
  await page.mouse.click(box.left + cx * box.sx, box.top + cy * box.sy);
  const clickId = await page.waitForFunction(() => document.getElementById('goal-info').dataset.requestId || '', { timeout: 10000 }).then((h) => h.jsonValue());
  if (clickId === requestId) fail('the click did not make a new plan request');
  await page.waitForFunction((id) => document.getElementById('plan-info').dataset.requestId === id, { timeout: 90000 }, clickId);
  const shown = await page.$eval('#plan-info', (e) => ({ id: e.dataset.requestId, status: e.dataset.status, footholds: Number(e.dataset.footholds), text: e.textContent }));
  result.browser.click_plan = shown;
  await sleep(200);
  await page.screenshot({ path: `${work}/operator_plan.png` });
  if (shown.status !== 'ok' || shown.footholds === 0) fail(`clicked goal's plan: ${JSON.stringify(shown)}`);
  if (consoleErrors.length) fail(`page errors: ${consoleErrors.join('; ')}`);
} catch (e) {
  fail(String(e && e.message ? e.message : e));
  if (browser) {
    const [page] = (await browser.pages()).slice(-1);
    if (page) {
      await page.screenshot({ path: `${work}/operator_failure.png` }).catch(() => {});
      result.page = await page.evaluate(() => ({ connection: document.getElementById('connection').textContent,
        map: document.getElementById('map-info').textContent, plan: document.getElementById('plan-info').textContent,
        goal: document.getElementById('goal-info').textContent })).catch((err) => String(err));
    }
  }
} finally {
  if (browser) await browser.close();
  client.close();
}
result.seconds = Number(elapsed());
result.ok = result.failures.length === 0;
process.stdout.write(JSON.stringify(result) + '\n');
process.exit(result.ok ? 0 : 1);
