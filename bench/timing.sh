# Shared by the bench scripts (sourced): best-of-REPEAT wall time and peak memory.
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
