"""Kinematics against the thesis's matrices (eq. 3.3-3.12, 3.32-3.33), finite differences
and the discrete CLIK error dynamics (eq. 3.39-3.44)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cnc_gym.machine.kinematics import (
    TABLE_3_3_VERTICES,
    DHChain,
    DHLink,
    clik,
    tool_chain,
    workpiece_chain,
    workpiece_points_in_base,
)
from cnc_gym.process.trajectory import CircularPath, LinearPath, Trajectory

RNG = np.random.default_rng(20261212)


def eq_3_6(d1, d2, d_bar):
    return np.array([[0, -1, 0, d2], [0, 0, -1, -d_bar], [1, 0, 0, d1], [0, 0, 0, 1.0]])


def eq_3_10_corrected(d1, th2, th3, a_bar):
    c2, s2, c3, s3 = np.cos(th2), np.sin(th2), np.cos(th3), np.sin(th3)
    # thesis prints the (3,2) entry as -s2*c3; the product A1 A2 A3 gives -s2*s3
    return np.array(
        [[s3, c3, 0, a_bar], [c2 * c3, -c2 * s3, s2, 0], [s2 * c3, -s2 * s3, -c2, d1], [0, 0, 0, 1.0]]
    )


def eq_3_12(d1, th2, th3, a_bar, a1_bar, a2_bar):
    c2, s2, c3, s3 = np.cos(th2), np.sin(th2), np.cos(th3), np.sin(th3)
    return np.array(
        [
            [s3, c3, 0, a_bar - a1_bar],
            [s2 * c3, -s2 * s3, -c2, d1 - a2_bar],
            [-c2 * c3, c2 * s3, -s2, 0],
            [0, 0, 0, 1.0],
        ]
    )


def test_link_matrices_eq_3_3_3_4_3_7_3_8_3_9():
    tc = tool_chain(0.0)
    d1, d2 = 0.31, -0.12
    np.testing.assert_allclose(
        tc.links[0].transform(d1), [[0, 0, 1, 0], [1, 0, 0, 0], [0, 1, 0, d1], [0, 0, 0, 1]], atol=1e-15
    )
    np.testing.assert_allclose(
        tc.links[1].transform(d2), [[0, 0, -1, 0], [1, 0, 0, 0], [0, -1, 0, d2], [0, 0, 0, 1]], atol=1e-15
    )
    wc = workpiece_chain(0.25, 0.0, 0.0)
    th2, th3 = 0.7, -1.3
    c2, s2, c3, s3 = np.cos(th2), np.sin(th2), np.cos(th3), np.sin(th3)
    np.testing.assert_allclose(wc.links[0].transform(d1), tc.links[0].transform(d1), atol=1e-15)  # eq. 3.7
    np.testing.assert_allclose(
        wc.links[1].transform(th2), [[c2, 0, s2, 0], [s2, 0, -c2, 0], [0, 1, 0, 0.25], [0, 0, 0, 1]], atol=1e-15
    )
    np.testing.assert_allclose(
        wc.links[2].transform(th3), [[c3, -s3, 0, 0], [s3, c3, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], atol=1e-15
    )


def test_tool_chain_equals_eq_3_5_and_3_6():
    for _ in range(20):
        d1, d2, d_bar = RNG.uniform(-1, 1, 3)
        np.testing.assert_allclose(tool_chain(0.0).fkine([d1, d2]), eq_3_6(d1, d2, 0.0), atol=1e-14)  # eq. 3.5
        np.testing.assert_allclose(tool_chain(d_bar).fkine([d1, d2]), eq_3_6(d1, d2, d_bar), atol=1e-14)


def test_workpiece_chain_equals_eq_3_10_and_3_12():
    for _ in range(20):
        d1, th2, th3 = RNG.uniform(-1, 1), *RNG.uniform(-np.pi, np.pi, 2)
        a_bar, a1_bar, a2_bar = RNG.uniform(0, 1, 3)
        wc = workpiece_chain(a_bar, a1_bar, a2_bar)
        no_base = DHChain(wc.links)
        np.testing.assert_allclose(no_base.fkine([d1, th2, th3]), eq_3_10_corrected(d1, th2, th3, a_bar), atol=1e-14)
        np.testing.assert_allclose(
            wc.fkine([d1, th2, th3]), eq_3_12(d1, th2, th3, a_bar, a1_bar, a2_bar), atol=1e-14
        )


def test_tool_chain_jacobian_eq_3_32():
    jac = tool_chain(0.05).jacobian([0.2, -0.3])
    expected = np.zeros((6, 2))
    expected[0, 1] = expected[2, 0] = 1.0
    np.testing.assert_allclose(jac, expected, atol=1e-15)
    np.testing.assert_allclose(jac[[0, 2]], [[0, 1], [1, 0]], atol=1e-15)  # eq. 3.33


def _fd_jacobian(chain, q, step=1e-6):
    """Central differences of position and of the rotation (omega^ = dR R^T)."""
    jac = np.zeros((6, q.size))
    for i in range(q.size):
        dq = np.zeros_like(q)
        dq[i] = step
        tp, tm = chain.fkine(q + dq), chain.fkine(q - dq)
        jac[:3, i] = (tp[:3, 3] - tm[:3, 3]) / (2 * step)
        omega_hat = (tp[:3, :3] - tm[:3, :3]) / (2 * step) @ chain.fkine(q)[:3, :3].T
        jac[3:, i] = [omega_hat[2, 1], omega_hat[0, 2], omega_hat[1, 0]]
    return jac


def _generic_chain():
    links = [
        DHLink(a=RNG.uniform(-0.5, 0.5), alpha=RNG.uniform(-np.pi, np.pi), d=RNG.uniform(-0.5, 0.5),
               theta=RNG.uniform(-np.pi, np.pi), joint=kind)
        for kind in ("revolute", "prismatic", "revolute", "revolute", "prismatic", "revolute")
    ]
    base = workpiece_chain(0.3, 0.1, 0.2).fkine([0.1, 0.4, -0.2])  # any rigid transform
    tool = tool_chain(0.07).fkine([0.05, -0.02])
    return DHChain(links, base=base, tool=tool)


@pytest.mark.parametrize("name", ["tool", "workpiece", "generic"])
def test_jacobian_matches_finite_differences(name):
    chain = {"tool": tool_chain(0.1), "workpiece": workpiece_chain(0.2, 0.15, 0.05), "generic": _generic_chain()}[name]
    for _ in range(10):
        q = RNG.uniform(-1.5, 1.5, chain.n_joints)
        np.testing.assert_allclose(chain.jacobian(q), _fd_jacobian(chain, q), atol=1e-6)


def test_batched_fkine_and_jacobian_equal_single_calls():
    chain = _generic_chain()
    q = RNG.uniform(-2, 2, (50, chain.n_joints))
    poses, jacs = chain.fkine(q), chain.jacobian(q)
    assert poses.shape == (50, 4, 4) and jacs.shape == (50, 6, chain.n_joints)
    for i in range(50):
        np.testing.assert_allclose(poses[i], chain.fkine(q[i]), atol=1e-15)
        np.testing.assert_allclose(jacs[i], chain.jacobian(q[i]), atol=1e-15)


def test_workpiece_vertices_table_3_3():
    a_bar, a1_bar, a2_bar = 0.2, 0.05, 0.1
    wc = workpiece_chain(a_bar, a1_bar, a2_bar)
    q = np.array([0.03, 0.5, 0.8])
    out = workpiece_points_in_base(wc, q)
    pose = eq_3_12(*q, a_bar, a1_bar, a2_bar)
    expected = (pose[:3, :3] @ TABLE_3_3_VERTICES.T).T + pose[:3, 3]
    np.testing.assert_allclose(out, expected, atol=1e-15)
    # the surface stays rigid: pairwise distances are preserved by every pose
    for q in RNG.uniform(-1, 1, (5, 3)):
        pts = workpiece_points_in_base(wc, q)
        dist = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
        ref = np.linalg.norm(TABLE_3_3_VERTICES[:, None] - TABLE_3_3_VERTICES[None], axis=-1)
        np.testing.assert_allclose(dist, ref, atol=1e-14)
    batch = workpiece_points_in_base(wc, RNG.uniform(-1, 1, (7, 3)))
    assert batch.shape == (7, 4, 3)


def test_bad_inputs_name_the_field():
    with pytest.raises(ValueError, match="joint"):
        DHLink(0, 0, 0, 0, joint="spherical")
    with pytest.raises(ValueError, match="alpha"):
        DHLink(0, float("nan"), 0, 0, joint="revolute")
    with pytest.raises(ValueError, match="q must have shape"):
        tool_chain(0.1).fkine([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="q must be finite"):
        tool_chain(0.1).fkine([np.nan, 0.0])
    with pytest.raises(ValueError, match="base"):
        DHChain(tool_chain(0).links, base=np.ones((4, 4)))
    with pytest.raises(ValueError, match="links"):
        DHChain([])


# --------------------------------------------------------------------------- CLIK

CM = 0.01


def _line_table_4_1():
    path = LinearPath(np.array([6.0, 8.0]) * CM, np.array([10.0, 13.0]) * CM)  # (x, z)
    return Trajectory.plan(path, duration=2.0, cruise_speed=4.0 * CM)


def _circle_table_4_3():
    path = CircularPath([0, 1, 0], np.array([4.0, -5.0, 4.0]) * CM, np.array([6.0, -6.0, 4.0]) * CM)
    return Trajectory.plan(path, duration=2.0, cruise_speed=7.0 * CM)


def _tool_q0(chain, xz):
    # eq. 3.6: x = d2, z = d1
    return np.array([xz[1], xz[0]])


@pytest.mark.parametrize("which", ["line", "circle"])
def test_clik_tracks_thesis_trajectories(which):
    dt, gain = 1e-3, 500.0
    t = np.arange(0, 2.0 + dt / 2, dt)
    traj = _line_table_4_1() if which == "line" else _circle_table_4_3()
    pos, vel = traj.position(t), traj.velocity(t)
    if which == "circle":  # 2-D task in the base x-z plane
        pos, vel = pos[:, [0, 2]], vel[:, [0, 2]]
    chain = tool_chain(0.1)
    res = clik(chain, pos, vel, _tool_q0(chain, pos[0]), dt, gain)
    assert res.task_axes == (0, 2)
    # error bound from the discrete dynamics: |e| <= max curvature accel * dt / (2 K)
    acc = np.abs(traj.acceleration(t)).max()
    assert np.abs(res.error).max() <= acc * dt / (2 * gain) * 1.05 + 1e-15
    np.testing.assert_allclose(res.x[-1], pos[-1], atol=1e-6)


@pytest.mark.slow
def test_clik_error_decays_as_predicted_by_K():
    dt, gain = 1e-3, 5.0
    traj = _line_table_4_1()
    t = np.arange(0, 2.0, dt)
    pos, vel = traj.position(t), traj.velocity(t)
    chain = tool_chain(0.0)
    offset = np.array([2e-3, -1e-3])
    res = clik(chain, pos, vel, _tool_q0(chain, pos[0] - offset), dt, gain)
    cruise = (t > traj.profile.t_c + 2 * dt) & (t < traj.profile.t_c + 0.5)
    k = np.flatnonzero(cruise)
    # in cruise x_d is linear in t: e_{k+1} = (1 - K dt) e_k exactly (eq. 3.44 discretised)
    ratio = res.error[k[1:]] / res.error[k[:-1]]
    assert np.abs(res.error[k]).min() > 1e-5  # far above round-off over the whole window
    np.testing.assert_allclose(ratio, 1 - gain * dt, rtol=1e-9)
    # in the acceleration phase, from e_0 = 0, the Euler forcing a dt^2/2 per step gives
    # e_k = e_ss (1 - (1 - K dt)^k) with e_ss = a dt / (2 K)
    slow = clik(chain, pos, vel, _tool_q0(chain, pos[0]), dt, gain)
    k = np.arange(1, np.searchsorted(t, traj.profile.t_c))
    e_ss = traj.profile.accel * dt / (2 * gain) * traj.path.direction
    predicted = e_ss * (1 - (1 - gain * dt) ** k)[:, None]
    np.testing.assert_allclose(slow.error[k], predicted, rtol=1e-6)


def test_clik_batch_equals_single_runs():
    dt = 1e-3
    traj = _line_table_4_1()
    t = np.arange(0, 0.5, dt)
    pos, vel = traj.position(t), traj.velocity(t)
    chain = tool_chain(0.1)
    q0 = np.stack([_tool_q0(chain, pos[0]), _tool_q0(chain, pos[0] + 1e-3)])
    batch = clik(chain, np.stack([pos, pos]), np.stack([vel, vel]), q0, dt, 100.0)
    for i in range(2):
        single = clik(chain, pos, vel, q0[i], dt, 100.0)
        np.testing.assert_array_equal(batch.q[i], single.q)


def test_clik_pseudo_inverse_for_redundant_chain():
    """A planar 3R arm (J_P is 2x3 in the task) tracks a line through the pseudo-inverse."""
    links = [DHLink(a=0.3, alpha=0, d=0, theta=0, joint="revolute") for _ in range(3)]
    chain = DHChain(links)
    dt = 1e-3
    q0 = np.array([0.3, 0.4, 0.5])
    p0 = chain.position(q0)[:2]
    traj = Trajectory.plan(LinearPath(p0, p0 + [0.05, -0.03]), duration=1.0, cruise_speed=0.08)
    t = np.arange(0, 1.0, dt)
    res = clik(chain, traj.position(t), traj.velocity(t), q0, dt, 200.0)
    assert res.task_axes == (0, 1)
    assert np.abs(res.error).max() < 1e-4


@pytest.mark.parametrize("gain", [2000.0, -1.0, 0.0])
def test_clik_refuses_unstable_gain(gain):
    traj = _line_table_4_1()
    t = np.arange(0, 0.1, 1e-3)
    with pytest.raises(ValueError, match=r"K\*dt eigenvalues must lie in \(0, 2\)"):
        clik(tool_chain(0.1), traj.position(t), traj.velocity(t), [0.08, 0.06], 1e-3, gain)


@settings(max_examples=30, deadline=None)
@given(
    q=st.lists(st.floats(-3, 3), min_size=6, max_size=6),
)
def test_property_fkine_rigid_and_finite(q):
    chain = _GENERIC
    pose = chain.fkine(np.array(q))
    assert np.all(np.isfinite(pose))
    np.testing.assert_allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3), atol=1e-12)
    assert np.linalg.det(pose[:3, :3]) == pytest.approx(1.0)


_GENERIC = _generic_chain()


def test_factored_fkine_equals_product_of_eq_3_1_matrices():
    """fkine's element-wise factorisation equals base @ A_1 ... A_n @ tool (eq. 3.1-3.2)."""
    chain = _GENERIC
    for q in RNG.uniform(-2, 2, (10, chain.n_joints)):
        product = chain.base.copy()
        for link, qi in zip(chain.links, q):
            product = product @ link.transform(qi)
        np.testing.assert_allclose(chain.fkine(q), product @ chain.tool, atol=1e-14)
        rot, pos = chain.frames(q)
        np.testing.assert_allclose(rot[-1], product[:3, :3], atol=1e-14)
        np.testing.assert_allclose(pos[-1], product[:3, 3], atol=1e-14)


def test_one_workpiece_chain_for_the_presets_the_stock_poses_and_the_figures():
    """Table 3.2's illustrative offsets are stated once (``THESIS_WORKPIECE_OFFSETS``): the machine
    presets' chain and the 3+2 stock poses' chain are that chain (10 cm, 5 cm, 5 cm)."""
    from cnc_gym.machine.kinematics import THESIS_WORKPIECE_OFFSETS, thesis_workpiece_chain, workpiece_chain
    from cnc_gym.machine.presets import get_machine
    from cnc_gym.sim.stock import rotary_chain

    assert THESIS_WORKPIECE_OFFSETS == (0.10, 0.05, 0.05)
    q = np.array([[0.0, 0.0, 0.0], [0.02, 0.3, -0.7]])
    expected = workpiece_chain(0.10, 0.05, 0.05).fkine(q)
    for chain in (thesis_workpiece_chain(), get_machine("machining-centre").workpiece, rotary_chain()):
        np.testing.assert_allclose(chain.fkine(q), expected, atol=1e-15)
