// The cleanpath report viewer: the 3D view (cloud + trajectory + tool axes, three.js), the unfolded
// slice map (paper Fig. 8b) in a 2D canvas, the metrics and the job parameters. Everything it shows
// is embedded in the page (see data.js); it makes no request.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

import { loadData } from './data.js';
import { COVERAGE_CLASSES, coverageColor, css, kindColor, KIND_COLORS, sliceColor, standoffColor } from './colors.js';
import { renderTables } from './tables.js';
import { renderVerdict } from './verdict.js';
import { UnfoldedMap } from './unfolded.js';

const $ = (id) => document.getElementById(id);
const fmtNum = (x, d = 3) => (Number.isFinite(x) ? x.toFixed(d) : '—');
const KINDS = ['clean', 'transition', 'approach', 'retract'];

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'class') e.className = v;
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

// Per-point layer from the plan's slice lists (the cloud carries slice ids only).
function pointLayers(plan, cloud) {
  const sliceLayer = new Map();
  for (const L of plan.layers ?? []) for (const s of L.slices ?? []) sliceLayer.set(s.id, L.index);
  const layer = new Int32Array(cloud.n).fill(-1);
  if (cloud.slice) for (let i = 0; i < cloud.n; ++i) layer[i] = sliceLayer.get(cloud.slice[i]) ?? -1;
  return layer;
}

function targetsOf(plan) {
  const out = [];
  (plan.targets ?? []).forEach((t, index) => {
    // The laser head's path (paper eq. 18: Q = u + L n) when given, else the TCP (focal point).
    const p = t.tool_point_part ?? t.position_part ?? t.position;
    if (!Array.isArray(p) || p.length !== 3) return;
    out.push({ ...t, index, p: new THREE.Vector3(p[0], p[1], p[2]),
      axis: Array.isArray(t.tool_axis_part) ? new THREE.Vector3(...t.tool_axis_part).normalize() : null,
      layer: Number.isInteger(t.layer) ? t.layer : -1, region: Number.isInteger(t.region) ? t.region : 0,
      kind: KINDS.includes(t.kind) ? t.kind : 'clean' });
  });
  return out;
}

// The kind of the move from target a to target b: b's kind, except that the leg from an approach or
// transition pose down to the first cleaning target belongs to that approach or transition (the
// same rule as report/preview.cpp).
function moveKind(a, b) {
  return b.kind === 'clean' && (a.kind === 'approach' || a.kind === 'transition') ? a.kind : b.kind;
}

class Viewer {
  constructor(plan, cloud) {
    this.plan = plan;
    this.cloud = cloud;
    this.layerOf = pointLayers(plan, cloud);
    this.targets = targetsOf(plan);
    this.hiddenLayers = new Set();
    this.hiddenRegions = new Set();
    this.hiddenKinds = new Set();
    this.showAxes = true;
    this.selected = -1;
    this.renders = 0;
    this.standoffRange = 0;
    if (cloud.standoff) {
      for (let i = 0; i < cloud.n; ++i) this.standoffRange = Math.max(this.standoffRange, Math.abs(cloud.standoff[i]));
      if (this.standoffRange === 0) this.standoffRange = 1;
    }
    this.mode = 'slice';
    this.sliceColors = new Map();
    this.initScene();
    this.buildCloud();
    this.buildPath();
    this.map = new UnfoldedMap($('unfolded'), cloud, this.layerOf);
    this.buildControls();
    this.recolor();
    renderTables(plan, cloud, this.targets, $('metrics'), $('job'));
    this.frame();
  }

  initScene() {
    const canvas = $('view3d');
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xf3f4f6);
    this.camera = new THREE.PerspectiveCamera(40, 1, 1, 1e6);
    this.camera.up.set(0, 0, 1);  // part frame: +z is the symmetry axis, base to apex
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.addEventListener('change', () => this.render());
    new ResizeObserver(() => this.resize()).observe(canvas.parentElement);
    this.resize();
    canvas.addEventListener('pointerdown', (e) => { this.down = [e.clientX, e.clientY]; });
    canvas.addEventListener('pointerup', (e) => {
      if (!this.down || Math.hypot(e.clientX - this.down[0], e.clientY - this.down[1]) > 4) return;
      this.pick(e.clientX, e.clientY);
    });
  }

  resize() {
    const wrap = this.renderer.domElement.parentElement;
    const w = Math.max(wrap.clientWidth, 50), h = Math.max(wrap.clientHeight, 50);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  // Renders at the next animation frame, once however many changes asked for it.
  render() {
    if (!this.renderer || this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => {
      this.pending = false;
      this.renderer.render(this.scene, this.camera);
      this.renders++;
    });
  }

  // The cloud: one THREE.Points per layer (so a layer toggles by visibility), ordered by layer.
  buildCloud() {
    const { n, positions } = this.cloud;
    const counts = new Map();
    for (let i = 0; i < n; ++i) counts.set(this.layerOf[i], (counts.get(this.layerOf[i]) ?? 0) + 1);
    const groups = new Map([...counts].map(([k, m]) => [k, { idx: new Int32Array(m), used: 0 }]));
    for (let i = 0; i < n; ++i) {
      const g = groups.get(this.layerOf[i]);
      g.idx[g.used++] = i;
    }
    this.cloudGroups = [];
    const material = new THREE.PointsMaterial({ size: 2.5, sizeAttenuation: false, vertexColors: true });
    for (const k of [...groups.keys()].sort((a, b) => a - b)) {
      const idx = groups.get(k).idx;
      const pos = new Float32Array(3 * idx.length);
      idx.forEach((i, j) => pos.set(positions.subarray(3 * i, 3 * i + 3), 3 * j));
      const geo = new THREE.BufferGeometry();
      geo.setAttribute('position', new THREE.BufferAttribute(pos, 3));
      geo.setAttribute('color', new THREE.BufferAttribute(new Float32Array(3 * idx.length), 3));
      const obj = new THREE.Points(geo, material);
      this.scene.add(obj);
      this.cloudGroups.push({ layer: k, idx, obj });
    }
  }

  pointColor(i) {
    const c = this.cloud;
    if (this.mode === 'coverage' && c.coverage) return coverageColor(c.coverage[i]);
    if (this.mode === 'standoff' && c.standoff) return standoffColor(c.standoff[i], this.standoffRange);
    if (!c.slice) return sliceColor(-1);
    const id = c.slice[i];
    let rgb = this.sliceColors.get(id);
    if (!rgb) this.sliceColors.set(id, (rgb = sliceColor(id)));
    return rgb;
  }

  recolor() {
    for (const g of this.cloudGroups) {
      const col = g.obj.geometry.getAttribute('color');
      g.idx.forEach((i, j) => {
        const rgb = this.pointColor(i);
        col.setXYZ(j, rgb[0] / 255, rgb[1] / 255, rgb[2] / 255);
      });
      col.needsUpdate = true;
    }
    this.map.draw((i) => this.pointColor(i), this.hiddenLayers, $('uncovered')?.checked ?? false);
    this.legend();
    this.render();
  }

  // The trajectory: the move ending at target i is drawn in the colour of target i's kind, in the
  // group of target i's (layer, region), so toggles hide whole moves.
  buildPath() {
    const T = this.targets;
    const box = new THREE.Box3(new THREE.Vector3(...this.cloud.bbox.min), new THREE.Vector3(...this.cloud.bbox.max));
    for (const t of T) box.expandByPoint(t.p);
    this.box = box;
    const diag = box.getSize(new THREE.Vector3()).length() || 1;
    this.axisLength = 0.04 * diag;
    const groups = new Map();
    const key = (t) => `${t.layer}|${t.region}|${t.kind}`;
    const group = (t) => {
      const k = key(t);
      if (!groups.has(k)) groups.set(k, { layer: t.layer, region: t.region, kind: t.kind, seg: [], axes: [], pts: [] });
      return groups.get(k);
    };
    T.forEach((t, j) => {
      const g = group(t);
      // Between regions the part is turned and a new routine starts: no robot move to draw.
      if (j > 0 && T[j - 1].region === t.region) group({ ...t, kind: moveKind(T[j - 1], t) }).seg.push(T[j - 1].p, t.p);
      if (t.axis) g.axes.push(t.p, t.p.clone().addScaledVector(t.axis, this.axisLength));
      g.pts.push(t.p);
    });
    this.pathGroups = [];
    for (const g of groups.values()) {
      const color = new THREE.Color(kindColor(g.kind));
      const line = new THREE.LineSegments(new THREE.BufferGeometry().setFromPoints(g.seg), new THREE.LineBasicMaterial({ color }));
      const axes = new THREE.LineSegments(new THREE.BufferGeometry().setFromPoints(g.axes),
        new THREE.LineBasicMaterial({ color: 0x2446b8, transparent: true, opacity: 0.7 }));
      const dots = new THREE.Points(new THREE.BufferGeometry().setFromPoints(g.pts),
        new THREE.PointsMaterial({ color, size: 4, sizeAttenuation: false }));
      for (const o of [line, axes, dots]) { o.renderOrder = 2; this.scene.add(o); }
      this.pathGroups.push({ ...g, line, axes, dots });
    }
    const selGeo = new THREE.BufferGeometry().setFromPoints([new THREE.Vector3()]);
    this.marker = new THREE.Points(selGeo, new THREE.PointsMaterial({ color: 0xff0000, size: 12, sizeAttenuation: false, depthTest: false }));
    this.marker.visible = false;
    this.marker.renderOrder = 3;
    this.scene.add(this.marker);
  }

  targetVisible(t) {
    return !this.hiddenLayers.has(t.layer) && !this.hiddenRegions.has(t.region) && !this.hiddenKinds.has(t.kind);
  }

  applyVisibility() {
    for (const g of this.cloudGroups) g.obj.visible = !this.hiddenLayers.has(g.layer);
    for (const g of this.pathGroups) {
      const on = this.targetVisible(g);
      g.line.visible = on;
      g.dots.visible = on;
      g.axes.visible = on && this.showAxes;
    }
    if (this.selected >= 0 && !this.targetVisible(this.targets[this.selected])) this.select(-1);
    this.map.draw((i) => this.pointColor(i), this.hiddenLayers, $('uncovered')?.checked ?? false);
    this.render();
  }

  frame() {
    const c = this.box.getCenter(new THREE.Vector3());
    const r = this.box.getSize(new THREE.Vector3()).length() / 2 || 1;
    const d = (0.85 * r) / Math.sin((this.camera.fov * Math.PI) / 360);
    this.camera.position.copy(c).add(new THREE.Vector3(0.75, -0.95, 0.55).normalize().multiplyScalar(d));
    this.camera.near = d / 1000;
    this.camera.far = d * 10;
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(c);
    this.controls.update();
    this.render();
  }

  // Client (CSS pixel) coordinates of target j in the 3D view, or null when off screen/hidden.
  screenOf(j) {
    const t = this.targets[j];
    if (!t || !this.targetVisible(t)) return null;
    const v = t.p.clone().project(this.camera);
    if (v.z < -1 || v.z > 1) return null;
    const r = this.renderer.domElement.getBoundingClientRect();
    return { x: r.left + ((v.x + 1) / 2) * r.width, y: r.top + ((1 - v.y) / 2) * r.height };
  }

  pick(x, y) {
    let best = -1, bestD = 10;  // pixels
    for (let j = 0; j < this.targets.length; ++j) {
      const s = this.screenOf(j);
      if (!s) continue;
      const d = Math.hypot(s.x - x, s.y - y);
      if (d < bestD) { bestD = d; best = j; }
    }
    this.select(best);
  }

  select(j) {
    this.selected = j;
    const info = $('info');
    if (j < 0) {
      this.marker.visible = false;
      info.classList.add('empty');
      info.textContent = 'Click a target to inspect it.';
      this.render();
      return;
    }
    const t = this.targets[j];
    this.marker.geometry.setFromPoints([t.p]);
    this.marker.visible = true;
    const v3 = (a) => (Array.isArray(a) ? a.map((x) => fmtNum(x, 2)).join(', ') : '—');
    const rows = [
      ['index', String(t.index)], ['kind', t.kind], ['layer', String(t.layer)], ['region', String(t.region)],
      ['laser', t.laser === undefined ? '—' : t.laser ? 'on' : 'off'],
      ['speed', Number.isFinite(t.speed_mm_s) ? `${fmtNum(t.speed_mm_s, 1)} mm/s` : '—'],
      ['position (robot, mm)', v3(t.position)], ['quaternion (w, x, y, z)', Array.isArray(t.quaternion) ? t.quaternion.map((x) => fmtNum(x, 4)).join(', ') : '—'],
      ['TCP / focal point (part, mm)', v3(t.position_part)], ['tool point Q (part, mm)', v3(t.tool_point_part)], ['tool axis (part)', Array.isArray(t.tool_axis_part) ? t.tool_axis_part.map((x) => fmtNum(x, 3)).join(', ') : '—'],
      ['joints (deg)', Array.isArray(t.joints_deg) ? t.joints_deg.map((x) => fmtNum(x, 2)).join(', ') : 'not computed'],
    ];
    info.classList.remove('empty');
    info.replaceChildren(el('h3', {}, `Target ${t.index}`),
      el('table', {}, ...rows.map(([k, v]) => el('tr', {}, el('th', {}, k), el('td', { 'data-key': k }, v)))));
    info.dataset.index = String(t.index);
    this.render();
  }

  legend() {
    const box = $('legend');
    box.replaceChildren();
    const swatch = (rgb, label) => el('span', { class: 'item' }, el('i', { style: `background:${css(rgb)}` }), label);
    if (this.mode === 'coverage') {
      box.append(el('b', {}, 'passes over a point: '), ...COVERAGE_CLASSES.map((c) => swatch(c.rgb, c.label)));
    } else if (this.mode === 'standoff') {
      const r = this.standoffRange;
      const stops = [-1, -0.5, 0, 0.5, 1].map((t) => `${css(standoffColor(t * r, r))} ${(t + 1) * 50}%`).join(',');
      box.append(el('b', {}, 'standoff error (mm, − near / + far): '), el('span', {}, fmtNum(-r, 2)),
        el('span', { class: 'bar', style: `background:linear-gradient(to right,${stops})` }), el('span', {}, `+${fmtNum(r, 2)}`));
    } else {
      const nSlices = new Set(this.cloud.slice ?? []).size;
      box.append(el('b', {}, `slice id (${nSlices} slices; colours as slices.ply): `),
        ...[0, 1, 2, 3, 4, 5].map((id) => swatch(sliceColor(id), String(id))), el('span', {}, '…'));
    }
    box.append(el('span', { class: 'sep' }, '|'), el('b', {}, 'path: '),
      ...Object.entries(KIND_COLORS).map(([k, c]) => el('span', { class: 'item' }, el('i', { class: 'line', style: `background:${c}` }), k)),
      el('span', { class: 'item' }, el('i', { class: 'line', style: 'background:#2446b8' }), 'tool axis'));
  }

  buildControls() {
    const sel = $('coloring');
    for (const [value, label, ok] of [['slice', 'slice', true], ['coverage', 'coverage count', !!this.cloud.coverage],
      ['standoff', 'standoff error', !!this.cloud.standoff]]) {
      const o = el('option', { value }, label + (ok ? '' : ' (not in this report)'));
      if (!ok) o.disabled = true;
      sel.append(o);
    }
    sel.addEventListener('change', () => { this.mode = sel.value; this.recolor(); });
    const uncovered = $('uncovered');
    uncovered.disabled = !this.cloud.coverage;
    uncovered.addEventListener('change', () => this.recolor());

    const toggles = (boxId, values, label, hidden) => {
      const box = $(boxId);
      for (const v of values) {
        const cb = el('input', { type: 'checkbox', 'data-value': String(v) });
        cb.checked = true;
        cb.addEventListener('change', () => {
          if (cb.checked) hidden.delete(v); else hidden.add(v);
          this.applyVisibility();
        });
        box.append(el('label', {}, cb, label(v)));
      }
    };
    const layers = new Set(this.cloudGroups.map((g) => g.layer));
    for (const t of this.targets) layers.add(t.layer);
    toggles('layers', [...layers].sort((a, b) => a - b), (k) => (k < 0 ? 'none' : String(k)), this.hiddenLayers);
    toggles('regions', [...new Set(this.targets.map((t) => t.region))].sort((a, b) => a - b), String, this.hiddenRegions);
    toggles('kinds', KINDS.filter((k) => this.targets.some((t) => t.kind === k)), (k) => k, this.hiddenKinds);
    $('axes').addEventListener('change', (e) => { this.showAxes = e.target.checked; this.applyVisibility(); });
    $('reset').addEventListener('click', () => this.frame());
    this.select(-1);
  }
}

function main() {
  const t0 = performance.now();
  const { plan, cloud } = loadData();
  // The verdict first: it must show even where the 3D view cannot start (no WebGL).
  renderVerdict(plan, $('verdict'));
  const t1 = performance.now();
  const v = new Viewer(plan, cloud);
  const t2 = performance.now();
  // For automated checks (tests/report/browser_test.mjs) and the curious: where a target is drawn.
  window.cleanpathViewer = {
    targets: v.targets.length,
    points: cloud.n,
    screenOf: (j) => v.screenOf(j),
    select: (j) => v.select(j),
    plan,  // as decoded from the page (data.js)
    renders: () => v.renders,
    timings_ms: { start: t0, decode: t1 - t0, build: t2 - t1 },
  };
  document.body.dataset.ready = '1';
}

main();
