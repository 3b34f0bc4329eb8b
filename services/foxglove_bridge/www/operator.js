// The operator page of terrain-foxglove-bridge: a plain browser WebSocket speaking the Foxglove
// WebSocket protocol (subprotocol foxglove.websocket.v1) to the bridge that served the page.
// Subscribes /grid_coarse (foxglove.Grid: the whole map's coarse grid), /plan
// (foxglove.SceneUpdate), /plan_progress (JSON) and /log (foxglove.Log); decodes the protobuf
// messages with the small reader below (only the fields drawn here); a click on the class map
// publishes a JSON foxglove.PoseInFrame on /goal (clientPublish), the bridge answers with a status
// naming the plan request and the plan arrives on /plan.
'use strict';

// ---- protobuf wire format: just enough to read the fields we draw ----
class PbReader {
  constructor(bytes) { this.b = bytes; this.p = 0; this.view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength); }
  done() { return this.p >= this.b.length; }
  varint() {  // up to 2^53, enough for the lengths and enums we read
    let result = 0, scale = 1, byte;
    do {
      if (this.p >= this.b.length) throw new Error('truncated varint');
      byte = this.b[this.p++];
      result += (byte & 0x7f) * scale;
      scale *= 128;
    } while (byte & 0x80);
    return result;
  }
  // Calls fn(field, wireType, reader) for every field; fn returns true when it consumed the value.
  fields(fn) {
    while (!this.done()) {
      const key = this.varint();
      const field = Math.floor(key / 8), wire = key & 7;
      if (!fn(field, wire, this)) this.skip(wire);
    }
  }
  skip(wire) {
    if (wire === 0) this.varint();
    else if (wire === 1) this.p += 8;
    else if (wire === 2) { const n = this.varint(); this.p += n; }  // not p += varint(): p is read first
    else if (wire === 5) this.p += 4;
    else throw new Error('unsupported wire type ' + wire);
  }
  double() { const v = this.view.getFloat64(this.p, true); this.p += 8; return v; }
  fixed32() { const v = this.view.getUint32(this.p, true); this.p += 4; return v; }
  bytes() { const n = this.varint(); const out = this.b.subarray(this.p, this.p + n); this.p += n; return out; }
  string() { return new TextDecoder().decode(this.bytes()); }
  message() { return new PbReader(this.bytes()); }
}

function readXyz(r) {  // foxglove.Vector3 / Point3 / Vector2 (doubles 1, 2, 3)
  const v = { x: 0, y: 0, z: 0 };
  r.fields((f, w, r) => {
    if (w !== 1) return false;
    if (f === 1) v.x = r.double(); else if (f === 2) v.y = r.double(); else if (f === 3) v.z = r.double(); else return false;
    return true;
  });
  return v;
}
function readColor(r) {
  const c = { r: 0, g: 0, b: 0, a: 0 };
  r.fields((f, w, r) => {
    if (w !== 1 || f < 1 || f > 4) return false;
    c['rgba'[f - 1]] = r.double();
    return true;
  });
  return c;
}
function readPosePosition(r) {  // foxglove.Pose: position = 1
  let p = { x: 0, y: 0, z: 0 };
  r.fields((f, w, r) => { if (f === 1 && w === 2) { p = readXyz(r.message()); return true; } return false; });
  return p;
}

// foxglove.Grid -> {origin, columnCount, cellSize, rowStride, cellStride, fields: {name: {offset, type}}, data}
function decodeGrid(bytes) {
  const g = { origin: { x: 0, y: 0 }, columnCount: 0, cellSize: { x: 0, y: 0 }, rowStride: 0, cellStride: 0, fields: {}, data: new Uint8Array(0), frameId: '' };
  new PbReader(bytes).fields((f, w, r) => {
    if (f === 2 && w === 2) g.frameId = r.string();
    else if (f === 3 && w === 2) g.origin = readPosePosition(r.message());
    else if (f === 4 && w === 5) g.columnCount = r.fixed32();
    else if (f === 5 && w === 2) g.cellSize = readXyz(r.message());
    else if (f === 6 && w === 5) g.rowStride = r.fixed32();
    else if (f === 7 && w === 5) g.cellStride = r.fixed32();
    else if (f === 8 && w === 2) {
      const field = { name: '', offset: 0, type: 0 };
      r.message().fields((f2, w2, r2) => {
        if (f2 === 1 && w2 === 2) field.name = r2.string();
        else if (f2 === 2 && w2 === 5) field.offset = r2.fixed32();
        else if (f2 === 3 && w2 === 0) field.type = r2.varint();
        else return false;
        return true;
      });
      g.fields[field.name] = field;
    } else if (f === 9 && w === 2) g.data = r.bytes();
    else return false;
    return true;
  });
  g.rows = g.rowStride > 0 ? Math.floor(g.data.length / g.rowStride) : 0;
  return g;
}

// foxglove.SceneUpdate -> [{id, metadata, path: [{x, y}], spheres: [{x, y, color}], cubes: [{x, y}], texts: []}]
function decodeSceneUpdate(bytes) {
  const entities = [];
  new PbReader(bytes).fields((f, w, r) => {
    if (f !== 2 || w !== 2) return false;
    const e = { id: '', metadata: {}, path: [], spheres: [], cubes: [], texts: [] };
    r.message().fields((f2, w2, r2) => {
      if (w2 !== 2) return false;
      if (f2 === 3) e.id = r2.string();
      else if (f2 === 6) {
        let k = '', v = '';
        r2.message().fields((f3, w3, r3) => { if (w3 !== 2) return false; if (f3 === 1) k = r3.string(); else if (f3 === 2) v = r3.string(); else return false; return true; });
        e.metadata[k] = v;
      } else if (f2 === 11) {  // LinePrimitive: points = 5
        r2.message().fields((f3, w3, r3) => { if (f3 === 5 && w3 === 2) { e.path.push(readXyz(r3.message())); return true; } return false; });
      } else if (f2 === 9) {  // SpherePrimitive: pose = 1, color = 3
        const s = { x: 0, y: 0, color: { r: 1, g: 1, b: 1, a: 1 } };
        r2.message().fields((f3, w3, r3) => {
          if (w3 !== 2) return false;
          if (f3 === 1) Object.assign(s, readPosePosition(r3.message())); else if (f3 === 3) s.color = readColor(r3.message()); else return false;
          return true;
        });
        e.spheres.push(s);
      } else if (f2 === 8) {  // CubePrimitive: pose = 1
        r2.message().fields((f3, w3, r3) => { if (f3 === 1 && w3 === 2) { e.cubes.push(readPosePosition(r3.message())); return true; } return false; });
      } else if (f2 === 13) {  // TextPrimitive: text = 6
        r2.message().fields((f3, w3, r3) => { if (f3 === 6 && w3 === 2) { e.texts.push(r3.string()); return true; } return false; });
      } else return false;
      return true;
    });
    entities.push(e);
    return true;
  });
  return entities;
}

// foxglove.Log -> {level, message, name, file, line}
function decodeLog(bytes) {
  const l = { level: 0, message: '', name: '', file: '', line: 0 };
  new PbReader(bytes).fields((f, w, r) => {
    if (f === 2 && w === 0) l.level = r.varint();
    else if (f === 3 && w === 2) l.message = r.string();
    else if (f === 4 && w === 2) l.name = r.string();
    else if (f === 5 && w === 2) l.file = r.string();
    else if (f === 6 && w === 5) l.line = r.fixed32();
    else return false;
    return true;
  });
  return l;
}

// ---- state ----
const state = {
  ws: null, channels: new Map(), subscriptions: new Map(), nextSub: 1,
  grid: null, gridCount: 0, plans: new Map(), latestPlan: null, goal: null, pendingGoal: null,
  goalChannel: 1, cancelChannel: 2, advertised: false, services: new Map(),
};
const WANTED = ['/grid_coarse', '/plan', '/plan_progress', '/log'];
const $ = (id) => document.getElementById(id);

// World <-> canvas: the map's extent fitted into the canvas, x right, y up.
function view(canvas) {
  const g = state.grid;
  if (!g) return null;
  const w = g.columnCount * g.cellSize.x, h = g.rows * g.cellSize.y;
  const scale = Math.min(canvas.width / w, canvas.height / h);
  const ox = (canvas.width - w * scale) / 2, oy = (canvas.height - h * scale) / 2;
  return {
    scale,
    toCanvas: (x, y) => [ox + (x - g.origin.x) * scale, canvas.height - oy - (y - g.origin.y) * scale],
    toWorld: (cx, cy) => [g.origin.x + (cx - ox) / scale, g.origin.y + (canvas.height - oy - cy) / scale],
    rect: [ox, oy, w * scale, h * scale],
  };
}

function cellFloat32(g, i, name) {
  const f = g.fields[name];
  if (!f) return NaN;
  const dv = new DataView(g.data.buffer, g.data.byteOffset, g.data.byteLength);
  return dv.getFloat32(i * g.cellStride + f.offset, true);
}

function elevationColour(t) {  // t in [0, 1]: blue - green - yellow - red
  const stops = [[40, 60, 200], [40, 180, 90], [240, 220, 60], [200, 50, 40]];
  const s = Math.min(stops.length - 1.001, Math.max(0, t) * (stops.length - 1));
  const i = Math.floor(s), u = s - i;
  return stops[i].map((v, k) => Math.round(v + (stops[i + 1][k] - v) * u));
}

function drawMaps() {
  const g = state.grid;
  for (const [id, kind] of [['classes', 'class'], ['elevation', 'elevation']]) {
    const canvas = $(id), ctx = canvas.getContext('2d');
    ctx.fillStyle = '#1e1e1e';
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    if (!g || g.rows === 0) continue;
    const img = new ImageData(g.columnCount, g.rows);
    let lo = Infinity, hi = -Infinity;
    if (kind === 'elevation') {
      for (let i = 0; i < g.columnCount * g.rows; ++i) {
        const h = cellFloat32(g, i, 'elevation');
        if (!Number.isNaN(h)) { lo = Math.min(lo, h); hi = Math.max(hi, h); }
      }
      $('elevation-range').textContent = Number.isFinite(lo) ? `(${lo.toFixed(2)} .. ${hi.toFixed(2)} m)` : '';
    }
    const red = g.fields.red ? g.fields.red.offset : 5;
    for (let row = 0; row < g.rows; ++row) {
      for (let col = 0; col < g.columnCount; ++col) {
        const i = row * g.columnCount + col, o = row * g.rowStride + col * g.cellStride;
        const p = ((g.rows - 1 - row) * g.columnCount + col) * 4;  // picture row 0 = largest y
        if (kind === 'class') {
          if (g.data[o + red + 3] === 0) continue;
          img.data[p] = g.data[o + red]; img.data[p + 1] = g.data[o + red + 1]; img.data[p + 2] = g.data[o + red + 2]; img.data[p + 3] = 255;
        } else {
          const h = cellFloat32(g, i, 'elevation');
          if (Number.isNaN(h)) continue;
          const c = elevationColour(hi > lo ? (h - lo) / (hi - lo) : 0.5);
          img.data[p] = c[0]; img.data[p + 1] = c[1]; img.data[p + 2] = c[2]; img.data[p + 3] = 255;
        }
      }
    }
    if (kind === 'class') drawLegend(g);
    const off = document.createElement('canvas');
    off.width = g.columnCount; off.height = g.rows;
    off.getContext('2d').putImageData(img, 0, 0);
    const v = view(canvas);
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(off, v.rect[0], v.rect[1], v.rect[2], v.rect[3]);
    drawPlan(ctx, v);
  }
}

// Legend: the classes present, names from the "p_<class>" fields (offset 10 + class id).
function drawLegend(g) {
  const names = {};
  for (const f of Object.values(g.fields)) if (f.name.startsWith('p_')) names[f.offset - 10] = f.name.slice(2);
  const seen = new Map();
  const red = g.fields.red ? g.fields.red.offset : 5, cls = g.fields.class ? g.fields.class.offset : 4;
  for (let i = 0; i < g.columnCount * g.rows; ++i) {
    const o = Math.floor(i / g.columnCount) * g.rowStride + (i % g.columnCount) * g.cellStride;
    const id = g.data[o + cls];
    if (id !== 255 && !seen.has(id)) seen.set(id, [g.data[o + red], g.data[o + red + 1], g.data[o + red + 2]]);
  }
  const legend = $('legend');
  legend.textContent = '';
  for (const [id, rgb] of [...seen].sort((a, b) => a[0] - b[0])) {
    const span = document.createElement('span'), box = document.createElement('i');
    box.style.background = `rgb(${rgb.join(',')})`;
    span.append(box, names[id] || `class ${id}`);
    legend.appendChild(span);
  }
}

function drawPlan(ctx, v) {
  const plan = state.latestPlan;
  if (plan) {
    // Bodies and footholds first, the path on top (magenta).
    ctx.fillStyle = 'rgba(255, 255, 255, 0.35)';
    for (const c of plan.cubes) { const [x, y] = v.toCanvas(c.x, c.y); ctx.fillRect(x - 2, y - 2, 4, 4); }
    for (const s of plan.spheres) {
      const [x, y] = v.toCanvas(s.x, s.y);
      ctx.fillStyle = `rgb(${Math.round(s.color.r * 255)}, ${Math.round(s.color.g * 255)}, ${Math.round(s.color.b * 255)})`;
      ctx.beginPath(); ctx.arc(x, y, 2.5, 0, 2 * Math.PI); ctx.fill();
    }
    ctx.lineWidth = 4;
    ctx.lineJoin = 'round';
    ctx.strokeStyle = '#ff00ff';
    ctx.beginPath();
    plan.path.forEach((pt, k) => { const [x, y] = v.toCanvas(pt.x, pt.y); if (k) ctx.lineTo(x, y); else ctx.moveTo(x, y); });
    ctx.stroke();
  }
  if (state.goal) {
    const [x, y] = v.toCanvas(state.goal.x, state.goal.y);
    ctx.strokeStyle = '#ffffff'; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.arc(x, y, 8, 0, 2 * Math.PI); ctx.moveTo(x - 12, y); ctx.lineTo(x + 12, y); ctx.moveTo(x, y - 12); ctx.lineTo(x, y + 12); ctx.stroke();
  }
}

function showPlan(e) {
  const id = e.id.replace(/^plan\//, '');
  const info = $('plan-info');
  info.dataset.requestId = id;
  info.dataset.status = e.metadata.status || '';
  info.dataset.footholds = String(e.spheres.length);
  info.textContent = `${id}: ${e.metadata.status || '?'} (revision ${e.metadata.revision || 0}), ` +
    `${e.path.length} path points, ${e.cubes.length} body poses, ${e.spheres.length} footholds` +
    (e.texts.length ? ` - ${e.texts[0]}` : '');
}

function addLogLine(l) {
  const li = document.createElement('li');
  li.className = ['', 'debug', 'info', 'warning', 'error', 'fatal'][l.level] || '';
  li.textContent = `${l.name}: ${l.message}`;
  const log = $('log');
  log.appendChild(li);
  while (log.children.length > 200) log.removeChild(log.firstChild);
  log.scrollTop = log.scrollHeight;
  // Service state: the heartbeat lines end in "is <state>" or "<old> -> <state>".
  const m = /(?: is | -> )(starting|running|degraded|stopping|failed)$/.exec(l.message);
  const key = `${l.name}/${l.file}/${l.line}`;
  if (m || !state.services.has(key)) {
    state.services.set(key, { name: l.name, host: l.file, pid: l.line, state: m ? m[1] : (state.services.get(key) || {}).state || '?' });
    const body = $('services').tBodies[0];
    body.textContent = '';
    for (const s of [...state.services.values()].sort((a, b) => a.name.localeCompare(b.name))) {
      const tr = body.insertRow();
      for (const [text, cls] of [[s.name], [s.host], [String(s.pid)], [s.state, s.state]]) {
        const td = tr.insertCell(); td.textContent = text; if (cls) td.className = cls;
      }
    }
  }
}

function onBinary(buffer) {
  const bytes = new Uint8Array(buffer);
  if (bytes[0] !== 0x01 || bytes.length < 13) return;  // Message Data
  const dv = new DataView(buffer);
  const sub = dv.getUint32(1, true);
  const topic = state.subscriptions.get(sub);
  const payload = bytes.subarray(13);
  try {
    if (topic === '/grid_coarse') {
      state.grid = decodeGrid(payload);
      state.gridCount += 1;
      const g = state.grid;
      $('map-info').textContent = `${g.columnCount} x ${g.rows} cells of ${(g.cellSize.x * 100).toFixed(1)} cm, ` +
        `origin (${g.origin.x.toFixed(2)}, ${g.origin.y.toFixed(2)}) m; map messages: ${state.gridCount}`;
      $('map-info').dataset.messages = String(state.gridCount);
      drawMaps();
    } else if (topic === '/plan') {
      for (const e of decodeSceneUpdate(payload)) {
        state.plans.set(e.id, e);
        state.latestPlan = e;
        showPlan(e);
      }
      drawMaps();
    } else if (topic === '/plan_progress') {
      const p = JSON.parse(new TextDecoder().decode(payload));
      $('progress').textContent = `${p.request_id}: ${p.status}, ${p.iterations} iterations, ` +
        `${p.distance_covered_m.toFixed(2)} of ${p.distance_total_m.toFixed(2)} m`;
    } else if (topic === '/log') {
      addLogLine(decodeLog(payload));
    }
  } catch (err) {
    console.error(`${topic}: cannot decode: ${err}`);
  }
}

function onText(msg) {
  if (msg.op === 'serverInfo') {
    $('server-name').textContent = msg.name;
    if ((msg.capabilities || []).includes('clientPublish') && !state.advertised) {
      state.ws.send(JSON.stringify({ op: 'advertise', channels: [
        { id: state.goalChannel, topic: '/goal', encoding: 'json', schemaName: 'foxglove.PoseInFrame' },
        { id: state.cancelChannel, topic: '/goal_cancel', encoding: 'json', schemaName: 'terrain.GoalCancel' }] }));
      state.advertised = true;
    }
  } else if (msg.op === 'advertise') {
    const subscribe = [];
    for (const ch of msg.channels) {
      state.channels.set(ch.id, ch);
      if (WANTED.includes(ch.topic) && ![...state.subscriptions.values()].includes(ch.topic)) {
        const id = state.nextSub++;
        state.subscriptions.set(id, ch.topic);
        subscribe.push({ id, channelId: ch.id });
      }
    }
    if (subscribe.length) state.ws.send(JSON.stringify({ op: 'subscribe', subscriptions: subscribe }));
  } else if (msg.op === 'unadvertise') {
    for (const id of msg.channelIds) {
      const ch = state.channels.get(id);
      state.channels.delete(id);
      for (const [sub, topic] of state.subscriptions) if (ch && topic === ch.topic) state.subscriptions.delete(sub);
    }
  } else if (msg.op === 'status') {
    const info = $('goal-info');
    if (/plan request|goal|cancel/.test(msg.message)) {
      info.textContent = msg.message;
      info.className = msg.level >= 2 ? 'error' : '';
      const m = /^plan request (\S+) sent/.exec(msg.message);
      if (m) info.dataset.requestId = m[1];
    }
  }
}

function publish(channel, object) {
  const json = new TextEncoder().encode(JSON.stringify(object));
  const frame = new Uint8Array(5 + json.length);
  frame[0] = 0x01;  // Client Message Data
  new DataView(frame.buffer).setUint32(1, channel, true);
  frame.set(json, 5);
  state.ws.send(frame);
}

function sendGoal(x, y) {
  state.goal = { x, y };
  $('goal-info').textContent = `goal (${x.toFixed(2)}, ${y.toFixed(2)}) sent, waiting for the bridge`;
  publish(state.goalChannel, { frame_id: 'map', pose: { position: { x, y, z: 0 }, orientation: { x: 0, y: 0, z: 0, w: 1 } } });
  drawMaps();
}

function connect() {
  const ws = new WebSocket(`ws://${location.host}/`, ['foxglove.websocket.v1']);
  ws.binaryType = 'arraybuffer';
  state.ws = ws;
  ws.onopen = () => { $('connection').textContent = 'connected'; $('connection').className = 'state'; };
  ws.onclose = () => {
    $('connection').textContent = 'disconnected, retrying'; $('connection').className = 'state bad';
    state.channels.clear(); state.subscriptions.clear(); state.advertised = false;
    setTimeout(connect, 2000);
  };
  ws.onmessage = (ev) => {
    if (typeof ev.data === 'string') onText(JSON.parse(ev.data));
    else onBinary(ev.data);
  };
}

$('classes').addEventListener('click', (ev) => {
  const canvas = ev.currentTarget, v = view(canvas);
  if (!v || !state.ws || state.ws.readyState !== WebSocket.OPEN) return;
  const box = canvas.getBoundingClientRect();
  const [x, y] = v.toWorld((ev.clientX - box.left) * canvas.width / box.width, (ev.clientY - box.top) * canvas.height / box.height);
  sendGoal(x, y);
});
$('cancel').addEventListener('click', () => { if (state.ws) publish(state.cancelChannel, {}); });
drawMaps();
connect();
