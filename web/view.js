// The page of `stylecast view`: a client of the server's Foxglove WebSocket protocol
// (foxglove.websocket.v1) that subscribes to the 3-D scene channel (foxglove.SceneUpdate,
// view/scene.hpp) and draws it with three.js (vendored into the build from npm; no CDN).
// Entities replace those of the same id and go after their lifetime, as in Foxglove's 3D panel.
// window.stylecastView exposes counters for scripts (the Chromium test reads them).
import * as THREE from "./three.module.js";

const kSceneTopic = "/stylecast/scene";
const status = document.getElementById("status");
const subjectsBox = document.getElementById("subjects");
const state = { connected: false, scenes: 0, framesDrawn: 0, entities: 0, subjects: {}, error: null };
window.stylecastView = state;

// --- protobuf wire format: just what SceneUpdate needs (msgs/foxglove/*.proto) -----------------
// A schema maps a field number to [name, type, repeated]; type is a wire scalar or a schema.
const Vector3 = { 1: ["x", "double"], 2: ["y", "double"], 3: ["z", "double"] };
const Quaternion = { 1: ["x", "double"], 2: ["y", "double"], 3: ["z", "double"], 4: ["w", "double"] };
const Pose = { 1: ["position", Vector3], 2: ["orientation", Quaternion] };
const Color = { 1: ["r", "double"], 2: ["g", "double"], 3: ["b", "double"], 4: ["a", "double"] };
const Point3 = Vector3;
const Time = { 1: ["sec", "varint"], 2: ["nsec", "varint"] };
const KeyValuePair = { 1: ["key", "string"], 2: ["value", "string"] };
const LinePrimitive = { 1: ["type", "varint"], 2: ["pose", Pose], 3: ["thickness", "double"], 5: ["points", Point3, true],
                        6: ["color", Color] };
const TextPrimitive = { 1: ["pose", Pose], 5: ["color", Color], 6: ["text", "string"] };
const SceneEntity = { 1: ["timestamp", Time], 2: ["frame_id", "string"], 3: ["id", "string"], 4: ["lifetime", Time],
                      6: ["metadata", KeyValuePair, true], 11: ["lines", LinePrimitive, true], 13: ["texts", TextPrimitive, true] };
const SceneEntityDeletion = { 1: ["timestamp", Time], 2: ["type", "varint"], 3: ["id", "string"] };
const SceneUpdate = { 1: ["deletions", SceneEntityDeletion, true], 2: ["entities", SceneEntity, true] };

const utf8 = new TextDecoder();
function decode(bytes, schema) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  let p = 0;
  const varint = () => {
    let value = 0, scale = 1, b;
    do {
      if (p >= bytes.length) throw new Error("truncated varint");
      b = bytes[p++];
      value += (b & 0x7f) * scale;
      scale *= 128;
    } while (b & 0x80);
    return value;
  };
  const out = {};
  for (const [, [name, , repeated]] of Object.entries(schema)) if (repeated) out[name] = [];
  while (p < bytes.length) {
    const key = varint();
    const number = Math.floor(key / 8), wire = key & 7;
    const field = schema[number];
    let value;
    if (wire === 0) value = varint();
    else if (wire === 1) { value = view.getFloat64(p, true); p += 8; }
    else if (wire === 5) { value = view.getUint32(p, true); p += 4; }
    else if (wire === 2) {
      const n = varint();
      if (p + n > bytes.length) throw new Error("truncated field");
      const sub = bytes.subarray(p, p + n);
      p += n;
      if (field && typeof field[1] === "object") value = decode(sub, field[1]);
      else if (field && field[1] === "string") value = utf8.decode(sub);
      else value = sub;
    } else throw new Error(`wire type ${wire}`);
    if (!field) continue;
    if (field[2]) out[field[0]].push(value); else out[field[0]] = value;
  }
  return out;
}

// --- the scene ----------------------------------------------------------------------------------
const container = document.getElementById("scene");
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
container.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x1b1e23);
const camera = new THREE.PerspectiveCamera(45, 1, 0.05, 200);
camera.up.set(0, 0, 1);  // the scene is Z-up, metres
// The floor: a grid on z = 0 of 0.5-m cells, its lines cut into cell-long pieces (a 40-m line that
// crosses the camera's near plane is lost by some renderers, SwiftShader among them).
function floorGrid(size, step) {
  const positions = [], colours = [];
  const minor = new THREE.Color(0x474c55), major = new THREE.Color(0x6a707b);
  const half = size / 2, n = Math.round(size / step);
  for (let i = 0; i <= n; i += 1) {
    const u = -half + i * step;
    const c = Math.abs(u % 5) < 1e-9 ? major : minor;  // every 5 m
    for (let j = 0; j < n; j += 1) {
      const v0 = -half + j * step, v1 = v0 + step;
      positions.push(u, v0, 0, u, v1, 0, v0, u, 0, v1, u, 0);
      for (let k = 0; k < 4; k += 1) colours.push(c.r, c.g, c.b);
    }
  }
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.Float32BufferAttribute(positions, 3));
  geometry.setAttribute("color", new THREE.Float32BufferAttribute(colours, 3));
  return new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ vertexColors: true }));
}
const grid = floorGrid(40, 0.5);
scene.add(grid);
scene.add(new THREE.AxesHelper(0.5));
scene.add(new THREE.HemisphereLight(0xffffff, 0x404040, 2.0));
const sun = new THREE.DirectionalLight(0xffffff, 1.5);
sun.position.set(3, -4, 6);
scene.add(sun);

const entities = new Map();  // id -> { group, expires (ms, page clock), labels: [{div, position}] }
const target = new THREE.Vector3(0, 0, 1);
let distance = 3.5;

function removeEntity(id) {
  const e = entities.get(id);
  if (!e) return;
  scene.remove(e.group);
  e.group.traverse((o) => o.material?.dispose());  // the geometry is shared
  for (const l of e.labels) l.div.remove();
  entities.delete(id);
}

function colour(c) { return c ? new THREE.Color(c.r ?? 0, c.g ?? 0, c.b ?? 0) : new THREE.Color(1, 1, 1); }

// Bones as cylinders (WebGL draws lines one pixel wide): one shared unit cylinder along +Y from
// 0 to 1, scaled to each segment's length and the line's thickness.
const unitCylinder = new THREE.CylinderGeometry(0.5, 0.5, 1, 8).translate(0, 0.5, 0);
const yAxis = new THREE.Vector3(0, 1, 0);

function segmentMesh(a, b, thickness, material) {
  const direction = new THREE.Vector3().subVectors(b, a);
  const length = direction.length();
  const mesh = new THREE.Mesh(unitCylinder, material);
  mesh.position.copy(a);
  if (length > 0) mesh.quaternion.setFromUnitVectors(yAxis, direction.clone().divideScalar(length));
  mesh.scale.set(thickness, Math.max(length, 1e-6), thickness);
  return mesh;
}

function addEntity(entity) {
  removeEntity(entity.id);
  const group = new THREE.Group();
  for (const line of entity.lines) {
    const points = line.points.map((pt) => new THREE.Vector3(pt.x ?? 0, pt.y ?? 0, pt.z ?? 0));
    const alpha = line.color?.a ?? 1;
    const material = new THREE.MeshLambertMaterial({ color: colour(line.color), transparent: alpha < 1, opacity: alpha,
                                                     depthWrite: alpha >= 1 });
    const type = line.type ?? 0;  // 0 strip, 1 loop, 2 list
    const pairs = [];
    if (type === 2) for (let i = 0; i + 1 < points.length; i += 2) pairs.push([points[i], points[i + 1]]);
    else for (let i = 0; i + 1 < points.length; i += 1) pairs.push([points[i], points[i + 1]]);
    if (type === 1 && points.length > 2) pairs.push([points[points.length - 1], points[0]]);
    const thickness = line.thickness > 0 ? line.thickness : 0.02;
    for (const [a, b] of pairs) group.add(segmentMesh(a, b, thickness, material));
  }
  const labels = entity.texts.map((t) => {
    const div = document.createElement("div");
    div.className = "label";
    div.textContent = (t.text ?? "").split("\n")[0];  // the name and style; the scores are in the panel
    document.body.appendChild(div);
    const p = t.pose?.position ?? {};
    return { div, position: new THREE.Vector3(p.x ?? 0, p.y ?? 0, p.z ?? 0) };
  });
  scene.add(group);
  const lifetimeMs = entity.lifetime ? (entity.lifetime.sec ?? 0) * 1000 + (entity.lifetime.nsec ?? 0) / 1e6 : 0;
  entities.set(entity.id, { group, labels, expires: lifetimeMs > 0 ? performance.now() + lifetimeMs : Infinity,
                            metadata: Object.fromEntries(entity.metadata.map((kv) => [kv.key, kv.value])) });
  const meta = entities.get(entity.id).metadata;
  if (meta.subject) {
    const s = (state.subjects[meta.subject] ??= { style: "", label: "" });
    if (meta.style) s.style = meta.style;
    if (meta.kind === "label") s.label = entity.texts[0]?.text ?? "";
  }
}

function applyUpdate(update) {
  for (const d of update.deletions) {
    if ((d.type ?? 0) === 1) for (const id of [...entities.keys()]) removeEntity(id);
    else removeEntity(d.id);
  }
  for (const e of update.entities) addEntity(e);
  state.scenes += 1;
  state.entities = entities.size;
}

function resize() {
  const w = container.clientWidth, h = container.clientHeight;
  renderer.setSize(w, h, false);
  camera.aspect = w / Math.max(1, h);
  camera.updateProjectionMatrix();
}
window.addEventListener("resize", resize);
resize();

function frame() {
  const now = performance.now();
  for (const [id, e] of entities) if (e.expires < now) removeEntity(id);
  // The camera frames the people: it looks at the middle of the observed skeletons' bounds, from
  // a distance that grows with their spread.
  const bounds = new THREE.Box3();
  for (const e of entities.values()) if (e.metadata.kind === "observed") bounds.union(new THREE.Box3().setFromObject(e.group));
  if (!bounds.isEmpty()) {
    target.lerp(bounds.getCenter(new THREE.Vector3()), 0.2);
    const size = bounds.getSize(new THREE.Vector3());
    distance += (Math.max(3.5, 1.3 * Math.hypot(size.x, size.y)) - distance) * 0.2;
  }
  grid.position.set(5 * Math.round(target.x / 5), 5 * Math.round(target.y / 5), 0);  // the floor goes where they walk
  camera.position.set(target.x + 0.55 * distance, target.y - 0.75 * distance, target.z + 0.25 * distance);
  camera.lookAt(target);
  renderer.render(scene, camera);
  // Labels over the scene; one that would cover another placed before it moves up.
  const w = container.clientWidth, h = container.clientHeight;
  const placed = [];
  for (const e of entities.values()) {
    for (const l of e.labels) {
      const p = l.position.clone().project(camera);
      l.div.style.display = p.z < 1 ? "" : "none";
      const x = (p.x + 1) / 2 * w, height = l.div.offsetHeight || 18, width = l.div.offsetWidth || 100;
      let y = (1 - p.y) / 2 * h;
      for (const q of placed) if (Math.abs(q.x - x) < (q.width + width) / 2 && Math.abs(q.y - y) < height) y = q.y - height - 2;
      placed.push({ x, y, width });
      l.div.style.left = `${x}px`;
      l.div.style.top = `${y}px`;
    }
  }
  state.framesDrawn += 1;
  subjectsBox.textContent = Object.entries(state.subjects).map(([name, s]) => s.label || `${name} · ${s.style}`).join("\n\n");
  requestAnimationFrame(frame);
}
requestAnimationFrame(frame);

// --- the Foxglove WebSocket client ----------------------------------------------------------------
function connect() {
  const ws = new WebSocket(`ws://${location.host}/`, ["foxglove.websocket.v1"]);
  ws.binaryType = "arraybuffer";
  let sceneSubscription = null;
  ws.onopen = () => { state.connected = true; status.textContent = "connected, waiting for the scene…"; };
  ws.onmessage = (event) => {
    if (typeof event.data === "string") {
      const message = JSON.parse(event.data);
      if (message.op === "advertise" && sceneSubscription === null) {
        const channel = message.channels.find((c) => c.topic === kSceneTopic);
        if (channel) {
          sceneSubscription = 1;
          ws.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: sceneSubscription, channelId: channel.id }] }));
        }
      } else if (message.op === "status" && message.level >= 2) {
        state.error = message.message;
      }
      return;
    }
    const bytes = new Uint8Array(event.data);
    if (bytes[0] !== 0x01 || bytes.length < 13) return;  // Message Data: opcode, subscription, time, payload
    const subscription = new DataView(event.data).getUint32(1, true);
    if (subscription !== sceneSubscription) return;
    try {
      applyUpdate(decode(bytes.subarray(13), SceneUpdate));
      status.textContent = `live: ${state.scenes} scene updates, ${Object.keys(state.subjects).length} subject(s)`;
    } catch (e) {
      state.error = `scene message: ${e.message}`;
      status.textContent = state.error;
    }
  };
  ws.onclose = () => {
    state.connected = false;
    status.textContent = "disconnected: retrying…";
    setTimeout(connect, 1000);
  };
}
connect();
