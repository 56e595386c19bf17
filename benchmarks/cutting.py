"""Engagement + cutting-force throughput (issue: contact, cutting forces and wear).

    python -m cnc_gym.benchmarks.cutting [--samples 400000] [--repeats 5]

A Ø20 mm 4-flute carbide end mill, 10 axial slices, slotting C45 on a 0.1 mm Z-map at
5 kHz (f_z = 0.08 mm, 1910 rpm: the tool advances 2 um per sample). Measured:

* ``points_and_forces``: edge points against the engagement profile plus the summed
  linear-edge forces, per tool position (sample) -- the per-sample work of a pass;
* ``with_profile``: the same with a fresh periphery scan of the Z-map every 0.1 mm of
  travel (one grid cell, the design notes' spatial step), i.e. the whole per-pass cost;
* ``profile_scan``: the periphery scan alone, per position.

Target: >= 1e6 tool positions/s. Results -> benchmarks/results/cutting.json.
"""

from __future__ import annotations

import time

import numpy as np

from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.benchmarks._io import best_of, machine_info, write_json
from cnc_gym.process.contact import ZMap, edge_cloud, engage_points, engagement_profile
from cnc_gym.process.cutting import EdgeCoefficients, mechanistic_forces
from cnc_gym.process.materials import get_material, get_tool

TARGET = 1e6
CHUNK = 8192  # samples per call: keeps the (chunk, 40) temporaries in cache


def main(argv=None) -> dict:
    parser = benchmark_parser(__spec__, __doc__)
    parser.add_argument("--samples", type=int, default=400_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)

    tool = get_tool("carbide-4f-d20").geometry
    coeffs = EdgeCoefficients.for_material(get_material("C45"))
    resolution, depth, f_z, rate = 0.1e-3, 5e-3, 0.08e-3, 5000.0
    omega = 1910 * 2 * np.pi / 60
    feed_speed = f_z * tool.flutes * omega / (2 * np.pi)
    zmap = ZMap.block(1.0, 0.06, 0.02, resolution)
    cloud = edge_cloud(tool, depth, slices=10)
    n = args.samples
    t = np.arange(n) / rate
    x = 0.05 + feed_speed * t
    per_cell = max(int(round(resolution / (feed_speed / rate))), 1)
    coarse = np.arange(0, n, per_cell)
    centers = np.column_stack([x[coarse], np.full(coarse.size, 0.03)])
    feed = np.tile([1.0, 0.0], (coarse.size, 1))
    tips = np.full(coarse.size, 0.02 - depth)
    theta = omega * t
    fz = np.full(n, f_z)
    position = np.arange(n) // per_cell

    def profile():
        return engagement_profile(zmap, tool, centers, tips, feed)

    prof = profile()

    def points_and_forces():
        for i in range(0, n, CHUNK):
            sl = slice(i, i + CHUNK)
            eng = engage_points(prof, cloud, fz[sl], theta[sl], position[sl])
            mechanistic_forces(eng, coeffs, 0.0, tool.radius)

    def with_profile():
        global_prof = profile()
        for i in range(0, n, CHUNK):
            sl = slice(i, i + CHUNK)
            eng = engage_points(global_prof, cloud, fz[sl], theta[sl], position[sl])
            mechanistic_forces(eng, coeffs, 0.0, tool.radius)

    points_and_forces()  # warm-up (first-touch page faults)
    t_points = best_of(points_and_forces, args.repeats)
    t_full = best_of(with_profile, args.repeats)
    t_scan = best_of(profile, args.repeats)
    start = time.perf_counter()
    eng = engage_points(prof, cloud, fz[:CHUNK], theta[:CHUNK], position[:CHUNK])
    torque = mechanistic_forces(eng, coeffs, 0.0, tool.radius).torque
    payload = {
        "tool": "carbide-4f-d20 (4 flutes, 10 axial slices)",
        "grid_resolution_m": resolution,
        "samples": n,
        "chunk": CHUNK,
        "samples_per_profile_scan": per_cell,
        "scan_angles": int(prof.angles.size),
        "points_and_forces_positions_per_s": n / t_points,
        "with_profile_positions_per_s": n / t_full,
        "profile_scan_positions_per_s": coarse.size / t_scan,
        "target_positions_per_s": TARGET,
        "target_met": bool(n / t_full >= TARGET),
        "mean_torque_Nm": float(torque.mean()),
        "check_s": time.perf_counter() - start,
        "machine": machine_info(),
    }
    print(f"points + forces      {n / t_points:>12,.0f} positions/s")
    print(f"with profile scans   {n / t_full:>12,.0f} positions/s  (one scan per {per_cell} samples)")
    print(f"profile scan alone   {coarse.size / t_scan:>12,.0f} positions/s  ({prof.angles.size} angles)")
    print(f"mean torque {payload['mean_torque_Nm']:.2f} N m; target {TARGET:,.0f}/s met: {payload['target_met']}")
    write_json("cutting.json", payload)
    return payload


if __name__ == "__main__":
    main()
