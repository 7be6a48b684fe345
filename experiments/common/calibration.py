"""How honest a particle filter's posterior is: interval coverage and the RULA distribution's
reliability, shared by the estimation studies.

A posterior is calibrated when its intervals hold the truth as often as they say. Per joint:

- the central 50% and 90% intervals, between the cloud's weighted quantiles (the filter's
  ``ParticleFilterOutput.quantiles`` at ``INTERVAL_LEVELS``), should hold the truth on 50% and
  90% of frames;
- mean +- 2 sd should hold it on about 95% of frames (exactly 95.4% for a Gaussian posterior).

For the RULA distribution (``ParticleFilterOutput.risk_histogram``, the probability of each
grand score 1..7 per frame):

- the 90% credible set is the smallest set of scores holding at least 90% of the probability
  (the most probable scores first); the truth should be in it on at least 90% of frames;
- reliability: over every (frame, score) pair, the predicted probability of the score against
  whether it was the true score, in bins of the predicted probability; a calibrated
  distribution has the observed frequency equal to the mean prediction in every bin.

Every function takes plain NumPy arrays, frames on the leading axis; ``tests/
test_calibration_measures_match_per_row_oracles.py`` checks them against per-row loops and
``tests/test_pf_intervals_cover_at_their_nominal_rate.py`` on a filter whose posterior is known.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

# The filter's quantile levels for the central 50% and 90% intervals.
INTERVAL_LEVELS = (0.05, 0.25, 0.75, 0.95)
INTERVALS = {"50%": (0.25, 0.75), "90%": (0.05, 0.95)}


def interval_coverage(truth: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Share of frames with ``lower <= truth <= upper``, per column.

    Args:
        truth, lower, upper: (n_frames, n_joints).

    Returns:
        (n_joints,).
    """
    truth, lower, upper = (np.asarray(a, np.float64) for a in (truth, lower, upper))
    if not truth.shape == lower.shape == upper.shape or truth.ndim != 2:
        raise ValueError(f"truth, lower and upper must be (n_frames, n_joints) alike, got "
                         f"{truth.shape}, {lower.shape}, {upper.shape}")
    return np.mean((truth >= lower) & (truth <= upper), axis=0)


def sd_coverage(truth: np.ndarray, mean: np.ndarray, std: np.ndarray,
                k: float = 2.0) -> np.ndarray:
    """Share of frames with ``|truth - mean| <= k std``, per column, (n_joints,)."""
    mean, std = np.asarray(mean, np.float64), np.asarray(std, np.float64)
    return interval_coverage(truth, mean - k * std, mean + k * std)


def quantile_coverage(truth: np.ndarray, quantiles: np.ndarray,
                      levels: tuple[float, ...] = INTERVAL_LEVELS) -> dict[str, np.ndarray]:
    """Coverage of the central intervals ``INTERVALS`` from the filter's quantiles, per joint.

    Args:
        truth: (n_frames, n_joints).
        quantiles: (n_frames, n_levels, n_joints), at ``levels``.
        levels: the quantile levels of ``quantiles``; must contain every end of ``INTERVALS``.

    Returns:
        ``{"50%": (n_joints,), "90%": (n_joints,)}``.
    """
    quantiles = np.asarray(quantiles, np.float64)
    index = {round(float(v), 12): i for i, v in enumerate(levels)}
    out = {}
    for name, (lo, hi) in INTERVALS.items():
        if lo not in index or hi not in index:
            raise ValueError(f"levels {levels} must contain {lo} and {hi} for the {name} "
                             f"interval")
        out[name] = interval_coverage(truth, quantiles[:, index[lo]], quantiles[:, index[hi]])
    return out


def credible_set(probs: np.ndarray, level: float = 0.9) -> np.ndarray:
    """The smallest set of scores holding at least ``level`` of the probability, per frame.

    The scores are taken in order of decreasing probability (ties: the lower score first) until
    their total reaches ``level`` (less 1e-9, for rounding).

    Args:
        probs: probability of each score per frame, (n_frames, n_scores).
        level: in (0, 1].

    Returns:
        (n_frames, n_scores) bool, True for the scores in the set.
    """
    probs = np.asarray(probs, np.float64)
    if probs.ndim != 2:
        raise ValueError(f"probs must be (n_frames, n_scores), got {probs.shape}")
    if not 0.0 < level <= 1.0:
        raise ValueError(f"level must be in (0, 1], got {level!r}")
    order = np.argsort(-probs, axis=1, kind="stable")
    sorted_p = np.take_along_axis(probs, order, axis=1)
    before = np.cumsum(sorted_p, axis=1) - sorted_p  # probability of the scores ahead
    take = before < level - 1e-9
    out = np.zeros(probs.shape, bool)
    np.put_along_axis(out, order, take, axis=1)
    return out


def credible_set_hits(probs: np.ndarray, true_score: np.ndarray,
                      level: float = 0.9) -> np.ndarray:
    """Whether each frame's true score is in its ``level`` credible set, (n_frames,) bool.

    Args:
        probs: probability of scores 1..n_scores per frame, (n_frames, n_scores).
        true_score: the true score per frame, 1..n_scores, (n_frames,).
    """
    true_score = np.asarray(true_score).astype(int)
    sets = credible_set(probs, level)
    if true_score.shape != sets.shape[:1]:
        raise ValueError(f"true_score must be (n_frames,) = {sets.shape[:1]}, "
                         f"got {true_score.shape}")
    return sets[np.arange(sets.shape[0]), true_score - 1]


class Reliability(NamedTuple):
    """The reliability of a categorical forecast, binned by predicted probability.

    Attributes:
        edges: bin edges of the predicted probability, (n_bins + 1,); the last bin is closed.
        predicted: mean predicted probability in each bin (NaN where empty), (n_bins,).
        observed: share of the bin's (frame, score) pairs whose score was the true one (NaN
            where empty), (n_bins,).
        count: pairs per bin, (n_bins,).
    """

    edges: np.ndarray
    predicted: np.ndarray
    observed: np.ndarray
    count: np.ndarray


def reliability(probs: np.ndarray, true_score: np.ndarray, n_bins: int = 10) -> Reliability:
    """Predicted probability of each score against how often it was the true score.

    Every (frame, score) pair is one forecast: probability ``probs[f, s]`` that score ``s + 1``
    is the truth, outcome ``true_score[f] == s + 1``. The pairs are binned by the forecast into
    ``n_bins`` equal bins of [0, 1].

    Args:
        probs: (n_frames, n_scores).
        true_score: 1..n_scores, (n_frames,).
        n_bins: number of bins.
    """
    probs = np.asarray(probs, np.float64)
    true_score = np.asarray(true_score).astype(int)
    if probs.ndim != 2 or true_score.shape != probs.shape[:1]:
        raise ValueError(f"probs must be (n_frames, n_scores) and true_score (n_frames,), got "
                         f"{probs.shape} and {true_score.shape}")
    outcome = true_score[:, None] == np.arange(1, probs.shape[1] + 1)[None, :]
    p, o = probs.ravel(), outcome.ravel()
    edges = np.linspace(0.0, 1.0, n_bins + 1)
    bin_of = np.clip(np.searchsorted(edges, p, side="right") - 1, 0, n_bins - 1)
    count = np.bincount(bin_of, minlength=n_bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        predicted = np.bincount(bin_of, weights=p, minlength=n_bins) / count
        observed = np.bincount(bin_of, weights=o.astype(float), minlength=n_bins) / count
    return Reliability(edges=edges, predicted=predicted, observed=observed, count=count)


def calibration_record(truth: np.ndarray, mean: np.ndarray, std: np.ndarray,
                       quantiles: np.ndarray | None, joint_names, probs: np.ndarray | None = None,
                       true_score: np.ndarray | None = None) -> dict:
    """Every measure for one estimator, pooled over frames, as plain numbers for results.json.

    Args:
        truth, mean, std: (n_frames, n_joints), radians or degrees alike.
        quantiles: (n_frames, n_levels, n_joints) at ``INTERVAL_LEVELS``, or None.
        joint_names: the n_joints names.
        probs: the RULA distribution (n_frames, 7), or None; true_score: (n_frames,).

    Returns:
        ``{"per_joint": {name: {"2sd": .., "50%": .., "90%": ..}}, "overall": {...},
        "rula_90_set_hit": .., "reliability": {...}}`` (the RULA keys only with ``probs``).
    """
    cov = {"2sd": sd_coverage(truth, mean, std)}
    if quantiles is not None:
        cov.update(quantile_coverage(truth, quantiles))
    out = {"per_joint": {n: {k: float(v[j]) for k, v in cov.items()}
                         for j, n in enumerate(joint_names)},
           "overall": {k: float(np.mean(v)) for k, v in cov.items()}}
    if probs is not None:
        out["rula_90_set_hit"] = float(np.mean(credible_set_hits(probs, true_score, 0.9)))
        rel = reliability(probs, true_score)
        out["reliability"] = {"edges": rel.edges.tolist(),
                              "predicted": [None if np.isnan(v) else float(v)
                                            for v in rel.predicted],
                              "observed": [None if np.isnan(v) else float(v)
                                           for v in rel.observed],
                              "count": rel.count.tolist()}
    return out


def reliability_png(curves: dict[str, dict], title: str, dpi: int = 110) -> bytes:
    """A reliability diagram (PNG bytes): per estimator, observed frequency against mean
    predicted probability (``calibration_record``'s ``"reliability"``), point size by count."""
    from .plotting import png, pyplot

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.2, 5.0))
    ax.plot([0, 1], [0, 1], color="0.6", lw=1, ls="--", label="calibrated")
    for label, rel in curves.items():
        pred = np.array([np.nan if v is None else v for v in rel["predicted"]], float)
        obs = np.array([np.nan if v is None else v for v in rel["observed"]], float)
        count = np.asarray(rel["count"], float)
        ok = count > 0
        ax.plot(pred[ok], obs[ok], marker="o", lw=1.2, label=label, ms=4)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_xlabel("predicted probability of a RULA score")
    ax.set_ylabel("how often it was the true score")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    return png(fig, dpi)


def coverage_table(records: dict[str, dict], joint_names) -> list[str]:
    """Markdown lines: per joint the coverage of the 50% / 90% / 2-sd intervals per estimator
    (``calibration_record``s by label), then the overall row and the 90%-set hit rate."""
    labels = list(records)
    lines = ["| joint | " + " | ".join(f"{lab}: 50% / 90% / 2 sd" for lab in labels) + " |",
             "|---|" + "---|" * len(labels)]

    def cell(block):
        return " / ".join(f"{100 * block[k]:.0f}" if k in block else "-"
                          for k in ("50%", "90%", "2sd"))

    for name in joint_names:
        lines.append(f"| {name} | " + " | ".join(cell(records[lab]["per_joint"][name])
                                                 for lab in labels) + " |")
    lines.append("| overall | " + " | ".join(cell(records[lab]["overall"]) for lab in labels)
                 + " |")
    if all("rula_90_set_hit" in records[lab] for lab in labels):
        lines.append("| true RULA in the 90% credible set | " + " | ".join(
            f"{100 * records[lab]['rula_90_set_hit']:.0f}" for lab in labels) + " |")
    return lines


def rula_default_person(q):
    """RULA grand score of one posture (10,) with the default person's segment lengths: a
    filter's ``risk_fn`` (one compilation for every participant; the lengths enter only the
    "across the midline / out to the side" test) and the scorer of the truth it is compared
    with."""
    import dula_jax
    from kinematics import default_params

    return dula_jax.score_joints(q, default_params()).grand
