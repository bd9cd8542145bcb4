// The live view page. One WebSocket: the server sends a hello (columns, scales, loops, current
// record/gains state), then the latest sample at the view's rate and every reply of the loop;
// the page sends commands {ref, kind, args} (SI units: m, rad, z down) and gets an ack with the
// command's id, then the loop's reply with that id. Drawing happens in requestAnimationFrame
// from the latest sample only, so a run far faster than real time never backs the page up.
import { VehicleScene } from "view/scene";
import { History, LivePlot } from "view/plots";

const $ = (id) => document.getElementById(id);
const DEG = Math.PI / 180;
const fmt = (v, digits = 3) => (v === null || v === undefined ? "–" : Number(v).toFixed(digits));

// The page's state, read by the browser test: counters, the attitude the 3D object has.
const view = (window.__view = { connected: false, samples: 0, samplesPerS: 0, fps: 0, seq: 0,
                                 t: null, rendered: null, recording: null, gains: {},
                                 replies: [] });

let hello = null, ws = null, latest = null, fresh = false, redraw = false, nextRef = 1;
let scene = null, history, plots, col, tables;
const refKinds = new Map();       // ref -> kind, to name a command refused on arrival
const myIds = new Set();          // ids of commands this page submitted

function log(text, bad = false) {
  const li = document.createElement("li");
  li.textContent = `${new Date().toLocaleTimeString()} ${text}`;
  if (bad) li.className = "bad";
  $("log").prepend(li);
  while ($("log").children.length > 50) $("log").lastChild.remove();
}

function send(kind, args = {}) {
  if (!ws || ws.readyState !== WebSocket.OPEN) return log(`${kind}: not connected`, true);
  const ref = nextRef++;
  refKinds.set(ref, kind);
  ws.send(JSON.stringify({ ref, kind, args }));
}

function connect() {
  const token = new URLSearchParams(location.search).get("token");
  const q = token ? `?token=${encodeURIComponent(token)}` : "";
  ws = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws${q}`);
  ws.onmessage = (ev) => receive(JSON.parse(ev.data));
  ws.onopen = () => { view.connected = true; badge("link", "on", "connected"); };
  ws.onclose = () => {
    view.connected = false;
    badge("link", "bad", "disconnected");
    setTimeout(connect, 1000);
  };
}

function badge(id, cls, text) {
  $(id).className = `badge ${cls}`;
  $(id).textContent = text;
}

function receive(msg) {
  if (msg.type === "sample") {
    latest = msg;
    fresh = true;
    view.samples++;
    view.seq = msg.seq;
    history?.push(msg.row);
  } else if (msg.type === "hello") {
    if (!hello) build(msg);
    hello = msg;
    setRecording(msg.state.recording);
    applyGains(msg.state.gains);
    if (!Object.keys(msg.state.gains).length) send("get_gains");
  } else if (msg.type === "ack") {
    myIds.add(msg.id);
    refKinds.delete(msg.ref);
  } else if (msg.type === "reply") {
    reply(msg);
  }
}

function reply(r) {
  view.replies.push(r);
  const mine = myIds.delete(r.id);
  const extra = r.path ? ` ${r.path}` : r.error ? `: ${r.error}` : "";
  const kind = r.kind ?? refKinds.get(r.ref);
  refKinds.delete(r.ref);
  log(`${kind} #${r.id ?? "-"} ${r.ok ? "ok" : "failed"}${extra}`, !r.ok);
  if (!r.ok) {
    if (r.kind === "record_start" || r.kind === "record_stop") setRecording(view.recording);
    return;
  }
  if (r.kind === "get_gains") applyGains(r.gains);
  if (r.kind === "set_gains" && mine) send("get_gains");     // show what the board now has
  if (r.kind === "record_start") setRecording(r.path);
  if (r.kind === "record_stop") setRecording(null);
}

function setRecording(path) {
  view.recording = path;
  $("record").checked = path !== null;
  $("record-path").textContent = path ?? "";
}

// --- building the page from the hello ---

function build(h) {
  col = Object.fromEntries(h.columns.map((c, i) => [c, i]));
  $("run").textContent = [h.meta.scenario, h.meta.pace && `${h.meta.pace}x real time`]
    .filter(Boolean).join(", ");
  try {
    scene = new VehicleScene($("scene"), h.motor_us);
    scene.controls.addEventListener("change", () => { redraw = true; });
  } catch (e) {
    log(`3D view unavailable (WebGL): ${e.message}`, true);
  }
  history = new History(h.columns);
  plots = [new LivePlot($("plot0"), history, h.axis_columns, "pitch"),
           new LivePlot($("plot1"), history, h.axis_columns, "z")];
  tables = [table("state", columnRows(h.state_columns)),
            table("wrench", columnRows(h.wrench_columns)),
            table("tele", h.telemetry_fields.map(([n, u]) => [label(n, u), (s) => {
              const x = s.tele?.[n];
              return [x === undefined ? "–" : teleText(n, u, x)];
            }])),
            table("frame", h.frame_fields.map(([n, u]) => [label(n, u), (s) =>
              (s.frame ? [String(s.frame[n]), wire(s.frame[n], u)] : ["–", "–"])]))];
  buildControls(h);
}

// How a value is shown, by its unit: a run-log column's suffix (the value is SI) or a
// protocol.toml [scale] key (the value is raw, SI = raw * lsb): [label, factor on SI, digits].
const SHOW = { rad: ["deg", 1 / DEG, 2], radps: ["deg/s", 1 / DEG, 1], m: ["m", 1, 3],
               mps: ["m/s", 1, 3], N: ["N", 1, 3], Nm: ["N m", 1, 3], us: ["us", 1, 0],
               angle: ["deg", 1 / DEG, 2], rate: ["deg/s", 1 / DEG, 1], pos: ["m", 1, 3],
               vel: ["m/s", 1, 3], time: ["s", 1, 2] };
const label = (name, unit) =>
  (name.endsWith(`_${unit}`) ? name : `${name} ${SHOW[unit]?.[0] ?? unit}`.trim());
const si = (value, unit) => fmt(value * (SHOW[unit]?.[1] ?? 1), SHOW[unit]?.[2] ?? 3);
const wire = (raw, unit) => (unit in hello.scale ? si(raw * hello.scale[unit], unit) : `${raw}`);

function columnRows(columns) {
  return columns.map((c) => {
    const cut = c.lastIndexOf("_");
    const unit = c.slice(cut + 1);
    return [label(c.slice(0, cut), unit), (s) => [si(s.row[col[c]], unit)]];
  });
}

function teleText(name, unit, x) {
  const names = hello.enums[name];
  if (name === "flags") {
    return Object.keys(names).filter((f) => (x >> names[f]) & 1).join(" ") || "0";
  }
  if (names) return Object.keys(names).find((k) => names[k] === x) ?? `${x}`;
  return Array.isArray(x) ? x.map((v) => wire(v, unit)).join(" ") : wire(x, unit);
}

// A table of labelled rows; each row's function gives its value cells' texts for a sample.
function table(id, rows) {
  const made = rows.map(([name, texts]) => {
    const tr = $(id).insertRow();
    tr.insertCell().textContent = name;
    return { tr, texts, cells: null };
  });
  return (sample) => {
    for (const r of made) {
      const texts = r.texts(sample);
      r.cells ??= texts.map(() => r.tr.insertCell());
      texts.forEach((t, i) => { r.cells[i].textContent = t; });
    }
  };
}

function buildControls(h) {
  $("arm").onclick = () => send("arm");
  $("disarm").onclick = () => send("disarm");
  $("record").onchange = (ev) => send(ev.target.checked ? "record_start" : "record_stop");

  const sp = $("setpoint");
  sp.mode.append(...Object.keys(h.enums.mode).map((m) => new Option(m, m)));
  sp.onsubmit = (ev) => {
    ev.preventDefault();
    send("setpoint", { mode: sp.mode.value, x: +sp.x.value, y: +sp.y.value, z: +sp.z.value,
                       roll: sp.roll.value * DEG, pitch: sp.pitch.value * DEG,
                       yaw: sp.yaw.value * DEG });
  };
  // A step as `quadhil sim --axis A` flies it: the hold setpoint of the axis's mode with that
  // one axis moved by the paper's size (z: a climb, so z decreases).
  // "hold": the hover's setpoint, position mode at the origin.
  const steps = { ...h.steps, hold: { size: 0, mode: "position" } };
  for (const [axis, { size, mode }] of Object.entries(steps)) {
    const angle = ["roll", "pitch", "yaw"].includes(axis);
    const b = document.createElement("button");
    b.id = `step-${axis}`;
    b.textContent = axis === "hold" ? "hold at origin"
      : `${axis} ${angle ? `${fmt(size / DEG, 0)}°` : `${size} m`}`;
    b.onclick = () => {
      const value = axis === "z" ? -size : size;
      sp.mode.value = mode;
      for (const k of ["x", "y", "z", "roll", "pitch", "yaw"]) {
        sp[k].value = k === axis ? fmt(angle ? value / DEG : value, 4) : 0;
      }
      sp.requestSubmit();
    };
    $("steps").append(b);
  }

  const ge = $("gain-edit");
  const head = $("gains").createTHead().insertRow();
  for (const k of ["loop", ...h.gain_keys]) {
    head.append(Object.assign(document.createElement("th"), { textContent: k }));
  }
  for (const loop of h.loops) {
    const tr = $("gains").insertRow();
    tr.insertCell().textContent = loop;
    for (const k of h.gain_keys) tr.insertCell().id = `gain-${loop}-${k}`;
    ge.loop.append(new Option(loop, loop));
  }
  for (const k of [...h.gain_keys].reverse()) {
    const label = document.createElement("label");
    label.append(k, Object.assign(document.createElement("input"),
                                  { name: k, type: "number", step: "any" }));
    ge.loop.parentElement.after(label);
  }
  ge.loop.onchange = () => fillGainInputs();
  ge.onsubmit = (ev) => {
    ev.preventDefault();
    const args = { loop: ge.loop.value, save: ge.save.checked };
    for (const k of h.gain_keys) args[k] = +ge[k].value;
    send("set_gains", args);
  };
  $("gains-read").onclick = () => send("get_gains");
  $("gains-save").onclick = () => send("save_gains");
}

function applyGains(gains) {
  Object.assign(view.gains, gains);
  for (const [loop, g] of Object.entries(gains)) {
    for (const [k, v] of Object.entries(g)) {
      const cell = $(`gain-${loop}-${k}`);
      if (cell) cell.textContent = +v.toPrecision(6);
    }
  }
  fillGainInputs();
}

function fillGainInputs() {
  const ge = $("gain-edit");
  const g = view.gains[ge.loop.value];
  if (g) for (const k of hello?.gain_keys ?? []) ge[k].value = +g[k].toPrecision(6);
}

// --- drawing ---

function show(s) {
  const row = s.row, v = (c) => row[col[c]];
  const st = { x: v("x_m"), y: v("y_m"), z: v("z_m"), roll: v("roll_rad"),
               pitch: v("pitch_rad"), yaw: v("yaw_rad") };
  const motors = [v("m1_us"), v("m2_us"), v("m3_us"), v("m4_us")];
  scene?.update(st, motors);
  view.t = v("t_s");
  $("t").textContent = fmt(view.t, 2);

  const tele = s.tele;
  const armed = tele && (tele.flags >> hello.enums.flags.armed) & 1;
  badge("armed", armed ? "on" : "off", tele ? (armed ? "armed" : "disarmed") : "no telemetry");
  for (const update of tables) update(s);
  for (const p of plots) p.redraw();
}

let frames = 0, lastSecond = performance.now(), lastSamples = 0;
function animate(now) {
  requestAnimationFrame(animate);
  frames++;
  if (now - lastSecond >= 1000) {
    view.fps = Math.round((frames * 1000) / (now - lastSecond));
    view.samplesPerS = Math.round(((view.samples - lastSamples) * 1000) / (now - lastSecond));
    $("fps").textContent = view.samplesPerS;
    frames = 0;
    lastSamples = view.samples;
    lastSecond = now;
  }
  if (fresh) {
    fresh = false;
    redraw = true;
    show(latest);
  }
  if (redraw && scene) {
    redraw = false;
    const a = scene.render();
    view.rendered = { roll: a.roll / DEG, pitch: a.pitch / DEG, yaw: a.yaw / DEG };
    const c = $("scene").dataset;
    c.rollDeg = view.rendered.roll.toFixed(2);
    c.pitchDeg = view.rendered.pitch.toFixed(2);
    c.yawDeg = view.rendered.yaw.toFixed(2);
  }
}

connect();
requestAnimationFrame(animate);
