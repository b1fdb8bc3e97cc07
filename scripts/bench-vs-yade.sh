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
# Feldspar runs just before and just after YADE and is compared with YADE through the mean of
# the two, so that a drift of the machine's speed during the (much longer) YADE run cancels
# to first order.
F1=$(RAYON_NUM_THREADS=$THREADS ./target/release/examples/lattice_bench "$N" "$STEPS")
Y=$(LATTICE_PARTICLES=$N LATTICE_STEPS=$STEPS yade -n -x -j "$THREADS" scripts/yade_lattice.py 2>/dev/null | grep '"code": "yade"')
F2=$(RAYON_NUM_THREADS=$THREADS ./target/release/examples/lattice_bench "$N" "$STEPS")
echo "$F1"
echo "$Y"
echo "$F2"
python3 - "$F1" "$Y" "$F2" <<'PY'
import json, sys
f1, y, f2 = (json.loads(a) for a in sys.argv[1:4])
f = 0.5 * (f1["contact_steps_per_second"] + f2["contact_steps_per_second"])
print(f"feldspar {f:.3e} contact-steps/s, mean of {f1['contact_steps_per_second']:.3e} before and "
      f"{f2['contact_steps_per_second']:.3e} after YADE ({f1['particles']} particles, {f1['contacts']} contacts)")
print(f"yade     {y['contact_steps_per_second']:.3e} contact-steps/s ({y['particles']} particles, {y['contacts']} contacts)")
print(f"ratio feldspar/yade per contact-step: {f / y['contact_steps_per_second']:.1f}x")
PY
