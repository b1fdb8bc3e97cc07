#!/usr/bin/env bash
# The measurement behind `feldspar study`'s default of one thread per run (docs/studies.md):
# two quick UCS runs at once on one thread each, against the same two runs one after the other
# on two threads each. Usage: scripts/study-threads.sh [ROUNDS] (default 2), after
# `cargo build --release -p feldspar-cli`.
set -euo pipefail
B="$(cd "$(dirname "$0")/.." && pwd)/target/release/feldspar"
rounds=${1:-2}
dir=$(mktemp -d)
cd "$dir"
"$B" example alashan-ucs > ucs.toml
for round in $(seq "$rounds"); do
    rm -rf a1 a2 b1 b2
    t0=$(date +%s.%N)
    "$B" run ucs.toml --seed 1 --threads 1 --out a1 --quiet > /dev/null &
    "$B" run ucs.toml --seed 2 --threads 1 --out a2 --quiet > /dev/null &
    wait
    t1=$(date +%s.%N)
    "$B" run ucs.toml --seed 1 --threads 2 --out b1 --quiet > /dev/null
    "$B" run ucs.toml --seed 2 --threads 2 --out b2 --quiet > /dev/null
    t2=$(date +%s.%N)
    echo "round $round: 2 runs x 1 thread $(echo "$t1 - $t0" | bc) s; 1 run x 2 threads, twice $(echo "$t2 - $t1" | bc) s"
done
rm -rf "$dir"
