#!/usr/bin/env bash
# Weak and strong scaling of the distributed CPU engine (docs/distributed.md, "Scaling").
#   cargo build --release --features mpi && scripts/mpi-scaling.sh
# Weak: 1 rank stepping N = 64³ particles against 2 ranks stepping 2N (a 64 × 64 × 128 body),
# one rayon thread per rank, each rank bound to its own core; efficiency = rate(2) / (2·rate(1)).
# Strong: the same body (64³, 128³) on 1 rank with 2 rayon threads against 2 ranks with 1 each;
# efficiency = rate(2 ranks) / rate(1 rank × 2 threads). Each pair runs interleaved, REPEATS
# times; the best of each is kept (timings on a shared VM drift between runs).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${SPRINGCUT_MPI_BIN:-target/release/springcut}
repeats=${REPEATS:-3}
mpirun=(mpirun --allow-run-as-root --oversubscribe --bind-to core)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# cube-drop's body, made 64 × 64 × 128 particles in a room that holds it.
sed -e 's/^max = \[4.0, 4.0, 4.0\]/max = [10.0, 10.0, 16.0]/' \
    -e 's/^size = \[0.9, 0.9, 0.9\].*/size = [6.3, 6.3, 12.7]/' \
    -e 's/^origin = \[1.55, 0.5, 1.55\].*/origin = [1.85, 0.5, 1.65]/' scenes/cube-drop.toml >"$work/long.toml"
grep -q '12.7' "$work/long.toml" || { echo "cube-drop.toml changed: the long body was not made" >&2; exit 1; }
cp scenes/cube-drop.toml "$work/cube.toml"
# COLLISIONS=off: the same without particle contacts (what the springs alone scale to).
if [ "${COLLISIONS:-on}" = off ]; then
    printf '\n[collision]\nenabled = false\n' | tee -a "$work/long.toml" >>"$work/cube.toml"
fi

# Particle-steps per second of `springcut run` (steps timed, no start-up), sleeping off.
rate() { grep '^{' | head -1 | python3 -c 'import json,sys; print(json.load(sys.stdin)["particle_steps_per_s"])'; }
one() { # threads, scene args...
    local threads=$1; shift
    RAYON_NUM_THREADS=$threads "$bin" run --backend cpu --json "$@" | rate
}
ranks() { # n, scene args...
    local n=$1; shift
    RAYON_NUM_THREADS=1 "${mpirun[@]}" -np "$n" "$bin" run --backend cpu --json "$@" | rate
}
best() { python3 -c 'import sys; print(max(float(x) for x in sys.argv[1:]))' "$@"; }
report() { # name, rate A, rate B, ideal factor
    python3 -c 'import sys; n,a,b,f=sys.argv[1],float(sys.argv[2]),float(sys.argv[3]),float(sys.argv[4]); print(f"{n}: {a:.3e} against {b:.3e} particle-steps/s: efficiency {b/(f*a)*100:.1f} %")' "$@"
}

cube64=(--scene "$work/cube.toml" --size 64 --steps "${STEPS64:-40}")
cube128=(--scene "$work/cube.toml" --size 128 --steps "${STEPS128:-8}")
long=(--scene "$work/long.toml" --steps "${STEPS64:-40}")
w1=() w2=() s64a=() s64b=() s128a=() s128b=()
for _ in $(seq "$repeats"); do
    w1+=("$(taskset -c 0 env RAYON_NUM_THREADS=1 "$bin" run --backend cpu --json "${cube64[@]}" | rate)")
    w2+=("$(ranks 2 "${long[@]}")")
    s64a+=("$(one 2 "${cube64[@]}")")
    s64b+=("$(ranks 2 "${cube64[@]}")")
    s128a+=("$(one 2 "${cube128[@]}")")
    s128b+=("$(ranks 2 "${cube128[@]}")")
done
echo "collisions ${COLLISIONS:-on}; machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs); $(date -u +%F)"
report "weak, 64³ per rank (1 rank × 1 thread, N; 2 ranks × 1 thread, 2N)" "$(best "${w1[@]}")" "$(best "${w2[@]}")" 2
report "strong, 64³ (1 rank × 2 threads; 2 ranks × 1 thread)" "$(best "${s64a[@]}")" "$(best "${s64b[@]}")" 1
report "strong, 128³ (1 rank × 2 threads; 2 ranks × 1 thread)" "$(best "${s128a[@]}")" "$(best "${s128b[@]}")" 1
