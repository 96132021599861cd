// The live view: told of every analysed frame by server-sent events, it
// fetches one picture at a time (the next only when the last has arrived)
// and shows the table of the frame that picture is of. Paused, it keeps the
// picture and the table as they are (a row can then be clicked while frames
// change) and catches up with the latest frame on resuming.
"use strict";

const view = document.getElementById("view");
const marks = document.getElementById("marks");
const tbody = document.querySelector("#objects tbody");
const scaleSelect = document.getElementById("scale");
const $ = (id) => document.getElementById(id);

// Recent frames' table data by sequence number (the picture may be of a
// frame whose event is a little older or newer than the last one seen).
const frames = new Map();
const KEEP_FRAMES = 64;
let latestSeq = null;   // newest frame announced
let shown = null;       // {seq, url, highlight} of the picture on screen
let loading = false;
let again = false;
// Objects are followed by their track id when the service tracks fibres
// (the per-frame id changes from frame to frame), else by their id.
let selected = null;    // key of the clicked object
// The selected object was not in a frame (it left, or the tracker lost it):
// {key, seq}; the picture is asked for without it until a newer frame.
let absent = null;
let hovered = null;     // key of the object under the pointer
let lastStatus = null;  // previous status, for rates
let paused = false;     // picture and table frozen

// "t7" for track 7, "i3" for the frame's object 3.
function keyOf(o) {
  return o.track_id === null || o.track_id === undefined ? "i" + o.id : "t" + o.track_id;
}

function fmt(v, digits) {
  return v === null || v === undefined ? "–" : Number(v).toFixed(digits);
}
// Points as spans that do not break inside, so that a narrow table wraps
// between them.
function pts(p, digits) {
  return p.flatMap((q, i) => {
    const s = document.createElement("span");
    s.className = "pt";
    s.textContent = "(" + fmt(q[0], digits) + ", " + fmt(q[1], digits) + ")";
    return i === 0 ? [s] : [" ", s];
  });
}
// The overlay's label: T and the track id (with its steady frames), else the id.
function labelOf(o) {
  if (o.track_id === null || o.track_id === undefined) return String(o.id);
  return "T" + o.track_id + (o.stable_frames ? " (" + o.stable_frames + ")" : "");
}

// The object to highlight in the next picture: the selected one, unless it
// was found absent from the newest frame.
function wanted() {
  if (absent !== null && (absent.key !== selected || latestSeq > absent.seq)) absent = null;
  return absent === null ? selected : null;
}

async function fetchPicture() {
  if (latestSeq === null || paused) return;
  if (loading) { again = true; return; }
  loading = true;
  again = false;
  let failed = false;
  try {
    const q = new URLSearchParams({ scale: scaleSelect.value, seq: String(latestSeq) });
    const highlight = wanted();
    if (highlight !== null) {
      q.set(highlight[0] === "t" ? "highlight_track" : "highlight", highlight.slice(1));
    }
    const r = await fetch("/snapshot.png?" + q.toString(), { cache: "no-store" });
    // A fibre clicked a moment ago may have left the frame: the service says
    // so (400); show the frame without it, and try again with a newer frame.
    if (r.status === 400 && highlight !== null) { absent = { key: highlight, seq: latestSeq }; again = true; return; }
    if (!r.ok) { failed = true; return; }
    const seq = Number(r.headers.get("x-frame-seq"));
    const hl = r.headers.get("x-highlight");
    const hlTrack = r.headers.get("x-highlight-track");
    const blob = await r.blob();
    if (paused) return; // asked for before the pause: the picture stays as it was
    const url = URL.createObjectURL(blob);
    await new Promise((ok) => { view.onload = ok; view.onerror = ok; view.src = url; });
    if (shown && shown.url) URL.revokeObjectURL(shown.url);
    const lit = hlTrack !== null ? "t" + hlTrack : hl !== null ? "i" + hl : null;
    shown = { seq, url, highlight: lit };
    view.dataset.seq = String(seq);
    // Which picture the frame number names: until the next one's load is
    // announced, the element may already show it.
    view.dataset.url = url;
    view.dataset.highlight = hl === null ? "" : hl;
    view.dataset.highlightTrack = hlTrack === null ? "" : hlTrack;
    view.dataset.loads = String(Number(view.dataset.loads || 0) + 1);
    // A picture on screen gets its table, even if paused meanwhile.
    showTable(true);
    if (paused) showPausedMark();
  } catch (e) {
    console.warn("picture:", e);
    failed = true;
  } finally {
    loading = false;
    if (failed) { setTimeout(fetchPicture, 500); return; }
    const stale = shown === null || latestSeq > shown.seq || (shown.highlight !== wanted());
    if (again || stale) setTimeout(fetchPicture, 0);
  }
}

function showTable(evenPaused) {
  if (paused && !evenPaused) return;
  const f = shown && frames.get(shown.seq);
  if (!f) return; // its event has not come yet; the frame event will call again
  if (tbody.dataset.seq === String(f.seq)) return;
  tbody.dataset.seq = String(f.seq);
  tbody.replaceChildren(...f.objects.map((o) => {
    const tr = document.createElement("tr");
    tr.dataset.id = String(o.id);
    tr.dataset.key = keyOf(o);
    if (o.track_id !== null && o.track_id !== undefined) tr.dataset.track = String(o.track_id);
    tr.dataset.status = o.status;
    if (keyOf(o) === selected) tr.classList.add("selected");
    if ((f.attempt_track_ids || []).includes(o.track_id)) tr.classList.add("attempt");
    const g = o.grasp;
    const status = document.createElement("span");
    status.className = "status s-" + o.status;
    status.textContent = o.status.replaceAll("_", " ");
    // Why: the rule's sentence on hover; a click draws its evidence.
    const why = o.reason ? o.reason.message : null;
    // In the header's order: what the bench looks at first.
    const cells = [
      ["label", labelOf(o)],
      ["status", [status]],
      ["grasp", g ? pts(g.points_px, 1) : "–"],
      ["length", fmt(o.length_um, 0)],
      ["width", fmt(o.width_um, 1)],
      ["curl", fmt(o.curl, 3)],
      ["id", String(o.id)],
      ["stage", g && g.points_stage_um ? pts(g.points_stage_um, 0) : "–"],
    ];
    for (const [name, c] of cells) {
      const td = document.createElement("td");
      td.className = "c-" + name;
      if (typeof c === "string") td.textContent = c; else td.replaceChildren(...c);
      if (name === "status" && why) { td.title = why; td.dataset.rule = o.reason.rule; }
      tr.appendChild(td);
    }
    tr.addEventListener("mouseenter", () => { hovered = keyOf(o); drawMarks(); });
    tr.addEventListener("mouseleave", () => { hovered = null; drawMarks(); });
    tr.addEventListener("click", () => select(keyOf(o)));
    return tr;
  }));
  const n = (s) => f.objects.filter((o) => o.status === s).length;
  $("summary").textContent = f.objects.length + " objects, " + n("graspable") + " graspable";
  $("caption").textContent = "frame " + f.seq + ", captured " +
    new Date(f.captured_unix_ms).toLocaleTimeString() + ", " + f.width + "×" + f.height + " px, analysed in " +
    fmt(f.analysis_ms, 0) + " ms";
  drawMarks();
}

// Freezes or thaws the picture and the table; thawed, they catch up with
// the latest frame.
function setPaused(p) {
  paused = p;
  document.body.classList.toggle("paused", paused);
  document.body.dataset.paused = String(paused);
  const b = $("pause");
  b.textContent = paused ? "resume" : "pause";
  b.setAttribute("aria-pressed", String(paused));
  showPausedMark();
  if (!paused) {
    showTable();
    fetchPicture();
  }
}

function showPausedMark() {
  const m = $("paused");
  m.hidden = !paused;
  if (paused) {
    m.textContent = "paused at frame " + (shown ? shown.seq : "–") +
      (latestSeq !== null && shown && latestSeq > shown.seq ? ", latest " + latestSeq : "");
  }
}

function select(key) {
  selected = selected === key ? null : key;
  for (const tr of tbody.rows) tr.classList.toggle("selected", tr.dataset.key === selected);
  drawMarks();
  fetchPicture();
}

// Outlines the hovered (and the selected) object at once, before the
// highlighted picture arrives.
function drawMarks() {
  const f = shown && frames.get(shown.seq);
  const w = view.clientWidth, h = view.clientHeight;
  marks.width = w;
  marks.height = h;
  const ctx = marks.getContext("2d");
  ctx.clearRect(0, 0, w, h);
  if (!f || !f.width) return;
  const k = w / f.width;
  for (const [key, colour] of [[selected, "#ffffff"], [hovered, "#00d2ff"]]) {
    const o = key === null ? null : f.objects.find((x) => keyOf(x) === key);
    if (!o) continue;
    const [x0, y0, x1, y1] = o.bbox_px;
    const pad = 6;
    ctx.lineWidth = 2;
    ctx.strokeStyle = colour;
    ctx.strokeRect(x0 * k - pad, y0 * k - pad, (x1 - x0 + 1) * k + 2 * pad, (y1 - y0 + 1) * k + 2 * pad);
  }
  // The fibre under an open grasp attempt (while the grippers let it be seen).
  for (const t of f.attempt_track_ids || []) {
    const o = f.objects.find((x) => x.track_id === t);
    if (!o) continue;
    const [x0, y0, x1, y1] = o.bbox_px;
    ctx.setLineDash([6, 4]);
    ctx.lineWidth = 2;
    ctx.strokeStyle = "#ff9f1a";
    ctx.strokeRect(x0 * k - 10, y0 * k - 10, (x1 - x0 + 1) * k + 20, (y1 - y0 + 1) * k + 20);
    ctx.setLineDash([]);
  }
}

function showStatus(s) {
  const state = s.source && s.source.state;
  $("c-source").textContent = (s.source ? s.source.kind + ": " : "") + (state || "?");
  const fr = s.frames || {};
  const set = s.source && s.source.stats && s.source.stats.fps;
  $("c-fps").textContent = fmt(fr.fps_measured, 1) + " / " +
    (set === null || set === undefined ? "–" : String(Math.round(set * 1000) / 1000));
  if (lastStatus && s.now_unix_ms > lastStatus.now_unix_ms) {
    const dt = (s.now_unix_ms - lastStatus.now_unix_ms) / 1000;
    $("c-fps-an").textContent = fmt((fr.analysed - lastStatus.frames.analysed) / dt, 1);
  }
  lastStatus = s;
  $("c-dropped").textContent = String(fr.dropped);
  $("c-skipped").textContent = fr.skipped + " / " + fr.failed;
  const a = s.analysis_ms || {};
  $("c-analysis").textContent = fmt(a.p50, 0) + " / " + fmt(a.p99, 0) + " ms";
  const age = $("c-age");
  if (s.latest) {
    age.textContent = fmt(s.latest.age_ms, 0) + " ms";
    age.classList.toggle("stale", !s.latest.fresh);
    $("c-seq").textContent = String(s.latest.seq);
  } else {
    age.textContent = "no frame yet";
  }
  if (s.web) $("c-viewers").textContent = String(s.web.viewers);
  const at = s.attempts;
  if (at) {
    const recent = (at.recent || []).map((r) => "T" + r.track_id + " " + r.outcome.replaceAll("_", " "));
    $("c-attempts").textContent = (at.open ? at.open + " open" + (recent.length ? " · " : "") : "") +
      (recent.join(", ") || (at.open ? "" : "none"));
  }
}

const events = new EventSource("/events");
events.addEventListener("open", () => { $("conn").textContent = "live"; $("conn").className = "conn live"; });
events.addEventListener("error", () => { $("conn").textContent = "reconnecting…"; $("conn").className = "conn lost"; });
events.addEventListener("frame", (e) => {
  const f = JSON.parse(e.data);
  frames.set(f.seq, f);
  while (frames.size > KEEP_FRAMES) frames.delete(frames.keys().next().value);
  latestSeq = latestSeq === null ? f.seq : Math.max(latestSeq, f.seq);
  document.body.dataset.latestSeq = String(latestSeq);
  const age = $("c-age");
  age.textContent = fmt(f.age_ms, 0) + " ms";
  age.classList.toggle("stale", !f.fresh);
  $("c-seq").textContent = String(f.seq);
  if (paused) {
    // The picture on screen may have come before its frame's event.
    if (shown && f.seq === shown.seq) showTable(true);
    showPausedMark();
    return;
  }
  showTable();
  fetchPicture();
});
events.addEventListener("status", (e) => showStatus(JSON.parse(e.data)));
scaleSelect.addEventListener("change", () => { if (shown && !paused) shown.seq = -1; fetchPicture(); });
$("pause").addEventListener("click", () => setPaused(!paused));
document.addEventListener("keydown", (e) => {
  if (e.key !== "p" && e.key !== "P") return;
  if (e.ctrlKey || e.metaKey || e.altKey) return;
  if (e.target && ["INPUT", "SELECT", "TEXTAREA"].includes(e.target.tagName)) return;
  e.preventDefault();
  setPaused(!paused);
});
$("stage-toggle").addEventListener("click", () => {
  const t = $("objects");
  const open = t.classList.toggle("hide-stage") === false;
  $("stage-toggle").setAttribute("aria-expanded", String(open));
  $("stage-toggle").textContent = open ? "stage µm ▾" : "stage µm ▸";
});
window.addEventListener("resize", drawMarks);

// The pairs for bonds on the latest frame (`/pairs.json`, as `pairs` over
// TCP), asked for every two seconds while not paused; one request at a time.
let pairsLoading = false;
function showPairs(doc) {
  const body = document.querySelector("#pairs tbody");
  body.replaceChildren();
  const list = doc.pairs || [];
  $("pairs-summary").textContent = "frame " + doc.seq + " · " + (list.length ? list.length + " proposed" : "none proposed");
  const who = (m) => (m.track_id === null || m.track_id === undefined ? "" : "T" + m.track_id + " ") + "(" + m.object + ")";
  for (const p of list) {
    const tr = document.createElement("tr");
    const cells = [
      who(p.lift),
      who(p.base),
      pts([p.crossing_px], 0),
      fmt(p.angle_deg, 0),
      fmt(p.free_um.lift[0], 0) + " / " + fmt(p.free_um.lift[1], 0) + " | " + fmt(p.free_um.base[0], 0) + " / " + fmt(p.free_um.base[1], 0),
      pts(p.place_px, 0),
      fmt(p.score, 2),
    ];
    for (const c of cells) {
      const td = document.createElement("td");
      if (Array.isArray(c)) td.append(...c); else td.textContent = c;
      tr.append(td);
    }
    body.append(tr);
  }
}
function fetchPairs() {
  if (paused || pairsLoading || latestSeq === null) return;
  pairsLoading = true;
  fetch("/pairs.json", { cache: "no-store" })
    .then((r) => (r.ok ? r.json() : null))
    .then((doc) => { if (doc && doc.ok) showPairs(doc); })
    .catch(() => {})
    .finally(() => { pairsLoading = false; });
}
setInterval(fetchPairs, 2000);

// The population of the fibres seen (`/population.json`, as `population`
// over TCP): its figures, and its length and curl histograms drawn as bars
// (the last, orange, bar counts the values beyond the bins). Asked for every
// five seconds while not paused; one request at a time.
let populationLoading = false;
// Drawn as markup set on the <svg> (its children are then SVG elements).
function drawHistogram(svg, h, label) {
  const bars = h.counts.concat([h.above]);
  const top = Math.max(1, ...bars);
  const w = 300 / bars.length;
  const parts = bars.map((n, i) => {
    const height = (100 * n) / top;
    const last = i === bars.length - 1;
    const title = last
      ? n + " at " + label(i * h.step) + " or more"
      : n + " in " + label(i * h.step) + "–" + label((i + 1) * h.step);
    return '<rect x="' + (i * w + 0.5) + '" y="' + (105 - height) + '" width="' + Math.max(0.5, w - 1) +
      '" height="' + height + '"' + (last ? ' class="above"' : "") + "><title>" + title + "</title></rect>";
  });
  const ticks = [[0, label(0)], [150, label((h.counts.length / 2) * h.step)], [300 - 6 * w, label(h.counts.length * h.step) + "+"]];
  for (const [x, text] of ticks) parts.push('<text x="' + x + '" y="116">' + text + "</text>");
  parts.push('<text x="2" y="9">max ' + top + "</text>");
  svg.innerHTML = parts.join("");
}
function showPopulation(doc) {
  const cut = doc.rule.lower_cut_off_um > 0 ? " (≥ " + fmt(doc.rule.lower_cut_off_um, 0) + " µm)" : "";
  $("population-summary").textContent = "N " + doc.n + " · L_n " + fmt(doc.l_n_um, 0) + " µm · L_l " + fmt(doc.l_l_um, 0) + " µm" + cut +
    " · fines (< " + fmt(doc.rule.fines_below_um, 0) + " µm) " + (doc.fines_share === null ? "–" : fmt(100 * doc.fines_share, 1) + " %") +
    " · curl index " + fmt(doc.curl_index_mean, 3) + " · kink index " + fmt(doc.kink_index_mean_per_mm, 2) + " /mm" +
    " · width " + (doc.width_um ? fmt(doc.width_um.p10, 0) + "–" + fmt(doc.width_um.median, 0) + "–" + fmt(doc.width_um.p90, 0) + " µm" : "–") +
    (doc.kept.complete ? "" : " · " + doc.kept.evicted + " forgotten");
  $("length-step").textContent = fmt(doc.length_histogram_um.step, 0) + " µm";
  $("curl-step").textContent = fmt(doc.curl_index_histogram.step, 2);
  drawHistogram($("length-histogram"), doc.length_histogram_um, (v) => fmt(v, 0));
  drawHistogram($("curl-histogram"), doc.curl_index_histogram, (v) => fmt(v, 2));
}
function fetchPopulation() {
  if (paused || populationLoading || latestSeq === null) return;
  populationLoading = true;
  fetch("/population.json", { cache: "no-store" })
    .then((r) => r.json().catch(() => null))
    .then((doc) => {
      if (doc && doc.ok) showPopulation(doc);
      else if (doc && doc.error) $("population-summary").textContent = doc.error.message || "";
    })
    .catch(() => {})
    .finally(() => { populationLoading = false; });
}
setInterval(fetchPopulation, 5000);
