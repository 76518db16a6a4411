#!/usr/bin/env python3
"""How many GPUs keep a body of N particles stepping S steps per 1/60 s frame, split into slabs
as springcut splits it (docs/distributed.md, "A model of a GPU cluster").

Per step, each of G GPUs steps its N/G particles plus a halo of 2m planes a side at R
particle-steps/s, and every m steps sends each neighbour 2m planes of A particles, 24 bytes each
(position and velocity), over a link of bandwidth W and latency L:

    t_step = (N/G + 2 * 2m * A) / R + (L + 2m * A * 24 / W) / m        (two neighbours, in parallel)

A = N^(2/3) for a cube split across one axis. Particle contacts are left out (see the doc: the
present design gathers the whole surface every step, which does not scale to a cluster).
"""

import math

# Inputs. R: no GPU was lent to this work, so it is the roofline of the explicit step's 120
# bytes per particle-step (EXPLICIT_TRAFFIC_PER_PARTICLE) at the H100 SXM's 3.35 TB/s, times an
# assumed 0.35 efficiency; replace it by `springcut bench --backends gpu` on the GPU.
R = 0.35 * 3.35e12 / 120
LINKS = {
    # name: (bandwidth per direction, bytes/s; latency, s) - datasheet bandwidths, typical latencies
    "NVLink 4 (H100, 450 GB/s a direction)": (450e9, 3e-6),
    "InfiniBand NDR (400 Gb/s, 50 GB/s)": (50e9, 2e-6),
}
FRAME = 1 / 60


def step_time(n, g, m, bandwidth, latency):
    a = n ** (2 / 3)
    compute = (n / g + 2 * 2 * m * a) / R
    exchange = (latency + 2 * m * a * 24 / bandwidth) / m
    return compute + exchange


def gpus_needed(n, steps_per_frame, bandwidth, latency, most=4096):
    """The fewest GPUs (and their m) whose step fits the frame, or None."""
    planes = round(n ** (1 / 3))
    for g in range(1, most + 1):
        for m in range(1, 9):
            if planes < g * 2 * m:
                break
            if steps_per_frame * step_time(n, g, m, bandwidth, latency) <= FRAME:
                return g, m
    return None


print(f"R = {R:.3g} particle-steps/s per GPU (assumed; see the docstring)")
print(f"one GPU, 10^8 particles: {1e8 / R * 1e3:.1f} ms a step")
for name, (w, l) in LINKS.items():
    for n in (1e7, 1e8, 1e9):
        for s in (10, 80):
            found = gpus_needed(n, s, w, l)
            a = n ** (2 / 3)
            floor = s * 2 * a * 24 / w * 1e3
            if found:
                g, m = found
                t = step_time(n, g, m, w, l)
                print(f"{name}: N = {n:.0e}, {s} steps a frame: {g} GPUs, m = {m} ({t * 1e3:.3f} ms a step)")
            else:
                print(f"{name}: N = {n:.0e}, {s} steps a frame: no slab count fits (the halo alone takes {floor:.1f} ms a frame)")
