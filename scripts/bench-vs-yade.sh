#!/usr/bin/env bash
# Feldspar against YADE on the same bonded assembly: a planar triangular lattice of N equal
# disks/spheres with every neighbour pair bonded, damping 0.7, same number of steps, both on
# the same threads. Prints both JSON lines and the ratio of contact-steps per second.
# Usage: scripts/bench-vs-yade.sh [PARTICLES] [STEPS] [THREADS]
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-10000}
STEPS=${2:-500}
THREADS=${3:-2}
if ! command -v yade >/dev/null 2>&1; then
    echo "installing Debian's yade package..." >&2
    apt-get update -qq && apt-get install -y -qq yade >/dev/null
fi
cargo build --release -q -p feldspar-lab --example lattice_bench
F=$(RAYON_NUM_THREADS=$THREADS ./target/release/examples/lattice_bench "$N" "$STEPS")
Y=$(LATTICE_PARTICLES=$N LATTICE_STEPS=$STEPS yade -n -x -j "$THREADS" scripts/yade_lattice.py 2>/dev/null | grep '"code": "yade"')
echo "$F"
echo "$Y"
python3 - "$F" "$Y" <<'PY'
import json, sys
f, y = json.loads(sys.argv[1]), json.loads(sys.argv[2])
print(f"feldspar {f['contact_steps_per_second']:.3e} contact-steps/s ({f['particles']} particles, {f['contacts']} contacts)")
print(f"yade     {y['contact_steps_per_second']:.3e} contact-steps/s ({y['particles']} particles, {y['contacts']} contacts)")
print(f"ratio feldspar/yade per contact-step: {f['contact_steps_per_second'] / y['contact_steps_per_second']:.1f}x")
PY
