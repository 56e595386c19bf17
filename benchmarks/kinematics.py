"""Batched forward kinematics and Jacobian throughput (issue: kinematics foundation).

    python -m cnc_gym.benchmarks.kinematics [--configs 100000] [--repeats 7]

Target: >= 1e6 configurations/s for the 5-joint workpiece chain (fkine and jacobian
each) on the 2-core project machine. Results -> benchmarks/results/kinematics.json.
"""

from __future__ import annotations


import numpy as np

from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.benchmarks._io import best_of, machine_info, write_json
from cnc_gym.machine.kinematics import DHChain, DHLink, thesis_workpiece_chain, tool_chain

TARGET_CONFIGS_PER_S = 1e6


def five_joint_workpiece_chain() -> DHChain:
    """The tool's two prismatic axes in front of the workpiece chain's three joints.

    The machine's five axes (X, Z of the tool side; Y, A, B of the table side) as one
    chain: Table 3.1's two links followed by Table 3.2's three, posed by eq. 3.11.
    """
    wc = thesis_workpiece_chain()
    tc = tool_chain(0.0)
    links: tuple[DHLink, ...] = tc.links + wc.links
    return DHChain(links, base=wc.base, tool=np.eye(4))


def main(argv=None) -> dict:
    parser = benchmark_parser(__spec__, __doc__)
    parser.add_argument("--configs", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    results = {}
    for name, chain in (
        ("workpiece_chain_5_joint", five_joint_workpiece_chain()),
        ("workpiece_chain_3_joint", thesis_workpiece_chain()),
        ("tool_chain_2_joint", tool_chain(0.1)),
    ):
        q = rng.uniform(-1.0, 1.0, (args.configs, chain.n_joints))
        t_fk = best_of(lambda: chain.fkine(q), args.repeats)
        t_jac = best_of(lambda: chain.jacobian(q), args.repeats)
        results[name] = {
            "n_joints": chain.n_joints,
            "fkine_configs_per_s": args.configs / t_fk,
            "jacobian_configs_per_s": args.configs / t_jac,
        }
        print(
            f"{name:<26} fkine {args.configs / t_fk:>12,.0f} /s   jacobian {args.configs / t_jac:>12,.0f} /s"
        )
    five = results["workpiece_chain_5_joint"]
    payload = {
        "configs": args.configs,
        "repeats": args.repeats,
        "target_configs_per_s": TARGET_CONFIGS_PER_S,
        "target_met": bool(min(five["fkine_configs_per_s"], five["jacobian_configs_per_s"]) >= TARGET_CONFIGS_PER_S),
        "chains": results,
        "machine": machine_info(),
    }
    path = write_json("kinematics.json", payload)
    print(f"target {TARGET_CONFIGS_PER_S:,.0f} /s met: {payload['target_met']}  -> {path}")
    return payload


if __name__ == "__main__":
    main()
