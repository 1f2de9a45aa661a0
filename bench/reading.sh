#!/usr/bin/env bash
# Reading and validating a project grows linearly with its size: projects of
# 250, 1000 and 4000 photos (10 000 with --large), as tables and as TOML
# entries, read by colinear (read_project: parse, check every value and id,
# build the image block), with pandas' C parser reading the same three CSV
# tables in the same run as the peer. Prints the time per size, the growth
# for 4x the photos (linear: 4) and the ratio colinear / pandas.
# Run by hand: cargo build --release -p colinear-cli -p colinear-formats --examples
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-$( [ -x .venv/bin/python ] && echo .venv/bin/python || echo python3 )}
cargo build -q --release -p colinear-cli
cargo build -q --release -p colinear-formats --example read_project
out=target/bench/reading
mkdir -p "$out"
sizes="5x50 20x50 40x100"
[ "${1:-}" = "--large" ] && sizes="$sizes 100x100"
has_pandas=$($PYTHON -c "import pandas" 2>/dev/null && echo 1 || echo 0)
printf "%-9s %8s %10s %10s %10s %10s %8s\n" photos obs tables_s growth toml_s pandas_s ratio
prev=""
for s in $sizes; do
    strips=${s%x*}; photos=${s#*x}; n=$((strips * photos)); d=$out/$n
    [ -f "$d/block.toml" ] || target/release/colinear generate aerial -o "$d" --strips "$strips" --photos "$photos" >/dev/null
    # The same project with every point and observation as a TOML entry.
    if [ ! -f "$d/entries.toml" ]; then
        $PYTHON - "$d" <<'PY'
import csv, sys, os
d = sys.argv[1]
head = open(os.path.join(d, "block.toml")).read()
head = "\n".join(l for l in head.splitlines() if not l.startswith(("points =", "observations =")))
with open(os.path.join(d, "entries.toml"), "w") as f:
    f.write(head.replace('photos = "block.photos.csv"', 'photos = "block.photos.csv"') + "\n")
    for r in csv.DictReader(open(os.path.join(d, "block.points.csv"))):
        f.write(f'\n[[point]]\nid = "{r["id"]}"\n')
        if r["X"]:
            f.write(f'X = {r["X"]}\nY = {r["Y"]}\nZ = {r["Z"]}\n')
        if r["role"]:
            f.write(f'role = "{r["role"]}"\n')
        if r.get("sX"):
            f.write(f'sigma = [{r["sX"]}, {r["sY"]}, {r["sZ"]}]\n')
    for r in csv.DictReader(open(os.path.join(d, "block.observations.csv"))):
        f.write(f'\n[[observation]]\nphoto = "{r["photo"]}"\npoint = "{r["point"]}"\nx = {r["x"]}\ny = {r["y"]}\nsigma = {r["sigma"]}\n')
PY
    fi
    obs=$(($(wc -l < "$d/block.observations.csv") - 1))
    best() { local b=999999 t; for _ in 1 2 3; do t=$("$@" | awk '{print $2}'); if (( $(echo "$t < $b" | bc -l) )); then b=$t; fi; done; echo "$b"; }
    tt=$(best target/release/examples/read_project "$d/block.toml")
    te=$(best target/release/examples/read_project "$d/entries.toml")
    tp="-"; ratio="-"
    if [ "$has_pandas" = 1 ]; then
        tp=$($PYTHON -c "
import time, pandas as pd, sys
d = sys.argv[1]; best = 1e9
for _ in range(3):
    t = time.perf_counter()
    for n in ('photos', 'points', 'observations'):
        pd.read_csv(f'{d}/block.{n}.csv', dtype={'id': str, 'photo': str, 'point': str, 'camera': str})
    best = min(best, time.perf_counter() - t)
print(best)" "$d")
        ratio=$(printf "%.2f" "$(echo "$tt / $tp" | bc -l)")
    fi
    growth="-"
    [ -n "$prev" ] && growth=$(printf "%.2f" "$(echo "$tt / $prev" | bc -l)")
    printf "%-9s %8s %10.3f %10s %10.3f %10s %8s\n" "$n" "$obs" "$tt" "$growth" "$te" "$tp" "$ratio"
    prev=$tt
done
echo "tables_s: colinear reading the CSV tables (best of 3); toml_s: the same project as TOML entries;"
echo "growth: time / time of the previous size (4x the photos: linear is 4); ratio: colinear / pandas.read_csv of the same tables."
