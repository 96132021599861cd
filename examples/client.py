#!/usr/bin/env python3
"""A small client of fibregrasp's TCP protocol (standard library only).

It subscribes and, for every result, decides for itself whether the result
is fresh enough to act on: the server's `fresh` says the source was running
and the frame was younger than `pipeline.stale_after_ms` *when the line was
written*, but the line may then have waited in this machine's receive buffer
while this program was busy. So it also compares the frame's
`captured_unix_ms` with its own clock (on the same machine as the service,
or with clocks kept in step, e.g. by NTP).

    python3 examples/client.py                      # 127.0.0.1:7878
    python3 examples/client.py 127.0.0.1:9000 --count 5 --max-age-ms 500

It prints what it would do with each result: grasp (fresh, with a graspable
fibre), wait (fresh, nothing graspable) or skip (stale). It ends at the
server's `shutdown` event, an error line (e.g. `lagging`, `evicted`), the
connection's end, or after --count results.
"""

import argparse
import json
import socket
import sys
import time


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("addr", nargs="?", default="127.0.0.1:7878", help="HOST:PORT of the service")
    ap.add_argument("--count", type=int, default=0, help="stop after this many results (0: never)")
    ap.add_argument("--max-age-ms", type=float, default=2000.0,
                    help="a result older than this by this program's clock is not acted on")
    ap.add_argument("--token", default=None, help="the service's [server] token, if it has one")
    ap.add_argument("--timeout-s", type=float, default=30.0, help="give up waiting for a line after this long")
    args = ap.parse_args()

    host, _, port = args.addr.rpartition(":")
    request = {"cmd": "subscribe", "graspable_only": False}
    if args.token:
        request["token"] = args.token
    results = 0
    with socket.create_connection((host, int(port)), timeout=args.timeout_s) as s:
        f = s.makefile("rw", encoding="utf-8", newline="\n")
        f.write(json.dumps(request) + "\n")
        f.flush()
        for line in f:
            msg = json.loads(line)
            if not msg.get("ok"):
                err = msg.get("error", {})
                print(f"server error {err.get('code')}: {err.get('message')}", flush=True)
                return 1 if err.get("code") not in ("lagging", "evicted") else 0
            if msg.get("event") == "shutdown":
                print("the service is stopping", flush=True)
                return 0
            if "frame" not in msg:
                print(f"subscribed (the server queues {msg.get('queue')} results)", flush=True)
                continue
            now_ms = time.time() * 1000.0
            frame = msg["frame"]
            own_age_ms = now_ms - frame["captured_unix_ms"]
            graspable = [o for o in msg.get("objects", []) if o.get("status") == "graspable"]
            if not msg["fresh"]:
                verdict = f"skip: the server says stale (source {msg['source_state']})"
            elif own_age_ms > args.max_age_ms:
                verdict = (f"skip: fresh when sent, but {own_age_ms:.0f} ms old by this clock "
                           f"(limit {args.max_age_ms:.0f} ms)")
            elif graspable:
                g = graspable[0]["grasp"]
                verdict = f"grasp fibre {graspable[0]['id']} at {g['points_px']}"
            else:
                verdict = "wait: nothing graspable"
            print(f"seq {frame['seq']} age {own_age_ms:.0f} ms (server said {msg['age_ms']} ms, "
                  f"fresh {str(msg['fresh']).lower()}), skipped {msg['skipped']}: {verdict}",
                  flush=True)
            results += 1
            if args.count and results >= args.count:
                return 0
    print("the connection ended", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
