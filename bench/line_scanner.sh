#!/usr/bin/env bash
# colinear against Ceres on three-line scanner flights (colinear generate
# line-scanner: the ADS40-like camera, 60 m/s at 3000 m, fixes every 2 s at
# the GNSS/IMU records, points every 150 m, control at every 8th), the same
# least-squares problem in the same run, both on 2 threads: `colinear
# adjust` whole (reading, check, approximations, iterations, full
# statistics, results written) against Ceres' solve alone
# (bench/ceres_line_scanner.cc: the same line observations through the
# same interpolated poses, GNSS, IMU and control priors, and start;
# SPARSE_SCHUR and ITERATIVE_SCHUR, DENSE_SCHUR up to 500 fixes), best of
# REPEAT runs (default 2). Prints the ratios, peak
# memory and both tools' final vᵀPv, which must agree: Ceres is the
# independent implementation of the model.
# Run by hand; needs Debian's libceres-dev, GNU time and bc:
#   apt-get install libceres-dev time bc
#   bench/line_scanner.sh            # 2 x 60 s, 6 x 150 s, 12 x 300 s
#   bench/line_scanner.sh --large    # + 24 x 600 s
set -euo pipefail
cd "$(dirname "$0")/.."
REPEAT=${REPEAT:-2}
CXX=${CXX:-g++}
export RAYON_NUM_THREADS=2
sizes="2x60 6x150 12x300"
for a in "$@"; do
    case "$a" in
        --large) sizes="$sizes 24x600" ;;
        *) echo "unknown argument $a" >&2; exit 2 ;;
    esac
done
. bench/timing.sh
build_tools ceres_line_scanner

printf "%-9s %6s %8s %-26s %5s %16s %9s %9s %9s %7s\n" strips fixes obs tool iters final_vtpv sigma0 wall_s peak_MiB ratio
for s in $sizes; do
    strips=${s%x*}; seconds=${s#*x}; d=target/bench/line_scanner/$s
    [ -f "$d/flight.toml" ] || target/release/colinear generate line-scanner -o "$d" --strips "$strips" --seconds "$seconds" >/dev/null
    obs=$(($(grep -vc '^#' "$d/flight.observations.csv") - 1))
    fixes=$(cat "$d"/flight.*.trajectory.csv | grep -vc -e '^#' -e '^time')
    solvers="SPARSE_SCHUR ITERATIVE_SCHUR"
    [ "$fixes" -le 500 ] && solvers="DENSE_SCHUR $solvers"
    cbest=999999
    for sol in $solvers; do
        run_timed target/bench/ceres_line_scanner "$d/flight" "$sol" 2
        c=$OUT
        cw=$(echo "$c" | awk '/^wall/ {print $2}')
        printf "%-9s %6s %8s %-26s %5s %16s %9s %9.3f %9.1f\n" "$s" "$fixes" "$obs" "ceres $sol (solve)" \
            "$(echo "$c" | awk '/^iterations/ {print $2}')" "$(echo "$c" | awk '/^final vtpv/ {print $3}')" \
            "$(echo "$c" | awk '/^sigma0/ {print $2}')" "$cw" "$(echo "$PEAK / 1024" | bc -l)"
        cbest=$(min "$cbest" "$cw")
    done
    run_timed target/release/colinear adjust "$d/flight.toml" -o "$d/colinear.results.json" --no-report --timings
    o=$OUT
    iters=$(echo "$o" | awk '/^ITERATIONS/ {f=1; next} f && /^ +[0-9]/ {n++} /termination/ {f=0} END {print n}')
    vtpv=$(echo "$o" | awk '/^SIGMA0/ {for (i=1;i<=NF;i++) if ($i=="vTPv") {v=$(i+2); gsub(",","",v); print v}}')
    s0=$(echo "$o" | awk '/^SIGMA0/ {print $2}')
    ratio=$(printf "%.2f" "$(echo "$WALL / $cbest" | bc -l)")
    printf "%-9s %6s %8s %-26s %5s %16s %9s %9.3f %9.1f %7s\n" "" "" "" "colinear adjust (all)" "$iters" "$vtpv" "$s0" "$WALL" \
        "$(echo "$PEAK / 1024" | bc -l)" "$ratio"
    echo "$o" | grep '^TIMINGS' | sed 's/^/        /'
done
echo "strips: strips x seconds. ratio = colinear adjust's whole run (reading, check, iterations, statistics, results) /"
echo "Ceres' solve alone (its best solver), 2 threads each."
