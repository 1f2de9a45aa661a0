# Shared by the bench scripts (sourced): building colinear and a Ceres
# driver, best-of-REPEAT wall time and peak memory.

# build_tools DRIVER: colinear's release CLI and target/bench/DRIVER from
# bench/DRIVER.cc (rebuilt when it or ceres_common.h is newer).
build_tools() {
    mkdir -p target/bench
    cargo build -q --release -p colinear-cli
    [ "target/bench/$1" -nt "bench/$1.cc" ] && [ "target/bench/$1" -nt bench/ceres_common.h ] ||
        ${CXX:-g++} -O3 -march=native -std=c++17 -I/usr/include/eigen3 "bench/$1.cc" -o "target/bench/$1" \
            -lceres -lglog -lgflags -lpthread
}

now() { date +%s.%N; }
min() { echo "if ($1 < $2) $1 else $2" | bc -l; }
# run_timed CMD...: sets WALL (best of REPEAT), PEAK (KiB) and OUT (stdout+stderr of the best run).
run_timed() {
    WALL=999999; PEAK=0; OUT=""
    for _ in $(seq "$REPEAT"); do
        local t0 t1 o w
        t0=$(now)
        o=$(/usr/bin/time -f "gnutime_peak %M" "$@" 2>&1) || true
        t1=$(now)
        w=$(echo "$t1 - $t0" | bc -l)
        if (( $(echo "$w < $WALL" | bc -l) )); then WALL=$w; OUT=$o; PEAK=$(echo "$o" | awk '/gnutime_peak/ {print $2}'); fi
    done
}
