// Reading the data that report.html embeds (written by src/report/html.cpp):
//  <script id="cleanpath-plan" type="application/json">  the plan.json object, as the planner wrote it,
//    less its "targets"
//  <script id="cleanpath-targets" type="application/json">  the plan's targets as columns, which
//    loadData turns back into plan.targets (the same objects, numbers at float32 precision, the
//    keys the viewer does not show left out: slice, fine, measured, standoff_mm, reachable,
//    roll_deg, dwell_s, touch_up — plan.json has them):
//    { n: number of targets,
//      columns: [ { key, type, data (base64, n entries), values? } ] in which type is
//        seq:   no data, every target's value is its place in the list (index),
//        dict8: uint8 code into values, the key's different values (strings, float32 numbers or
//               integers; a key has at most 255 of them for this; 255 = target without the key),
//        f32:   float32 (NaN = target without the key),
//        f32xK: K float32 a target, the key's array (first one NaN = without the key),
//        i16:   int16 (-32768 = without), i32: int32 (-2147483648 = without),
//        bool8: uint8 0 false, 1 true (255 = without);
//      extra?: [ [target index, {key: value}] ] what no column holds (other keys, values of another
//        type), as JSON with fractional numbers rounded to 1e-4 }
//  <script id="cleanpath-cloud" type="application/json">  the surface cloud as base64 typed arrays:
//    { n, total, bbox: {min:[3], max:[3]},
//      positions: u16 x3 quantised over bbox (value = min + q / 65535 * (max - min)),
//      slice16: u16 (65535 = none) or slice: i32 (-1 = none),
//      coverage?: u8 (255 = 255 or more), standoff_cmm?: i16 in 0.01 mm,
//      unfolded?: u16 x2 quantised over unfolded_range (u = azimuth in degrees, v = meridian arc
//      length from the base in mm) }
// Little-endian byte order (as written by the C++ side on x86/ARM).

function bytesOf(b64) {
  const s = atob(b64);
  const out = new Uint8Array(s.length);
  for (let i = 0; i < s.length; ++i) out[i] = s.charCodeAt(i);
  return out;
}

function typed(b64, Type, count) {
  if (typeof b64 !== 'string') return null;
  const bytes = bytesOf(b64);
  if (bytes.length !== count * Type.BYTES_PER_ELEMENT)
    throw new Error(`cleanpath report: embedded array has ${bytes.length} bytes, expected ${count * Type.BYTES_PER_ELEMENT}`);
  return new Type(bytes.buffer, 0, count);
}

const COLUMN_TYPES = {
  f32: [Float32Array, 1], i16: [Int16Array, 1], i32: [Int32Array, 1], dict8: [Uint8Array, 1], bool8: [Uint8Array, 1],
};

// plan.targets from the targets block (the layout above).
function decodeTargets(raw) {
  const n = raw.n | 0;
  const targets = Array.from({ length: n }, () => ({}));
  for (const col of raw.columns ?? []) {
    if (col.type === 'seq') {
      for (let i = 0; i < n; ++i) targets[i][col.key] = i;
      continue;
    }
    let spec = COLUMN_TYPES[col.type];
    const m = /^f32x(\d+)$/.exec(col.type);
    if (!spec && m) spec = [Float32Array, Number(m[1])];
    if (!spec) throw new Error(`cleanpath report: target column ${col.key} has an unknown type ${col.type}`);
    const [Type, w] = spec;
    const d = typed(col.data, Type, w * n);
    const key = col.key;
    for (let i = 0; i < n; ++i) {
      const x = d[w * i];
      if (col.type === 'dict8') { if (x !== 255) targets[i][key] = col.values[x]; }
      else if (col.type === 'bool8') { if (x !== 255) targets[i][key] = x === 1; }
      else if (col.type === 'i16') { if (x !== -32768) targets[i][key] = x; }
      else if (col.type === 'i32') { if (x !== -2147483648) targets[i][key] = x; }
      else if (!Number.isNaN(x)) targets[i][key] = w === 1 ? x : Array.from(d.subarray(w * i, w * i + w));
    }
  }
  for (const [i, rest] of raw.extra ?? []) Object.assign(targets[i], rest);
  return targets;
}

function readJsonScript(id) {
  const el = document.getElementById(id);
  if (!el) throw new Error(`cleanpath report: no <script id="${id}"> in the page`);
  return JSON.parse(el.textContent);
}

export function loadData() {
  const plan = readJsonScript('cleanpath-plan');
  plan.targets = decodeTargets(readJsonScript('cleanpath-targets'));
  const raw = readJsonScript('cleanpath-cloud');
  const n = raw.n | 0;
  const q = typed(raw.positions, Uint16Array, 3 * n);
  const lo = raw.bbox ? raw.bbox.min : [0, 0, 0];
  const hi = raw.bbox ? raw.bbox.max : [0, 0, 0];
  const positions = new Float32Array(3 * n);
  for (let i = 0; i < n; ++i)
    for (let c = 0; c < 3; ++c) positions[3 * i + c] = lo[c] + (q[3 * i + c] / 65535) * (hi[c] - lo[c]);
  let slice = null;
  if (raw.slice16) {
    const s16 = typed(raw.slice16, Uint16Array, n);
    slice = new Int32Array(n);
    for (let i = 0; i < n; ++i) slice[i] = s16[i] === 65535 ? -1 : s16[i];
  } else {
    slice = typed(raw.slice, Int32Array, n);
  }
  let standoff = null;
  const e = typed(raw.standoff_cmm, Int16Array, n);
  if (e) {
    standoff = new Float32Array(n);
    for (let i = 0; i < n; ++i) standoff[i] = e[i] / 100;
  }
  let unfolded = null;
  const uq = typed(raw.unfolded, Uint16Array, 2 * n);
  if (uq) {
    const a = raw.unfolded_range.min, b = raw.unfolded_range.max;
    unfolded = new Float32Array(2 * n);
    for (let i = 0; i < 2 * n; ++i) unfolded[i] = a[i % 2] + (uq[i] / 65535) * (b[i % 2] - a[i % 2]);
  }
  const cloud = {
    n,
    total: raw.total ?? n,
    bbox: { min: lo, max: hi },
    positions,
    slice,
    coverage: typed(raw.coverage, Uint8Array, n),
    standoff,
    unfolded,
  };
  return { plan, cloud };
}
