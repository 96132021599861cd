// The annotation page: walks through the images of the directory, shows
// each with its annotation (or, when it has none, the analysis' objects as
// suggestions to confirm), lets the person correct it with the tools of
// edit.js, and sends the whole annotation to the server after every change
// (the server validates it and replaces the file atomically). Each save
// says which version of the file it was made from (If-Match); a save the
// server refuses because the file changed since (another tab) shows the
// conflict and offers to reload the file or merge (merge.js); a save that
// fails (no answer, no place free, the server busy) is retried with
// back-off, saying "not saved, retrying" until it is saved. It opens on
// the image named in the address (#image=NAME), else on the first image
// that is not complete.
"use strict";

const $ = (id) => document.getElementById(id);
const el = (name, attrs) => {
  const e = document.createElementNS(View.svg.namespaceURI, name);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, String(v));
  return e;
};

let images = [];        // the server's list: name, size, progress
let index = 0;          // the image shown
let doc = null;         // its annotation, as it will be saved
let readOnly = false;   // its file could not be read: shown, never replaced
let edits = new Edit.History();
let selection = [];     // ids of the selected fibres, in the order chosen
let mode = "select";    // "select", "draw" or "cut"
let drawing = [];       // the vertices of the fibre being drawn
const pending = new Map(); // by image name: the newest body not yet saved
let sending = false;
let saves = 0;
const versions = {};    // by image name: the file's version this page's edits start from
const bases = {};       // by image name: the document at that version (for a merge)
let conflict = null;    // {name, version, annotation}: a save refused as stale
const FIRST_RETRY_MS = 500, LAST_RETRY_MS = 8000;

const body = document.body;
body.dataset.loads = "0";
body.dataset.saves = "0";

function message(text) { $("message").textContent = text || ""; }

function setSave(state, text) {
  const s = $("save");
  s.className = "conn " + state;
  s.textContent = text;
  body.dataset.saveState = state;
}

// ----- saving -----

function save() {
  if (!doc || readOnly) return;
  const annotator = $("annotator").value.trim();
  if (annotator) doc.annotator = annotator;
  pending.set(images[index].name, JSON.stringify(doc));
  if (conflict) { showConflict(); return; }   // held until the person chooses
  if (!sending) send();
}

const sleep = (ms) => new Promise((done) => setTimeout(done, ms));

// Sends the newest pending save; a failure that may pass (no answer, 5xx,
// 503 when the page's places are full) is retried with back-off, the
// newest edit always being what is sent.
async function send() {
  sending = true;
  let wait = FIRST_RETRY_MS;
  while (pending.size && !conflict) {
    const [name, text] = pending.entries().next().value;
    setSave("saving", "saving…");
    let r = null, answer = null;
    try {
      r = await fetch(`/api/annotations/${encodeURIComponent(name)}`, {
        method: "PUT",
        headers: { "content-type": "application/json", "if-match": `"${versions[name] || "none"}"` },
        body: text,
      });
      answer = await r.json().catch(() => null);
    } catch (e) {
      r = null;
    }
    if (r && r.ok && answer && answer.ok) {
      if (pending.get(name) === text) pending.delete(name);
      versions[name] = answer.version;
      bases[name] = JSON.parse(text);
      const i = images.findIndex((m) => m.name === name);
      if (i >= 0) images[i] = answer.progress;
      saves += 1;
      body.dataset.saves = String(saves);
      setSave("saved", "saved");
      wait = FIRST_RETRY_MS;
      continue;
    }
    if (r && r.status === 409 && answer) {
      conflict = { name, version: answer.version, annotation: answer.annotation };
      body.dataset.conflicts = String(Number(body.dataset.conflicts || "0") + 1);
      showConflict();
      break;
    }
    if (r && r.status >= 400 && r.status < 500 && r.status !== 408 && r.status !== 429) {
      // Refused for what it is: sending it again cannot help.
      if (pending.get(name) === text) pending.delete(name);
      setSave("error", "not saved");
      message(`not saved: ${answer && answer.error ? `${answer.error.code}: ${answer.error.message}` : `HTTP ${r.status}`}`);
      continue;
    }
    const why = r ? (answer && answer.error ? answer.error.message : `HTTP ${r.status}`) : "no answer from the page's server";
    setSave("retrying", "not saved, retrying");
    body.dataset.retries = String(Number(body.dataset.retries || "0") + 1);
    message(`not saved, retrying in ${(wait / 1000).toFixed(1)} s: ${why}`);
    await sleep(wait);
    wait = Math.min(LAST_RETRY_MS, wait * 2);
  }
  sending = false;
  progress();
}

// ----- a save refused because the file changed since -----

function showConflict() {
  if (!conflict) return;
  setSave("conflict", "not saved: changed elsewhere");
  body.dataset.saveState = "conflict";
  $("conflict").hidden = false;
  const theirs = conflict.annotation ? conflict.annotation.fibres.length : 0;
  $("conflict-text").textContent = `${conflict.name}'s annotation was saved elsewhere (another tab or person) ` +
    `since this page loaded it (it now has ${theirs} fibres); your changes are not saved. ` +
    "Reload theirs (your changes since are dropped), or merge both (theirs, with your changes on top).";
}

function resolve(how) {
  const c = conflict;
  if (!c) return;
  conflict = null;
  $("conflict").hidden = true;
  const mine = pending.has(c.name) ? JSON.parse(pending.get(c.name)) : null;
  pending.delete(c.name);
  versions[c.name] = c.version;
  const theirs = c.annotation;
  if (how === "merge" && mine) {
    const { doc: merged, renumbered } = Merge.threeWay(bases[c.name], mine, theirs);
    bases[c.name] = theirs;
    if (images[index].name === c.name) { doc = merged; edits = new Edit.History(); }
    message(renumbered.length
      ? `merged; your fibres ${renumbered.map(([a, b]) => `${a} → ${b}`).join(", ")} were renumbered`
      : "merged: theirs with your changes");
    pending.set(c.name, JSON.stringify(merged));
    render();
    if (!sending) send();
    return;
  }
  bases[c.name] = theirs;
  if (!theirs) { if (images[index].name === c.name) go(index); return; }   // the file was removed
  if (images[index].name === c.name) {
    doc = theirs;
    edits = new Edit.History();
    selection = [];
  }
  setSave("saved", "reloaded");
  message("reloaded: the annotation as saved elsewhere");
  render();
  if (pending.size && !sending) send();
}

// One change: remembered for undo, drawn, saved.
function change(edit) {
  if (!doc || readOnly) return;
  edits.push(doc);
  const kept = edit(doc);
  if (kept === false) { edits.undo(); return; }
  message("");
  render();
  save();
}

function undo() {
  const before = edits.undo();
  if (!before) { message("nothing to undo"); return; }
  doc = before;
  selection = selection.filter((id) => Edit.byId(doc, id));
  render();
  save();
}

// ----- drawing -----

function render() {
  const fibres = $("fibres"), handles = $("handles");
  fibres.replaceChildren();
  handles.replaceChildren();
  if (doc) {
    const r = View.handleRadius();
    for (const f of doc.fibres) {
      const points = f.polyline_px.map((p) => p.join(",")).join(" ");
      const g = el("g", { "data-id": f.id });
      g.classList.add("s-" + f.status);
      if (f.confirmed === false) g.classList.add("unconfirmed");
      if (selection.includes(f.id)) g.classList.add("selected");
      if (f.group !== null && f.group !== undefined) g.classList.add("grouped");
      g.append(el("polyline", { class: "hit", points, "data-id": f.id }),
        el("polyline", { class: "line", points }));
      fibres.append(g);
      (f.grasp_px || []).forEach((p, k) => {
        const c = el("circle", { cx: p[0], cy: p[1], r, "data-id": f.id, "data-k": k });
        if (selection.includes(f.id)) c.classList.add("selected");
        handles.append(c);
      });
    }
  }
  $("drawing").setAttribute("points", drawing.map((p) => p.join(",")).join(" "));
  table();
  progress();
  tools();
}

View.onZoom((scale) => {
  for (const c of document.querySelectorAll("#handles circle")) c.setAttribute("r", String(7 / scale));
});

function fmtPoint(p) { return `(${p[0].toFixed(0)}, ${p[1].toFixed(0)})`; }

function table() {
  const tbody = document.querySelector("#fibre-table tbody");
  tbody.replaceChildren();
  if (!doc) return;
  for (const f of doc.fibres) {
    const tr = document.createElement("tr");
    tr.dataset.id = String(f.id);
    tr.dataset.status = f.status;
    tr.dataset.confirmed = String(f.confirmed !== false);
    if (selection.includes(f.id)) tr.classList.add("selected");
    if (f.confirmed === false) tr.classList.add("unconfirmed");
    const cells = [
      ["c-id", String(f.id)],
      ["c-status", null],
      ["c-confirmed", f.confirmed === false ? "" : "✓"],
      ["c-group", f.group === null || f.group === undefined ? "–" : String(f.group)],
      ["c-grasp", f.grasp_px ? f.grasp_px.map(fmtPoint).join(" ") : "–"],
      ["c-vertices", String(f.polyline_px.length)],
    ];
    for (const [cls, text] of cells) {
      const td = document.createElement("td");
      td.className = cls;
      if (text === null) {
        const s = document.createElement("span");
        s.className = "status s-" + f.status;
        s.textContent = f.status;
        td.append(s);
      } else {
        td.textContent = text;
      }
      tr.append(td);
    }
    tr.addEventListener("click", (e) => select(f.id, e.shiftKey));
    tbody.append(tr);
  }
}

function progress() {
  if (!images.length) return;
  const complete = images.filter((m) => m.complete).length;
  const confirmed = doc ? doc.fibres.filter((f) => f.confirmed !== false).length : 0;
  const fibres = doc ? doc.fibres.length : 0;
  $("progress").textContent = `image ${index + 1} of ${images.length} · ${images[index].name} · ` +
    `fibres confirmed ${confirmed} / ${fibres} · images complete ${complete} / ${images.length}`;
  $("summary").textContent = doc ? `${fibres} · ${confirmed} confirmed` : "";
  $("complete").setAttribute("aria-pressed", String(Boolean(doc && doc.complete)));
}

function tools() {
  $("t-draw").setAttribute("aria-pressed", String(mode === "draw"));
  $("t-cut").setAttribute("aria-pressed", String(mode === "cut"));
  View.svg.classList.toggle("drawing", mode === "draw");
  View.svg.classList.toggle("cutting", mode === "cut");
  $("t-undo").disabled = edits.size === 0;
  $("prev").disabled = index === 0;
  $("next").disabled = index + 1 >= images.length;
  body.dataset.mode = mode;
}

function statusButtons() {
  Edit.STATUSES.forEach((s, k) => {
    const b = document.createElement("button");
    b.type = "button";
    b.className = "s-" + s;
    b.dataset.status = s;
    b.textContent = `${k + 1} ${s}`;
    b.title = `the selected fibres are ${s} (key ${k + 1})`;
    b.addEventListener("click", () => setStatus(s));
    $("statuses").append(b);
  });
}

// ----- tools -----

function select(id, add) {
  if (add) selection = selection.includes(id) ? selection.filter((x) => x !== id) : selection.concat([id]);
  else selection = [id];
  render();
}

function needSelection(n) {
  if (selection.length >= n) return true;
  message(n === 1 ? "select a fibre first (click it)" : `select ${n} fibres first (Shift-click adds)`);
  return false;
}

function setStatus(s) {
  if (needSelection(1)) change((d) => Edit.setStatus(d, selection, s));
}

function acceptAndNext() {
  if (selection.length) change((d) => Edit.accept(d, selection));
  nextUnconfirmed();
}

function nextUnconfirmed() {
  if (!doc) return;
  const open = doc.fibres.filter((f) => f.confirmed === false);
  if (!open.length) { message("every fibre of this image is confirmed"); return; }
  const after = open.find((f) => selection.length && f.id > selection[0]) || open[0];
  select(after.id, false);
}

function setMode(m) {
  mode = mode === m ? "select" : m;
  drawing = [];
  if (mode === "cut" && selection.length !== 1) {
    message("select the fibre to cut first");
    mode = "select";
  }
  render();
}

function finishDrawing() {
  const line = drawing;
  drawing = [];
  mode = "select";
  if (line.length < 2) { message("a fibre needs two points or more"); render(); return; }
  let id = null;
  change((d) => { id = Edit.addFibre(d, line); });
  selection = [id];
  render();
}

function inside(p) {
  const [w, h] = View.size();
  return [Math.min(w - 0.5, Math.max(-0.5, p[0])), Math.min(h - 0.5, Math.max(-0.5, p[1]))];
}

// A click on the image (not a drag): at image point `p` on `target`.
function clicked(target, p, shift) {
  if (mode === "draw") {
    drawing.push(inside(p));
    render();
    return;
  }
  if (mode === "cut") {
    const id = selection[0];
    mode = "select";
    let other = null;
    change((d) => { other = Edit.cut(d, id, p); if (other === null) { return false; } });
    if (other === null) message("cut inside the fibre, not at its end");
    else selection = [id, other];
    render();
    return;
  }
  const id = target && target.dataset && target.dataset.id;
  if (id !== undefined && target.classList.contains("hit")) select(Number(id), shift);
  else if (!shift) { selection = []; render(); }
}

// ----- pointer: drag a grasp point, pan, click -----

let press = null;
View.svg.addEventListener("pointerdown", (e) => {
  if (e.button !== 0 && e.button !== 1) return;
  const t = e.target;
  press = { x: e.clientX, y: e.clientY, target: t, moved: false, grasp: null };
  if (t.tagName === "circle" && t.dataset.k !== undefined && !readOnly && mode === "select") {
    edits.push(doc);
    press.grasp = { id: Number(t.dataset.id), k: Number(t.dataset.k) };
  }
  View.svg.setPointerCapture(e.pointerId);
});

View.svg.addEventListener("pointermove", (e) => {
  if (!press) return;
  const dx = e.clientX - press.x, dy = e.clientY - press.y;
  if (!press.moved && Math.hypot(dx, dy) < 3) return;
  press.moved = true;
  if (press.grasp) {
    const p = inside(View.toImage(e.clientX, e.clientY));
    Edit.moveGrasp(doc, press.grasp.id, press.grasp.k, p);
    press.target.setAttribute("cx", String(p[0]));
    press.target.setAttribute("cy", String(p[1]));
  } else {
    View.svg.classList.add("panning");
    View.panBy(dx, dy);
    press.x = e.clientX;
    press.y = e.clientY;
  }
});

View.svg.addEventListener("pointerup", (e) => {
  if (!press) return;
  const p = press;
  press = null;
  View.svg.classList.remove("panning");
  if (p.grasp) {
    if (p.moved) {
      if (!selection.includes(p.grasp.id)) selection = [p.grasp.id];
      render();
      save();
    } else {
      edits.undo();
      select(p.grasp.id, e.shiftKey);
    }
    return;
  }
  if (!p.moved) clicked(p.target, View.toImage(e.clientX, e.clientY), e.shiftKey);
});

View.svg.addEventListener("dblclick", (e) => {
  if (mode !== "draw") return;
  e.preventDefault();
  // The double click's second click placed a point on its first.
  const n = drawing.length;
  if (n >= 2 && Math.hypot(drawing[n - 1][0] - drawing[n - 2][0], drawing[n - 1][1] - drawing[n - 2][1]) < 3 * View.handleRadius()) drawing.pop();
  finishDrawing();
});

// ----- keys -----

document.addEventListener("keydown", (e) => {
  if (e.target.tagName === "INPUT") return;
  const k = e.key;
  if ((e.ctrlKey || e.metaKey) && k.toLowerCase() === "z") { e.preventDefault(); undo(); return; }
  if (e.ctrlKey || e.metaKey || e.altKey) return;
  const n = Number(k);
  if (Number.isInteger(n) && n >= 1 && n <= Edit.STATUSES.length) { setStatus(Edit.STATUSES[n - 1]); return; }
  const actions = {
    Enter: () => (mode === "draw" ? finishDrawing() : acceptAndNext()),
    Tab: nextUnconfirmed,
    Escape: () => { mode = "select"; drawing = []; selection = []; message(""); render(); },
    Backspace: () => { if (mode === "draw") { drawing.pop(); render(); } },
    d: () => setMode("draw"), c: () => setMode("cut"),
    m: () => { if (needSelection(2)) change((d) => Edit.merge(d, selection[0], selection[1])); },
    g: () => { if (needSelection(2)) change((d) => Edit.group(d, selection)); },
    u: () => { if (needSelection(1)) change((d) => Edit.ungroup(d, selection)); },
    x: removeSelected, Delete: removeSelected,
    z: undo, f: () => change((d) => Edit.toggleComplete(d)),
    "0": () => View.fit(), "+": () => View.zoomCentre(1.5), "=": () => View.zoomCentre(1.5), "-": () => View.zoomCentre(1 / 1.5),
    PageDown: () => go(index + 1), "]": () => go(index + 1),
    PageUp: () => go(index - 1), "[": () => go(index - 1),
  };
  const act = actions[k] || actions[k.toLowerCase()];
  if (act) { e.preventDefault(); act(); }
});

function removeSelected() {
  if (!needSelection(1)) return;
  const gone = selection;
  selection = [];
  change((d) => Edit.remove(d, gone));
}

// ----- images -----

async function go(i) {
  if (i < 0 || i >= images.length) return;
  index = i;
  edits = new Edit.History();
  Edit.forget();
  selection = [];
  mode = "select";
  drawing = [];
  message("");
  const m = images[i];
  window.history.replaceState(null, "", `#image=${encodeURIComponent(m.name)}`);
  View.show(`/api/images/${encodeURIComponent(m.name)}`, m.width, m.height);
  doc = null;
  readOnly = false;
  render();
  $("caption").textContent = "the analysis is looking at this image…";
  try {
    const r = await fetch(`/api/annotations/${encodeURIComponent(m.name)}`);
    const answer = await r.json();
    if (index !== i) return;
    if (!answer.ok) {
      readOnly = true;
      message(`this image's annotation cannot be used, and is left as it is: ${answer.error.message}`);
      body.dataset.source = "error";
    } else {
      doc = answer.annotation;
      versions[m.name] = answer.version;
      bases[m.name] = JSON.parse(JSON.stringify(answer.annotation));
      body.dataset.source = answer.source;
      $("caption").textContent = answer.source === "file"
        ? "its annotation file, as saved"
        : "the analysis' objects as suggestions (dashed until confirmed); nothing is saved until you change something";
    }
  } catch (e) {
    message(`cannot load the annotation: ${e.message}`);
  }
  body.dataset.image = m.name;
  body.dataset.loads = String(Number(body.dataset.loads) + 1);
  render();
}

async function start() {
  statusButtons();
  for (const [id, act] of Object.entries({
    prev: () => go(index - 1), next: () => go(index + 1),
    complete: () => change((d) => Edit.toggleComplete(d)),
    "t-accept": acceptAndNext, "t-draw": () => setMode("draw"), "t-cut": () => setMode("cut"),
    "t-merge": () => { if (needSelection(2)) change((d) => Edit.merge(d, selection[0], selection[1])); },
    "t-group": () => { if (needSelection(2)) change((d) => Edit.group(d, selection)); },
    "t-ungroup": () => { if (needSelection(1)) change((d) => Edit.ungroup(d, selection)); },
    "t-delete": removeSelected, "t-undo": undo,
    "c-reload": () => resolve("reload"), "c-merge": () => resolve("merge"),
    "t-fit": () => View.fit(), "t-zoom-in": () => View.zoomCentre(1.5), "t-zoom-out": () => View.zoomCentre(1 / 1.5),
  })) $(id).addEventListener("click", act);
  $("annotator").value = localStorage.getItem("fibregrasp-annotator") || "";
  $("annotator").addEventListener("change", () => localStorage.setItem("fibregrasp-annotator", $("annotator").value.trim()));
  const r = await fetch("/api/images");
  const answer = await r.json();
  images = answer.images;
  const named = decodeURIComponent((location.hash.match(/^#image=(.*)$/) || [])[1] || "");
  const at = images.findIndex((m) => m.name === named);
  go(at >= 0 ? at : answer.resume);
}

start();
