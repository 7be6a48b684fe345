"""Fitting the spread floor's per-joint std to a target 2-sd coverage, without rerunning filters.

The floor (``estimation.NullSpaceSpread``) changes only what the filter reports, never its
estimate, and what it adds to a step's variance depends on the cloud through one thing: the
cloud's covariance ``S`` (10 x 10, of the postures). With ``N`` the ``n_free`` free directions
at the mean (``estimation._spread.free_directions``), ``C = N^T S N`` and ``T = N^T diag(std^2)
N``, the reported variance of joint ``j`` is ``S_jj + [N (T - C)_+ N^T]_jj``
(``floor_variance``). So one run of a filter that records ``S`` per step (``run_capturing``)
gives the reported std for *any* floor (``reported_std``), and the std that puts each joint's
2-sd coverage at a target can be searched for offline (``fit_floor``), then checked with one
real run.

``run_capturing`` is ``filter_init`` then ``filter_step`` (the same program
``run_particle_filter`` scans; the same key gives the same outputs) and records the covariance
of the cloud each step carries on, after resampling where the step resampled: the floor
itself uses the weighted cloud before resampling, so the offline std is an approximation
(resampling is unbiased for the covariance; ``FloorData.check`` says how close it came against
the filter's own reported std). ``tests/test_floor_fit_matches_the_filters_floor.py`` checks
``reported_std`` against ``floor_variance`` on clouds whose covariance is known exactly.

Raising ``n_free`` beyond the 4 the grip pose leaves free (up to 10, every direction) lets the
floor also cover errors the hand does see but the model gets wrong (segment lengths, a
shoulder that rides up), which on real motion are a large part of the shoulder's error.
"""

from __future__ import annotations

import dataclasses
from statistics import NormalDist

import jax
import jax.numpy as jnp
import numpy as np

from estimation import ParticleFilterConfig, filter_step
from estimation._pf import _filter_keys, _initial_state, _prior_moments, _setup
from estimation._spread import free_directions
from kinematics import N_JOINTS

BAND = (0.85, 0.98)  # the calibration goal: each joint's 2-sd coverage inside this band


@jax.jit
def _capture(k0, k1, moments, observations, params, config):
    # ``estimation._pf._run``'s program with the covariance added: the same prior cloud (from
    # the lock-on's moments, solved outside, as ``run_particle_filter`` does) and steps.
    config, model = _setup(params, config, None)

    def step(state, obs):
        state, out = filter_step(state, obs, params, config)
        q = state.cloud[:N_JOINTS]
        w = jnp.exp(state.log_weights)
        m = q @ w
        d = q - m[:, None]
        return state, (out, (d * w[None, :]) @ d.T)

    init = _initial_state(k0, k1, moments, model, config)
    return jax.lax.scan(step, init, observations)[1]


def run_capturing(key, observations, params, config: ParticleFilterConfig):
    """``run_particle_filter``'s outputs and each step's carried-cloud covariance of ``q``.

    Args:
        key, observations, params, config: as for ``run_particle_filter`` (right arm; with
            ``config.lock_on`` the cloud starts at the IK solution of the first observation,
            as there).

    Returns:
        ``(outputs, cov)``: ``ParticleFilterOutput`` with (n_steps, ...) fields, on the host, and
        (n_steps, 10, 10) covariances (rad^2).
    """
    config, model = _setup(params, config, None)
    first = jax.tree.map(lambda a: a[0], observations) if config.lock_on is not None else None
    k0, k_ik, k1 = _filter_keys(key, config)
    # Solved eagerly, as in ``run_particle_filter``: the lock-on's IK is then its own program
    # (traced into this one it compiles differently, and its solution differs).
    moments = _prior_moments(k_ik, model, config, first)
    out, cov = jax.device_get(_capture(k0, k1, moments, observations, params, config))
    return out, np.asarray(cov)


@dataclasses.dataclass
class FloorData:
    """Per frame, what the reported std of any floor needs (frames pooled over trials).

    Attributes:
        err: estimate minus truth (rad), (n, 10).
        cov: the cloud's covariance (rad^2), (n, 10, 10).
        basis: the free directions at the estimate, (n, 10, n_free).
        reported: the std the filter itself reported (rad), (n, 10), with the floor it ran with
            (``floor``, (10,) rad, or None).
    """

    err: np.ndarray
    cov: np.ndarray
    basis: np.ndarray
    reported: np.ndarray
    floor: np.ndarray | None

    @property
    def n_free(self) -> int:
        return self.basis.shape[-1]

    def check(self) -> dict:
        """How far the offline std of the run's own floor is from the filter's reported std:
        relative difference, median and 95th percentile over frame-joint pairs."""
        std = reported_std(self, self.floor) if self.floor is not None else np.sqrt(
            np.einsum("njj->nj", self.cov))
        rel = np.abs(std - self.reported) / self.reported
        return {"median": float(np.median(rel)), "p95": float(np.percentile(rel, 95))}


_basis = jax.jit(jax.vmap(free_directions, in_axes=(0, None, None, None)), static_argnums=3)


def floor_data(truth, outputs, cov, params, noise, n_free: int, floor=None) -> FloorData:
    """``FloorData`` of one trial: ``truth`` (n, 10) rad, ``run_capturing``'s ``outputs`` and
    ``cov`` cut to the same n frames, the person, the observation noise, ``n_free``, and the
    floor std (10,) the run used (None without one)."""
    n = np.asarray(truth).shape[0]
    mean = np.asarray(outputs.mean)[:n]
    for name, a in (("truth", truth), ("the filter's mean", mean),
                    ("the filter's std", np.asarray(outputs.std)[:n]),
                    ("cov", np.asarray(cov)[:n])):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"floor_data: {name} has non-finite values: a coverage of them "
                             f"would be no coverage")
    basis = np.asarray(_basis(jnp.asarray(mean), params, noise, n_free))
    return FloorData(err=mean - np.asarray(truth), cov=np.asarray(cov)[:n], basis=basis,
                     reported=np.asarray(outputs.std)[:n],
                     floor=None if floor is None else np.broadcast_to(
                         np.asarray(floor, float), (N_JOINTS,)))


def pool(parts: list[FloorData]) -> FloorData:
    """The frames of several trials (the same ``n_free`` and floor) as one ``FloorData``."""
    if len({p.n_free for p in parts}) != 1:
        raise ValueError("pool: every part must have the same n_free")
    cat = lambda f: np.concatenate([getattr(p, f) for p in parts])
    return FloorData(err=cat("err"), cov=cat("cov"), basis=cat("basis"),
                     reported=cat("reported"), floor=parts[0].floor)


def reported_std(data: FloorData, std) -> np.ndarray:
    """The std (rad, (n, 10)) the filter reports with the floor ``std`` ((10,) rad or ())."""
    std = np.broadcast_to(np.asarray(std, float), (N_JOINTS,))
    b = data.basis
    target = np.einsum("nji,j,njk->nik", b, std * std, b)
    diff = target - np.einsum("nji,njl,nlk->nik", b, data.cov, b)
    lam, vec = np.linalg.eigh(0.5 * (diff + np.swapaxes(diff, 1, 2)))
    lifted = b @ vec
    added = np.einsum("njk,nk->nj", lifted * lifted, np.maximum(lam, 0.0))
    return np.sqrt(np.einsum("njj->nj", data.cov) + added)


def coverage(data: FloorData, std, k: float = 2.0) -> np.ndarray:
    """Share of frames with ``|err| <= k * reported std`` per joint, (10,)."""
    return np.mean(np.abs(data.err) <= k * reported_std(data, std), axis=0)


def fit_floor(data: FloorData | list[FloorData], target: float = 0.935, start=None,
              iterations: int = 80, bounds_deg=(0.05, 90.0)) -> dict:
    """The per-joint floor std whose 2-sd coverage on ``data`` is ``target`` on every joint.

    A fixed-point search: each round scales every joint's std by ``(z(target) /
    z(coverage))^g`` (``z`` the two-sided normal quantile, coverage clipped to [0.02, 0.9995]),
    inside ``bounds_deg``, from ``start`` (default: the RMS error per joint); a joint's ``g``
    starts at 1 and halves each time its coverage crosses the target (errors far from normal,
    such as a joint that barely moves, would make the plain step overshoot back and forth).
    With several data sets (a list) a joint's coverage is the mean over them, so each counts
    alike whatever its frames. Coverage is a share of frames, so the target is met to about
    one frame in ``n``; a joint still off it cannot reach it with this ``n_free``: above it,
    the cloud or the other joints' floor (through the free directions) covers it anyway, and
    its own std goes to the lower bound; below it at the upper bound, the floor's directions
    barely reach it.

    Returns:
        ``{"std_deg": (10,), "coverage": (10,) the mean over sets, "per_set": (n_sets, 10),
        "miss": max |coverage - target|, "reached": (10,) bool, within two frames of the
        smallest set, "rounds": rounds run}``.
    """
    if not 0.0 < target < 1.0:
        raise ValueError(f"fit_floor: target must be a share in (0, 1), got {target!r}")
    sets = data if isinstance(data, list) else [data]
    if not sets:
        raise ValueError("fit_floor: no data")
    z = lambda p: NormalDist().inv_cdf(0.5 + 0.5 * p)
    lo, hi = np.radians(bounds_deg)
    tol = 2.0 / min(d.err.shape[0] for d in sets)
    if start is None:
        start = np.sqrt(np.mean(np.concatenate([d.err for d in sets]) ** 2, axis=0))
    std = np.clip(np.broadcast_to(np.asarray(start, float), (N_JOINTS,)), lo, hi)
    mean_cov = lambda s: np.mean([coverage(d, s) for d in sets], axis=0)
    gain, side = np.ones(N_JOINTS), np.zeros(N_JOINTS)
    rounds = 0
    while rounds < iterations:
        rounds += 1
        cov = mean_cov(std)
        reached = np.abs(cov - target) <= tol
        stuck = ((cov > target) & (std <= lo)) | ((cov < target) & (std >= hi))
        if np.all(reached | stuck):
            break
        now = np.sign(cov - target)
        gain = np.where(now * side < 0, 0.5 * gain, gain)
        side = now
        factor = np.array([z(target) / z(float(np.clip(c, 0.02, 0.9995))) for c in cov])
        std = np.clip(std * np.where(reached, 1.0, factor ** gain), lo, hi)
    per = np.stack([coverage(d, std) for d in sets])
    cov = per.mean(axis=0)
    return {"std_deg": np.degrees(std).tolist(), "coverage": cov.tolist(),
            "per_set": per.tolist(), "miss": float(np.max(np.abs(cov - target))),
            "reached": (np.abs(cov - target) <= tol).tolist(), "rounds": rounds}


def coverage_png(panels: list[tuple[str, np.ndarray]], set_labels: list[str], joint_names,
                 target: float, band=BAND, dpi: int = 110) -> bytes:
    """2-sd coverage per joint, one point per data set, the mean as a bar, per panel.

    Args:
        panels: ``(title, per_set)`` per panel, ``per_set`` (n_sets, n_joints) shares.
        set_labels: a label per set (the legend).
        joint_names: the x axis.
        target: the fit's target (a dashed line); ``band`` shaded.
    """
    import io

    from .plotting import pyplot

    plt = pyplot()
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 2.6 * len(panels) + 0.6),
                             sharex=True, squeeze=False)
    x = np.arange(len(joint_names))
    colours = plt.get_cmap("tab10")
    for ax, (title, per_set) in zip(axes[:, 0], panels, strict=True):
        per_set = 100 * np.asarray(per_set)
        ax.axhspan(100 * band[0], 100 * band[1], color="0.9", zorder=0)
        ax.axhline(100 * target, color="0.4", lw=0.8, ls="--", zorder=1)
        for i, (label, row) in enumerate(zip(set_labels, per_set, strict=True)):
            off = (i - (len(set_labels) - 1) / 2) * 0.07
            ax.plot(x + off, row, "o" if i % 2 == 0 else "x", ms=4, color=colours(i // 2),
                    label=label, zorder=3)
        ax.hlines(per_set.mean(axis=0), x - 0.35, x + 0.35, color="k", lw=1.5, zorder=4)
        ax.set_ylim(max(0.0, per_set.min() - 5), 101)
        ax.set_ylabel("2-sd coverage (%)")
        ax.set_title(title, fontsize=9)
    axes[-1, 0].set_xticks(x, [n.replace("_", "\n", 1) for n in joint_names], fontsize=7)
    axes[0, 0].legend(fontsize=6, ncol=4, loc="lower left")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    return buf.getvalue()
