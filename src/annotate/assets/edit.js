// The annotation page's edits: what each tool does to the annotation
// document (`fibregrasp.annotation/1`, kept whole with any field this page
// does not know), and the undo history. No drawing, no network: the page
// calls these, then redraws and saves.
"use strict";

const Edit = (() => {
  // Keys 1–7: the contract's statuses in the paper's order, then not_object.
  const STATUSES = ["too_long", "overlapping", "too_close", "too_short",
    "no_grasp_points", "graspable", "not_object"];
  const MOST_UNDO = 200;

  const byId = (doc, id) => doc.fibres.find((f) => f.id === id);
  const nextId = (doc) => doc.fibres.reduce((m, f) => Math.max(m, f.id + 1), 0);
  const nextGroup = (doc) => doc.fibres.reduce((m, f) => (f.group === null || f.group === undefined ? m : Math.max(m, f.group + 1)), 0);
  const dist = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1]);

  // The point `t` of the way along a polyline (by length).
  function along(line, t) {
    const total = line.slice(1).reduce((s, p, i) => s + dist(line[i], p), 0);
    let want = total * t;
    for (let i = 1; i < line.length; i++) {
      const d = dist(line[i - 1], line[i]);
      if (want <= d && d > 0) {
        const u = want / d;
        return [line[i - 1][0] + u * (line[i][0] - line[i - 1][0]),
                line[i - 1][1] + u * (line[i][1] - line[i - 1][1])];
      }
      want -= d;
    }
    return line[line.length - 1].slice();
  }

  // Grasp points a quarter of the way in from each end, for the person to move.
  const defaultGrasp = (line) => [along(line, 0.25), along(line, 0.75)];

  // Grasp points set aside while a fibre is not graspable, by id, so that
  // making it graspable again brings them back.
  const setAside = new Map();

  function setStatus(doc, ids, status) {
    for (const id of ids) {
      const f = byId(doc, id);
      if (!f) continue;
      if (f.grasp_px) setAside.set(id, f.grasp_px);
      f.status = status;
      f.grasp_px = status === "graspable" ? (f.grasp_px || setAside.get(id) || defaultGrasp(f.polyline_px)) : null;
      f.confirmed = true;
    }
  }

  function accept(doc, ids) {
    for (const id of ids) {
      const f = byId(doc, id);
      if (f) f.confirmed = true;
    }
  }

  function moveGrasp(doc, id, k, p) {
    const f = byId(doc, id);
    if (!f || !f.grasp_px) return;
    f.grasp_px[k] = p;
    f.confirmed = true;
  }

  // A fibre the analysis missed, drawn by the person; its id.
  function addFibre(doc, line) {
    const id = nextId(doc);
    doc.fibres.push({ id, polyline_px: line, status: "graspable",
      grasp_px: defaultGrasp(line), group: null, confirmed: true });
    return id;
  }

  // The nearest point of `line` to `p`: the segment's index and the point.
  function nearest(line, p) {
    let best = { d: Infinity, k: 0, q: line[0] };
    for (let k = 0; k + 1 < line.length; k++) {
      const a = line[k], b = line[k + 1];
      const l2 = (b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2;
      const t = l2 > 0 ? Math.max(0, Math.min(1, ((p[0] - a[0]) * (b[0] - a[0]) + (p[1] - a[1]) * (b[1] - a[1])) / l2)) : 0;
      const q = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
      const d = dist(p, q);
      if (d < best.d) best = { d, k, q };
    }
    return best;
  }

  // Cuts fibre `id` at the point of it nearest to `p` into two fibres that
  // touch (one group); the new fibre's id, or null when `p` is at an end.
  function cut(doc, id, p) {
    const f = byId(doc, id);
    if (!f) return null;
    const { k, q } = nearest(f.polyline_px, p);
    const first = f.polyline_px.slice(0, k + 1).concat([q]);
    const second = [q].concat(f.polyline_px.slice(k + 1));
    const len = (l) => l.slice(1).reduce((s, v, i) => s + dist(l[i], v), 0);
    if (len(first) < 1 || len(second) < 1) return null;
    const group = f.group ?? nextGroup(doc);
    const other = nextId(doc);
    f.polyline_px = first;
    f.group = group;
    f.confirmed = true;
    const g = { ...JSON.parse(JSON.stringify(f)), id: other, polyline_px: second };
    if (f.status === "graspable") {
      f.grasp_px = defaultGrasp(first);
      g.grasp_px = defaultGrasp(second);
    }
    doc.fibres.splice(doc.fibres.indexOf(f) + 1, 0, g);
    return other;
  }

  // Merges fibre `b` into fibre `a`, joined at their nearest ends.
  function merge(doc, a, b) {
    const fa = byId(doc, a), fb = byId(doc, b);
    if (!fa || !fb || a === b) return false;
    const la = fa.polyline_px, lb = fb.polyline_px;
    const ends = [
      [dist(la[la.length - 1], lb[0]), la, lb],
      [dist(la[la.length - 1], lb[lb.length - 1]), la, lb.slice().reverse()],
      [dist(la[0], lb[0]), la.slice().reverse(), lb],
      [dist(la[0], lb[lb.length - 1]), la.slice().reverse(), lb.slice().reverse()],
    ].sort((x, y) => x[0] - y[0])[0];
    fa.polyline_px = ends[1].concat(ends[2]);
    fa.group = fa.group ?? fb.group ?? null;
    fa.confirmed = true;
    if (fa.status === "graspable") fa.grasp_px = defaultGrasp(fa.polyline_px);
    doc.fibres.splice(doc.fibres.indexOf(fb), 1);
    return true;
  }

  // The fibres touch: one group (joining the groups they were in).
  function group(doc, ids) {
    const chosen = ids.map((id) => byId(doc, id)).filter(Boolean);
    if (chosen.length < 2) return false;
    const old = new Set(chosen.map((f) => f.group).filter((g) => g !== null && g !== undefined));
    const g = old.size ? Math.min(...old) : nextGroup(doc);
    for (const f of doc.fibres) {
      if (chosen.includes(f) || old.has(f.group)) {
        f.group = g;
        f.confirmed = true;
      }
    }
    return true;
  }

  function ungroup(doc, ids) {
    for (const id of ids) {
      const f = byId(doc, id);
      if (f) { f.group = null; f.confirmed = true; }
    }
  }

  function remove(doc, ids) {
    doc.fibres = doc.fibres.filter((f) => !ids.includes(f.id));
  }

  // The image is complete: every fibre is marked, those not yet confirmed
  // as they are. Or, again, not complete.
  function toggleComplete(doc) {
    doc.complete = !doc.complete;
    if (doc.complete) for (const f of doc.fibres) f.confirmed = true;
  }

  // Snapshots of the document before each change.
  class History {
    constructor() { this.past = []; }
    push(doc) {
      this.past.push(JSON.stringify(doc));
      if (this.past.length > MOST_UNDO) this.past.shift();
    }
    // The document before the last change, or null.
    undo() { return this.past.length ? JSON.parse(this.past.pop()) : null; }
    get size() { return this.past.length; }
  }

  // Another image: its fibres' ids are others.
  function forget() { setAside.clear(); }

  return { STATUSES, forget, byId, setStatus, accept, moveGrasp, addFibre, cut, merge,
    group, ungroup, remove, toggleComplete, nearest, History };
})();
