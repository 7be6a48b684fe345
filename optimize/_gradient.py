"""Gradient-based posture optimisation on a differentiable risk (DULA): a small dense SQP.

Solves the paper's online postural optimisation (its Eq. 5) with a differentiable risk:

    min_q risk(q) + w_valid * validity_penalty(q)
    s.t.  c_pose(q) = pose_error(q) / epsilon - 1 <= 0
          c_vel(q)  = smoothmax_j (qdot_j / qdot_max_j)^2 - 1 <= 0   (only with a target twist)
          lower <= q <= upper

by sequential quadratic programming with a trust region on the step (Nocedal & Wright,
"Numerical Optimization", 2nd ed. 2006, ch. 18). Each iteration builds the QP

    min_d  g'd + d'Bd / 2   s.t.  c_i + a_i'd <= 0

with ``B`` a damped BFGS model of the Lagrangian's Hessian (Powell's damping, N&W Procedure
18.2). With one or two inequality constraints the QP is solved exactly by enumerating the active
sets (a dense 10x10 solve and an at most 2x2 one). The step is scaled into a trust region
``|d|_inf <= delta``, followed by a second-order correction (one min-norm Newton step on the
active constraints at the trial point, N&W section 18.3: the pose constraint curves strongly
along the pose manifold) and projected onto the joint box. The trial point is accepted when the
augmented-Lagrangian merit ``f + sum_i psi(c_i; mu_i, rho)`` (N&W Eq. 17.65, with the QP's
multipliers ``mu``) decreases; ``delta`` doubles (up to ``max_step``) on acceptance and shrinks
fourfold on rejection. One value-and-gradient of the risk per iteration, no line search; the
constraints (kinematics only) are linearised twice, the pose constraint in closed form from the
grip's geometric Jacobian (``kinematics.hand_jacobian``: ``dR/dq_j = [w_j]x R``), one pass of
the chain instead of ten forward-mode tangents.

``smoothmax`` is ``logsumexp(kappa x) / kappa >= max x``, so ``c_vel <= 0`` implies the exact
velocity term; the posture-dependent shoulder limit enters through the smooth
``kinematics.validity_penalty``.

Certification. The risk a solver can follow (a widened DULA, a quadratic surrogate) is not the
score that matters (exact RULA). Every iterate, the start included, is checked against the exact
constraints (:func:`optimize.is_feasible`) and scored with ``score_fn``; the result is the
feasible iterate of lowest score (the earliest among equals). With ``score_fn=None`` the score is
the last risk function. So the result is never worse by ``score_fn`` than a feasible start.

Search on the pose manifold. The score that matters is piecewise constant (exact RULA's grand
score), and a descent on the smooth risk stops on a plateau of it; the reachable postures form
a 4-dimensional manifold (10 joints, a 6-dimensional grip pose) on which other plateaus lie
near. With ``search_rounds > 0`` the certified result is refined by a deterministic pattern
search on that manifold (a compass search, Kolda, Lewis & Torczon, SIAM Review 45(3), 2003,
carried out in the null space of the pose residual's Jacobian): each round steps from the
incumbent along ``search_directions`` fixed unit directions of the Jacobian's null space, of
length ``search_radius`` halved every round, brings each trial back onto the manifold by two
Gauss-Newton steps on the pose residual, and keeps the feasible trial of lowest score when it
is lower than the incumbent's. The result stays the feasible point of lowest score found, so
the search never makes it worse; it evaluates ``score_fn`` only (no gradient).

Continuation. ``risk_fn`` may be a sequence of risk functions, e.g. DULA widened 40x, then 10x,
then the trained DULA; each stage runs its ``n_iters`` iterations (one count for every stage, or
one per stage) warm-started from the last iterate of the previous one (the BFGS model and trust
region restart, the risk is evaluated afresh there). Every count is static. The whole solve is
one ``lax.scan``: iteration ``k`` evaluates the trial point the previous iteration proposed
(a stage's first iteration evaluates the current point under the stage's risk instead), so the
risk is called at one place, a ``lax.switch`` on the stage index. That index depends only on
``k``, so under ``vmap`` the switch stays a branch (every lane is in the same stage) and the
program holds one copy of the iteration, not one per stage (a third of the compile time with
three stages). A batch of problems is one ``vmap``.

SciPy's SLSQP with JAX gradients (the paper's method) is the reference in the tests and in
``benchmarks/bench_optimize.py``.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

import kinematics as K
from kinematics._checks import check_count, check_number

from ._posture import (
    PoseTarget,
    check_start,
    check_target,
    is_feasible,
    min_norm_joint_velocity,
    pose_error,
    pose_residual,
    velocity_ratio,
)

# The recommended continuation on DULA (``dula_jax.load_dula(tau_scale=s)`` for each ``s``) and
# its iterations per stage, for ``GradientConfig(n_iters=DULA_CONTINUATION_ITERS)``; measured in
# benchmarks/README.md, "Posture optimisation".
DULA_CONTINUATION = (40.0, 10.0, 1.0)
DULA_CONTINUATION_ITERS = (16, 4, 4)
# The recommended rounds of the manifold search after it (``GradientConfig(search_rounds=...)``,
# with the default 32 directions and 1 rad first step), chosen on problems of another seed than
# benchmarks/bench_optimize.py's (benchmarks/README.md, "Posture optimisation").
DULA_SEARCH_ROUNDS = 3


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class GradientConfig:
    """SQP settings. ``n_iters`` is static; the numbers are traced (a new value does not
    recompile).

    Attributes:
        n_iters: SQP iterations per risk function (per continuation stage), static: one count
            for every stage, or a tuple of one count per stage (as many as risk functions).
        max_step: trust-region radius cap, ``|d|_inf`` in rad, > 0.
        initial_curvature: ``B = initial_curvature * I`` at the start of each stage, > 0.
        regularization: added to the QP's Hessian diagonal, >= 0.
        validity_weight: weight of ``kinematics.validity_penalty``, >= 0.
        merit_weight: initial ``rho`` of the L1 merit function, > 0 (raised to twice the
            largest QP multiplier when that is larger).
        task_curvature: floor on the weight of the pose constraint's Gauss-Newton curvature
            in the QP's Hessian, >= 0 (the ``step`` code says why).
        feasibility_rtol: the result counts as feasible with a pose error up to
            ``(1 + feasibility_rtol) * epsilon``, >= 0 (the SQP approaches an active
            constraint to rounding, from either side).
        velocity_sharpness: ``kappa`` of the smooth maximum in the velocity constraint, > 0.
        search_rounds: rounds of the pattern search on the pose manifold after the SQP (module
            docstring), static, >= 0; 0 (the default) turns it off.
        search_directions: trial directions per round, static, >= 1.
        search_radius: the first round's step length in rad (halved every round), > 0.
    """

    n_iters: int | tuple[int, ...] = dataclasses.field(default=30, metadata=dict(static=True))
    max_step: float | Array = 0.2
    initial_curvature: float | Array = 1.0
    regularization: float | Array = 1e-6
    validity_weight: float | Array = 100.0
    merit_weight: float | Array = 10.0
    task_curvature: float | Array = 0.05
    feasibility_rtol: float | Array = 1e-6
    velocity_sharpness: float | Array = 20.0
    search_rounds: int = dataclasses.field(default=0, metadata=dict(static=True))
    search_directions: int = dataclasses.field(default=32, metadata=dict(static=True))
    search_radius: float | Array = 1.0

    def __post_init__(self):
        if isinstance(self.n_iters, tuple):
            if not self.n_iters:
                raise ValueError("GradientConfig.n_iters must be an integer >= 1 or a non-empty "
                                 "tuple of them, got ()")
            for count in self.n_iters:
                check_count("GradientConfig", "n_iters", count)
        else:
            check_count("GradientConfig", "n_iters", self.n_iters)
        check_count("GradientConfig", "search_rounds", self.search_rounds, minimum=0)
        check_count("GradientConfig", "search_directions", self.search_directions)
        for name in ("max_step", "initial_curvature", "merit_weight", "velocity_sharpness",
                     "search_radius"):
            check_number("GradientConfig", name, getattr(self, name))
        for name in ("regularization", "validity_weight", "feasibility_rtol", "task_curvature"):
            check_number("GradientConfig", name, getattr(self, name), strict=False)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class GradientResult:
    """Solution of :func:`optimize_posture_gradient`.

    Attributes:
        q: posture found, (10,): the certified iterate (module docstring).
        risk: the last risk function at ``q``, (). score: ``score_fn(q)``, ().
        pose_error: weighted squared pose error, (). velocity_ratio: ``max_j |qdot_j| /
        qdot_max_j`` (0 without a twist), (). multiplier: final QP multiplier of the pose
        constraint, (). feasible: ``q`` meets every constraint (pose within
        ``(1 + feasibility_rtol) epsilon``, valid, velocity), ().
    """

    q: Array  # (10,)
    risk: Array  # ()
    score: Array  # ()
    pose_error: Array  # ()
    velocity_ratio: Array  # ()
    multiplier: Array  # ()
    feasible: Array  # ()


def pose_linearization(q, params: K.HumanParams, target: PoseTarget):
    """:func:`optimize.pose_residual` and its Jacobian in closed form: ``(r (12,), J (12, 10))``.

    One pass of the chain: the position rows are the geometric Jacobian's linear rows over
    ``position_scale``; the rotation rows follow from ``dR/dq_j = [w_j]x R`` (``w_j`` the
    Jacobian's angular column ``j``, the joint's world axis), i.e. column ``l`` of ``R`` moves
    by ``w_j x R[:, l]``, in the residual's row-major order and scale.
    """
    p, rot = K.hand_pose(q, params)
    jac = K.hand_jacobian(q, params)
    dtype = rot.dtype
    s_p = jnp.asarray(target.position_scale, dtype)
    s_r = jnp.asarray(target.rotation_scale, dtype)
    r_pos = (p - target.position.astype(dtype)) / s_p
    r_rot = ((rot - target.rotation.astype(dtype)) * (np.sqrt(0.5) / s_r)).reshape(9)
    # d R[k, l] / d q_j = (w_j x R[:, l])[k]: (10 joints, 3 columns l, 3 rows k).
    d_rot = jnp.cross(jac[3:].T[:, None, :], rot.T[None, :, :])
    j_rot = jnp.swapaxes(d_rot, 1, 2).reshape(K.N_JOINTS, 9).T * (np.sqrt(0.5) / s_r)
    return jnp.concatenate([r_pos, r_rot]), jnp.concatenate([jac[:3] / s_p, j_rot])


def _stage_counts(n_iters, n_stages: int) -> tuple[int, ...]:
    if isinstance(n_iters, tuple):
        if len(n_iters) != n_stages:
            raise ValueError(f"GradientConfig.n_iters has {len(n_iters)} counts for "
                             f"{n_stages} risk functions: give one per stage or a single "
                             f"integer, got {n_iters!r}")
        return n_iters
    return (n_iters,) * n_stages


def _qp_step(g, h, c, a):
    """Exact solution of ``min g'd + d'hd/2 s.t. c + a d <= 0`` (m <= 2 rows) by enumerating
    the active sets, smallest first; returns ``(d (n,), multipliers (m,))``."""
    m = c.shape[0]
    sol = jnp.linalg.solve(h, jnp.concatenate([g[:, None], a.T], axis=1))
    d0, hinv_at = -sol[:, 0], sol[:, 1:]
    gram = a @ hinv_at + 1e-12 * jnp.eye(m, dtype=g.dtype)
    rhs = c + a @ d0
    chosen_d, chosen_mu, found = d0, jnp.zeros(m, g.dtype), jnp.asarray(False)
    subsets = [s for k in range(m + 1) for s in itertools.combinations(range(m), k)]
    for subset in subsets:
        mask = jnp.asarray([i in subset for i in range(m)])
        both = mask[:, None] & mask[None, :]
        mat = jnp.where(both, gram, jnp.eye(m, dtype=g.dtype))
        mu = jnp.where(mask, jnp.linalg.solve(mat, jnp.where(mask, rhs, 0.0)), 0.0)
        d = d0 - hinv_at @ mu
        slack = c + a @ d
        ok = jnp.all(mu >= 0) & jnp.all(jnp.where(mask, True, slack <= 1e-12 * (1 + abs(c))))
        take = ok & ~found
        chosen_d = jnp.where(take, d, chosen_d)
        chosen_mu = jnp.where(take, mu, chosen_mu)
        found = found | ok
    # Inconsistent linearisation (should not happen with m <= 2 and a positive definite h):
    # the all-active solution with its multipliers clipped.
    return chosen_d, chosen_mu


def _al_merit(f, c, lam, rho):
    """Augmented-Lagrangian merit of inequality constraints ``c <= 0`` (N&W Eq. 17.65)."""
    psi = jnp.where(c >= -lam / rho, lam * c + 0.5 * rho * c**2, -0.5 * lam**2 / rho)
    return f + jnp.sum(psi)


def _bfgs(b, s, y):
    """Damped BFGS update of ``b`` (N&W Procedure 18.2); skipped for a vanishing step."""
    bs = b @ s
    sbs = s @ bs
    sy = s @ y
    theta = jnp.where(sy >= 0.2 * sbs, 1.0, 0.8 * sbs / jnp.maximum(sbs - sy, 1e-30))
    r = theta * y + (1.0 - theta) * bs
    sr = s @ r
    ok = (sbs > 1e-20) & (sr > 1e-20)
    new = b - jnp.outer(bs, bs) / jnp.where(ok, sbs, 1.0) + jnp.outer(r, r) / jnp.where(ok, sr, 1.0)
    return jnp.where(ok, new, b)


_NULL_DIM = K.N_JOINTS - 6  # the grip pose fixes 6 of the 10 joints' directions
_SEARCH_PROJECTIONS = 2  # Gauss-Newton steps back onto the pose manifold per trial


def _search_directions(n: int) -> np.ndarray:
    """``n`` fixed unit directions in the null-space coordinates, (n, 4): a constant design
    (normal draws of a fixed seed, normalised), so the search is deterministic."""
    z = np.random.default_rng(0).standard_normal((n, _NULL_DIM))
    return z / np.linalg.norm(z, axis=1, keepdims=True)


def _manifold_search(q, score, params, target, score_of, config: GradientConfig, lo, hi):
    """The pattern search on the pose manifold (module docstring) from ``q`` of certified
    ``score`` (inf: none feasible yet): the feasible point of lowest score found.

    One singular value decomposition of the pose residual's Jacobian per round, at the
    incumbent, gives both the null space the trials step in and the pseudo-inverse their
    Gauss-Newton steps back use (a chord method: the Jacobian is not re-evaluated at the
    trials, so a trial costs residuals only, not a linear solve)."""
    dtype = q.dtype
    dirs = jnp.asarray(_search_directions(config.search_directions), dtype)
    rank = K.N_JOINTS - _NULL_DIM
    lo, hi = lo[None], hi[None]  # the trials are rows

    def one_round(carry, radius):
        q, score = carry
        _, jres = pose_linearization(q, params, target)
        u, sv, vt = jnp.linalg.svd(jres.astype(dtype), full_matrices=False)
        pinv = (vt[:rank].T / sv[None, :rank]) @ u[:, :rank].T
        trial = jnp.clip(q[None] + radius * (dirs @ vt[rank:]), lo, hi)
        for _ in range(_SEARCH_PROJECTIONS):
            r = jax.vmap(lambda x: pose_residual(x, params, target))(trial).astype(dtype)
            trial = jnp.clip(trial - r @ pinv.T, lo, hi)
        scores = jax.vmap(lambda x: jnp.asarray(score_of(x), dtype))(trial)
        ok = jax.vmap(lambda x: is_feasible(x, params, target, config.feasibility_rtol))(trial)
        scores = jnp.where(ok, scores, jnp.inf)
        j = jnp.argmin(scores)
        better = scores[j] < score
        return (jnp.where(better, trial[j], q), jnp.where(better, scores[j], score)), None

    radii = jnp.asarray(config.search_radius, dtype) * 0.5 ** jnp.arange(
        config.search_rounds, dtype=dtype)
    (q, _), _ = jax.lax.scan(one_round, (q, score), radii)
    return q


def optimize_posture_gradient(
    q0,
    params: K.HumanParams,
    target: PoseTarget,
    risk_fn: Callable[[Array], Array] | Sequence[Callable[[Array], Array]],
    config: GradientConfig | None = None,
    *,
    score_fn: Callable[[Array], Array] | None = None,
) -> GradientResult:
    """Lowest-risk posture near ``q0`` (10,) keeping the grip pose (and velocity) of ``target``.

    Args:
        q0: starting posture, (10,); clipped into the joint limits.
        params: the person's ``HumanParams`` (None: the default person).
        target: the pose to keep, its tolerance ``epsilon`` and optionally the twist to
            produce within joint-velocity limits.
        risk_fn: differentiable risk of one posture, (10,) -> (), e.g. ``lambda q: dula(q,
            task)``; or a sequence of them, solved in turn (continuation, module docstring).
        config: ``GradientConfig``; ``None`` means the defaults.
        score_fn: what certifies the iterates, (10,) -> () (e.g. exact RULA's grand score);
            ``None``: the last risk function. Static (a callable).

    Returns:
        A :class:`GradientResult`.

    Raises:
        ValueError: ``q0`` not a finite float (10,) (finiteness checked when concrete); a
            ``target`` field of the wrong shape; an empty ``risk_fn`` sequence; a tuple
            ``config.n_iters`` whose length is not the number of risk functions.

    Example:
        >>> import jax.numpy as jnp
        >>> from kinematics import default_params
        >>> p = default_params()
        >>> q0 = jnp.zeros(10).at[6].set(1.2)
        >>> target = PoseTarget.from_posture(q0, p)
        >>> res = optimize_posture_gradient(q0, p, target, lambda q: jnp.sum(q[:3] ** 2))
        >>> bool(res.feasible)
        True
    """
    config = GradientConfig() if config is None else config
    risk_fns = (risk_fn,) if callable(risk_fn) else tuple(risk_fn)
    if not risk_fns or not all(callable(f) for f in risk_fns):
        raise ValueError(f"risk_fn must be a callable or a non-empty sequence of callables, "
                         f"got {risk_fn!r}")
    q0 = check_start(q0, "optimize_posture_gradient")
    check_target(target)
    dtype = q0.dtype
    lo, hi = (x.astype(dtype) for x in K.joint_limits(params))
    n = K.N_JOINTS
    eye = jnp.eye(n, dtype=dtype)
    w_valid = jnp.asarray(config.validity_weight, dtype)
    eps = jnp.asarray(target.epsilon, dtype)
    kappa = jnp.asarray(config.velocity_sharpness, dtype)
    # Traced config numbers arrive as float64 arrays under x64: cast so the scan's carry keeps
    # q0's dtype.
    max_step = jnp.asarray(config.max_step, dtype)
    curvature0 = jnp.asarray(config.initial_curvature, dtype)
    reg = jnp.asarray(config.regularization, dtype)
    task_curvature = jnp.asarray(config.task_curvature, dtype)
    score_of = risk_fns[-1] if score_fn is None else score_fn

    counts = _stage_counts(config.n_iters, len(risk_fns))
    m = 2 if target.has_velocity else 1

    def velocity_constraint(q):
        qdot = min_norm_joint_velocity(q, params, target.twist, target.velocity_damping)
        x = jnp.square(qdot / target.qdot_max)
        return (jax.nn.logsumexp(kappa * x) / kappa - 1.0).astype(dtype)

    def linearise(q):
        """Constraint values (m,), gradients (m, n) and ``2 J'J / epsilon`` (n, n), the
        Gauss-Newton curvature of the pose constraint (kinematics only)."""
        r, jres = pose_linearization(q, params, target)
        r, jres = r.astype(dtype), jres.astype(dtype)
        c = [jnp.sum(jnp.square(r)) / eps - 1.0]
        a = [2.0 * (jres.T @ r) / eps]
        if target.has_velocity:
            c_v, a_v = jax.value_and_grad(velocity_constraint)(q)
            c.append(c_v)
            a.append(a_v.astype(dtype))
        return jnp.stack(c).astype(dtype), jnp.stack(a), 2.0 * jres.T @ jres / eps

    def certify(q, best):
        best_q, best_score = best
        score = jnp.asarray(score_of(q), dtype)
        better = is_feasible(q, params, target, config.feasibility_rtol) & (score < best_score)
        return jnp.where(better, q, best_q), jnp.where(better, score, best_score)

    def value_and_grad(stage, x):
        # The risk may compute in another precision (float64 weights under x64): the iterates
        # keep q0's dtype, so the scan's carry keeps one type.
        branches = [
            jax.value_and_grad(
                lambda y, f=f: (f(y) + w_valid * K.validity_penalty(y, params)).astype(dtype))
            for f in risk_fns]
        if len(branches) == 1:
            return branches[0](x)
        return jax.lax.switch(stage, branches, x)

    def propose(q, c, a, hc, b, g, lam, delta):
        """The next trial point from ``q``: ``(trial, step d, QP multipliers mu, sigma)``."""
        # The pose constraint's Gauss-Newton curvature, weighted by its multiplier but at
        # least task_curvature: inside the tolerance (where the linearised constraint is
        # blind, its gradient vanishing at zero error) it keeps steps near the pose
        # manifold. A change of the QP's Hessian moves no KKT point.
        sigma = jnp.maximum(lam[0], task_curvature)
        h = b + sigma * hc + reg * eye
        d, mu = _qp_step(g, h, c, a)
        d = d * jnp.minimum(1.0, delta / jnp.maximum(jnp.max(jnp.abs(d)), 1e-30))
        d = jnp.clip(q + d, lo, hi) - q
        # Second-order correction (N&W section 18.3): the constraints curve strongly along
        # the pose manifold, so the linearised step drifts off it; one min-norm Newton step
        # on the active constraints (kinematics only, no risk evaluation) brings it back.
        c_s, a_s, _ = linearise(q + d)
        active = (mu > 0) | (c_s > 0)
        both = active[:, None] & active[None, :]
        eye_m = jnp.eye(m, dtype=dtype)
        gram = jnp.where(both, a_s @ a_s.T, eye_m) + 1e-12 * eye_m
        # Active in the QP: remove the linearisation's error; newly violated: restore.
        excess = jnp.where(mu > 0, c_s - (c + a @ d), jnp.maximum(c_s, 0.0))
        nu = jnp.where(active, jnp.linalg.solve(gram, jnp.where(active, excess, 0.0)), 0.0)
        d = jnp.clip(q + d - a_s.T @ nu, lo, hi) - q
        return (q + d).astype(dtype), d, mu, sigma

    # Stage of every scan iteration and whether it is the stage's first (static schedule:
    # one evaluation at the stage's start, then its n_iters steps).
    schedule = np.repeat(np.arange(len(counts)), np.asarray(counts) + 1)
    first = np.zeros(schedule.size, bool)
    first[np.cumsum((0,) + counts[:-1]) + np.arange(len(counts))] = True

    def step(state, xs):
        stage, is_first = xs
        (q, f, g, c, a, hc, b, delta, lam, rho, best, q_t, d, mu, sigma) = state
        # A stage starts at the current point under its own risk: nothing to compare.
        q_t = jnp.where(is_first, q, q_t)
        f_t, g_t = value_and_grad(stage, q_t)
        c_t, a_t, hc_t = linearise(q_t)
        # Augmented-Lagrangian merit with the new QP multipliers: unlike the L1 merit it
        # accepts full steps along a curved active constraint (no Maratos effect).
        actual = _al_merit(f, c, mu, rho) - _al_merit(f_t, c_t, mu, rho)
        ok = jnp.isfinite(f_t) & jnp.all(jnp.isfinite(g_t))
        accept = is_first | ((actual > 0) & ok)
        # Structured secant: B models the Lagrangian's Hessian less the explicit term.
        b_t = _bfgs(b, d, g_t - g + (a_t - a).T @ mu - sigma * hc_t @ d)
        b_t = jnp.where(is_first, curvature0 * eye, b_t)
        best = jax.lax.cond(accept & ~is_first, lambda: certify(q_t, best), lambda: best)
        pick = lambda new, old: jnp.where(accept, new, old)  # noqa: E731
        q, f, g, c, a, hc, b = (pick(q_t, q), pick(f_t, f), pick(g_t, g), pick(c_t, c),
                                pick(a_t, a), pick(hc_t, hc), pick(b_t, b))
        delta = jnp.where(is_first, max_step,
                          jnp.where(accept, jnp.minimum(2.0 * delta, max_step), 0.25 * delta))
        lam = jnp.where(accept & ~is_first, mu, lam)
        q_t, d, mu, sigma = propose(q, c, a, hc, b, g, lam, delta)
        return (q, f, g, c, a, hc, b, delta, lam, rho, best, q_t, d, mu, sigma), None

    q = jnp.clip(q0, lo, hi)
    best = certify(q, (q, jnp.asarray(jnp.inf, dtype)))
    c, a, hc = linearise(q)
    zero = jnp.zeros((), dtype)
    init = (q, zero, jnp.zeros(n, dtype), c, a, hc, curvature0 * eye, max_step,
            jnp.zeros(m, dtype), jnp.asarray(config.merit_weight, dtype), best, q,
            jnp.zeros(n, dtype), jnp.zeros(m, dtype), task_curvature)
    state, _ = jax.lax.scan(step, init, (jnp.asarray(schedule), jnp.asarray(first)))
    q_last, lam, (best_q, best_score) = state[0], state[8], state[10]
    found = jnp.isfinite(best_score)
    q = jnp.where(found, best_q, q_last)
    if config.search_rounds:
        q = _manifold_search(q, best_score, params, target, score_of, config, lo, hi)
    return GradientResult(
        q=q,
        risk=jnp.asarray(risk_fns[-1](q), dtype),
        score=jnp.asarray(score_of(q), dtype),
        pose_error=pose_error(q, params, target),
        velocity_ratio=velocity_ratio(q, params, target),
        multiplier=lam[0],
        feasible=is_feasible(q, params, target, config.feasibility_rtol),
    )
