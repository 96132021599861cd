// The annotation page's view: the image and its fibres in one SVG, zoomed
// and panned by one transform (image coordinates inside, pixel centres on
// whole numbers, as the annotation's), so a full 2452×2056 frame can be
// looked at whole or pixel by pixel. Strokes keep their width on screen;
// the grasp point handles are resized to stay the same on screen.
"use strict";

const View = (() => {
  const svg = document.getElementById("stage");
  const world = document.getElementById("world");
  const frame = document.getElementById("frame");
  const HANDLE_PX = 7;   // radius of a grasp point handle on screen
  const MOST_ZOOM = 16;  // screen pixels per image pixel at most
  let width = 1, height = 1;
  let scale = 1, tx = 0, ty = 0;
  const zoomListeners = [];

  function apply() {
    world.setAttribute("transform", `translate(${tx} ${ty}) scale(${scale})`);
    svg.dataset.scale = String(scale);
    for (const f of zoomListeners) f(scale);
  }

  function leastZoom() {
    const r = svg.getBoundingClientRect();
    return Math.min(r.width / width, r.height / height) / 2;
  }

  // The whole frame, centred.
  function fit() {
    const r = svg.getBoundingClientRect();
    scale = Math.min(r.width / width, r.height / height);
    tx = (r.width - width * scale) / 2;
    ty = (r.height - height * scale) / 2;
    apply();
  }

  // Zooms by `factor` keeping the point at (cx, cy) (client coordinates) in place.
  function zoomAt(factor, cx, cy) {
    const r = svg.getBoundingClientRect();
    const x = cx - r.left, y = cy - r.top;
    const next = Math.min(MOST_ZOOM, Math.max(leastZoom(), scale * factor));
    tx = x - (x - tx) * (next / scale);
    ty = y - (y - ty) * (next / scale);
    scale = next;
    apply();
  }

  function zoomCentre(factor) {
    const r = svg.getBoundingClientRect();
    zoomAt(factor, r.left + r.width / 2, r.top + r.height / 2);
  }

  // Client coordinates to image coordinates.
  function toImage(clientX, clientY) {
    const r = svg.getBoundingClientRect();
    return [(clientX - r.left - tx) / scale, (clientY - r.top - ty) / scale];
  }

  function panBy(dx, dy) {
    tx += dx;
    ty += dy;
    apply();
  }

  // Shows the image at `url`, `w`×`h` px, fitted.
  function show(url, w, h) {
    width = w;
    height = h;
    frame.setAttribute("width", String(w));
    frame.setAttribute("height", String(h));
    frame.setAttribute("href", url);
    fit();
  }

  svg.addEventListener("wheel", (e) => {
    e.preventDefault();
    zoomAt(Math.exp(-e.deltaY * 0.0015), e.clientX, e.clientY);
  }, { passive: false });

  window.addEventListener("resize", () => fit());

  return {
    svg, show, fit, zoomAt, zoomCentre, toImage, panBy,
    handleRadius: () => HANDLE_PX / scale,
    onZoom: (f) => zoomListeners.push(f),
    size: () => [width, height],
  };
})();
