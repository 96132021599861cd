#!/usr/bin/env python3
"""How still the tracker's ids hold on a running service (standard library only).

It subscribes to the service (the demo, say) for --seconds and counts, frame
to frame, the id switches per 1,000 object-frames, and the switches of objects
whose footprint did not move (the figure that must be 0):

    cargo run --release -- serve --config config/demo.toml &
    python3 examples/track_ids.py 127.0.0.1:7878 --seconds 600

or reads result lines kept from a subscription
(`fibregrasp query subscribe > results.jsonl`) with --file.

The ids are judged by the footprints alone, not by the tracker's own
matching: an object of one frame follows an object of the frame before when
their bounding boxes overlap by at least half (intersection over union) and
each is the other's best; it *switched* when their `track_id`s differ. Its
footprint *did not move* when every edge of its box is within 1 px of the one
before and its area within 10 %: the same blob, whatever its status says. A
subscriber that reads too slowly skips results (counted); the frames compared
are then the ones it read. Exit status 1 when an object whose footprint did
not move switched.
"""

import argparse
import json
import socket
import sys
import time


def iou(a, b):
    """Intersection over union of two inclusive boxes."""

    def w(lo, hi):
        return max(hi - lo + 1, 0)

    inter = w(max(a[0], b[0]), min(a[2], b[2])) * w(max(a[1], b[1]), min(a[3], b[3]))
    area = lambda b: w(b[0], b[2]) * w(b[1], b[3])
    return inter / (area(a) + area(b) - inter)


def best(o, among):
    """The index of the object of `among` whose box overlaps `o`'s most, by at least half."""
    i_best, v_best = None, 0.5
    for i, b in enumerate(among):
        v = iou(o["bbox_px"], b["bbox_px"])
        if v >= v_best:
            i_best, v_best = i, v
    return i_best


def still(o, b):
    """Whether `o`'s footprint is `b`'s, unmoved."""
    edges = all(abs(o["bbox_px"][k] - b["bbox_px"][k]) <= 1 for k in range(4))
    return edges and abs(o["area_px"] - b["area_px"]) <= 0.1 * max(o["area_px"], b["area_px"])


class Tally:
    def __init__(self):
        self.frames = self.object_frames = self.followed = self.switches = 0
        self.still = self.still_switches = self.status_changed = self.skipped = 0
        self.examples = []

    def compare(self, seq, before, now):
        self.frames += 1
        self.object_frames += len(now)
        for i, o in enumerate(now):
            j = best(o, before)
            if j is None or best(before[j], now) != i:
                continue
            b = before[j]
            self.followed += 1
            switched = o.get("track_id") != b.get("track_id")
            self.status_changed += o["status"] != b["status"]
            self.switches += switched
            if still(o, b):
                self.still += 1
                self.still_switches += switched
            if switched and len(self.examples) < 10:
                self.examples.append(
                    "frame %d: T%s (%s) -> T%s (%s), box %s%s"
                    % (seq, b.get("track_id"), b["status"], o.get("track_id"), o["status"],
                       o["bbox_px"], ", footprint unmoved" if still(o, b) else ""))

    def report(self, what):
        per_k = 1000.0 * self.switches / max(self.object_frames, 1)
        print(what)
        print("frames compared %d, object-frames %d, results skipped by the subscriber %d"
              % (self.frames, self.object_frames, self.skipped))
        print("followed by footprint %d (status changed in %d): id switches %d = %.2f per 1,000 object-frames"
              % (self.followed, self.status_changed, self.switches, per_k))
        print("footprint did not move %d: id switches %d" % (self.still, self.still_switches))
        for e in self.examples:
            print("  " + e)


def results_from_socket(addr, seconds):
    host, port = addr.rsplit(":", 1)
    s = socket.create_connection((host, int(port)), timeout=30)
    s.sendall(b'{"cmd":"subscribe"}\n')
    lines = s.makefile("r", encoding="utf-8")
    first = json.loads(lines.readline())
    if first.get("subscribed") is not True:
        sys.exit("not subscribed: %s" % first)
    until = time.monotonic() + seconds
    for line in lines:
        if time.monotonic() >= until:
            break
        yield json.loads(line)


def results_from_file(path):
    with open(path, encoding="utf-8") as f:
        for line in f:
            yield json.loads(line)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("addr", nargs="?", default="127.0.0.1:7878", help="HOST:PORT of the service")
    ap.add_argument("--seconds", type=float, default=600.0, help="how long to subscribe (600)")
    ap.add_argument("--file", help="read result lines from this file instead")
    a = ap.parse_args()
    results = results_from_file(a.file) if a.file else results_from_socket(a.addr, a.seconds)
    t = Tally()
    before = None
    for r in results:
        if "objects" not in r:
            if r.get("event") == "shutdown" or r.get("ok") is False:
                break
            continue
        t.skipped += r.get("skipped", 0)
        now = r["objects"]
        if before is not None:
            t.compare(r["frame"]["seq"], before, now)
        before = now
    t.report(a.file or "%g s of %s" % (a.seconds, a.addr))
    sys.exit(1 if t.still_switches else 0)


if __name__ == "__main__":
    main()
