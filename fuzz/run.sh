#!/usr/bin/env bash
# Runs every fuzz target for the given seconds each (default 600), one job,
# starting from the committed seeds; findings land in fuzz/artifacts/<target>/.
# Needs the nightly toolchain and cargo-fuzz (cargo install cargo-fuzz).
set -u
cd "$(dirname "$0")"
secs=${1:-600}
for t in adjust project_toml project_json csv_inputs esri_grid bal; do
    mkdir -p corpus/$t
    cp -n seeds/$t/* corpus/$t/ 2>/dev/null || true
    echo "== $t ($secs s)"
    cargo +nightly fuzz run -O $t corpus/$t -- -max_total_time=$secs -max_len=4096 -timeout=10 -rss_limit_mb=2048 2>&1 | grep -E "^#|Done|ERROR|panicked|SUMMARY|stat::" | tail -5
done
