// omnitrack console: the page's script (plain JavaScript, no library). The server's
// state comes from /api/state whenever an event says it changed; the live figures,
// trajectory points and preview numbers come as server-sent events (/api/events).
"use strict";

const $ = (id) => document.getElementById(id);
let state = null;
let trajectory = [];
let uncertainty = null;
let lastPreview = null;
let figures = null;

function fmt(v, digits) {
  return v === null || v === undefined ? "–" : Number(v).toFixed(digits);
}

async function api(path, body) {
  const r = await fetch(path, {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify(body || {}),
  });
  const j = await r.json().catch(() => ({ error: r.statusText }));
  $("message").textContent = r.ok ? "" : j.error || r.statusText;
  return r.ok ? j : null;
}

async function refresh() {
  const r = await fetch("/api/state");
  if (!r.ok) {
    $("message").textContent = (await r.json().catch(() => ({}))).error || r.statusText;
    return;
  }
  state = await r.json();
  render();
}

function groupLabel(id) {
  const g = state && state.groups.find((g) => g.id === id);
  return g ? g.label : "";
}

function render() {
  $("source").textContent = state.source;
  const sel = $("group");
  const chosen = sel.value;
  sel.innerHTML = "";
  for (const g of state.groups) {
    const o = document.createElement("option");
    o.value = g.id;
    o.textContent = `${g.label}: ${g.runs.length} runs${g.pending ? " (new)" : ""}`;
    sel.appendChild(o);
  }
  if (chosen && state.groups.some((g) => String(g.id) === chosen)) sel.value = chosen;
  const rec = state.recording;
  $("status").textContent = rec ? `recording ${rec[0]}` : "idle";
  $("status").className = "pill " + (rec ? "recording" : "idle");
  $("start").disabled = !!rec || state.groups.length === 0;
  $("stop").disabled = !rec;
  renderOutcome(state.last);
  renderUndecided();
  renderResults();
}

function renderOutcome(o) {
  const box = $("outcome");
  if (!o) {
    box.hidden = true;
    return;
  }
  box.hidden = false;
  const s = o.summary;
  $("take-name").textContent = `${o.name} (${groupLabel(o.group)})`;
  const good = s.verdict.length === 1 && s.verdict[0] === "good";
  $("verdict").textContent = good ? "good" : s.verdict.join("; ");
  $("verdict").className = good ? "good" : "bad";
  $("drift").textContent = fmt(s.drift_deg_per_m, 3);
  $("path-length").textContent = fmt(s.path_length_m, 3);
  $("final-error").textContent = fmt(s.delta_final_deg, 3);
  $("take-frames").textContent = `${s.measured} of ${s.frames} (${fmt(s.unmeasured_percent, 1)} % not measured)`;
  $("problems").textContent = s.reading_problems.length ? s.reading_problems.join("; ") : "none";
  const waiting = state.undecided.some(([u]) => u.name === o.name);
  $("keep").disabled = !waiting;
  $("discard").disabled = !waiting;
  $("keep").dataset.name = o.name;
  $("discard").dataset.name = o.name;
}

function renderUndecided() {
  const others = state.undecided.filter(([u]) => !state.last || u.name !== state.last.name);
  $("undecided-box").hidden = others.length === 0;
  const ul = $("undecided");
  ul.innerHTML = "";
  for (const [u, o] of others) {
    const li = document.createElement("li");
    const verdict = o ? o.summary.verdict.join("; ") : "not tracked in this session";
    li.textContent = u.unkeepable
      ? `${u.name}: ${u.unkeepable} `
      : `${u.name} (${groupLabel(u.group)}): ${verdict} `;
    for (const what of u.unkeepable ? ["discard"] : ["keep", "discard"]) {
      const b = document.createElement("button");
      b.textContent = what === "keep" ? "Keep" : "Discard";
      b.onclick = () => api(`/api/${what}`, { name: u.name });
      li.appendChild(b);
    }
    ul.appendChild(li);
  }
}

function renderResults() {
  const r = state.results;
  $("results-state").textContent = r.computing
    ? "computing…"
    : r.error
      ? r.error
      : r.warnings.length
        ? "warnings: " + r.warnings.join("; ")
        : "";
  $("table4").textContent = r.table4_md || "";
  $("per-run").textContent = r.per_run_md || "";
  const g = state.groups.find((g) => String(g.id) === $("group").value);
  let row = "";
  if (g && r.table4_md && g.trajectory_angle_deg !== null) {
    const lines = r.table4_md.split("\n").filter((l) => l.startsWith("|"));
    const mine = lines.filter((l) => {
      const a = parseFloat(l.split("|")[1]);
      return Math.abs(a - g.trajectory_angle_deg) < 0.01;
    });
    row = mine.length ? lines.slice(0, 2).concat(mine).join("\n") : "";
  }
  $("group-row").textContent = row || "no Table 4 row for this group yet";
  const ul = $("run-list");
  ul.innerHTML = "";
  for (const g of state.groups) {
    for (const run of g.runs) {
      const li = document.createElement("li");
      const a = document.createElement("a");
      a.href = "/api/plot?run=" + encodeURIComponent(run);
      a.target = "_blank";
      a.textContent = `${run} (${g.label})`;
      li.appendChild(a);
      ul.appendChild(li);
    }
  }
}

function showFigures(f) {
  figures = f;
  $("frames").textContent = f.frames;
  $("measured").textContent = f.measured;
  $("dropped").textContent = f.dropped;
  $("gaps").textContent = f.gaps;
  $("p").textContent = f.x_p === null ? "–" : `${fmt(f.x_p, 4)}, ${fmt(f.y_p, 4)}`;
  $("phi").textContent = fmt(f.phi_deg, 3);
  $("sigma-xy").textContent = fmt(f.sigma_xy_mm, 3);
  $("sigma-phi").textContent = fmt(f.sigma_phi_deg, 4);
  $("speed").textContent = fmt(f.speed_m_s, 3);
  $("stand-sigma").textContent = fmt(f.stand_sigma_xy_mm, 3);
  $("time").textContent = fmt(f.time_s, 2);
  $("lag").textContent = fmt(f.lag_s, 3);
  $("late").textContent = f.late_frames;
  $("reason").textContent = f.last_reason || (f.frames ? "measured" : "–");
}

// The field map: the stand's uncertainty as background, the field's outline, the
// trajectory of P so far and its last position.
function drawField() {
  const c = $("field");
  const ctx = c.getContext("2d");
  const [fw, fh] = state ? state.field_m : [3.0, 2.4];
  const m = 30;
  const s = Math.min((c.width - 2 * m) / fw, (c.height - 2 * m) / fh);
  const X = (x) => m + x * s;
  const Y = (y) => c.height - m - y * s;
  ctx.clearRect(0, 0, c.width, c.height);
  if (uncertainty) {
    const [nx, ny] = uncertainty.grid;
    const dx = fw / Math.max(nx - 1, 1), dy = fh / Math.max(ny - 1, 1);
    const max = uncertainty.max_sigma_xy_mm || 1;
    for (const p of uncertainty.points) {
      const t = Math.min(p.sigma_xy_mm / max, 1);
      ctx.fillStyle = `rgb(${255 - 90 * t}, ${255 - 150 * t}, 255)`;
      ctx.fillRect(X(p.x_m - dx / 2), Y(p.y_m + dy / 2), dx * s + 1, dy * s + 1);
    }
    $("field-caption").textContent =
      `Field (floor frame, m): the trajectory of P; background: the stand's uncertainty, up to ${fmt(max, 2)} mm`;
  }
  ctx.strokeStyle = "#37474f";
  ctx.lineWidth = 2;
  ctx.strokeRect(X(0), Y(fh), fw * s, fh * s);
  ctx.fillStyle = "#37474f";
  ctx.font = "12px sans-serif";
  for (let x = 0; x <= fw + 1e-9; x += 0.5) ctx.fillText(x.toFixed(1), X(x) - 8, c.height - m + 14);
  for (let y = 0; y <= fh + 1e-9; y += 0.5) ctx.fillText(y.toFixed(1), 2, Y(y) + 4);
  if (trajectory.length) {
    ctx.strokeStyle = "#c2185b";
    ctx.lineWidth = 2;
    ctx.beginPath();
    trajectory.forEach(([x, y], i) => (i ? ctx.lineTo(X(x), Y(y)) : ctx.moveTo(X(x), Y(y))));
    ctx.stroke();
    const [x, y] = trajectory[trajectory.length - 1];
    ctx.fillStyle = "#d32f2f";
    ctx.beginPath();
    ctx.arc(X(x), Y(y), 5, 0, 2 * Math.PI);
    ctx.fill();
  }
}

function listen() {
  const es = new EventSource("/api/events");
  es.addEventListener("state", () => refresh());
  es.addEventListener("live", (e) => {
    const d = JSON.parse(e.data);
    if (d.from === 0) trajectory = [];
    if (d.from === trajectory.length) trajectory.push(...d.points);
    showFigures(d.figures);
    if (d.preview !== null && d.preview.seq !== lastPreview) {
      // Loaded aside and shown once complete, with its frame number: the server answers
      // only for its latest preview, so the image shown and its number always agree.
      lastPreview = d.preview.seq;
      const { seq, frame } = d.preview;
      const next = new Image();
      next.onload = () => {
        const img = $("preview");
        if (seq > (Number(img.dataset.seq) || 0)) {
          img.src = next.src;
          img.dataset.seq = seq;
          img.dataset.frame = frame;
        }
      };
      next.src = "/api/preview.jpg?seq=" + seq;
    }
    drawField();
  });
  es.onerror = () => ($("message").textContent = "connection to the console lost; retrying…");
  es.onopen = () => ($("message").textContent = "");
}

$("start").onclick = () => api("/api/start", { group: Number($("group").value) });
$("stop").onclick = () => api("/api/stop");
$("keep").onclick = () => api("/api/keep", { name: $("keep").dataset.name });
$("discard").onclick = () => api("/api/discard", { name: $("discard").dataset.name });
$("group").onchange = () => state && renderResults();
$("add-group").onclick = async () => {
  const j = await api("/api/groups", {
    trajectory_angle_deg: Number($("angle").value),
    correction: $("correction").checked,
  });
  if (j) {
    await refresh();
    $("group").value = j.group;
    renderResults();
  }
};

(async () => {
  await refresh();
  const u = await fetch("/api/uncertainty");
  if (u.ok) uncertainty = await u.json();
  drawField();
  listen();
})();
