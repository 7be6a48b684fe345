"""Shipped DULA weights: safetensors + a JSON card; ``load_dula`` and ``dula_grad``.

``dula_jax/weights/dula.safetensors`` holds the network's parameters under their NNX state
paths; ``dula_jax/weights/dula.json`` (the card) holds the architecture, the input encoding,
the training run, the accuracy reached and the SHA-256 of the tensor file, which ``load_dula``
checks before use, so a damaged file is an error naming it, never a silently wrong model.
"""

from __future__ import annotations

import dataclasses
import functools
import io
import json
import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from flax import nnx

from ._checkpoint import CheckpointError, load_tensors
from .files import sha256_file, write_atomic
from .model import Dula, EncodingConfig, ModelConfig, _as_f32, encode
from .rula import UPPER_ARM_READINGS, RulaConfig

WEIGHTS_DIR = Path(__file__).parent / "weights"
WEIGHTS_NAME = "dula.safetensors"
CARD_NAME = "dula.json"


def _flat(tree) -> dict[str, np.ndarray]:
    leaves, _ = jax.tree_util.tree_flatten_with_path(tree)
    return {jax.tree_util.keystr(p): np.asarray(v) for p, v in leaves}


def save_weights(out_dir, graphdef, state, config, card: dict) -> Path:
    """Write ``dula.safetensors`` and ``dula.json`` for the model in ``(graphdef, state)``.

    Args:
        out_dir: target directory (created).
        graphdef, state: ``nnx.split((model, optimizer))`` of one trained model.
        config: the ``train.TrainConfig`` of the run.
        card: extra card entries (dataset seed and size, epochs, wall time, accuracy...).
    """
    from safetensors.numpy import save as to_bytes

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    model, _ = nnx.merge(graphdef, state)
    params = _flat(nnx.state(model, nnx.Param))
    path = out_dir / WEIGHTS_NAME
    write_atomic(path, to_bytes({k: np.ascontiguousarray(v, np.float32)
                                 for k, v in params.items()}))
    enc = config.model.encoding
    full = dict(
        model="DULA", format="safetensors, float32, keys are flax.nnx state paths",
        architecture=dict(n_inputs=enc.n_features, hidden=list(config.model.hidden),
                          activation="relu", output="linear scalar + 4.0",
                          paper_default=list(config.model.hidden) == [124, 124, 124, 7]),
        encoding=dict(kind=enc.kind, tau_angle_rad=enc.tau_angle, tau_length_m=enc.tau_length,
                      tau_load_kg=enc.tau_load, upper_arm_reading=RulaConfig().upper_arm_reading,
                      doc="dula_jax.model module docstring"),
        training=config.to_json(), **card, sha256=sha256_file(path), file=WEIGHTS_NAME)
    write_atomic(out_dir / CARD_NAME, json.dumps(full, indent=1))
    return path


def read_card(weights_dir=WEIGHTS_DIR) -> dict:
    """The JSON card of a weights directory."""
    path = Path(weights_dir) / CARD_NAME
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise CheckpointError(f"{path}: unreadable DULA card ({err})") from err


GRADIENTS = ("surrogate", "exact")


def card_rula_config(card: dict) -> RulaConfig:
    """The ``RulaConfig`` whose upper-arm reading the card's weights were trained with.

    Cards written before the reading was recorded were trained on the ``"sagittal"`` reading.
    """
    reading = card["encoding"].get("upper_arm_reading", "sagittal")
    if reading not in UPPER_ARM_READINGS:
        raise CheckpointError(f"DULA card: unknown upper_arm_reading {reading!r}")
    return RulaConfig(upper_arm_reading=reading)


def load_model(weights_dir=WEIGHTS_DIR) -> tuple[Dula, EncodingConfig, dict]:
    """``(model, encoding, card)`` from a weights directory; checks the SHA-256."""
    weights_dir = Path(weights_dir)
    card = read_card(weights_dir)
    e = card["encoding"]
    enc = EncodingConfig(kind=e["kind"], tau_angle=e["tau_angle_rad"],
                         tau_length=e["tau_length_m"], tau_load=e["tau_load_kg"])
    mc = ModelConfig(hidden=tuple(card["architecture"]["hidden"]), encoding=enc)
    model = Dula(enc.n_features, mc.hidden, rngs=nnx.Rngs(0))
    load_params_into(model, weights_dir, card)
    return model, enc, card


def load_params_into(model: Dula, weights_dir, card: dict | None = None) -> None:
    """Overwrite ``model``'s parameters with those of a weights directory (SHA-256 checked)."""
    weights_dir = Path(weights_dir)
    card = read_card(weights_dir) if card is None else card
    path = weights_dir / card.get("file", WEIGHTS_NAME)
    tensors = load_tensors(path, card["sha256"])
    params = nnx.state(model, nnx.Param)
    leaves, treedef = jax.tree_util.tree_flatten_with_path(params)
    new = []
    for p, v in leaves:
        k = jax.tree_util.keystr(p)
        if k not in tensors or tensors[k].shape != np.shape(v):
            raise CheckpointError(f"{path}: tensor {k} missing or of the wrong shape")
        new.append(jnp.asarray(tensors[k], jnp.float32))
    nnx.update(model, jax.tree_util.tree_unflatten(treedef, new))


def _task_columns(task):
    from .dataset import task_to_array
    from .task import TaskParams

    if task is None:
        task = TaskParams()
    if isinstance(task, TaskParams):
        return task_to_array(task)
    return task  # ``encode`` checks it (a ValueError naming ``task``) and casts it to float32


def _check_scale(name, value):
    try:
        ok = not isinstance(value, bool) and math.isfinite(value) and value > 0
    except TypeError:
        ok = False
    if not ok:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")


def _widened(enc: EncodingConfig, scale: float) -> EncodingConfig:
    if scale == 1.0:
        return enc
    return dataclasses.replace(enc, tau_angle=enc.tau_angle * scale,
                               tau_length=enc.tau_length * scale, tau_load=enc.tau_load * scale)


def load_dula(weights_dir=WEIGHTS_DIR, tau_scale: float = 1.0, gradient: str | None = None,
              gradient_tau_scale: float | None = None):
    """The shipped DULA as a pure, jit-able function ``dula(q, task=None) -> score``.

    ``q`` is one posture (10,) in radians (``kinematics.JOINT_NAMES`` order); ``task`` a
    ``TaskParams`` with scalar fields, task columns (10,) in ``dataset.TASK_FIELDS`` order, or
    ``None`` for ``TaskParams()``. The score is a float32 scalar, the continuous RULA grand
    score; ``round`` it for the class. Differentiable in ``q``; ``vmap`` it for batches.

    **The derivative is a surrogate by default.** The value is the network with the indicators
    at ``tau_scale`` times their trained softness; with ``gradient="surrogate"`` (the card's
    default) its derivative (``jax.grad``, ``jvp``, ``vjp``) is that of the *same network with
    the indicators widened* by ``gradient_tau_scale`` (the card's ``gradient.tau_scale``; a
    sequence of scales averages the widened networks), a ``jax.custom_jvp``. The sharp network
    is an accurate RULA whose gradient is flat except within a fraction of a degree of a band
    edge; the widened one is smooth and leads downhill on exact RULA far more often
    (results/dula/README.md, "Gradients"). The derivative is then not the derivative of the
    value: finite differences of ``dula`` do not match ``jax.grad``.
    ``gradient="exact"`` gives the true derivative of the value.

    ``tau_scale`` multiplies the softness of every band indicator (``model`` docstring) of the
    value: 1 is the trained encoding (the card's accuracy); larger values give a smoother
    surrogate value, at a cost in accuracy (the card's ``tau_scale`` table lists what was
    measured). With ``gradient="surrogate"`` the derivative stays that of the widened network
    whatever ``tau_scale``. Both scales must be finite numbers > 0.

    Outside its training domain (postures outside ``kinematics.is_valid``, task values outside
    the ranges the dataset sampled) DULA extrapolates and its number is not a RULA estimate.
    ``dula.in_domain(q, task=None)`` tells: ``dataset.in_training_domain`` with the dataset's
    default sampler (the shipped weights' dataset), a bool of the batch shape of ``q``
    (*batch, 10) and ``task``; pure and jit-able. ``dula`` itself is unchanged: it scores any
    numeric (10,) input, so a caller that needs the guarantee checks ``in_domain``.

    Args:
        weights_dir: a weights directory (``save_weights``).
        tau_scale: softness of the value's indicators, relative to the trained one.
        gradient: ``"surrogate"`` or ``"exact"`` (static); ``None`` for the card's default
            (``"exact"`` for a card that names none).
        gradient_tau_scale: softness of the surrogate derivative's indicators, or a sequence
            of them (the derivative is then that of the mean of the widened networks); ``None``
            for the card's.

    Raises:
        ValueError: ``tau_scale`` or ``gradient_tau_scale`` not a finite number > 0,
            ``gradient`` not one of ``GRADIENTS``, or a surrogate asked of a card with no
            ``gradient_tau_scale``; ``dula(q, task)``: ``q`` or ``task`` not a numeric (10,)
            array (named).

    Example:
        >>> dula = load_dula()
        >>> round(float(jax.jit(dula)(jnp.zeros(10))))
        2
        >>> bool(dula.in_domain(jnp.zeros(10))), bool(dula.in_domain(jnp.full(10, 3.0)))
        (True, False)
        >>> g_exact = jax.grad(load_dula(gradient="exact"))(jnp.zeros(10))
        >>> jax.grad(dula)(jnp.zeros(10)).shape, g_exact.shape
        ((10,), (10,))
    """
    from .dataset import in_training_domain

    _check_scale("tau_scale", tau_scale)
    model, enc, card = load_model(weights_dir)
    rula = card_rula_config(card)
    default = card.get("gradient", {})
    gradient = default.get("kind", "exact") if gradient is None else gradient
    if gradient not in GRADIENTS:
        raise ValueError(f"gradient must be one of {GRADIENTS}, got {gradient!r}")
    if gradient == "surrogate":
        if gradient_tau_scale is None:
            gradient_tau_scale = default.get("tau_scale")
        if gradient_tau_scale is None:
            raise ValueError("gradient_tau_scale must be given: the card has no "
                             "gradient.tau_scale")
        scales = (tuple(gradient_tau_scale) if isinstance(gradient_tau_scale, (list, tuple))
                  else (gradient_tau_scale,))
        if not scales:
            raise ValueError("gradient_tau_scale must be a number or a non-empty sequence")
        for sc in scales:
            _check_scale("gradient_tau_scale", sc)
        gradient_tau_scale = scales[0] if len(scales) == 1 else scales
    value_enc = _widened(enc, tau_scale)
    graphdef, params = nnx.split(model)

    def net_at(e):
        # Jitted, so that a program calling DULA many times (a solver's iterations, their
        # gradients) traces the encoding and the network, and rebuilds the module, once per
        # shape: JAX keeps the trace of a jitted function and of its derivatives.
        @jax.jit
        def f(q, task):
            return nnx.merge(graphdef, params)(encode(q, task, e, rula=rula))
        return f

    value = net_at(value_enc)
    if gradient == "surrogate":
        nets = [net_at(_widened(enc, sc)) for sc in scales]

        def wide(q, task):
            return sum(f(q, task) for f in nets) / len(nets)

        value = jax.custom_jvp(value)

        @value.defjvp
        def _surrogate_jvp(primals, tangents):
            return value.fun(*primals), jax.jvp(wide, primals, tangents)[1]

    def dula(q, task=None):
        # Checked and cast before the custom_jvp, so that its tangents are float32.
        return value(_as_f32(q, "q"), _as_f32(_task_columns(task), "task"))

    dula.in_domain = in_training_domain
    dula.gradient = gradient
    dula.gradient_tau_scale = gradient_tau_scale if gradient == "surrogate" else None
    return dula


@functools.cache
def _default_dula():
    return load_dula()


def dula_grad(q, task=None):
    """Gradient of the shipped DULA with respect to ``q``, (10,) float32.

    Example:
        >>> dula_grad(jnp.zeros(10)).shape
        (10,)
    """
    return jax.grad(_default_dula())(jnp.asarray(q, jnp.float32), task)


def plot_confusion(cm: np.ndarray, path, title: str = "DULA vs RULA") -> None:
    """Save a 7x7 confusion matrix (rows: RULA, columns: rounded DULA) as a PNG (written whole,
    ``files.write_atomic``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cm = np.asarray(cm)
    frac = cm / np.maximum(cm.sum(axis=1, keepdims=True), 1)
    fig, ax = plt.subplots(figsize=(6, 5))
    im = ax.imshow(frac, cmap="viridis", vmin=0, vmax=1)
    for i in range(7):
        for j in range(7):
            if cm[i, j]:
                ax.text(j, i, f"{cm[i, j]}", ha="center", va="center", fontsize=7,
                        color="black" if frac[i, j] > 0.5 else "white")
    ax.set_xticks(range(7), [str(i + 1) for i in range(7)])
    ax.set_yticks(range(7), [str(i + 1) for i in range(7)])
    ax.set_xlabel("DULA (rounded)")
    ax.set_ylabel("RULA grand score")
    ax.set_title(title)
    fig.colorbar(im, ax=ax, label="share of the row")
    fig.tight_layout()
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=120)
    plt.close(fig)
    write_atomic(path, png.getvalue())
