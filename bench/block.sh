#!/usr/bin/env bash
# colinear against Ceres on realistic aerial blocks (colinear generate aerial:
# c = 100 mm, 1:10 000, 60 % / 30 % overlap, weighted control, GNSS-grade
# approximations), the same least-squares problem in the same run, both on
# 2 threads: `colinear adjust` whole (reading, check, approximations,
# iterations, full statistics, results written) against Ceres' solve alone
# (bench/ceres_block.cc: the same collinearity residuals, weighted control
# priors and start; SPARSE_SCHUR, and DENSE_SCHUR where it finishes in
# reasonable time), best of REPEAT runs (default 2). With --covariance,
# Ceres' Covariance of every photo and point block is timed too (SPARSE_QR;
# it takes minutes from 1000 photos on). Prints the ratios and peak memory.
# Run by hand; needs Debian's libceres-dev, GNU time and bc:
#   apt-get install libceres-dev time bc
#   bench/block.sh                 # 250, 1000 and 4000 photos
#   bench/block.sh --large         # + 10 000 photos
#   bench/block.sh --covariance    # + Ceres' covariance (slow)
set -euo pipefail
cd "$(dirname "$0")/.."
REPEAT=${REPEAT:-2}
CXX=${CXX:-g++}
export RAYON_NUM_THREADS=2
sizes="10x25 20x50 40x100"
covariance=0
for a in "$@"; do
    case "$a" in
        --large) sizes="$sizes 100x100" ;;
        --covariance) covariance=1 ;;
        *) echo "unknown argument $a" >&2; exit 2 ;;
    esac
done
. bench/timing.sh
build_tools ceres_block

printf "%-7s %8s %-26s %5s %16s %9s %9s %9s %9s\n" photos obs tool iters final_vtpv sigma0 wall_s peak_MiB ratio
prev_photos=""; prev_wall=""
for s in $sizes; do
    strips=${s%x*}; photos=${s#*x}; n=$((strips * photos)); d=target/bench/block/$n
    [ -f "$d/block.toml" ] || target/release/colinear generate aerial -o "$d" --strips "$strips" --photos "$photos" >/dev/null
    obs=$(($(wc -l < "$d/block.observations.csv") - 1))
    solvers="SPARSE_SCHUR"
    [ "$n" -le 300 ] && solvers="DENSE_SCHUR SPARSE_SCHUR"
    cbest=999999
    for sol in $solvers; do
        run_timed target/bench/ceres_block "$d/block" "$sol" 2
        c=$OUT
        cw=$(echo "$c" | awk '/^wall/ {print $2}')
        printf "%-7s %8s %-26s %5s %16s %9s %9.3f %9.1f\n" "$n" "$obs" "ceres $sol (solve)" \
            "$(echo "$c" | awk '/^iterations/ {print $2}')" "$(echo "$c" | awk '/^final vtpv/ {print $3}')" \
            "$(echo "$c" | awk '/^sigma0/ {print $2}')" "$cw" "$(echo "$PEAK / 1024" | bc -l)"
        cbest=$(min "$cbest" "$cw")
    done
    ccov=""
    if [ "$covariance" = 1 ]; then
        c=$(target/bench/ceres_block "$d/block" SPARSE_SCHUR 2 covariance)
        ccov=$(echo "$c" | awk '/^covariance wall/ {print $3}')
        printf "%-7s %8s %-26s %5s %16s %9s %9.3f\n" "" "" "ceres Covariance (SPARSE_QR)" "" "" "" "$ccov"
    fi
    run_timed target/release/colinear adjust "$d/block.toml" -o "$d/colinear.results.json" --no-report --timings
    o=$OUT
    iters=$(echo "$o" | awk '/^ITERATIONS/ {f=1; next} f && /^ +[0-9]/ {n++} /termination/ {f=0} END {print n}')
    vtpv=$(echo "$o" | awk '/^SIGMA0/ {for (i=1;i<=NF;i++) if ($i=="vTPv") {v=$(i+2); gsub(",","",v); print v}}')
    s0=$(echo "$o" | awk '/^SIGMA0/ {print $2}')
    ratio=$(printf "%.2f" "$(echo "$WALL / $cbest" | bc -l)")
    printf "%-7s %8s %-26s %5s %16s %9s %9.3f %9.1f %9s\n" "" "" "colinear adjust (all)" "$iters" "$vtpv" "$s0" "$WALL" \
        "$(echo "$PEAK / 1024" | bc -l)" "$ratio"
    if [ -n "$ccov" ]; then
        printf "%-7s %8s %-26s %5s %16s %9s %9s %9s %9.3f\n" "" "" "  vs ceres solve+covariance" "" "" "" "" "" \
            "$(echo "$WALL / ($cbest + $ccov)" | bc -l)"
    fi
    echo "$o" | grep '^TIMINGS' | sed 's/^/        /'
    if [ -n "$prev_wall" ]; then
        printf "        growth: %sx the photos cost %.2fx the time\n" "$(echo "$n / $prev_photos" | bc)" "$(echo "$WALL / $prev_wall" | bc -l)"
    fi
    prev_photos=$n; prev_wall=$WALL
done
echo "ratio = colinear adjust's whole run (reading, check, iterations, statistics, results) / Ceres' solve alone (its"
echo "best solver), 2 threads each. Targets at 1000 photos: <= 0.5 (moonshot 0.33); <= 0.1 of solve + covariance."
