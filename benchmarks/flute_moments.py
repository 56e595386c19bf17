"""Cost of the per-flute engagement terms (runout, chipped flute) against the plain path.

    python -m cnc_gym.benchmarks.flute_moments [--samples 31000] [--repeats 5]

A steel-slot-sized call: the Ø20 mm 4-flute carbide end mill, 10 axial slices over 5 mm,
slotting C45 at 5 kHz and 1910 rpm, ``--samples`` samples over 12 positions of a steady slot
(one recurring profile: the table path) and, separately, the same samples spread over
positions that each recur too rarely for a table (the point-by-point path). For N = 1 and 8
machines: ``engagement_moments`` + ``mechanistic_forces`` without flute terms (plain) and
with a 10 um runout and one 50 um chipped flute per machine (flute). Prints the timings
(best of ``--repeats``); writes nothing.
"""

from __future__ import annotations


import numpy as np

from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.benchmarks._io import best_of
from cnc_gym.process.contact import ZMap, edge_cloud, engagement_moments, engagement_profile, runout_chip_load
from cnc_gym.process.cutting import EdgeCoefficients, mechanistic_forces
from cnc_gym.process.materials import get_material, get_tool

MM = 1e-3


def main(argv=None) -> dict:
    parser = benchmark_parser(__spec__, __doc__)
    parser.add_argument("--samples", type=int, default=31_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    tool = get_tool("carbide-4f-d20").geometry
    coeffs = EdgeCoefficients.for_material(get_material("C45"))
    omega, fs, f_z = 1910 * 2 * np.pi / 60, 5000.0, 0.08 * MM
    results = {}
    for n in (1, 8):
        zmap = ZMap.block(0.1, 0.06, 0.02, 0.1 * MM, n_machines=n)
        cloud = edge_cloud(tool, 5 * MM, slices=10)
        s = args.samples
        theta = np.broadcast_to(omega * np.arange(s) / fs, (n, s)) + np.arange(n)[:, None]
        fz = np.full((n, s), f_z)
        chip = runout_chip_load(np.full(n, 10e-6), np.linspace(0, 1, n), tool.flutes)
        wear = np.zeros((n, tool.flutes))
        wear[:, 0] = 50e-6
        vb = np.full((n, 1), 0.1 * MM)
        for label, m in (("table", 12), ("direct", max(s // 500, 1))):
            if label == "table":
                x = 0.03 + np.linspace(0, 1.2 * MM, m)
            else:
                x = 0.02 + 1e-3 * np.linspace(0, 60, m) ** 1.5 / 60**0.5
            centers = np.stack([x, np.full(m, 0.03)], -1)
            if label == "direct":  # a slot getting deeper along x: every position its own profile
                zmap.heights[:] = 0.02 + np.linspace(0, 3 * MM, zmap.shape[0])[None, :, None]
            prof = engagement_profile(zmap, tool, np.broadcast_to(centers, (n, m, 2)), np.full((n, m), 0.02 - 5 * MM),
                                      np.tile([1.0, 0.0], (n, m, 1)))
            pos = np.broadcast_to(np.arange(s) * m // s, (n, s))

            def plain():
                eng = engagement_moments(prof, cloud, fz, theta, pos)
                return mechanistic_forces(eng, coeffs, vb, tool.radius)

            def flute():
                eng = engagement_moments(prof, cloud, fz, theta, pos, flute_chip=chip, flute_wear=wear)
                return mechanistic_forces(eng, coeffs, vb, tool.radius)

            t_plain, t_flute = best_of(plain, args.repeats), best_of(flute, args.repeats)
            results[f"N{n}_{label}"] = {"plain_s": t_plain, "flute_s": t_flute, "ratio": t_flute / t_plain}
            print(f"N={n} {label:6s} {s} samples: plain {t_plain * 1e3:7.2f} ms, flute {t_flute * 1e3:7.2f} ms, "
                  f"x{t_flute / t_plain:.2f}")
    return results


if __name__ == "__main__":
    main()
