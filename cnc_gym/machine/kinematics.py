"""Kinematics of the 5-axis milling machine (thesis ch. 3, eq. 3.1-3.44).

The machine is two open chains that share one base frame (thesis Fig. 3.4):

* the **tool chain** (Table 3.1): two prismatic joints that move the spindle in the
  base x-z plane; the tool frame sits ``d_bar`` along z2 (eq. 3.6);
* the **workpiece chain** (Table 3.2): a prismatic joint that brings the table to
  the tool and two revolute joints that tilt/rotate it, with the base transform
  T_0^b of eq. 3.11 so that its forward kinematics is eq. 3.12.

Everything here is batch-first: a joint vector ``q`` of shape ``(n,)`` gives one
pose, a batch of shape ``(m, n)`` gives ``m`` poses in one vectorised pass.
Lengths are metres, angles radians (the thesis's tables in cm/deg are converted at
the edges, see ``docs/model.md``).

Conventions (Siciliano et al., *Robotics: Modelling, Planning and Control*, 2009,
sec. 2.8.2 and 3.1 -- the thesis's reference [17]):

* standard Denavit-Hartenberg, A_i^{i-1} = Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha)
  (eq. 3.1);
* geometric Jacobian with rows (vx, vy, vz, wx, wy, wz) expressed in the base frame
  (eq. 3.15-3.27).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from cnc_gym._util.validation import finite_scalar as _finite_scalar
from cnc_gym._util.validation import integer, real_array

PRISMATIC = "prismatic"
REVOLUTE = "revolute"
JOINT_TYPES = (PRISMATIC, REVOLUTE)


def _homogeneous(name: str, value) -> np.ndarray:
    if value is None:
        return np.eye(4)
    mat = real_array(name, value)
    if mat.shape != (4, 4):
        raise ValueError(f"{name} must be a (4, 4) homogeneous transform, got shape {mat.shape}")
    if not np.all(np.isfinite(mat)):
        raise ValueError(f"{name} must be finite, got {mat.tolist()}")
    rot = mat[:3, :3]
    if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-9) or not np.isclose(np.linalg.det(rot), 1.0):
        raise ValueError(f"{name} rotation block must be orthonormal with det +1, got {rot.tolist()}")
    if not np.allclose(mat[3], [0.0, 0.0, 0.0, 1.0]):
        raise ValueError(f"{name} last row must be [0, 0, 0, 1], got {mat[3].tolist()}")
    return mat.copy()


def translation(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    """Homogeneous translation matrix (4, 4)."""
    mat = np.eye(4)
    mat[:3, 3] = (_finite_scalar("x", x), _finite_scalar("y", y), _finite_scalar("z", z))
    return mat


@dataclass(frozen=True)
class DHLink:
    """One standard Denavit-Hartenberg link (eq. 3.1).

    Parameters
    ----------
    a : float
        Link length a_i along x_i [m].
    alpha : float
        Link twist alpha_i about x_i [rad].
    d : float
        Offset d_i along z_{i-1} [m]; replaced by the joint variable when prismatic.
    theta : float
        Joint angle theta_i about z_{i-1} [rad]; replaced by the joint variable when revolute.
    joint : {"prismatic", "revolute"}
        Which of ``d`` / ``theta`` is the joint variable q_i.
    """

    a: float
    alpha: float
    d: float
    theta: float
    joint: str

    def __post_init__(self) -> None:
        for name in ("a", "alpha", "d", "theta"):
            object.__setattr__(self, name, _finite_scalar(name, getattr(self, name)))
        if not isinstance(self.joint, str) or self.joint not in JOINT_TYPES:
            raise ValueError(f"joint must be one of {JOINT_TYPES}, got {self.joint!r}")

    @property
    def is_revolute(self) -> bool:
        return self.joint == REVOLUTE

    def transform(self, q) -> np.ndarray:
        """A_i^{i-1}(q) of eq. 3.1 for a scalar q -> (4, 4) or a batch (m,) -> (m, 4, 4)."""
        q_arr = real_array("q", q, finite=True)
        if q_arr.ndim > 1:
            raise ValueError(f"q must be a scalar or a 1-D batch, got shape {q_arr.shape}")
        batch = q_arr.reshape(-1)
        if self.is_revolute:
            theta, d = batch, np.full_like(batch, self.d)
        else:
            theta, d = np.full_like(batch, self.theta), batch
        ct, st = np.cos(theta), np.sin(theta)
        ca, sa = np.cos(self.alpha), np.sin(self.alpha)
        mat = np.zeros((batch.size, 4, 4))
        # eq. 3.1
        mat[:, 0, 0] = ct
        mat[:, 0, 1] = -st * ca
        mat[:, 0, 2] = st * sa
        mat[:, 0, 3] = self.a * ct
        mat[:, 1, 0] = st
        mat[:, 1, 1] = ct * ca
        mat[:, 1, 2] = -ct * sa
        mat[:, 1, 3] = self.a * st
        mat[:, 2, 1] = sa
        mat[:, 2, 2] = ca
        mat[:, 2, 3] = d
        mat[:, 3, 3] = 1.0
        return mat[0] if q_arr.ndim == 0 else mat


@dataclass(frozen=True, eq=False)
class DHChain:
    """Open kinematic chain of DH links with optional base and tool transforms.

    T_e^b(q) = base @ A_1^0(q_1) @ ... @ A_n^{n-1}(q_n) @ tool        (eq. 3.2)

    ``fkine`` and ``jacobian`` take ``q`` of shape ``(n,)`` or a batch ``(m, n)``.
    """

    links: tuple[DHLink, ...]
    base: np.ndarray | None = None
    tool: np.ndarray | None = None
    _base: np.ndarray = field(init=False, repr=False, compare=False)
    _tool: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if isinstance(self.links, DHLink):
            raise ValueError("links must be a sequence of DHLink, got a single DHLink (wrap it in a tuple)")
        try:
            links = tuple(self.links)
        except TypeError:
            raise ValueError(f"links must be a sequence of DHLink, got {type(self.links).__name__}") from None
        if not links:
            raise ValueError("links must contain at least one DHLink, got an empty sequence")
        for idx, link in enumerate(links):
            if not isinstance(link, DHLink):
                raise ValueError(f"links[{idx}] must be a DHLink, got {type(link).__name__}")
        object.__setattr__(self, "links", links)
        object.__setattr__(self, "_base", _homogeneous("base", self.base))
        object.__setattr__(self, "_tool", _homogeneous("tool", self.tool))

    @property
    def n_joints(self) -> int:
        return len(self.links)

    def _check_q(self, q) -> tuple[np.ndarray, bool]:
        q_arr = real_array("q", q)
        single = q_arr.ndim == 1
        if q_arr.ndim not in (1, 2) or q_arr.shape[-1] != self.n_joints:
            raise ValueError(
                f"q must have shape ({self.n_joints},) or (m, {self.n_joints}), got {q_arr.shape}"
            )
        if not np.all(np.isfinite(q_arr)):
            raise ValueError("q must be finite, got NaN or inf")
        return np.atleast_2d(q_arr), single

    def _frame_columns(self, q_batch: np.ndarray) -> list[tuple[np.ndarray, ...]]:
        """Frames 0..n in the base frame as column vectors (x_i, y_i, z_i, p_i), each (m, 3).

        Each step applies A_i = Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha) (eq. 3.1)
        to the previous frame's columns with element-wise operations only: batched
        3x3 matrix products are several times slower in numpy for small matrices.
        """
        m = q_batch.shape[0]
        col = [np.broadcast_to(self._base[:3, j], (m, 3)) for j in range(4)]
        frames = [tuple(col)]
        x, y, z, p = col
        for i, link in enumerate(self.links):
            if link.is_revolute:
                theta = q_batch[:, i : i + 1]
                c, s, d = np.cos(theta), np.sin(theta), link.d
            else:
                c, s, d = np.cos(link.theta), np.sin(link.theta), q_batch[:, i : i + 1]
            # Rot_z(theta): x' = c x + s y, y' = -s x + c y, z' = z
            x, y = c * x + s * y, c * y - s * x
            # Trans_z(d) along z_{i-1}, then Trans_x(a) along the new x
            p = p + d * z
            if link.a != 0.0:
                p = p + link.a * x
            # Rot_x(alpha): y'' = ca y' + sa z', z'' = ca z' - sa y'
            if link.alpha != 0.0:
                ca, sa = np.cos(link.alpha), np.sin(link.alpha)
                y, z = ca * y + sa * z, ca * z - sa * y
            frames.append((x, y, z, p))
        return frames

    def _end_effector(self, last: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray]:
        """R_e = R_n R_tool as (m, 3, 3) and p_e = p_n + R_n t_tool as (m, 3)."""
        x, y, z, p = last
        tool = self._tool
        rot = np.stack([x * tool[0, j] + y * tool[1, j] + z * tool[2, j] for j in range(3)], axis=-1)
        pos = p + x * tool[0, 3] + y * tool[1, 3] + z * tool[2, 3]
        return rot, pos

    def frames(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Rotations and origins of frames 0..n in the base frame.

        Returns ``R`` of shape (m, n+1, 3, 3) and ``p`` of shape (m, n+1, 3) for a batch,
        (n+1, 3, 3) and (n+1, 3) for a single q; frame n is the last link frame (the
        tool transform is not applied).
        """
        q_batch, single = self._check_q(q)
        frames = self._frame_columns(q_batch)
        rot = np.stack([np.stack(f[:3], axis=-1) for f in frames], axis=1)
        pos = np.stack([f[3] for f in frames], axis=1)
        return (rot[0], pos[0]) if single else (rot, pos)

    def fkine(self, q) -> np.ndarray:
        """End-effector pose T_e^b(q): (4, 4) for q of shape (n,), (m, 4, 4) for (m, n)."""
        q_batch, single = self._check_q(q)
        rot, pos = self._end_effector(self._frame_columns(q_batch)[-1])
        out = np.zeros((q_batch.shape[0], 4, 4))
        out[:, :3, :3] = rot
        out[:, :3, 3] = pos
        out[:, 3, 3] = 1.0
        return out[0] if single else out

    def position(self, q) -> np.ndarray:
        """End-effector position p_e [m]: (3,) or (m, 3)."""
        q_batch, single = self._check_q(q)
        frames = self._frame_columns(q_batch)
        x, y, z, p = frames[-1]
        t = self._tool[:3, 3]
        pos = np.broadcast_to(p + x * t[0] + y * t[1] + z * t[2], (q_batch.shape[0], 3))
        return pos[0].copy() if single else pos.copy()

    def jacobian(self, q) -> np.ndarray:
        """Geometric Jacobian (eq. 3.27): (6, n) for q of shape (n,), (m, 6, n) for (m, n).

        Column i is [z_{i-1}; 0] for a prismatic joint (eq. 3.19, 3.24) and
        [z_{i-1} x (p_e - p_{i-1}); z_{i-1}] for a revolute joint (eq. 3.21, 3.26),
        with z_{i-1}, p_{i-1} from eq. 3.28-3.30, all in the base frame.
        """
        q_batch, single = self._check_q(q)
        frames = self._frame_columns(q_batch)
        _, p_e = self._end_effector(frames[-1])
        jac = np.zeros((q_batch.shape[0], 6, self.n_joints))
        for i, link in enumerate(self.links):
            _, _, z_prev, p_prev = frames[i]  # z_{i-1} (eq. 3.28), p_{i-1} (eq. 3.30)
            if link.is_revolute:
                jac[:, :3, i] = np.cross(z_prev, p_e - p_prev)  # eq. 3.21
                jac[:, 3:, i] = z_prev  # eq. 3.26
            else:
                jac[:, :3, i] = z_prev  # eq. 3.19; j_O = 0 (eq. 3.24)
        return jac[0] if single else jac


# --------------------------------------------------------------------------- presets

def tool_chain(d_bar: float) -> DHChain:
    """Tool side of the machine, Table 3.1, with the tool frame ``d_bar`` [m] along z2.

    fkine(q=[d1, d2]) equals eq. 3.6: position (d2, -d_bar, d1), i.e. d1 moves the
    spindle along base z and d2 along base x; the tool axis z_e points along -y.
    """
    d_bar = _finite_scalar("d_bar", d_bar)
    half_pi = np.pi / 2
    links = (
        DHLink(a=0.0, alpha=half_pi, d=0.0, theta=half_pi, joint=PRISMATIC),  # Table 3.1 joint 1
        DHLink(a=0.0, alpha=-half_pi, d=0.0, theta=half_pi, joint=PRISMATIC),  # Table 3.1 joint 2
    )
    return DHChain(links, tool=translation(z=d_bar))  # eq. 3.6


def base_to_workpiece_base(a1_bar: float, a2_bar: float) -> np.ndarray:
    """T_0^b of eq. 3.11: the workpiece chain's frame 0 in the shared base frame."""
    a1_bar = _finite_scalar("a1_bar", a1_bar)
    a2_bar = _finite_scalar("a2_bar", a2_bar)
    return np.array(
        [
            [1.0, 0.0, 0.0, -a1_bar],
            [0.0, 0.0, 1.0, -a2_bar],
            [0.0, -1.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def workpiece_chain(a_bar: float, a1_bar: float, a2_bar: float) -> DHChain:
    """Workpiece side of the machine, Table 3.2, posed in the base frame by eq. 3.11.

    Joint variables ``q = [d1, theta2, theta3]`` [m, rad, rad]; fkine equals eq. 3.12
    (with eq. 3.10's (3,2) entry read as -s2*s3, see docs/model.md).
    """
    a_bar = _finite_scalar("a_bar", a_bar)
    a1_bar = _finite_scalar("a1_bar", a1_bar)
    a2_bar = _finite_scalar("a2_bar", a2_bar)
    half_pi = np.pi / 2
    links = (
        DHLink(a=0.0, alpha=half_pi, d=0.0, theta=half_pi, joint=PRISMATIC),  # Table 3.2 joint 1
        DHLink(a=0.0, alpha=half_pi, d=a_bar, theta=0.0, joint=REVOLUTE),  # Table 3.2 joint 2
        DHLink(a=0.0, alpha=0.0, d=0.0, theta=0.0, joint=REVOLUTE),  # Table 3.2 joint 3
    )
    return DHChain(links, base=base_to_workpiece_base(a1_bar, a2_bar))


#: The workpiece chain's offsets (a_bar, a1_bar, a2_bar) [m] of the thesis's illustrative
#: machine (Table 3.2 with a_bar = 10 cm, a1_bar = a2_bar = 5 cm): the one copy of these numbers
#: (the machine presets, the 3+2 stock poses, the figures and the kinematics benchmark use it).
THESIS_WORKPIECE_OFFSETS = (0.10, 0.05, 0.05)


def thesis_workpiece_chain() -> DHChain:
    """The workpiece chain of the thesis's illustrative machine (``THESIS_WORKPIECE_OFFSETS``)."""
    return workpiece_chain(*THESIS_WORKPIECE_OFFSETS)


#: Table 3.3: surface vertices of a 10 cm cube in the frame of joint 3, converted to m.
TABLE_3_3_VERTICES = 0.01 * np.array(
    [
        [5.0, 0.0, 5.0],
        [5.0, 0.0, -5.0],
        [5.0, 10.0, 5.0],
        [5.0, 10.0, -5.0],
    ]
)


def transform_points(pose: np.ndarray, points) -> np.ndarray:
    """Map points (k, 3) through pose (4, 4) -> (k, 3) or a batch (m, 4, 4) -> (m, k, 3)."""
    pts = real_array("points", points)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (k, 3), got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError("points must be finite, got NaN or inf")
    pose = real_array("pose", pose, finite=True)
    if pose.ndim < 2 or pose.shape[-2:] != (4, 4):
        raise ValueError(f"pose must have shape (4, 4) or (m, 4, 4), got {pose.shape}")
    return np.einsum("...ij,kj->...ki", pose[..., :3, :3], pts) + pose[..., None, :3, 3]


def workpiece_points_in_base(chain: DHChain, q, points=TABLE_3_3_VERTICES) -> np.ndarray:
    """Points given in the workpiece (joint-3) frame, expressed in the base frame (eq. 3.12).

    ``q`` (3,) gives (k, 3); a batch (m, 3) gives (m, k, 3).
    """
    if not isinstance(chain, DHChain):
        raise ValueError(f"chain must be a DHChain, got {type(chain).__name__}")
    return transform_points(chain.fkine(q), points)


# --------------------------------------------------------------------------- CLIK

@dataclass(frozen=True, eq=False)
class CLIKResult:
    """Output of :func:`clik`.

    Attributes
    ----------
    t : (k,) sample times [s]
    q : (k, n) or (N, k, n) joint values at each sample (before that sample's update)
    x : (k, m) or (N, k, m) task-space positions of the end effector [m]
    error : (k, m) or (N, k, m) task error e = x_d - x_e (eq. 3.40) [m]
    qdot : (k, n) or (N, k, n) joint velocities commanded by eq. 3.43
    task_axes : base-frame axes (0=x, 1=y, 2=z) that form the task
    """

    t: np.ndarray
    q: np.ndarray
    x: np.ndarray
    error: np.ndarray
    qdot: np.ndarray
    task_axes: tuple[int, ...]


def _gain_matrix(K, dim: int, dt: float) -> np.ndarray:
    k_arr = real_array("K", K)
    if k_arr.ndim == 0:
        k_mat = float(k_arr) * np.eye(dim)
    elif k_arr.ndim == 1:
        if k_arr.shape[0] != dim:
            raise ValueError(f"K as a vector must have {dim} entries, got {k_arr.shape[0]}")
        k_mat = np.diag(k_arr)
    elif k_arr.shape == (dim, dim):
        k_mat = k_arr
    else:
        raise ValueError(f"K must be a scalar, ({dim},) or ({dim}, {dim}), got shape {k_arr.shape}")
    if not np.all(np.isfinite(k_mat)):
        raise ValueError(f"K must be finite, got {k_mat.tolist()}")
    # Discrete error dynamics of eq. 3.43 with Euler (eq. 3.39): e_{k+1} = (I - K dt) e_k,
    # asymptotically stable iff every eigenvalue of K dt lies inside the unit disc around 1,
    # i.e. in (0, 2) for real eigenvalues (docs/model.md, "CLIK stability bound").
    eig = np.linalg.eigvals(k_mat * dt)
    if np.any(np.abs(1.0 - eig) >= 1.0):
        raise ValueError(
            f"K*dt eigenvalues must lie in (0, 2) for a stable discrete CLIK; "
            f"got eigenvalues {np.round(eig, 6).tolist()} for K={k_mat.tolist()}, dt={dt}"
        )
    return k_mat


def clik(
    chain: DHChain,
    x_d,
    xdot_d,
    q0,
    dt: float,
    K,
    task_axes: Sequence[int] | None = None,
    rank_tol: float = 1e-9,
) -> CLIKResult:
    """Closed-loop inverse kinematics for a position task (eq. 3.40-3.44).

    q_{k+1} = q_k + J_r^+(q_k) (xdot_d,k + K e_k) dt,   e_k = x_d,k - x_e(q_k)

    with J_r the rows of the positional Jacobian J_P that form the task (eq. 3.33):
    its inverse when square and full rank (eq. 3.36), its Moore-Penrose
    pseudo-inverse otherwise. Euler integration as eq. 3.39.

    Parameters
    ----------
    chain : DHChain
    x_d, xdot_d : (k, m) or (N, k, m)
        Desired task positions [m] and velocities [m/s], sampled every ``dt``.
    q0 : (n,) or (N, n)
        Initial joint values.
    dt : float
        Integration step [s].
    K : scalar, (m,) or (m, m)
        Error gain [1/s]; each eigenvalue of K*dt must lie in (0, 2).
    task_axes : sequence of base axes (0=x, 1=y, 2=z), optional
        Default: the axes in which J_P has a non-zero row at q0 (for the tool chain,
        x and z, as eq. 3.33).
    """
    if not isinstance(chain, DHChain):
        raise ValueError(f"chain must be a DHChain, got {type(chain).__name__}")
    dt = _finite_scalar("dt", dt, positive=True)
    rank_tol = _finite_scalar("rank_tol", rank_tol, positive=True)
    x_d = real_array("x_d", x_d)
    xdot_d = real_array("xdot_d", xdot_d)
    q0 = real_array("q0", q0)
    batched = x_d.ndim == 3
    if x_d.ndim not in (2, 3):
        raise ValueError(f"x_d must have shape (k, m) or (N, k, m), got {x_d.shape}")
    if xdot_d.shape != x_d.shape:
        raise ValueError(f"xdot_d must have the shape of x_d {x_d.shape}, got {xdot_d.shape}")
    for name, arr in (("x_d", x_d), ("xdot_d", xdot_d), ("q0", q0)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite, got NaN or inf")
    x_d3 = x_d if batched else x_d[None]
    xdot_d3 = xdot_d if batched else xdot_d[None]
    n_batch, n_steps, task_dim = x_d3.shape
    if q0.shape not in ((chain.n_joints,), (n_batch, chain.n_joints)):
        raise ValueError(f"q0 must have shape ({chain.n_joints},) or ({n_batch}, {chain.n_joints}), got {q0.shape}")
    q = np.broadcast_to(q0, (n_batch, chain.n_joints)).astype(float).copy()

    if task_axes is None:
        jp0 = chain.jacobian(q[:1])[0, :3]
        task_axes = tuple(int(i) for i in np.flatnonzero(np.linalg.norm(jp0, axis=1) > rank_tol))
    if isinstance(task_axes, (str, bytes)) or not hasattr(task_axes, "__iter__"):
        raise ValueError(f"task_axes must be a sequence of base axes (0, 1, 2), got {task_axes!r}")
    task_axes = tuple(integer(f"task_axes[{j}]", i, minimum=0, maximum=2) for j, i in enumerate(task_axes))
    if len(task_axes) != task_dim or len(set(task_axes)) != len(task_axes):
        raise ValueError(
            f"task_axes {task_axes} must name {task_dim} distinct base axes in (0, 1, 2) to match x_d"
        )
    k_mat = _gain_matrix(K, task_dim, dt)
    axes = np.array(task_axes)

    q_hist = np.empty((n_batch, n_steps, chain.n_joints))
    x_hist = np.empty((n_batch, n_steps, task_dim))
    qdot_hist = np.empty_like(q_hist)
    # The recursion is sequential in time; every step is vectorised over the N machines.
    for k in range(n_steps):
        x_e = chain.position(q)[:, axes]
        e = x_d3[:, k] - x_e  # eq. 3.40
        j_r = chain.jacobian(q)[:, axes]  # reduced J_P, eq. 3.33
        v = xdot_d3[:, k] + e @ k_mat.T  # xdot_d + K e, eq. 3.43
        qdot = np.einsum("bij,bj->bi", np.linalg.pinv(j_r, rcond=rank_tol), v)
        q_hist[:, k], x_hist[:, k], qdot_hist[:, k] = q, x_e, qdot
        q = q + qdot * dt  # eq. 3.39
    err = x_d3 - x_hist
    t = np.arange(n_steps) * dt
    if not batched:
        q_hist, x_hist, err, qdot_hist = q_hist[0], x_hist[0], err[0], qdot_hist[0]
    return CLIKResult(t=t, q=q_hist, x=x_hist, error=err, qdot=qdot_hist, task_axes=task_axes)
