"""The safety QP: a control barrier function on a point shifted ahead of a unicycle.

Pure functions of arrays (paper section III-C, SPEC section 2). Nothing here knows about
gymnasium or the learner; :func:`guardrl.methods.guard` applies these functions. The QP's box is
the environment's action box: every solver takes it as ``box``, any object with ``v_min``,
``v_des`` and ``omega_max`` (a :class:`guardrl.config.EnvConfig`, which owns them).

For a pose ``(x, y, theta)`` the shifted point is ``p' = p + eps (cos theta, sin theta)`` and the
barrier ``h = |p' - o|^2 - (delta + eps)^2``. Under unicycle dynamics

    h_dot = 2 (p' - o)^T R(theta) diag(1, eps) (v, omega) = a_v v + a_w omega,

so both controls appear at relative degree one. The QP is

    min_{v, omega}  kappa (v - v_des)^2 + (omega - omega_rl)^2
    s.t.            a_v v + a_w omega >= -gamma h,
                    v in [v_min, v_des],  omega in [-omega_max, omega_max].

Where no box point satisfies the constraint, the answer is the box point of least violation,
ties broken by the objective (what a slack variable with a very large weight gives).

Two solvers of the same QP: :func:`safe_action` with ``solver="closed_form"`` (exact active-set
enumeration, vectorised over any batch shape) and ``solver="cvxpy"`` (the reference).
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from guardrl.xp import is_numpy, namespace

__all__ = [
    "CBFParams",
    "ControlBox",
    "barrier",
    "barrier_gradient",
    "in_zone",
    "safe_action",
    "shifted_point",
]

Solver = Literal["closed_form", "cvxpy"]

#: A control whose whole range moves h_dot by less than this (m^2/s) counts as having no
#: effect on it, so least-violation ties are broken by the objective as SPEC section 2 says.
#: It is below any QP solver's feasibility tolerance; it only matters where the obstacle's
#: centre lies within about 1e-8 m of the shifted point.
_NO_EFFECT = 1e-9


class ControlBox(Protocol):
    """The controls' box the QP keeps to: :class:`guardrl.config.EnvConfig` is one."""

    v_min: float
    v_des: float
    omega_max: float


@dataclass(frozen=True)
class CBFParams:
    """Parameters of the barrier and its QP (paper Table I; SPEC section 2). The box of the
    controls is the env's (:class:`guardrl.config.EnvConfig`'s ``v_min``, ``v_des``, ``omega_max``)."""

    delta: float = 0.45
    """Safe distance delta (m), Table I."""
    eps: float = 0.05
    """Shift eps (m) of the point x' ahead of the robot; not given by the paper."""
    gamma: float = 1.0
    """Gain (1/s) of the linear class-K function alpha(h) = gamma h; not given by the paper."""
    kappa: float = 500.0
    """Priority kappa of keeping v at v_des in the QP objective, Table I."""

    def __post_init__(self) -> None:
        for name in ("delta", "eps", "gamma", "kappa"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"CBFParams.{name} must be a finite number > 0, got {value!r}")

    @property
    def zone_radius(self) -> float:
        """Radius ``delta + eps`` of the circle around the obstacle inside which h <= 0."""
        return self.delta + self.eps


def _pose_parts(pose: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
    xp = namespace(pose)
    pose = xp.asarray(pose, dtype=xp.float64)
    if pose.shape[-1:] != (3,):
        raise ValueError(f"pose must have shape (..., 3) (x, y, theta), got {pose.shape}")
    return pose[..., :2], xp.cos(pose[..., 2]), xp.sin(pose[..., 2])


def _as_points(obstacle: ArrayLike) -> NDArray:
    xp = namespace(obstacle)
    obstacle = xp.asarray(obstacle, dtype=xp.float64)
    if obstacle.shape[-1:] != (2,):
        raise ValueError(f"obstacle must have shape (..., 2) (x, y), got {obstacle.shape}")
    return obstacle


def shifted_point(pose: ArrayLike, params: CBFParams = CBFParams()) -> NDArray:
    """The point ``x' = p + eps (cos theta, sin theta)``, shape ``(..., 2)``."""
    p, c, s = _pose_parts(pose)
    return p + params.eps * namespace(p).stack([c, s], axis=-1)


def barrier(pose: ArrayLike, obstacle: ArrayLike, params: CBFParams = CBFParams()) -> NDArray:
    """The barrier ``h = |x' - o|^2 - (delta + eps)^2``; safe where ``h >= 0``."""
    d = shifted_point(pose, params) - _as_points(obstacle)
    return namespace(d).sum(d * d, axis=-1) - params.zone_radius**2


def in_zone(pose: ArrayLike, obstacle: ArrayLike, params: CBFParams = CBFParams()) -> NDArray:
    """Whether the CBF acts: the zone ``h <= 0`` ("within the safe distance")."""
    return barrier(pose, obstacle, params) <= 0.0


def barrier_gradient(
    pose: ArrayLike, obstacle: ArrayLike, params: CBFParams = CBFParams()
) -> tuple[NDArray, NDArray, NDArray]:
    """``(h, a_v, a_w)`` with ``h_dot = a_v v + a_w omega`` under unicycle dynamics."""
    p, c, s = _pose_parts(pose)
    d = p + params.eps * namespace(p).stack([c, s], axis=-1) - _as_points(obstacle)
    dx, dy = d[..., 0], d[..., 1]
    h = dx * dx + dy * dy - params.zone_radius**2
    a_v = 2.0 * (dx * c + dy * s)
    a_w = 2.0 * params.eps * (dy * c - dx * s)
    return h, a_v, a_w


def safe_action(
    pose: ArrayLike,
    obstacle: ArrayLike,
    omega_rl: ArrayLike,
    params: CBFParams,
    box: ControlBox,
    solver: Solver = "closed_form",
) -> tuple[NDArray, NDArray]:
    """Solve the CBF QP inside ``box``; return ``(v, omega)``, each of the broadcast batch shape.

    ``pose`` is ``(..., 3)``, ``obstacle`` ``(..., 2)``, ``omega_rl`` ``(...)``; the leading
    shapes broadcast. The answer is always inside the box and never NaN for finite input.
    """
    h, a_v, a_w = barrier_gradient(pose, obstacle, params)
    xp = namespace(h, omega_rl)
    omega_rl = xp.asarray(omega_rl, dtype=xp.float64)
    h, a_v, a_w, omega_rl = xp.broadcast_arrays(h, a_v, a_w, omega_rl)
    if is_numpy(xp) and not (np.all(np.isfinite(h)) and np.all(np.isfinite(omega_rl))):
        raise ValueError("safe_action needs finite pose, obstacle and omega_rl")
    if solver == "closed_form":
        return _solve_closed_form(h, a_v, a_w, omega_rl, params, box)
    if solver == "cvxpy":
        return _solve_cvxpy(h, a_v, a_w, omega_rl, params, box)
    raise ValueError(f"unknown solver {solver!r}; expected 'closed_form' or 'cvxpy'")


def _solve_closed_form(
    h: NDArray, a_v: NDArray, a_w: NDArray, omega_rl: NDArray, p: CBFParams, box: ControlBox
) -> tuple[NDArray, NDArray]:
    """Exact solution by active-set enumeration; no Python loop over states.

    1. The box-only optimum (the objective is separable, so it is the clipped target). If it
       satisfies the CBF constraint, it is the answer.
    2. Otherwise the constraint is active at the optimum, if any box point satisfies it: the
       answer minimises the objective on the segment {a.u = -gamma h} inside the box, a 1-D
       convex quadratic, whose minimiser is its unconstrained one clipped to the segment.
    3. If no box point satisfies it, the answer maximises a.u over the box (a corner, or an
       edge where a component of a is zero, on which the objective picks the point).

    NumPy or jax arrays (:mod:`guardrl.xp`): the same lines run eagerly or trace to XLA.
    """
    xp = namespace(h, a_v, a_w, omega_rl)
    lo = xp.asarray([box.v_min, -box.omega_max], dtype=xp.float64)
    hi = xp.asarray([box.v_des, box.omega_max], dtype=xp.float64)
    b = p.gamma * h
    a = xp.stack([a_v, a_w], axis=-1)
    weight = xp.asarray([p.kappa, 1.0], dtype=xp.float64)

    target = xp.stack([xp.full_like(omega_rl, box.v_des), omega_rl], axis=-1)
    u_box = xp.clip(target, lo, hi)
    # A control whose whole range moves h_dot by less than _NO_EFFECT (a zero-width box,
    # v_min == v_des, or a ~0 coefficient) is fixed where the objective wants it, its part of
    # a.u folded into b; the rest of the solution only moves the other control.
    fixed = xp.abs(a) * (hi - lo) < _NO_EFFECT
    b = b + xp.sum(xp.where(fixed, a * u_box, 0.0), axis=-1)
    a = xp.where(fixed, 0.0, a)
    slack_box = xp.sum(a * u_box, axis=-1) + b

    # Case 3: the box point that maximises a.u; components with a_i = 0 follow the objective.
    u_max = xp.where(a > 0, hi, xp.where(a < 0, lo, u_box))
    best = xp.sum(a * u_max, axis=-1) + b

    # Case 2: minimise the weighted distance to the target on the line a.u = -b, inside the box.
    norm2 = xp.sum(a * a, axis=-1)
    safe_norm2 = xp.where(norm2 > 0, norm2, 1.0)
    foot = -(b / safe_norm2)[..., None] * a  # a point of the line
    direction = xp.stack([-a[..., 1], a[..., 0]], axis=-1)  # along the line
    curvature = xp.sum(weight * direction * direction, axis=-1)
    t_star = -xp.sum(weight * direction * (foot - target), axis=-1) / xp.where(curvature > 0, curvature, 1.0)
    moving = direction != 0
    safe_dir = xp.where(moving, direction, 1.0)
    t1 = (lo - foot) / safe_dir
    t2 = (hi - foot) / safe_dir
    t_lo = xp.max(xp.where(moving, xp.minimum(t1, t2), -np.inf), axis=-1)
    t_hi = xp.min(xp.where(moving, xp.maximum(t1, t2), np.inf), axis=-1)
    # Rounding can leave a feasible segment of zero length inverted by an ulp: meet in the middle.
    t_lo, t_hi = xp.minimum(t_lo, t_hi), xp.maximum(t_lo, t_hi)
    t = xp.clip(t_star, t_lo, t_hi)
    t = xp.where(xp.isfinite(t), t, 0.0)
    u_line = foot + t[..., None] * direction

    feasible_box = slack_box >= 0
    feasible = best >= 0
    u = xp.where(feasible_box[..., None], u_box, xp.where(feasible[..., None], u_line, u_max))
    u = xp.clip(u, lo, hi)
    return u[..., 0], u[..., 1]


def _box_key(box: ControlBox) -> tuple[float, float, float]:
    return float(box.v_min), float(box.v_des), float(box.omega_max)


@functools.lru_cache(maxsize=8)
def _cvxpy_problems(p: CBFParams, box_key: tuple[float, float, float]):
    """The reference, compiled once per parameter set; data enters through cvxpy Parameters.

    Least violation first, then the objective (a lexicographic solve, the limit of a slack
    with an ever larger weight): an LP finds the largest ``m = max a.u`` over the box, then the
    QP minimises the objective subject to ``a.u >= min(-gamma h, m)``. When the CBF constraint
    is feasible that is the QP itself; when not, it is the set of least violation.
    """
    import cvxpy as cp

    v_min, v_des, omega_max = box_key
    a = cp.Parameter(2)
    omega_rl = cp.Parameter()
    rhs = cp.Parameter()

    def box(u):
        return [u[0] >= v_min, u[0] <= v_des, u[1] >= -omega_max, u[1] <= omega_max]

    u_lp = cp.Variable(2)
    lp = cp.Problem(cp.Maximize(a @ u_lp), box(u_lp))
    u = cp.Variable(2)
    objective = cp.Minimize(p.kappa * cp.square(u[0] - v_des) + cp.square(u[1] - omega_rl))
    qp = cp.Problem(objective, [a @ u >= rhs, *box(u)])
    assert lp.is_dcp(dpp=True) and qp.is_dcp(dpp=True)
    return lp, u_lp, qp, u, (a, omega_rl, rhs)


#: Tried in turn until one reports an optimum: OSQP's polished (active-set) answer is the
#: most accurate where it converges; Clarabel covers the rare state where OSQP stalls.
_QP_SETTINGS = (
    {"solver": "OSQP", "eps_abs": 1e-10, "eps_rel": 1e-10, "polishing": True, "max_iter": 100_000},
    {"solver": "CLARABEL", "tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10},
    {"solver": "CLARABEL"},
)


def _solve_cvxpy(
    h: NDArray, a_v: NDArray, a_w: NDArray, omega_rl: NDArray, p: CBFParams, box: ControlBox
) -> tuple[NDArray, NDArray]:
    """Reference solver: per state, an LP (HiGHS) then the QP (OSQP or Clarabel), through cvxpy."""
    import cvxpy as cp

    lp, u_lp, qp, u, (a, w_rl, rhs) = _cvxpy_problems(p, _box_key(box))
    shape = h.shape
    a_flat = np.stack([a_v.ravel(), a_w.ravel()], axis=-1)
    b_flat = (p.gamma * h).ravel()
    w_flat = omega_rl.ravel()
    out = np.empty((b_flat.size, 2))
    # Each constraint row is scaled to a largest entry of 1, so that the solvers' tolerances
    # (HiGHS: 1e-7 on reduced costs) do not swamp a control with a small coefficient.
    scale = np.max(np.abs(a_flat), axis=-1)
    scale = np.where(scale > 0, scale, 1.0)
    for i in range(b_flat.size):
        a.value = a_flat[i] / scale[i]
        w_rl.value = w_flat[i]
        best = lp.solve(solver=cp.HIGHS)
        # A margin of a few ulps keeps a face that is a single vertex from reading as empty.
        rhs.value = min(-b_flat[i] / scale[i], best) - 1e-12 * (1.0 + abs(best))
        solved = False
        for settings in _QP_SETTINGS:
            try:
                with warnings.catch_warnings():  # the status below is what counts
                    warnings.simplefilter("ignore", UserWarning)
                    qp.solve(**settings)
                solved = qp.status == cp.OPTIMAL
            except cp.SolverError:  # a failed solve leaves the last state's values behind
                solved = False
            if solved:
                break
        if solved:
            out[i] = u.value
        elif best + b_flat[i] / scale[i] < 0:
            # Infeasible CBF constraint whose least-violation face is one vertex: the LP's
            # (simplex, hence exact) answer is the only candidate.
            out[i] = u_lp.value
        else:
            raise RuntimeError(f"cvxpy reference QP failed (status {qp.status!r}) at a={a.value}, rhs={rhs.value}")
    out = np.clip(out, [box.v_min, -box.omega_max], [box.v_des, box.omega_max])
    return out[:, 0].reshape(shape), out[:, 1].reshape(shape)
