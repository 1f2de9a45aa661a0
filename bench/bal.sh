#!/usr/bin/env bash
# colinear against Ceres on the same BAL files, same run, both on 2 threads,
# same stopping rules (Ceres' defaults), best of REPEAT runs each (default 3).
# Run by hand; needs Debian's libceres-dev, GNU time, bc, and a release build:
#   apt-get install libceres-dev time bc && cargo build --release -p colinear-cli
#   bench/bal.sh                  # the real Ladybug-49 problem
#   bench/bal.sh --synthetic      # + the three BAL-sized synthetic problems
#   bench/bal.sh FILE...          # any BAL files (.bz2 too)
# Ceres runs with every Schur solver that suits the size (DENSE_SCHUR up to
# 200 cameras, SPARSE_SCHUR, ITERATIVE_SCHUR + SCHUR_JACOBI up to 200 cameras
# — beyond that it takes minutes) and the ratio is taken against its best.
# The synthetic problems come from ../shared/tools/gen_bal.py (needs numpy:
# PYTHON defaults to .venv/bin/python when `make test` has made it).
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p target/bench
REPEAT=${REPEAT:-3}
PYTHON=${PYTHON:-$( [ -x .venv/bin/python ] && echo .venv/bin/python || echo python3 )}
CXX=${CXX:-g++}
$CXX -O3 -march=native -std=c++17 -I/usr/include/eigen3 bench/ceres_bal.cc -o target/bench/ceres_bal -lceres -lglog -lgflags -lpthread
files=("$@")
if [ ${#files[@]} -eq 0 ] || [ "${files[0]}" = "--synthetic" ]; then
    files=(testdata/reference/bal/problem-49-7776-pre.txt)
    if [ "${1:-}" = "--synthetic" ]; then
        for spec in "16 22106 83718 orbit" "93 61203 287451 orbit" "1723 156502 678718 street"; do
            set -- $spec
            f=target/bench/synth-$1-$2.txt
            [ -f "$f" ] || $PYTHON ../shared/tools/gen_bal.py --cams $1 --points $2 --obs $3 --mode $4 -o "$f" >/dev/null
            files+=("$f")
        done
    fi
fi

# best_of CMD...: runs CMD REPEAT times; prints the output of the fastest
# run with its peak memory (KiB) appended as "peak KIB".
best_of() {
    local best="" bw=999999 o w
    for _ in $(seq "$REPEAT"); do
        o=$(/usr/bin/time -f "gnutime_peak %M" "$@" 2>&1) || true
        w=$(echo "$o" | awk '/^wall/ {print ($2 == "time") ? $3 : $2}')
        if (( $(echo "$w < $bw" | bc -l) )); then bw=$w; best=$o; fi
    done
    echo "$best"
}
field() { echo "$1" | awk -v k="$2" '$0 ~ "^"k {print $NF}'; }

printf "%-26s %-24s %5s %16s %16s %9s %9s %7s\n" problem tool iters initial final wall_s peak_MiB ratio
for f in "${files[@]}"; do
    ncam=$(head -c 200 "$f" | awk 'NR==1 {print $1}')
    case "$f" in *.bz2) ncam=0 ;; esac
    solvers="SPARSE_SCHUR"
    if [ "$ncam" -le 200 ]; then solvers="DENSE_SCHUR SPARSE_SCHUR ITERATIVE_SCHUR"; fi
    cbest=999999
    for s in $solvers; do
        c=$(best_of target/bench/ceres_bal "$f" $s 2)
        cw=$(echo "$c" | awk '/^wall/ {print $2}')
        printf "%-26s %-24s %5s %16s %16s %9.3f %9.1f\n" "$(basename "$f")" "ceres $s" "$(field "$c" iterations)" \
            "$(echo "$c" | awk '/^initial/ {print $3}')" "$(echo "$c" | awk '/^final/ {print $3}')" "$cw" \
            "$(echo "$(field "$c" gnutime_peak) / 1024" | bc -l)"
        if (( $(echo "$cw < $cbest" | bc -l) )); then cbest=$cw; fi
    done
    o=$(best_of target/release/colinear bal "$f" --threads 2)
    ow=$(echo "$o" | awk '/^wall time/ {print $3}')
    printf "%-26s %-24s %5s %16s %16s %9.3f %9.1f %7.2f\n" "" "colinear $(echo "$o" | awk '/^solver/ {print $2}')" \
        "$(echo "$o" | awk '/^iterations/ {print $2}')" "$(echo "$o" | awk '/^initial cost/ {print $3}')" \
        "$(echo "$o" | awk '/^final cost/ {print $3}')" "$ow" "$(echo "$(field "$o" gnutime_peak) / 1024" | bc -l)" \
        "$(echo "$ow / $cbest" | bc -l)"
done
echo "ratio = colinear wall time / the best Ceres wall time on that problem (2 threads each); the target is <= 0.33."
echo "Iterations: Ceres does not count the step that met the function tolerance; colinear does (one more)."
