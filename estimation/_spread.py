"""A floor on the particle cloud's spread along the directions the grip pose leaves free.

The grip pose fixes 6 of the posture's 10 degrees of freedom; along the other 4 (the null space
of the grip Jacobian: trunk and elbow swivel) the observations say nothing, and what the
posture does there is the person's habit, not the hand's. A bootstrap filter represents that
uncertainty badly: every resampling step keeps the descendants of a few particles, the cloud's
genealogy coalesces, and its spread along the free directions shrinks to the little the process
noise regrows between two resamplings. In the synthetic study the truth was then within 2
posterior standard deviations for only 7-16% of frame-joint pairs.

``NullSpaceSpread`` says how far a person's posture typically sits from the posture the filter
tracks, per joint (``std``, rad), along what the hand does not show. It enters the posterior the
filter *reports*, not its motion model. Each step, at the weighted cloud's mean, the free
directions ``N`` (the ``n_free`` right singular vectors of the noise-whitened grip Jacobian with
the smallest singular values, ``hand_jacobian``), the cloud's weighted covariance along them
``C`` and the target ``T = N^T diag(std^2) N`` give the covariance the floor adds, ``N (T - C)_+
N^T`` (the positive part of the symmetric difference, by eigendecomposition), so that the
covariance along ``N`` becomes ``C + (T - C)_+``. The reported ``std`` is the cloud's with that
added to each joint's variance, computed exactly (``floor_variance``: one pass over the cloud
and 4 x 4 algebra). The reported quantiles and RULA distribution need postures: only when a
filter asks for them, the cloud it carries into the next step (resampled if it resampled) is
jittered along ``N`` toward the same target (``spread_jitter``), drawn so that, under the
weights, the jitter has mean exactly zero, covariance exactly ``(T - C')_+`` (``C'`` that
cloud's covariance along ``N``) and no correlation with the cloud's own free coordinates: the
mean and every coordinate outside ``N`` are kept, and the covariance along ``N`` becomes ``C' +
(T - C')_+`` (``tests/test_spread_floor_sets_the_covariance_it_claims.py`` checks all three
against NumPy, and ``floor_variance`` against a NumPy oracle). The mean, the MAP and the cloud
the filter carries on are untouched, so the estimate is exactly the filter's without the floor.

Why not in the motion model: ``N`` is only the tangent of a curved set of postures that fit the
hand. Jitter of the whole missing spread in each prediction moved particles off that set, the
sharp likelihood kept a few and the mean random-walked (on the synthetic study's tuning
participants 13.0 / 28.9 deg median / upper quartile, the constant-velocity filter's error);
raised at a quarter of a second's rate it still cost accuracy (5.2 / 9.4 against 3.2 / 6.0 deg on
six tuning trials) and reached only about 40% 2-sd coverage. Reported, the floor is the
hierarchical statement "the person's posture is the tracked one plus their own offset along what
the hand leaves free", and it cannot move the estimate. The sizes chosen and what they bought are
on the results pages of the estimation studies.

With ``n_free = 10`` the floor fills every direction (``N`` the identity, no Jacobian): the
target is ``diag(std^2)`` and the floor adds ``(diag(std^2) - S)_+``, ``S`` the cloud's
covariance. It then also covers errors the hand does show but the model of the person gets wrong
(segment lengths, a shoulder girdle that rides up), and a large floor on one joint cannot leak
onto another, as it does through the 4 free directions (they mix trunk and arm). The shipped
floors (``WORKING_POSTURE_FILTER`` and the real-data study's) use it, their sizes fitted to
2-sd coverage on development data (``experiments/common/floor_fit.py``). ``floor_variance``
then forms ``S`` (a 10 x n_particles product with itself) only where the floor can bind, and
otherwise reports the floor's std from the cloud's per-joint variance alone (its docstring).
"""

# ruff: noqa: F821  (jaxtyping dimension names such as "n_particles" are not Python names)

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike
from jaxtyping import Array, Float

from kinematics import N_JOINTS, HumanParams, hand_jacobian
from kinematics._checks import check_count, check_number

from . import _random
from ._observation import ObservationNoise

_static = dict(static=True)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class NullSpaceSpread:
    """The floor on the cloud's spread along the free directions of the grip pose.

    Static: ``n_free``. ``std`` is traced (a new value does not recompile).

    Attributes:
        std: how far a person's posture typically sits from the rest posture, per joint (rad),
            () or (10,), > 0. The target covariance along the free directions ``N`` (10,
            n_free) is ``N^T diag(std^2) N``.
        n_free: how many directions the floor fills (static), 1 to 10: 4 are those the grip
            pose leaves free (6 observed of 10); 10 is every direction (the target is then
            ``diag(std^2)`` itself), which also covers errors the hand does show but the
            filter's model of the person gets wrong (segment lengths, a shoulder girdle that
            rides up, a grip offset): on real motion a large part of the shoulder's error.

    Example:
        >>> s = NullSpaceSpread(std=np.radians(10.0))
        >>> s.n_free
        4
        >>> NullSpaceSpread(std=-1.0)
        Traceback (most recent call last):
        ...
        ValueError: NullSpaceSpread.std must be a finite number > 0, got -1.0
    """

    std: ArrayLike = float(np.radians(10.0))
    n_free: int = dataclasses.field(default=4, metadata=_static)

    def __post_init__(self):
        check_number("NullSpaceSpread", "std", self.std)
        check_count("NullSpaceSpread", "n_free", self.n_free)
        if self.n_free > N_JOINTS:
            raise ValueError(f"NullSpaceSpread.n_free must be at most {N_JOINTS}, "
                             f"got {self.n_free!r}")


def check_spread(spread: NullSpaceSpread) -> None:
    """Shape checks (trace time), ``ValueError`` naming the field."""
    if not isinstance(spread, NullSpaceSpread):
        raise TypeError(f"config.spread must be a NullSpaceSpread or None, "
                        f"got {type(spread).__name__}")
    if np.shape(spread.std) not in ((), (N_JOINTS,)):
        raise ValueError(f"config.spread.std must be a scalar or ({N_JOINTS},), "
                         f"got shape {np.shape(spread.std)}")


def free_directions(
    q: Float[Array, "10"], params: HumanParams, noise: ObservationNoise, n_free: int
) -> Float[Array, "10 n_free"]:
    """The ``n_free`` joint-space directions the grip pose observes least, orthonormal.

    The right singular vectors of the whitened grip Jacobian ``diag(1 / position (x3),
    1 / orientation (x3)) hand_jacobian(q)`` with the smallest singular values: for a full-rank
    Jacobian and ``n_free = 4`` its null space (the whitening does not change it; it decides
    which directions are weakest near a singular posture). ``n_free = 10`` is every direction:
    the identity, with no Jacobian (the floor does not depend on the basis of the space it
    fills).

    Args:
        q: the posture (rad), (10,).
        params: the person.
        noise: the observation noise (its position and orientation set the whitening).
        n_free: how many directions (static).

    Returns:
        (10, n_free), orthonormal columns.
    """
    if n_free == N_JOINTS:
        return jnp.eye(N_JOINTS, dtype=q.dtype)
    jac = hand_jacobian(q, params)
    w = jnp.concatenate([jnp.full((3,), 1.0 / jnp.asarray(noise.position, q.dtype)),
                         jnp.full((3,), 1.0 / jnp.asarray(noise.orientation, q.dtype))])
    _, _, vt = jnp.linalg.svd(w[:, None] * jac, full_matrices=True)
    return vt[N_JOINTS - n_free:].T


def spread_jitter(
    key: Array,
    x: Float[Array, "d n_particles"],
    log_weights: Float[Array, "n_particles"],
    basis: Float[Array, "d k"] | None,
    target: Float[Array, "k k"],
    fraction: ArrayLike = 1.0,
) -> Float[Array, "d n_particles"]:
    """Jitter a weighted cloud along ``basis`` toward a covariance of at least ``target`` there.

    With ``y = basis^T (x - m)`` the cloud's coordinates along the (orthonormal) ``basis``
    around its weighted mean ``m`` and ``C`` their weighted covariance, returns
    ``x + basis A e`` with ``A A^T = fraction (target - C)_+`` (the positive part, by
    eigendecomposition)
    and ``e`` (k, n_particles) standard normals made exactly, under the weights, zero-mean,
    uncorrelated with ``y`` and of identity covariance (weighted Gram-Schmidt, then whitening
    by Cholesky). So the weighted mean and every coordinate orthogonal to ``basis`` are kept,
    and the weighted covariance along ``basis`` becomes ``C + fraction (target - C)_+`` (rounding
    and a ridge of 1e-12 of the traces). If the cloud is too degenerate for that (fewer
    effectively weighted particles than ``k + 1``, a non-finite result) it is returned unchanged.

    Args:
        key: PRNG key.
        x: the cloud, one column per particle, (d, n_particles).
        log_weights: normalised log-weights, (n_particles,).
        basis: orthonormal directions, (d, k); None for every direction (the identity, k = d,
            without its products).
        target: the covariance wanted along them, (k, k), symmetric.
        fraction: the share of the missing covariance added, in [0, 1], ().

    Returns:
        The jittered cloud, (d, n_particles).

    Example:
        >>> import jax, jax.numpy as jnp
        >>> x = jnp.zeros((3, 100)).at[0].set(jnp.linspace(-0.1, 0.1, 100))
        >>> lw = jnp.full((100,), -jnp.log(100.0))
        >>> out = spread_jitter(jax.random.key(0), x, lw, jnp.eye(3)[:, :1], jnp.eye(1))
        >>> round(float(jnp.var(out[0])), 6), float(jnp.abs(out[1:]).max())
        (1.0, 0.0)
    """
    dtype = x.dtype
    k, n = (x.shape[0] if basis is None else basis.shape[1]), x.shape[1]
    w = jnp.exp(log_weights).astype(dtype)
    m = x @ w
    y = x - m[:, None] if basis is None else basis.T @ (x - m[:, None])  # (k, n)
    eps = _random.normal(key, (k, n + (n % 2)), dtype)[:, :n]
    # Every weighted second moment of [eps; y] in one pass over the cloud; the rest is (k, k)
    # algebra (a triangular solve over the whole cloud was most of the cost).
    z = jnp.concatenate([eps, y])
    z_mean = z @ w
    moments = (z * w[None, :]) @ z.T - jnp.outer(z_mean, z_mean)
    s_ee, s_ey, cov = moments[:k, :k], moments[:k, k:], moments[k:, k:]
    diff = target - cov
    lam, vec = jnp.linalg.eigh(0.5 * (diff + diff.T))
    lam = jnp.asarray(fraction, dtype) * jnp.maximum(lam, 0.0)
    a = vec * jnp.sqrt(lam)[None, :]  # A A^T = fraction (target - C)_+
    eye = jnp.eye(k, dtype=dtype)
    tiny = jnp.asarray(np.finfo(np.dtype(dtype)).tiny, dtype) ** 0.5
    ridge = lambda c: (1e-12 * jnp.trace(c) / k + tiny) * eye
    # e = L^-1 (eps - mean - B y), B = S_ey C^-1: under the weights zero-mean, uncorrelated
    # with y, and of covariance L^-1 (S_ee - B S_ye) L^-T = I for L the Cholesky factor of the
    # Schur complement.
    b = jnp.linalg.solve(cov + ridge(cov), s_ey.T).T
    schur = s_ee - b @ s_ey.T
    chol = jnp.linalg.cholesky(0.5 * (schur + schur.T) + ridge(schur))
    lift = (a if basis is None else basis @ a) @ jnp.linalg.inv(chol)  # (d, k): jitter lift @ e
    # Fewer effectively weighted particles than the directions (and the mean) cannot carry a
    # covariance of rank k: the whitening would only magnify rounding. Then nothing is added.
    ess = 1.0 / jnp.sum(w * w)
    lift_b = lift @ b
    ok = jnp.all(jnp.isfinite(lift)) & jnp.all(jnp.isfinite(lift_b)) & (ess > k + 1)
    lift, lift_b = jnp.where(ok, lift, 0.0), jnp.where(ok, lift_b, 0.0)
    shift = lift @ z_mean[:k]  # the jitter's weighted mean before centring, (d,)
    return x + lift @ eps - lift_b @ y - shift[:, None]


def floor_variance(
    q: Float[Array, "10 n_particles"],
    log_weights: Float[Array, "n_particles"],
    mean: Float[Array, "10"],
    params: HumanParams,
    noise: ObservationNoise,
    spread: NullSpaceSpread,
    var: Float[Array, "10"] | None = None,
) -> tuple[Float[Array, "10"], Float[Array, "10 n_free"] | None,
           Float[Array, "n_free n_free"]]:
    """What the floor adds to each joint's variance, and its free directions and target.

    With ``N = free_directions(mean)``, the target ``T = N^T diag(spread.std^2) N`` and ``C``
    the weighted covariance of the cloud's coordinates along ``N``, the floor adds covariance
    ``N (T - C)_+ N^T`` (the positive part, by eigendecomposition) to the cloud's: the
    variance of joint ``j`` grows by its diagonal entry ``j``. That is exactly what
    ``spread_jitter`` adds along ``N`` to a cloud of covariance ``C`` there (its jitter is
    uncorrelated with the coordinates along ``N``), so the reported ``std`` needs no jittered
    cloud: one pass over the cloud for ``C`` and 4 x 4 algebra. (A jittered cloud's own
    per-joint variance differs from it by a Monte Carlo term: the sample correlation of its
    jitter with the cloud's coordinates outside ``N``.)

    With ``n_free = 10`` the covariance ``S`` is formed only where the floor can bind. If
    ``sum_j S_jj / std_j^2 <= 1`` then ``diag(std)^-1 S diag(std)^-1``, whose trace that is, has
    no eigenvalue above 1, so ``T - S`` is positive semi-definite, its positive part is itself and
    the floor adds ``std_j^2 - S_jj``: the reported variance is the floor's, from the diagonal
    alone. A narrow cloud (the usual case once the filter has locked on: on the benchmark's
    trajectory every step) then costs no 10 x n_particles covariance product and no
    eigendecomposition; otherwise ``lax.cond`` takes the general path. The two agree to rounding
    (``tests/test_spread_floor_sets_the_covariance_it_claims.py``).

    Args:
        q: the postures (rad), (10, n_particles).
        log_weights: their normalised log-weights, (n_particles,).
        mean: their weighted mean (rad), (10,): the free directions are the grip Jacobian's
            there.
        params: the person (the grip Jacobian).
        noise: the observation noise (the Jacobian's whitening).
        spread: the floor.
        var: the cloud's weighted variance per joint (rad^2), (10,), if the caller has it (the
            filter's summary does); otherwise computed here. Used only with ``n_free = 10``.

    Returns:
        ``(added, basis, target)``: the variance added per joint (rad^2), (10,), >= 0; the free
        directions ``N``, (10, n_free), orthonormal (None for ``n_free = 10``: the identity,
        which ``spread_jitter`` takes as None too); the target ``T``, (n_free, n_free).
    """
    dtype = q.dtype
    w = jnp.exp(log_weights).astype(dtype)
    std = jnp.broadcast_to(jnp.asarray(spread.std, dtype), (N_JOINTS,))

    def positive_part(basis, target, y):
        diff = target - (y * w[None, :]) @ y.T
        lam, vec = jnp.linalg.eigh(0.5 * (diff + diff.T))
        # N V, so that N (T - C)_+ N^T = lifted diag(lam_+) lifted^T
        lifted = vec if basis is None else basis @ vec
        return (lifted * lifted) @ jnp.maximum(lam, 0.0)

    if spread.n_free == N_JOINTS:  # every direction: N = I, T = diag(std^2), no products by N
        target = jnp.diag(std * std)
        if var is None:
            var = (q - mean[:, None]) ** 2 @ w
        binds = jnp.sum(var / (std * std)) > 1.0  # else T - S is PSD (docstring)
        # The centred cloud only inside the branch that needs it: not a pass per step otherwise.
        added = jax.lax.cond(binds, lambda: positive_part(None, target, q - mean[:, None]),
                             lambda: jnp.maximum(std * std - var, 0.0))
        return added, None, target
    basis = free_directions(mean, params, noise, spread.n_free)
    target = (basis * (std * std)[:, None]).T @ basis
    y = basis.T @ (q - mean[:, None])  # (n_free, n_particles), weighted mean zero
    return positive_part(basis, target, y), basis, target
