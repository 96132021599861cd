// Merging two versions of one image's annotation, for a save refused
// because another tab (or person) saved since this page loaded the file.
// Three-way, fibre by fibre (by id), from the version both started from
// (`base`): a fibre changed on one side only takes that side's change; a
// fibre changed on both keeps this page's; a fibre deleted on one side and
// untouched on the other is deleted; a fibre deleted on one side and
// changed on the other is kept with the change; fibres added on both sides
// under the same id are both kept, this page's renumbered. Nothing either
// side did is dropped without the person seeing it.
"use strict";

const Merge = (() => {
  const same = (a, b) => JSON.stringify(a) === JSON.stringify(b);
  const index = (doc) => new Map((doc ? doc.fibres : []).map((f) => [f.id, f]));

  // The merged document (a new object) and the ids renumbered.
  function threeWay(base, mine, theirs) {
    const b = index(base), m = index(mine), t = index(theirs);
    const out = [];
    const renumbered = [];
    const ids = new Set([...t.keys(), ...m.keys()]);
    let next = Math.max(-1, ...b.keys(), ...m.keys(), ...t.keys()) + 1;
    const taken = new Set();
    // Their order first, then the fibres only this page has.
    const order = [...t.keys(), ...[...m.keys()].filter((id) => !t.has(id))];
    for (const id of order) {
      if (!ids.has(id)) continue;
      const bf = b.get(id), mf = m.get(id), tf = t.get(id);
      const mineChanged = !same(bf, mf), theirsChanged = !same(bf, tf);
      if (bf === undefined && mf && tf && !same(mf, tf)) {
        // Added on both sides under one id: both kept.
        out.push(tf);
        const moved = JSON.parse(JSON.stringify(mf));
        moved.id = next++;
        renumbered.push([id, moved.id]);
        out.push(moved);
      } else if (!mineChanged) {
        if (tf) out.push(tf);            // theirs (changed, kept or deleted)
      } else if (!theirsChanged) {
        if (mf) out.push(mf);            // mine (changed, added or deleted)
      } else {
        // Both changed: this page's change, or the other's if mine deleted it.
        if (mf) out.push(mf); else if (tf) out.push(tf);
      }
      taken.add(id);
    }
    const doc = JSON.parse(JSON.stringify(theirs || mine));
    for (const [k, v] of Object.entries(mine)) {
      if (k === "fibres") continue;
      const baseValue = base ? base[k] : undefined;
      if (!same(baseValue, v)) doc[k] = v;   // fields this page changed
    }
    doc.fibres = out;
    return { doc, renumbered };
  }

  return { threeWay };
})();
