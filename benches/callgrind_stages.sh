#!/bin/sh
# Instructions per analysis and stage from a callgrind profile of the analysis
# bench in its frames-only mode (docs/performance.md says how to record it):
#
#   benches/callgrind_stages.sh callgrind.out.<pid> [analyses]
#
# `analyses` is how many analyses the profile holds (FIBREGRASP_BENCH_FRAMES + 1
# for the warm-up; default 5). Each per-blob stage is a function of its own
# (`#[inline(never)]` in src/analysis/inspect.rs), counted with everything it
# calls; a function inlined into others appears under several source files,
# and the largest entry is the one that holds its calls.
set -eu
profile=$1
analyses=${2:-5}
callgrind_annotate --inclusive=yes --tree=calling --threshold=100 --auto=no "$profile" 2>/dev/null |
  awk -v n="$analyses" '
    # "  1,234 (12.3%)  *  path/file.rs:crate::fn::name [binary]": a function
    # with everything it calls; "  567 ( 4.5%)  >   path:callee (3x) [binary]":
    # what it spent in one callee.
    /^ *[0-9,]+ \( *[0-9.]+%\)  +[*>] +[^ :]+:/ {
        cost = $1; gsub(",", "", cost); cost += 0
        kind = $0; sub(/^[^%]*%\) +/, "", kind); kind = substr(kind, 1, 1)
        name = $0; sub(/^.*%\) +[*>] +[^ :]*:/, "", name); sub(/ .*$/, "", name)
        if (kind == "*") {
            caller = name
            if (!(name in inc) || cost > inc[name]) inc[name] = cost
        } else {
            key = caller " > " name
            if (!(key in edge) || cost > edge[key]) edge[key] = cost
        }
    }
    function f(s) { return (s in inc) ? inc[s] : 0 }
    function e(a, b) { return ((a " > " b) in edge) ? edge[a " > " b] : 0 }
    END {
        p = "fibregrasp::analysis::"
        i = p "inspect::"
        total = f(p "analyze")
        inspect = f(i "inspect")
        st["closing"] = f(i "close")
        st["skeleton"] = f(i "thin")
        st["prune"] = f(i "prune_skeleton")
        st["centreline"] = f(i "order_and_smooth") + f(i "refine")
        st["width"] = f(i "coarse_width") + f(i "half_max_width")
        st["clearance"] = f(i "measure") + f(i "clearance")
        inner = 0
        for (s in st) inner += st[s]
        # The grasp search is inlined into the inspection: it is counted here.
        st["grasp and the rest"] = inspect - inner
        st["ring"] = f(p "ring::find_region") + f(p "ring::edge::refine") + f(p "ring::edge::refine_on")
        # The trash test: its own function, or (before it was one) the hulls
        # and diameters analyze itself asks for.
        trash = f(p "parallel::trash")
        if (trash == 0) trash = e(p "analyze", p "geometry::blob_hull") + e(p "analyze", p "geometry::diameter")
        st["trash"] = trash
        st["valley"] = f(p "valley::split_blobs")
        st["threshold and label"] = total - inspect - st["ring"] - trash - st["valley"]
        printf "%-24s %10s\n", "stage", "M instr."
        for (s in st) printf "%-24s %10.2f\n", s, st[s] / n / 1e6 | "sort"
        close("sort")
        printf "%-24s %10.2f\n", "whole analysis", total / n / 1e6
    }'
