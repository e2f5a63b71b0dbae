// mmplan plan viewer. Runs as an inline ES module after the vendored three.js has been imported
// into `THREE` (see viewer.html). World frame: z up, metres; times in seconds.
// The scene JSON (app/viewer/scene.py) gives per-frame world poses of the robot's bodies; every
// shape, skeleton point and the tool frame is a child of its body at a fixed local pose.

const $ = (id) => document.getElementById(id);
const JOINT_COLORS = ['#1f77b4', '#ff7f0e', '#2ca02c', '#d62728', '#9467bd', '#8c564b'];
const C = {
  requested: '#f28e2b', achieved: '#2f6db5', base: '#3a9a4a', obstacle: '#d04a4a',
  clearance: '#7a4fb0', v: '#2f6db5', omega: '#c2543a', grid: '#c9d1d9',
};
const DEG = 180 / Math.PI;

// ---------- small helpers ----------
const fmt = (x, digits = 2) => (x == null || !isFinite(x) ? '–' : Number(x).toFixed(digits));
const shortJoint = (name) => name.replace(/_joint$/, '');
function lowerBound(arr, t) { // last index i with arr[i] <= t (0 when t < arr[0])
  let lo = 0, hi = arr.length - 1;
  if (t <= arr[0]) return 0;
  if (t >= arr[hi]) return hi;
  while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (arr[mid] <= t) lo = mid; else hi = mid; }
  return lo;
}
function nearest(arr, t) {
  const i = lowerBound(arr, t);
  return i + 1 < arr.length && Math.abs(arr[i + 1] - t) < Math.abs(arr[i] - t) ? i + 1 : i;
}
function niceStep(span, count) {
  const raw = span / Math.max(1, count);
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const r = raw / mag;
  return (r < 1.5 ? 1 : r < 3 ? 2 : r < 7 ? 5 : 10) * mag;
}
function ticks(lo, hi, count) {
  const step = niceStep(hi - lo || 1, count);
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-6; v += step) {
    out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  }
  return { values: out, step };
}
const tickText = (v, step) => v.toFixed(Math.max(0, -Math.floor(Math.log10(step) + 1e-9)));

// ---------- 2-D plots (canvas) with a time cursor ----------
class Plot {
  // spec: {title, yLabel, y2Label?, lines: [{label, color, t, y, axis?, step?, dash?}],
  //        hlines: [{y, label, color, axis?}], yMin?, yMax?, note?}
  constructor(box, spec, onSeek) {
    this.spec = spec;
    this.onSeek = onSeek;
    box.innerHTML = '';
    const head = document.createElement('div');
    head.className = 'plot-head';
    const title = document.createElement('span');
    title.className = 'plot-title';
    title.textContent = spec.title;
    head.appendChild(title);
    for (const line of spec.lines.filter((l) => l.label)) {
      const item = document.createElement('span');
      item.className = 'plot-key';
      item.innerHTML = '<i></i>';
      item.firstChild.style.borderTopColor = line.color;
      if (line.dash) item.firstChild.style.borderTopStyle = 'dashed';
      item.append(line.label);
      head.appendChild(item);
    }
    box.appendChild(head);
    this.wrap = document.createElement('div');
    this.wrap.className = 'plot-canvas';
    box.appendChild(this.wrap);
    this.base = document.createElement('canvas');
    this.over = document.createElement('canvas');
    this.over.className = 'overlay';
    this.wrap.append(this.base, this.over);
    this.cursorT = null;
    const seek = (ev) => {
      if (!this.frame) return;
      const r = this.over.getBoundingClientRect();
      const x = ev.clientX - r.left;
      const f = this.frame;
      const t = f.t0 + ((x - f.left) / f.w) * (f.t1 - f.t0);
      this.onSeek(Math.min(f.t1, Math.max(f.t0, t)));
    };
    this.over.addEventListener('pointerdown', (ev) => {
      this.over.setPointerCapture(ev.pointerId); this.dragging = true; seek(ev);
    });
    this.over.addEventListener('pointermove', (ev) => { if (this.dragging) seek(ev); });
    this.over.addEventListener('pointerup', () => { this.dragging = false; });
  }

  ranges() {
    const s = this.spec;
    const axes = { left: [Infinity, -Infinity], right: [Infinity, -Infinity] };
    let t0 = Infinity, t1 = -Infinity;
    for (const line of s.lines) {
      const a = axes[line.axis || 'left'];
      for (let i = 0; i < line.y.length; i++) {
        const v = line.y[i];
        if (v == null || !isFinite(v)) continue;
        if (v < a[0]) a[0] = v;
        if (v > a[1]) a[1] = v;
      }
      t0 = Math.min(t0, line.t[0]);
      t1 = Math.max(t1, line.t[line.t.length - 1]);
    }
    for (const h of s.hlines || []) {
      if (h.fit === false) continue;
      const a = axes[h.axis || 'left'];
      a[0] = Math.min(a[0], h.y); a[1] = Math.max(a[1], h.y);
    }
    for (const a of Object.values(axes)) {
      if (!isFinite(a[0])) { a[0] = 0; a[1] = 1; }
      if (a[1] - a[0] < 1e-9) { a[0] -= 0.5; a[1] += 0.5; }
      const pad = 0.06 * (a[1] - a[0]);
      a[0] -= pad; a[1] += pad;
    }
    if (s.symmetric) { // zero at the same height on both axes (signed commands)
      for (const a of Object.values(axes)) { const m = Math.max(-a[0], a[1]); a[0] = -m; a[1] = m; }
    }
    if (s.yMin != null) axes.left[0] = Math.min(axes.left[0], s.yMin);
    if (s.y2Min != null) axes.right[0] = Math.min(axes.right[0], s.y2Min);
    return { axes, t0, t1 };
  }

  draw() {
    const dpr = window.devicePixelRatio || 1;
    const W = this.wrap.clientWidth, H = this.wrap.clientHeight;
    for (const c of [this.base, this.over]) {
      c.width = Math.round(W * dpr); c.height = Math.round(H * dpr);
      c.style.width = W + 'px'; c.style.height = H + 'px';
    }
    const g = this.base.getContext('2d');
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, W, H);
    const s = this.spec;
    const hasRight = s.lines.some((l) => l.axis === 'right');
    const left = 58, right = hasRight ? 58 : 14, top = 10, bottom = 34;
    const w = W - left - right, h = H - top - bottom;
    if (w < 20 || h < 20) return;
    if (s.note) {
      g.fillStyle = '#6b7785'; g.font = '13px system-ui, sans-serif'; g.textAlign = 'center';
      g.fillText(s.note, W / 2, H / 2);
      this.frame = null;
      return;
    }
    const { axes, t0, t1 } = this.ranges();
    this.frame = { left, top, w, h, t0, t1, axes };
    const X = (t) => left + ((t - t0) / (t1 - t0 || 1)) * w;
    const Y = (v, axis) => {
      const a = axes[axis || 'left'];
      return top + h - ((v - a[0]) / (a[1] - a[0])) * h;
    };
    this.X = X; this.Y = Y;
    g.font = '11px system-ui, sans-serif';
    g.lineWidth = 1;
    // grid and ticks
    const xt = ticks(t0, t1, Math.max(2, Math.floor(w / 70)));
    const yt = ticks(axes.left[0], axes.left[1], Math.max(2, Math.floor(h / 36)));
    g.strokeStyle = '#e3e8ee'; g.fillStyle = '#4d5966';
    g.textAlign = 'center'; g.textBaseline = 'top';
    for (const v of xt.values) {
      const x = X(v);
      g.beginPath(); g.moveTo(x, top); g.lineTo(x, top + h); g.stroke();
      g.fillText(tickText(v, xt.step), x, top + h + 4);
    }
    g.textAlign = 'right'; g.textBaseline = 'middle';
    for (const v of yt.values) {
      const y = Y(v);
      g.beginPath(); g.moveTo(left, y); g.lineTo(left + w, y); g.stroke();
      g.fillText(tickText(v, yt.step), left - 5, y);
    }
    if (hasRight) {
      const rt = ticks(axes.right[0], axes.right[1], Math.max(2, Math.floor(h / 36)));
      g.textAlign = 'left';
      for (const v of rt.values) g.fillText(tickText(v, rt.step), left + w + 5, Y(v, 'right'));
    }
    g.strokeStyle = '#9aa5b1';
    g.strokeRect(left + 0.5, top + 0.5, w, h);
    // axis labels (with units)
    g.fillStyle = '#33404d'; g.textAlign = 'center'; g.textBaseline = 'bottom';
    g.fillText('time (s)', left + w / 2, H - 2);
    g.save(); g.translate(12, top + h / 2); g.rotate(-Math.PI / 2);
    g.textBaseline = 'middle'; g.fillText(s.yLabel, 0, 0); g.restore();
    if (hasRight) {
      g.save(); g.translate(W - 10, top + h / 2); g.rotate(Math.PI / 2);
      g.textBaseline = 'middle'; g.fillText(s.y2Label, 0, 0); g.restore();
    }
    g.save();
    g.beginPath(); g.rect(left, top, w, h); g.clip();
    for (const hl of s.hlines || []) {
      g.strokeStyle = hl.color || '#7d8894'; g.setLineDash([5, 4]); g.lineWidth = 1.2;
      const y = Y(hl.y, hl.axis);
      g.beginPath(); g.moveTo(left, y); g.lineTo(left + w, y); g.stroke();
      if (hl.label) { // labels of the right axis' lines go to the right
        g.setLineDash([]); g.fillStyle = hl.color || '#7d8894';
        const onRight = hl.axis === 'right';
        g.textAlign = onRight ? 'right' : 'left';
        g.textBaseline = y < top + 14 ? 'top' : 'bottom';
        g.fillText(hl.label, onRight ? left + w - 4 : left + 4, y + (y < top + 14 ? 2 : -2));
      }
    }
    for (const line of s.lines) {
      g.strokeStyle = line.color; g.lineWidth = line.width || 1.6;
      g.setLineDash(line.dash || []);
      g.beginPath();
      let started = false, prevY = null;
      for (let i = 0; i < line.t.length; i++) {
        const v = line.y[i];
        if (v == null || !isFinite(v)) { started = false; continue; }
        const x = X(line.t[i]), y = Y(v, line.axis);
        if (!started) { g.moveTo(x, y); started = true; } else {
          if (line.step) g.lineTo(x, prevY); // zero-order hold: the value holds until the next
          g.lineTo(x, y);
        }
        prevY = y;
      }
      g.stroke();
    }
    g.restore();
    g.setLineDash([]);
    this.setCursor(this.cursorT);
  }

  setCursor(t) {
    this.cursorT = t;
    const dpr = window.devicePixelRatio || 1;
    const g = this.over.getContext('2d');
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, this.over.width, this.over.height);
    if (t == null || !this.frame) return;
    const f = this.frame;
    const x = this.X(t);
    g.strokeStyle = '#1b2631'; g.lineWidth = 1;
    g.beginPath(); g.moveTo(x, f.top); g.lineTo(x, f.top + f.h); g.stroke();
    for (const line of this.spec.lines) {
      const i = line.step ? lowerBound(line.t, t) : nearest(line.t, t);
      const v = line.y[i];
      if (v == null || !isFinite(v)) continue;
      g.fillStyle = line.color;
      g.beginPath(); g.arc(x, this.Y(v, line.axis), 3, 0, 2 * Math.PI); g.fill();
    }
  }
}

// ---------- 3-D: camera control (orbit about a target, z up) ----------
class OrbitCamera {
  constructor(camera, dom, onChange) {
    this.camera = camera; this.dom = dom; this.onChange = onChange;
    this.target = new THREE.Vector3();
    this.azimuth = -0.9; this.elevation = 0.5; this.distance = 6;
    let mode = null, lastX = 0, lastY = 0;
    dom.addEventListener('contextmenu', (e) => e.preventDefault());
    dom.addEventListener('pointerdown', (e) => {
      dom.setPointerCapture(e.pointerId);
      mode = e.button === 2 || e.button === 1 || e.shiftKey ? 'pan' : 'rotate';
      lastX = e.clientX; lastY = e.clientY;
    });
    dom.addEventListener('pointermove', (e) => {
      if (!mode) return;
      const dx = e.clientX - lastX, dy = e.clientY - lastY;
      lastX = e.clientX; lastY = e.clientY;
      if (mode === 'rotate') {
        this.azimuth -= dx * 0.006;
        this.elevation = Math.min(1.55, Math.max(-0.2, this.elevation + dy * 0.006));
      } else {
        const scale = this.distance * 0.0016;
        const right = new THREE.Vector3().setFromMatrixColumn(camera.matrix, 0);
        const up = new THREE.Vector3().setFromMatrixColumn(camera.matrix, 1);
        this.target.addScaledVector(right, -dx * scale).addScaledVector(up, dy * scale);
      }
      this.update();
    });
    dom.addEventListener('pointerup', () => { mode = null; });
    dom.addEventListener('wheel', (e) => {
      e.preventDefault();
      this.distance = Math.min(200, Math.max(0.3, this.distance * Math.exp(e.deltaY * 0.001)));
      this.update();
    }, { passive: false });
  }
  update() {
    const ce = Math.cos(this.elevation);
    this.camera.position.set(
      this.target.x + this.distance * ce * Math.cos(this.azimuth),
      this.target.y + this.distance * ce * Math.sin(this.azimuth),
      this.target.z + this.distance * Math.sin(this.elevation));
    this.camera.up.set(0, 0, 1);
    this.camera.lookAt(this.target);
    this.camera.updateMatrixWorld();
    this.onChange();
  }
}

// ---------- the scene ----------
function material(color, opts = {}) {
  return new THREE.MeshStandardMaterial({ color, roughness: 0.55, metalness: 0.1, ...opts });
}
function setPose(obj, p) { // p = [x, y, z, qx, qy, qz, qw]
  obj.position.set(p[0], p[1], p[2]);
  obj.quaternion.set(p[3], p[4], p[5], p[6]);
}
function shapeGeometry(s) {
  if (s.kind === 'box') return new THREE.BoxGeometry(s.size[0], s.size[1], s.size[2]);
  if (s.kind === 'sphere') return new THREE.SphereGeometry(s.radius, 24, 16);
  // URDF cylinders and capsules run along local z; three.js builds them along y
  const geo = s.kind === 'capsule'
    ? new THREE.CapsuleGeometry(s.radius, s.length, 6, 24)
    : new THREE.CylinderGeometry(s.radius, s.radius, s.length, 32);
  geo.rotateX(Math.PI / 2);
  return geo;
}
const DEFAULT_RGBA = [0.9, 0.9, 0.9, 1]; // Pinocchio's colour of a shape without a material
function shapeColor(s) {
  const isDefault = s.rgba.every((v, i) => Math.abs(v - DEFAULT_RGBA[i]) < 1e-3);
  if (isDefault) return new THREE.Color(s.body === 0 ? '#8e979f' : '#b9cbe0');
  return new THREE.Color().setRGB(s.rgba[0], s.rgba[1], s.rgba[2], THREE.SRGBColorSpace);
}
function polyline(points, color, opts = {}) {
  const geo = new THREE.BufferGeometry().setFromPoints(points.map((p) => new THREE.Vector3(...p)));
  const mat = opts.dashed
    ? new THREE.LineDashedMaterial({ color, dashSize: opts.dash || 0.03, gapSize: opts.gap || 0.02,
      depthTest: opts.depthTest !== false, transparent: true, opacity: opts.opacity || 1 })
    : new THREE.LineBasicMaterial({ color, depthTest: opts.depthTest !== false,
      transparent: true, opacity: opts.opacity || 1 });
  const line = new THREE.Line(geo, mat);
  if (opts.dashed) line.computeLineDistances();
  if (opts.order) line.renderOrder = opts.order;
  return line;
}
function tube(points, color, radius) {
  if (points.length < 2) return new THREE.Group();
  const curve = new THREE.CatmullRomCurve3(points.map((p) => new THREE.Vector3(...p)));
  const geo = new THREE.TubeGeometry(curve, Math.min(4000, points.length * 4), radius, 8, false);
  return new THREE.Mesh(geo, material(color, { roughness: 0.4 }));
}

function bounds(scene) {
  const pts = [...scene.paths.achieved, ...(scene.paths.requested || []),
    ...scene.paths.base.map((p) => [p[0], p[1], 0])];
  for (const ob of scene.obstacles) pts.push(ob.center);
  const lo = [Infinity, Infinity, 0], hi = [-Infinity, -Infinity, 1.2];
  for (const p of pts) for (let k = 0; k < 3; k++) {
    lo[k] = Math.min(lo[k], p[k]); hi[k] = Math.max(hi[k], p[k]);
  }
  return { lo, hi };
}

function floorGrid({ lo, hi }) {
  const group = new THREE.Group();
  const x0 = Math.floor(lo[0] - 1.5), x1 = Math.ceil(hi[0] + 1.5);
  const y0 = Math.floor(lo[1] - 1.5), y1 = Math.ceil(hi[1] + 1.5);
  const minor = [], major = [];
  for (let x = x0; x <= x1 + 1e-9; x += 0.25) {
    (Math.abs(x - Math.round(x)) < 1e-9 ? major : minor).push(x, y0, 0, x, y1, 0);
  }
  for (let y = y0; y <= y1 + 1e-9; y += 0.25) {
    (Math.abs(y - Math.round(y)) < 1e-9 ? major : minor).push(x0, y, 0, x1, y, 0);
  }
  for (const [arr, color] of [[minor, '#dde3e9'], [major, '#b4bec8']]) {
    const geo = new THREE.BufferGeometry();
    geo.setAttribute('position', new THREE.Float32BufferAttribute(arr, 3));
    group.add(new THREE.LineSegments(geo, new THREE.LineBasicMaterial({ color })));
  }
  const floor = new THREE.Mesh(new THREE.PlaneGeometry(x1 - x0, y1 - y0),
    new THREE.MeshStandardMaterial({ color: '#f4f6f8', roughness: 1 }));
  floor.position.set((x0 + x1) / 2, (y0 + y1) / 2, -0.001);
  group.add(floor);
  const axes = new THREE.AxesHelper(0.4); // world frame: x red, y green, z blue
  axes.position.z = 0.002;
  group.add(axes);
  return group;
}

function obstacleMesh(ob) {
  let geo;
  if (ob.shape === 'box') geo = new THREE.BoxGeometry(...ob.size);
  else if (ob.shape === 'sphere') geo = new THREE.SphereGeometry(ob.radius, 32, 20);
  else { geo = new THREE.CylinderGeometry(ob.radius, ob.radius, ob.height, 40); geo.rotateX(Math.PI / 2); }
  const group = new THREE.Group();
  group.add(new THREE.Mesh(geo, material(C.obstacle, { transparent: true, opacity: 0.35,
    depthWrite: false })));
  group.add(new THREE.LineSegments(new THREE.EdgesGeometry(geo, 20),
    new THREE.LineBasicMaterial({ color: '#9c2f2f' })));
  group.position.set(...ob.center);
  if (ob.shape === 'box' && ob.yaw) group.rotation.z = ob.yaw;
  return group;
}

function footprintGhosts(scene) { // the base's outline at a few instants of the plan
  const group = new THREE.Group();
  const poses = scene.paths.base;
  const [sx, sy] = scene.footprint.size_xy_m, [cx, cy] = scene.footprint.center_xy_m;
  const corners = [[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]]
    .map(([a, b]) => [cx + a * sx / 2, cy + b * sy / 2]);
  const count = Math.min(8, poses.length);
  for (let k = 0; k < count; k++) {
    const [x, y, phi] = poses[Math.round((k * (poses.length - 1)) / Math.max(1, count - 1))];
    const c = Math.cos(phi), s = Math.sin(phi);
    group.add(polyline(corners.map(([u, v]) => [x + c * u - s * v, y + s * u + c * v, 0.002]),
      C.base, { opacity: 0.45 }));
  }
  return group;
}

class Robot {
  constructor(scene) {
    this.scene = scene;
    this.root = new THREE.Group();
    this.bodies = scene.bodies.map(() => new THREE.Group());
    this.bodies.forEach((b) => this.root.add(b));
    for (const s of scene.shapes) {
      const mesh = new THREE.Mesh(shapeGeometry(s), material(shapeColor(s)));
      setPose(mesh, s.pose);
      mesh.name = s.name;
      this.bodies[s.body].add(mesh);
    }
    // link origins, drawn as a skeleton when the URDF has no shapes
    this.points = scene.skeleton.points.map((p) => {
      const o = new THREE.Object3D();
      setPose(o, p.pose);
      this.bodies[p.body].add(o);
      return o;
    });
    this.skeleton = scene.shapes.length === 0;
    if (this.skeleton) {
      const jointMat = material('#34495e');
      this.points.forEach((o) => o.add(new THREE.Mesh(new THREE.SphereGeometry(0.035, 20, 14),
        jointMat)));
      this.bones = scene.skeleton.edges.map(() => {
        const m = new THREE.Mesh(new THREE.CylinderGeometry(0.022, 0.022, 1, 16),
          material('#7f9bb8'));
        this.root.add(m);
        return m;
      });
    }
    this.tool = new THREE.Object3D();
    setPose(this.tool, scene.tool.pose);
    this.bodies[scene.tool.body].add(this.tool);
    this.tool.add(new THREE.AxesHelper(0.12));
    // base outline on the floor, with a heading arrow
    const fp = scene.footprint;
    const [sx, sy] = fp.size_xy_m, [cx, cy] = fp.center_xy_m;
    const z = 0.004;
    const outline = polyline([[cx - sx / 2, cy - sy / 2, z], [cx + sx / 2, cy - sy / 2, z],
      [cx + sx / 2, cy + sy / 2, z], [cx - sx / 2, cy + sy / 2, z], [cx - sx / 2, cy - sy / 2, z],
    ], '#2d3a46');
    this.bodies[0].add(outline);
    const arrow = new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(cx, cy, z),
      sx * 0.45, '#2d3a46', 0.08, 0.06);
    this.bodies[0].add(arrow);
  }

  setBodyPoses(posesA, posesB, alpha) {
    const qa = new THREE.Quaternion(), qb = new THREE.Quaternion();
    this.bodies.forEach((body, i) => {
      const a = posesA[i], b = posesB[i];
      body.position.set(a[0] + alpha * (b[0] - a[0]), a[1] + alpha * (b[1] - a[1]),
        a[2] + alpha * (b[2] - a[2]));
      qa.set(a[3], a[4], a[5], a[6]); qb.set(b[3], b[4], b[5], b[6]);
      body.quaternion.slerpQuaternions(qa, qb, alpha);
    });
    this.root.updateMatrixWorld(true);
    if (this.skeleton) this.updateBones();
  }

  updateBones() {
    const up = new THREE.Vector3(0, 1, 0);
    this.scene.skeleton.edges.forEach(([i, j], k) => {
      const a = new THREE.Vector3().setFromMatrixPosition(this.points[i].matrixWorld);
      const b = new THREE.Vector3().setFromMatrixPosition(this.points[j].matrixWorld);
      const d = b.clone().sub(a);
      const len = d.length();
      const bone = this.bones[k];
      bone.visible = len > 1e-4;
      if (!bone.visible) return;
      bone.position.copy(a).addScaledVector(d, 0.5);
      bone.scale.set(1, len, 1);
      bone.quaternion.setFromUnitVectors(up, d.normalize());
    });
  }

  toolWorld() {
    const p = new THREE.Vector3().setFromMatrixPosition(this.tool.matrixWorld);
    return [p.x, p.y, p.z];
  }
  baseWorld() { return this.bodies[0].position; }
}

// ---------- the page ----------
function header(scene) {
  const m = scene.metrics || {};
  const s = scene.series;
  const chip = $('status');
  chip.textContent = scene.status || 'unknown';
  chip.className = 'chip ' + (String(scene.status).startsWith('solved') ? 'ok' : 'bad');
  const n = scene.frames.sample.length ? scene.frames.sample[scene.frames.sample.length - 1] + 1 : 0;
  const facts = [
    ['robot', scene.robot],
    ['samples', `${n} over ${fmt(s.t_s[s.t_s.length - 1] - s.t_s[0], 2)} s`],
    ['plan', scene.cyclic ? 'cyclic (laps repeat)' : 'open (rest to rest)'],
  ];
  if (m.position_error_norm_max_m != null) facts.push(['max position error', `${fmt(1e3 * m.position_error_norm_max_m, 3)} mm`]);
  if (m.orientation_error_max_deg != null) facts.push(['max orientation error', `${fmt(m.orientation_error_max_deg, 3)} deg`]);
  if (m.clearance_min_m != null) facts.push(['min clearance', `${fmt(1e3 * m.clearance_min_m, 1)} mm` + (m.clearance_pair ? ` (${[].concat(m.clearance_pair).join(' – ')})` : '')]);
  if (m.base_path_length_m != null) facts.push(['base path', `${fmt(m.base_path_length_m, 2)} m`]);
  const sv = scene.solver || {};
  if (sv.iterations != null) facts.push(['solver', `${sv.iterations} it, ${fmt((sv.build_time_s || 0) + (sv.solve_time_s || 0), 2)} s`]);
  if (scene.plan_id) facts.push(['plan_id', scene.plan_id]);
  $('facts').innerHTML = '';
  for (const [k, v] of facts) {
    const el = document.createElement('span');
    el.className = 'fact';
    el.innerHTML = '<b></b> <span></span>';
    el.firstChild.textContent = k;
    el.lastChild.textContent = v;
    $('facts').appendChild(el);
  }
  $('message').textContent = scene.message || '';
}

function jointTable(scene) {
  const tbody = $('joints');
  tbody.innerHTML = '';
  return scene.joint_names.map((name, j) => {
    const tr = document.createElement('tr');
    tr.innerHTML = `<td><i style="background:${JOINT_COLORS[j % 6]}"></i></td><td class="jn"></td>`
      + '<td class="num"></td><td class="bar"><div><span></span></div></td>';
    tr.children[1].textContent = shortJoint(name);
    tbody.appendChild(tr);
    return { value: tr.children[2], mark: tr.querySelector('.bar span') };
  });
}

function buildPlots(scene, seek) {
  const s = scene.series;
  const plots = [];
  const tol = scene.tolerances;
  const err = { title: 'Tracking error', yLabel: 'position error (mm)', lines: [], hlines: [],
    yMin: 0, y2Min: 0 };
  if (s.position_error_mm) {
    err.lines.push({ label: 'position |p − p_req|', color: C.achieved, t: s.t_s, y: s.position_error_mm });
    if (tol) err.hlines.push({ y: tol.position_mm, label: `tolerance ${fmt(tol.position_mm, 2)} mm`, color: C.achieved });
  }
  if (s.orientation_error_deg) {
    err.y2Label = 'orientation error (deg)';
    err.lines.push({ label: 'orientation', color: C.requested, t: s.t_s, y: s.orientation_error_deg, axis: 'right' });
    if (tol) err.hlines.push({ y: tol.orientation_deg, axis: 'right', label: `${fmt(tol.orientation_deg, 2)} deg`, color: C.requested });
  }
  if (!err.lines.length) err.note = 'load the request too to see the tracking error';
  plots.push(['plot-error', err]);

  const lim = scene.limits;
  const joints = { title: 'Joint positions against their limits', yLabel: 'joint angle (deg)',
    lines: scene.joint_names.map((name, j) => ({ label: shortJoint(name), color: JOINT_COLORS[j % 6],
      t: s.t_s, y: s.q_rad.map((row) => row[j] * DEG) })), hlines: [] };
  if (lim) {
    const uniq = new Set([...lim.q_min_rad, ...lim.q_max_rad].map((v) => v.toFixed(6)));
    if (uniq.size <= 2) {
      joints.hlines.push({ y: lim.q_max_rad[0] * DEG, label: `limit ${fmt(lim.q_max_rad[0] * DEG, 0)} deg` },
        { y: lim.q_min_rad[0] * DEG, label: `limit ${fmt(lim.q_min_rad[0] * DEG, 0)} deg` });
    } else {
      lim.q_min_rad.forEach((lo, j) => joints.hlines.push(
        { y: lo * DEG, color: JOINT_COLORS[j % 6] }, { y: lim.q_max_rad[j] * DEG, color: JOINT_COLORS[j % 6] }));
    }
  }
  plots.push(['plot-joints', joints]);

  const base = { title: 'Base commands (held until the next sample)', yLabel: 'forward speed v (m/s)',
    y2Label: 'turn rate ω (rad/s)', lines: [
      { label: 'v', color: C.v, t: s.t_s, y: s.base_cmd.map((r) => r[0]), step: true },
      { label: 'ω', color: C.omega, t: s.t_s, y: s.base_cmd.map((r) => r[1]), step: true, axis: 'right' },
    ], hlines: [{ y: 0, color: '#aab4be', fit: false }], symmetric: true };
  plots.push(['plot-base', base]);

  const clear = { title: 'Clearance', yLabel: 'clearance (mm)', lines: [], hlines: [], yMin: 0 };
  if (s.clearance_m) {
    clear.lines.push({ label: 'smallest distance', color: C.clearance, t: s.t_s,
      y: s.clearance_m.map((v) => 1e3 * v) });
    clear.hlines.push({ y: 0, label: 'contact', color: C.obstacle });
    if (scene.clearance_margin_m != null) {
      const mm = 1e3 * scene.clearance_margin_m;
      clear.hlines.push({ y: mm, label: `margin ${fmt(mm, 0)} mm`, color: C.clearance });
    }
  } else {
    clear.note = 'this plan carries no clearance figures';
  }
  plots.push(['plot-clearance', clear]);
  return plots.map(([id, spec]) => new Plot($(id), spec, seek));
}

function start(scene) {
  document.body.classList.add('loaded');
  header(scene);
  $('key-requested').hidden = !scene.paths.requested;
  $('key-obstacles').hidden = scene.obstacles.length === 0;
  const frames = scene.frames;
  const s = scene.series;
  const t0 = frames.t_s[0], t1 = frames.t_s[frames.t_s.length - 1];
  const period = Math.max(1e-6, t1 - t0);
  const state = { t: t0, lap: 1, playing: false, speed: 1, follow: false };

  // 3-D
  const canvas = $('view3d');
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  const world = new THREE.Scene();
  world.background = new THREE.Color('#eef1f4');
  world.add(new THREE.HemisphereLight('#ffffff', '#8a8f96', 1.6));
  const sun = new THREE.DirectionalLight('#ffffff', 1.8);
  sun.position.set(3, -4, 6);
  world.add(sun);
  const box = bounds(scene);
  world.add(floorGrid(box));
  // the base's path shows through the robot (as a floor marking would in a top view)
  world.add(polyline(scene.paths.base.map((p) => [p[0], p[1], 0.003]), C.base,
    { depthTest: false, order: 5 }));
  world.add(footprintGhosts(scene));
  world.add(tube(scene.paths.achieved, C.achieved, 0.004));
  if (scene.paths.requested) {
    // drawn last and through everything, so the request stays visible over the achieved path
    world.add(polyline(scene.paths.requested, C.requested,
      { dashed: true, dash: 0.025, gap: 0.015, depthTest: false, order: 10 }));
  }
  for (const ob of scene.obstacles) world.add(obstacleMesh(ob));
  const robot = new Robot(scene);
  world.add(robot.root);
  const target = new THREE.Mesh(new THREE.SphereGeometry(0.014, 16, 12),
    new THREE.MeshBasicMaterial({ color: C.requested, depthTest: false }));
  target.renderOrder = 11;
  target.visible = !!scene.paths.requested;
  world.add(target);

  const camera = new THREE.PerspectiveCamera(40, 1, 0.02, 500);
  let dirty = true;
  const orbit = new OrbitCamera(camera, canvas, () => { dirty = true; });
  const center = new THREE.Vector3((box.lo[0] + box.hi[0]) / 2, (box.lo[1] + box.hi[1]) / 2,
    Math.max(0.5, (box.lo[2] + box.hi[2]) / 2));
  const radius = Math.max(1.5, 0.5 * Math.hypot(box.hi[0] - box.lo[0], box.hi[1] - box.lo[1],
    box.hi[2] - box.lo[2]));
  const home = () => {
    orbit.target.copy(center); orbit.distance = radius * 2.6;
    orbit.azimuth = -2.2; orbit.elevation = 0.55; orbit.update();
  };
  const top = () => { // x to the right, y up, as on a floor plan
    orbit.target.copy(center); orbit.distance = radius * 3;
    orbit.azimuth = -Math.PI / 2; orbit.elevation = 1.55; orbit.update();
  };

  function resize() {
    const w = canvas.clientWidth, h = canvas.clientHeight;
    renderer.setSize(w, h, false);
    camera.aspect = w / Math.max(1, h);
    camera.updateProjectionMatrix();
    dirty = true;
  }

  // read-outs
  const jointRows = jointTable(scene);
  const plots = buildPlots(scene, (t) => { setTime(t, true); });

  function requestedAt(t) { // the request's position at t, linear between its samples
    const ts = scene.paths.requested_t_s, ps = scene.paths.requested;
    const i = lowerBound(ts, t), j = Math.min(i + 1, ts.length - 1);
    const a = ts[j] > ts[i] ? Math.min(1, Math.max(0, (t - ts[i]) / (ts[j] - ts[i]))) : 0;
    return [0, 1, 2].map((k) => ps[i][k] + a * (ps[j][k] - ps[i][k]));
  }
  function sampleAt(t) { return nearest(s.t_s, t); }
  function setTime(t, fromUser = false) {
    state.t = Math.min(t1, Math.max(t0, t));
    if (fromUser) pause();
    const k = lowerBound(frames.t_s, state.t);
    const k2 = Math.min(k + 1, frames.t_s.length - 1);
    const span = frames.t_s[k2] - frames.t_s[k];
    const alpha = span > 0 ? (state.t - frames.t_s[k]) / span : 0;
    robot.setBodyPoses(frames.body_poses[k], frames.body_poses[k2], alpha);
    if (scene.paths.requested) target.position.set(...requestedAt(state.t));
    if (state.follow) {
      const b = robot.baseWorld();
      orbit.target.set(b.x, b.y, Math.max(0.5, orbit.target.z));
      orbit.update();
    }
    readouts();
    for (const p of plots) p.setCursor(state.t);
    $('slider').value = String(state.t);
    dirty = true;
  }

  function readouts() {
    const i = sampleAt(state.t);
    const ih = lowerBound(s.t_s, state.t); // commands hold from their sample to the next
    $('t-now').textContent = fmt(state.t, 2);
    $('t-end').textContent = fmt(t1, 2);
    $('lap').textContent = scene.cyclic ? `lap ${state.lap}` : '';
    $('ro-pos').textContent = s.position_error_mm ? fmt(s.position_error_mm[i], 3) : '–';
    $('ro-ori').textContent = s.orientation_error_deg ? fmt(s.orientation_error_deg[i], 3) : '–';
    $('ro-clear').textContent = s.clearance_m ? fmt(1e3 * s.clearance_m[i], 1)
      : (scene.metrics && scene.metrics.clearance_min_m != null ? `min ${fmt(1e3 * scene.metrics.clearance_min_m, 1)}` : '–');
    const pose = s.base_pose[i];
    const headingDeg = ((((pose[2] * DEG + 180) % 360) + 360) % 360) - 180;
    $('ro-base').textContent = `${fmt(pose[0], 3)}, ${fmt(pose[1], 3)} m · ${fmt(headingDeg, 1)}°`;
    $('ro-cmd').textContent = `${fmt(s.base_cmd[ih][0], 3)} m/s · ${fmt(s.base_cmd[ih][1], 3)} rad/s`;
    const lim = scene.limits;
    jointRows.forEach((row, j) => {
      const q = s.q_rad[i][j];
      row.value.textContent = `${fmt(q * DEG, 1)}°`;
      if (lim) {
        const frac = (q - lim.q_min_rad[j]) / (lim.q_max_rad[j] - lim.q_min_rad[j]);
        row.mark.style.left = `${Math.min(100, Math.max(0, 100 * frac))}%`;
        row.mark.className = frac < 0.05 || frac > 0.95 ? 'near' : '';
      }
    });
  }

  // transport
  const slider = $('slider');
  slider.min = String(t0); slider.max = String(t1); slider.step = 'any';
  slider.addEventListener('input', () => setTime(parseFloat(slider.value), true));
  const playBtn = $('play');
  function play() {
    if (!scene.cyclic && state.t >= t1 - 1e-9) { state.t = t0; }
    state.playing = true; playBtn.classList.add('playing'); playBtn.title = 'pause (space)';
    lastWall = null;
  }
  function pause() { state.playing = false; playBtn.classList.remove('playing'); playBtn.title = 'play (space)'; }
  playBtn.addEventListener('click', () => (state.playing ? pause() : play()));
  $('speed').addEventListener('change', (e) => { state.speed = parseFloat(e.target.value); });
  $('follow').addEventListener('change', (e) => { state.follow = e.target.checked; setTime(state.t); });
  $('home').addEventListener('click', home);
  $('topview').addEventListener('click', top);
  $('restart').addEventListener('click', () => { state.lap = 1; setTime(t0, true); });
  document.addEventListener('keydown', (e) => {
    if (e.target.tagName === 'INPUT' && e.target.type !== 'range') return;
    const dt = frames.t_s.length > 1 ? (t1 - t0) / (frames.t_s.length - 1) : 0.1;
    if (e.code === 'Space') { e.preventDefault(); state.playing ? pause() : play(); }
    else if (e.code === 'ArrowRight') { e.preventDefault(); setTime(state.t + dt, true); }
    else if (e.code === 'ArrowLeft') { e.preventDefault(); setTime(state.t - dt, true); }
  });

  let lastWall = null;
  function tick(now) {
    if (state.playing) {
      if (lastWall != null) {
        let t = state.t + ((now - lastWall) / 1000) * state.speed; // real time x speed
        if (t > t1) {
          if (scene.cyclic) { // the last state is the first: the next lap starts seamlessly
            const laps = Math.floor((t - t0) / period);
            state.lap += laps; t = t0 + ((t - t0) - laps * period);
          } else { t = t1; pause(); }
        }
        setTime(t);
      }
      lastWall = now;
    }
    if (dirty) { renderer.render(world, camera); dirty = false; }
    requestAnimationFrame(tick);
  }

  window.addEventListener('resize', () => { resize(); plots.forEach((p) => p.draw()); });
  resize();
  home();
  plots.forEach((p) => p.draw());
  setTime(t0);
  renderer.render(world, camera);
  requestAnimationFrame(tick);

  // for tests and the curious: the drawn state
  window.mmplanViewer = {
    ready: true, scene, state,
    setTime: (t) => { setTime(t, true); renderer.render(world, camera); },
    toolWorldPosition: () => robot.toolWorld(),
    setRobotVisible: (visible) => { robot.root.visible = visible; renderer.render(world, camera); },
    play, pause,
  };
}

// ---------- loading: embedded data, or (service page) a file / a plan_id ----------
function showError(text) {
  const el = $('load-error');
  el.textContent = text;
  el.hidden = false;
}

async function sceneFromService(plan, request) {
  const res = await fetch('viewer/scene', {
    method: 'POST', headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ plan, request }),
  });
  const body = await res.json().catch(() => ({}));
  if (!res.ok) throw new Error(body.message || `the service answered HTTP ${res.status}`);
  return body;
}

async function loadFiles(files) {
  let plan = null, request = null;
  for (const file of files) {
    let data;
    try { data = JSON.parse(await file.text()); } catch (e) {
      showError(`${file.name}: not JSON (${e.message})`); return;
    }
    if (data && data.joints && data.times) plan = data;
    else if (data && data.trajectory) request = data;
  }
  if (!plan) { showError('none of the files is a plan (a plan has "times" and "joints")'); return; }
  await open(plan, request);
}

async function open(plan, request) {
  $('load-error').hidden = true;
  $('loading').hidden = false;
  try {
    const scene = await sceneFromService(plan, request);
    $('picker').hidden = true;
    start(scene);
  } catch (e) {
    showError(String(e.message || e));
  } finally {
    $('loading').hidden = true;
  }
}

function servicePage() {
  const input = $('file');
  input.addEventListener('change', () => loadFiles(input.files));
  document.body.dataset.picker = 'ready'; // for tests: files picked from now on are read
  const zone = document.body;
  zone.addEventListener('dragover', (e) => { e.preventDefault(); document.body.classList.add('drag'); });
  zone.addEventListener('dragleave', () => document.body.classList.remove('drag'));
  zone.addEventListener('drop', (e) => {
    e.preventDefault(); document.body.classList.remove('drag');
    loadFiles(e.dataTransfer.files);
  });
  const planId = new URLSearchParams(location.search).get('plan_id');
  if (planId) {
    fetch(`plans/${encodeURIComponent(planId)}`).then(async (res) => {
      const body = await res.json().catch(() => ({}));
      if (!res.ok) throw new Error(body.message || `no plan ${planId} (HTTP ${res.status})`);
      await open(body, null);
    }).catch((e) => showError(String(e.message || e)));
  }
}

const embedded = JSON.parse($('scene-data').textContent);
if (embedded) {
  $('picker').hidden = true;
  start(embedded);
} else {
  servicePage();
}
