// The experts' page: plain JavaScript over the service's own routes (no build step, nothing fetched elsewhere).
// window.heph gives the page's state to the browser console (and to the page tests).
"use strict";

const $ = (id) => document.getElementById(id);
const state = {
  classes: [], rules: [], image: null, blob: null, imageName: "", drawing: null, inputLines: new Map(),
  results: { A: null, B: null }, labels: { A: "", B: "" }, shown: "A", changed: new Map(), selected: null,
  survey: null,
};
window.heph = { state, clientPoint, classOf };

// ------------------------------------------------------------------ talking to the service
function authHeaders(extra) {
  const headers = Object.assign({}, extra || {});
  const token = $("token").value.trim();
  if (token) headers["Authorization"] = "Bearer " + token;
  return headers;
}

async function api(method, url, body, contentType) {
  const options = { method, headers: authHeaders(contentType ? { "content-type": contentType } : {}) };
  if (body !== undefined) options.body = body;
  const res = await fetch(url, options);
  const type = res.headers.get("content-type") || "";
  const data = type.includes("json") ? await res.json() : await res.text();
  if (!res.ok) {
    const error = new Error((data && data.message) || `${res.status} ${res.statusText}`);
    error.status = res.status;
    error.body = data;
    throw error;
  }
  return { data, res };
}

function say(text, isError) {
  $("status").textContent = text;
  $("status").classList.toggle("error", !!isError);
}

function esc(value) {
  return String(value ?? "").replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" })[c]);
}

function fmt(value) {
  if (typeof value !== "number") return esc(value);
  return Number.isInteger(value) ? String(value) : String(Math.round(value * 1000) / 1000);
}

function table(headers, rows) {
  const head = headers.map((h) => `<th>${esc(h)}</th>`).join("");
  const body = rows.map((r) => `<tr>${r.map((c) => `<td>${c}</td>`).join("")}</tr>`).join("");
  return `<table><tr>${head}</tr>${body}</table>`;
}

// ------------------------------------------------------------------ probability classes (figure 7.6)
function classOf(p) {
  const value = Number.isFinite(p) ? p : -Infinity;
  return state.classes.find((c) => c.lower === null || value >= c.lower);
}

function drawLegend() {
  const items = state.classes.map((c) => `<span><span class="swatch" style="background:${c.colour}"></span>${esc(c.name)}` +
    (c.lower === null ? "" : ` (P &ge; ${c.lower})`) + "</span>");
  items.push('<span><span class="swatch changed"></span>changed between A and B</span>');
  items.push("<span>dashed: rejected; thin: merged into a joined line</span>");
  $("legend").innerHTML = items.join("");
}

// ------------------------------------------------------------------ the image and its lines
async function loadImage(blob, name) {
  state.blob = blob;
  state.imageName = name;
  state.results = { A: null, B: null };
  state.changed = new Map();
  state.selected = null;
  state.survey = null;
  $("changes").innerHTML = "";
  $("summary").innerHTML = "";
  $("hypotheses").innerHTML = "";
  $("details").classList.add("muted");
  $("details").textContent = "Click a line of the image to see its attributes and every rule that fired on it.";
  state.image = await createImageBitmap(blob);
  const canvas = $("overlay");
  canvas.width = state.image.width;
  canvas.height = state.image.height;
  draw();
  say(`detecting the lines of ${name}...`);
  const form = new FormData();
  form.append("file", blob, name);
  try {
    const { data } = await api("POST", "/detect", form);
    state.drawing = data;
    state.inputLines = new Map(data.lines.map((l) => [l.id, l]));
    say(`${name}: ${data.lines.length} lines detected`);
    await run();
  } catch (error) {
    say(`${name}: ${error.message}`, true);
  }
}

async function enhance(rules) {
  const body = JSON.stringify({ drawing: state.drawing, rules });
  const { data, res } = await api("POST", "/enhance", body, "application/json");
  return { result: data, label: res.headers.get("x-rule-base-version") || "" };
}

function counts(result) {
  const n = { kept: 0, rejected: 0, merged: 0 };
  for (const d of result.lines) n[d.status] = (n[d.status] || 0) + 1;
  return n;
}

function summaryLine(key) {
  const r = state.results[key];
  if (!r) return "";
  const n = counts(r);
  return `<div><b>${key}</b>: rule base <b>${esc(r.rule_base)}</b> version ${esc(r.rule_base_activation)} ` +
    `(its own version ${esc(r.rule_base_version)}): ${n.kept} kept, ${n.rejected} rejected, ${n.merged} merged ` +
    `of ${r.lines.length} lines</div>`;
}

async function run() {
  if (!state.drawing) return say("load an image first", true);
  try {
    say(`running ${$("rulesA").value}...`);
    const a = await enhance($("rulesA").value);
    state.results = { A: a.result, B: null };
    state.labels = { A: a.label, B: "" };
    state.changed = new Map();
    state.shown = "A";
    $("changes").innerHTML = "";
    showResults();
    say(`${state.imageName}: ${state.drawing.lines.length} lines, judged by ${a.label}`);
  } catch (error) {
    say(error.message, true);
  }
}

// The rules that fired on a line in one result and not in the other: what made the difference.
function firedOnlyIn(d, other) {
  const theirs = new Set(other ? other.fired.map((f) => f.rule) : []);
  return [...new Set(d ? d.fired.map((f) => f.rule) : [])].filter((rule) => !theirs.has(rule));
}

function decisionKey(result, d) {
  return d ? `${d.status} ${classOf(d.probability).name}` : "absent";
}

async function compare() {
  if (!state.drawing) return say("load an image first", true);
  try {
    say(`running ${$("rulesA").value} and ${$("rulesB").value}...`);
    const [a, b] = await Promise.all([enhance($("rulesA").value), enhance($("rulesB").value)]);
    state.results = { A: a.result, B: b.result };
    state.labels = { A: a.label, B: b.label };
    const byA = new Map(a.result.lines.map((d) => [d.id, d]));
    const byB = new Map(b.result.lines.map((d) => [d.id, d]));
    state.changed = new Map();
    for (const id of new Set([...byA.keys(), ...byB.keys()])) {
      const ka = decisionKey(a.result, byA.get(id));
      const kb = decisionKey(b.result, byB.get(id));
      if (ka !== kb) state.changed.set(id, [ka, kb, firedOnlyIn(byA.get(id), byB.get(id)), firedOnlyIn(byB.get(id), byA.get(id))]);
    }
    const rows = [...state.changed].sort((x, y) => x[0] - y[0])
      .map(([id, [ka, kb, onlyA, onlyB]]) => [`<a href="#" data-line="${id}">${id}</a>`, esc(ka), esc(kb),
        esc(onlyA.join(", ")), esc(onlyB.join(", "))]);
    $("changes").innerHTML = `<h2>${state.changed.size} lines changed from A (${esc(a.label)}) to B (${esc(b.label)})</h2>` +
      (rows.length ? table(["line", "A", "B", "rules only A fired", "rules only B fired"], rows) : "");
    showResults();
    say(`compared ${a.label} with ${b.label}: ${state.changed.size} lines differ`);
  } catch (error) {
    say(error.message, true);
  }
}

function showResults() {
  $("summary").innerHTML = summaryLine("A") + summaryLine("B");
  const both = state.results.B !== null;
  $("shown").innerHTML = both ? ["A", "B"].map((k) => `<label><input type="radio" name="shown" value="${k}"` +
    `${state.shown === k ? " checked" : ""}> show ${k}</label>`).join(" ") : "";
  draw();
  if (state.selected !== null) showDetails(state.selected);
}

function segmentOf(result, decision) {
  if (decision.origin === "input") return state.inputLines.get(decision.id);
  return result.drawing.lines.find((l) => l.id === decision.id);
}

function draw() {
  const canvas = $("overlay");
  const ctx = canvas.getContext("2d");
  ctx.setLineDash([]);
  if (state.image) ctx.drawImage(state.image, 0, 0);
  else { ctx.fillStyle = "#333"; ctx.fillRect(0, 0, canvas.width, canvas.height); }
  const result = state.results[state.shown];
  const unit = Math.max(1, canvas.width / 640);
  if (result) {
    const stroke = (l, colour, width, dash) => {
      ctx.strokeStyle = colour; ctx.lineWidth = width; ctx.setLineDash(dash || []);
      ctx.beginPath(); ctx.moveTo(l.x1, l.y1); ctx.lineTo(l.x2, l.y2); ctx.stroke();
    };
    for (const d of result.lines) {  // changed lines first, under the others, wide
      const seg = segmentOf(result, d);
      if (seg && state.changed.has(d.id)) stroke(seg, "rgba(255,0,255,0.75)", 6 * unit);
    }
    for (const d of result.lines) {
      const seg = segmentOf(result, d);
      if (!seg) continue;
      const colour = classOf(d.probability).colour;
      if (d.status === "rejected") stroke(seg, colour, 1.2 * unit, [4 * unit, 3 * unit]);
      else if (d.status === "merged") stroke(seg, colour, 1 * unit);
      else stroke(seg, colour, 2 * unit);
    }
    const chosen = result.lines.find((d) => d.id === state.selected);
    const seg = chosen && segmentOf(result, chosen);
    if (seg) { stroke(seg, "#ffffff", 4 * unit); stroke(seg, classOf(chosen.probability).colour, 2 * unit); }
  }
  drawSurvey(ctx, unit);
  canvas.dataset.shown = result ? state.shown : "";
  canvas.dataset.lines = result ? String(result.lines.length) : "0";
}

function drawSurvey(ctx, unit) {
  if (!state.survey) return;
  for (const h of state.survey.hypotheses) {
    ctx.strokeStyle = h.status === "confirmed" ? "#00e5ff" : "#ff5252";
    ctx.lineWidth = 3 * unit;
    ctx.setLineDash(h.status === "confirmed" ? [] : [6 * unit, 4 * unit]);
    if (h.image_segment) {
      const [x1, y1, x2, y2] = h.image_segment;
      ctx.beginPath(); ctx.moveTo(x1, y1); ctx.lineTo(x2, y2); ctx.stroke();
    }
    if (h.image_ellipse) {
      const e = h.image_ellipse;
      ctx.beginPath();
      ctx.ellipse(e.cx, e.cy, e.semi_major, e.semi_minor, e.angle * Math.PI / 180, 0, 2 * Math.PI);
      ctx.stroke();
    }
  }
  ctx.setLineDash([]);
}

// The page position of a point of line ``id`` (its midpoint) in the image: for clicking it.
function clientPoint(id) {
  const result = state.results[state.shown];
  const d = result && result.lines.find((x) => x.id === id);
  const seg = d && segmentOf(result, d);
  if (!seg) return null;
  const rect = $("overlay").getBoundingClientRect();
  const sx = rect.width / $("overlay").width, sy = rect.height / $("overlay").height;
  return { x: rect.left + sx * (seg.x1 + seg.x2) / 2, y: rect.top + sy * (seg.y1 + seg.y2) / 2 };
}

function distanceToSegment(px, py, l) {
  const dx = l.x2 - l.x1, dy = l.y2 - l.y1;
  const t = Math.max(0, Math.min(1, ((px - l.x1) * dx + (py - l.y1) * dy) / (dx * dx + dy * dy || 1)));
  return Math.hypot(px - (l.x1 + t * dx), py - (l.y1 + t * dy));
}

function pick(event) {
  const result = state.results[state.shown];
  if (!result) return;
  const canvas = $("overlay");
  const rect = canvas.getBoundingClientRect();
  const x = (event.clientX - rect.left) * canvas.width / rect.width;
  const y = (event.clientY - rect.top) * canvas.height / rect.height;
  let best = null, bestDistance = 8 * canvas.width / rect.width;
  for (const d of result.lines) {
    const seg = segmentOf(result, d);
    if (!seg) continue;
    // a kept line wins over the rejected or merged one under it
    const distance = distanceToSegment(x, y, seg) + (d.status === "kept" ? 0 : 1.5);
    if (distance < bestDistance) { best = d; bestDistance = distance; }
  }
  if (best) { state.selected = best.id; draw(); showDetails(best.id); }
}

function firedTable(result, id) {
  const d = result.lines.find((x) => x.id === id);
  if (!d) return "<p class='muted'>not in this result</p>";
  const cls = classOf(d.probability);
  const head = `<p>${esc(d.origin)} line, <b>${esc(d.status)}</b>, P = ${fmt(d.probability)} ` +
    `(<span style="color:${cls.colour};background:#333;padding:0 4px">${esc(cls.name)}</span>)` +
    (d.merged_into != null ? `, merged into ${d.merged_into}` : "") +
    (d.output_id != null ? `, output line ${d.output_id}` : "") +
    (d.sources.length ? `, joined from ${d.sources.join(", ")}` : "") + "</p>";
  const rows = d.fired.map((f) => [esc(f.stage), fmt(f.pass_number), `<b>${esc(f.rule)}</b>`, esc(f.action),
    f.value == null ? "" : fmt(f.value) + (f.overridden ? " (overridden)" : ""), f.other == null ? "" : fmt(f.other),
    esc(f.detail || "")]);
  return head + (rows.length ? table(["stage", "pass", "rule", "action", "value", "other line", "detail"], rows)
    : "<p class='muted'>no rule fired</p>");
}

function showDetails(id) {
  const line = state.inputLines.get(id) ||
    (state.results[state.shown] && state.results[state.shown].drawing.lines.find((l) => l.id === id));
  let html = `<h3>Line ${id}</h3>`;
  if (line) {
    const rows = [["x1, y1", `${fmt(line.x1)}, ${fmt(line.y1)}`], ["x2, y2", `${fmt(line.x2)}, ${fmt(line.y2)}`]];
    for (const [k, v] of Object.entries(line.attributes || {})) if (v !== null) rows.push([esc(k), fmt(v)]);
    html += table(["attribute", "value"], rows);
  }
  for (const key of ["A", "B"]) {
    const result = state.results[key];
    if (result) html += `<h3>${key}: ${esc(state.labels[key])}</h3>` + firedTable(result, id);
  }
  $("details").classList.remove("muted");
  $("details").innerHTML = html;
}

// ------------------------------------------------------------------ rule bases: lists, editor, lint, upload
async function loadRules() {
  const { data } = await api("GET", "/rules");
  state.rules = data;
  const lines = data.filter((r) => r.kind === "lines").map((r) => r.name);
  for (const [id, preferred] of [["rulesA", "default"], ["rulesB", "linesel-1992"]]) {
    const select = $(id), was = select.value;
    select.innerHTML = lines.map((n) => `<option>${esc(n)}</option>`).join("");
    select.value = lines.includes(was) ? was : (lines.includes(preferred) ? preferred : lines[0] || "");
  }
  const edit = $("editName"), was = edit.value;
  edit.innerHTML = data.map((r) => `<option value="${esc(r.name)}">${esc(r.name)} (${esc(r.kind || "errors")}, ` +
    `v${esc(r.active_version ?? "-")})</option>`).join("");
  if (was) edit.value = was;
}

async function loadText() {
  const name = $("editName").value;
  try {
    const { data } = await api("GET", `/rules/${encodeURIComponent(name)}/text`);
    $("editor").value = data;
    $("saveName").value = name;
    gutter([]);
    await lint();
  } catch (error) {
    $("uploadResult").textContent = error.message;
  }
}

function gutter(diagnostics) {
  const count = $("editor").value.split("\n").length;
  const byLine = new Map();
  for (const d of diagnostics) if (d.line) byLine.set(d.line, (byLine.get(d.line) || []).concat(d));
  const out = [];
  for (let n = 1; n <= count; n++) {
    const here = byLine.get(n);
    out.push(here ? `<span class="err" data-line="${n}" title="${esc(here.map((d) => `${d.code} ${d.message}`).join("\n"))}">${n}</span>` : String(n));
  }
  $("gutter").innerHTML = out.join("\n");
  $("gutter").scrollTop = $("editor").scrollTop;
}

function showDiagnostics(diagnostics) {
  $("lint").innerHTML = diagnostics.length
    ? diagnostics.map((d) => `<li data-line="${d.line ?? ""}" data-col="${d.col ?? ""}">line ${esc(d.line ?? "?")}, ` +
      `col ${esc(d.col ?? "?")}: <b>${esc(d.code)}</b> ${esc(d.message)}${d.rule_id ? ` (rule ${esc(d.rule_id)})` : ""}</li>`).join("")
    : '<li class="ok">no errors</li>';
  gutter(diagnostics);
}

let lintTimer = null, lintSerial = 0;
async function lint() {
  const serial = ++lintSerial;
  const file = ($("saveName").value || $("editName").value || "rules") + ".yaml";
  try {
    const { data } = await api("POST", `/rules/lint?file=${encodeURIComponent(file)}`, $("editor").value, "text/yaml");
    if (serial === lintSerial) showDiagnostics(data.diagnostics);  // an older answer is stale
  } catch (error) {
    if (serial === lintSerial) $("lint").innerHTML = `<li class="error">${esc(error.message)}</li>`;
  }
}

function goToLine(line, col) {
  const text = $("editor").value.split("\n");
  let offset = 0;
  for (let i = 0; i < Math.min(line - 1, text.length); i++) offset += text[i].length + 1;
  offset += Math.max(0, (col || 1) - 1);
  $("editor").focus();
  $("editor").setSelectionRange(offset, offset);
  $("editor").scrollTop = Math.max(0, (line - 5) * 16);
  $("gutter").scrollTop = $("editor").scrollTop;
}

async function upload() {
  const name = $("saveName").value.trim();
  if (!name) return ($("uploadResult").textContent = "give the rule base a name to upload it as");
  $("uploadResult").classList.remove("error");
  try {
    const { data } = await api("PUT", `/rules/${encodeURIComponent(name)}`, $("editor").value, "text/yaml");
    $("uploadResult").textContent = data.unchanged ? `${name}: version ${data.version} was active already`
      : `${name}: version ${data.version} is active` + (data.previous ? ` (was ${data.previous})` : " (new rule base)");
    await loadRules();
    $("editName").value = name;
  } catch (error) {
    $("uploadResult").textContent = `not uploaded: ${error.message}`;
    $("uploadResult").classList.add("error");
    if (error.body && error.body.diagnostics && error.status === 422) showDiagnostics(error.body.diagnostics);
  }
}

async function versions() {
  const name = $("editName").value;
  try {
    const { data } = await api("GET", `/rules/${encodeURIComponent(name)}/versions`);
    const rows = data.map((v) => [fmt(v.version), esc(v.rule_base_version), esc(v.origin), esc(v.source), esc(v.created),
      v.active ? "<b>active</b>" : `<button data-restore="${v.version}">activate</button>`]);
    $("versionList").innerHTML = `<h3>Versions of ${esc(name)}</h3>` +
      table(["version", "its version:", "from", "source", "kept since", ""], rows);
  } catch (error) {
    $("versionList").textContent = error.message;
  }
}

async function restore(version) {
  const name = $("editName").value;
  try {
    const { data } = await api("POST", `/rules/${encodeURIComponent(name)}/restore?version=${version}`);
    $("uploadResult").textContent = `${name}: version ${data.version} is active (was ${data.previous})`;
    await loadRules();
    $("editName").value = name;
    await versions();
  } catch (error) {
    $("uploadResult").textContent = `not restored: ${error.message}`;
  }
}

// ------------------------------------------------------------------ seam and pothole hypotheses
async function findHypotheses() {
  if (!state.blob) return say("load an image first", true);
  const params = new URLSearchParams({ camera: $("camera").value });
  for (const key of ["workpiece", "pose", "lighting"]) if ($(key).value.trim()) params.set(key, $(key).value.trim());
  if ($("potholes").checked) { params.set("potholes", "true"); params.delete("workpiece"); }
  const form = new FormData();
  form.append("file", state.blob, state.imageName);
  $("hypotheses").innerHTML = "<p class='muted'>surveying...</p>";
  try {
    const { data, res } = await api("POST", `/hypotheses/image?${params}`, form);
    state.survey = data;
    draw();
    const items = data.hypotheses.map((h) => {
      const what = h.seam ? `seam ${esc(h.seam)} (${esc(h.seam_type || h.kind)})` : esc(h.kind);
      const rules = h.rules.map((r) => [esc(r.stage), `<b>${esc(r.rule)}</b>`, esc(r.action),
        r.value == null ? "" : fmt(r.value), r.line == null ? "" : fmt(r.line), esc(r.detail || "")]);
      const measures = Object.entries(h.measures).filter(([, v]) => v !== null).map(([k, v]) => `${esc(k)} ${fmt(v)}`);
      return `<div class="hyp ${esc(h.status)}"><b>#${h.id} ${what}</b> <span class="pill">${esc(h.status)}</span> ` +
        `confidence ${fmt(h.confidence)}` +
        (h.reasons.length ? `<div class="error">why rejected: ${h.reasons.map(esc).join("; ")}</div>` : "") +
        (measures.length ? `<div class="muted">${measures.join(", ")}</div>` : "") +
        (rules.length ? table(["stage", "rule", "action", "value", "line", "detail"], rules) : "") + "</div>";
    });
    const pot = data.pothole ? `<p>pothole present: <b>${data.pothole.is_present}</b>` +
      (data.pothole.distance_ft != null ? `, ${fmt(data.pothole.distance_ft)} ft ahead` : "") + "</p>" : "";
    $("hypotheses").innerHTML = `<p>${esc(data.kind)} survey by ${esc(res.headers.get("x-rule-base-version"))}: ` +
      `${data.hypotheses.filter((h) => h.status === "confirmed").length} confirmed of ${data.hypotheses.length}</p>` +
      pot + items.join("");
  } catch (error) {
    $("hypotheses").innerHTML = `<p class="error">${esc(error.message)}</p>`;
  }
}

// ------------------------------------------------------------------ wiring
async function pickSample() {
  const name = $("sample").value;
  if (!name) return;
  const sample = state.samples.find((s) => s.name === name);
  if (sample && sample.form) {
    for (const key of ["workpiece", "camera", "pose"]) if (sample.form[key]) $(key).value = sample.form[key];
    $("potholes").checked = !!sample.form.potholes;
  }
  $("file").value = "";
  say(`rendering sample ${name}...`);
  const res = await fetch(`/ui/samples/${encodeURIComponent(name)}.png`);
  await loadImage(await res.blob(), `${name}.png`);
}

async function start() {
  $("token").value = sessionStorage.getItem("heph-token") || "";
  $("token").addEventListener("change", () => { sessionStorage.setItem("heph-token", $("token").value.trim()); loadRules().catch(() => {}); });
  $("file").addEventListener("change", () => { const f = $("file").files[0]; if (f) loadImage(f, f.name); });
  $("sample").addEventListener("change", pickSample);
  $("run").addEventListener("click", run);
  $("compare").addEventListener("click", compare);
  $("overlay").addEventListener("click", pick);
  $("shown").addEventListener("change", (e) => { state.shown = e.target.value; draw(); });
  $("changes").addEventListener("click", (e) => {
    const id = e.target.dataset && e.target.dataset.line;
    if (id) { e.preventDefault(); state.selected = Number(id); draw(); showDetails(Number(id)); }
  });
  $("loadText").addEventListener("click", loadText);
  $("editor").addEventListener("input", () => { gutter([]); clearTimeout(lintTimer); lintTimer = setTimeout(lint, 300); });
  $("editor").addEventListener("scroll", () => { $("gutter").scrollTop = $("editor").scrollTop; });
  $("lint").addEventListener("click", (e) => {
    const li = e.target.closest("li");
    if (li && li.dataset.line) goToLine(Number(li.dataset.line), Number(li.dataset.col));
  });
  $("upload").addEventListener("click", upload);
  $("versions").addEventListener("click", versions);
  $("versionList").addEventListener("click", (e) => { if (e.target.dataset.restore) restore(e.target.dataset.restore); });
  $("findHyp").addEventListener("click", findHypotheses);
  try {
    state.classes = (await api("GET", "/ui/classes.json")).data;
    drawLegend();
    state.samples = (await api("GET", "/ui/samples.json")).data;
    $("sample").innerHTML += state.samples.map((s) => `<option value="${esc(s.name)}">${esc(s.title)}</option>`).join("");
    await loadRules();
    draw();
    say("upload an image or pick a sample");
  } catch (error) {
    say(error.status === 401 ? "this service protects reads: enter its token above" : error.message, true);
  }
}

start();
