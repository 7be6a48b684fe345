"""Input domains of the scoring worksheets: field checks at trace time, a validity mask per row.

Every field of ``RulaInputs`` and ``RebaInputs`` has a kind and a closed domain (the tables are
in ``rula.INPUT_DOMAIN`` and ``reba.INPUT_DOMAIN``; reasons in ``docs/contracts.md``, "Scoring
inputs"). Two levels, as everywhere in the project (docs/design.md section 3):

- a field that is not a real number array (a string, complex numbers, a bool where a number is
  meant) or whose shape does not broadcast with the others raises ``ValueError`` naming it, at
  trace time (``check_fields``);
- a row with a value outside its field's domain (NaN and infinities included) is reported by
  ``domain_mask`` and scored as not ``valid`` with 0 in every score: the worksheet does not
  define it, so no score is given.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp


@dataclasses.dataclass(frozen=True)
class Angle:
    """An angle field (radians in the API) on the closed range ``[low_deg, high_deg]`` degrees."""

    low_deg: float
    high_deg: float

    @property
    def bounds(self) -> tuple[float, float]:
        return math.radians(self.low_deg), math.radians(self.high_deg)


@dataclasses.dataclass(frozen=True)
class Flag:
    """A yes/no field: a bool, or a number exactly 0 or 1."""


@dataclasses.dataclass(frozen=True)
class Category:
    """A categorical field: an integer-valued number in ``{0, ..., n - 1}``."""

    n: int


@dataclasses.dataclass(frozen=True)
class Load:
    """A load or force in kilograms: finite and ``>= 0`` (the worksheets' top band is open)."""


Kind = Angle | Flag | Category | Load


def _real_dtype(dtype) -> bool:
    return bool(jnp.issubdtype(dtype, jnp.integer) or jnp.issubdtype(dtype, jnp.floating))


def check_fields(obj, domain: dict[str, Kind]) -> tuple[dict[str, jax.Array], tuple[int, ...]]:
    """All fields of the dataclass ``obj`` as arrays broadcast to their common shape, and it.

    Raises:
        ValueError: ``"{Class}.{field} ..."``, for the first field in declaration order that is
            not a number or a real numeric array (bools only for ``Flag`` fields), or whose
            shape does not broadcast with the fields before it.
    """
    cls = type(obj).__name__
    values, shapes = {}, {}
    shape: tuple[int, ...] = ()
    for f in dataclasses.fields(obj):
        raw = getattr(obj, f.name)
        kind = domain[f.name]
        try:
            v = jnp.asarray(raw)
        except (TypeError, ValueError) as err:
            raise ValueError(
                f"{cls}.{f.name} must be a number or a numeric array, got "
                f"{type(raw).__name__} ({err})"
            ) from None
        allowed = "a bool, integer or floating-point" if isinstance(kind, Flag) else (
            "an integer or floating-point")
        if not (_real_dtype(v.dtype) or (isinstance(kind, Flag) and v.dtype == jnp.bool_)):
            raise ValueError(f"{cls}.{f.name} must be {allowed} array, got dtype {v.dtype}")
        try:
            shape = tuple(jnp.broadcast_shapes(shape, v.shape))
        except ValueError:
            others = ", ".join(f"{k} {s}" for k, s in shapes.items() if s)
            raise ValueError(
                f"{cls}.{f.name} has shape {v.shape}, which does not broadcast with the batch "
                f"shape {shape} of the fields before it ({others}); every field must be a "
                "scalar or share one batch shape (*batch,)"
            ) from None
        values[f.name] = v
        shapes[f.name] = v.shape
    return {k: jnp.broadcast_to(v, shape) for k, v in values.items()}, shape


def domain_mask(values: dict[str, jax.Array], shape, domain: dict[str, Kind]) -> jax.Array:
    """True where every field is inside its domain (so finite), bool (*batch,). Traced only."""
    ok = jnp.ones(shape, bool)
    for name, v in values.items():
        kind = domain[name]
        inexact = jnp.issubdtype(v.dtype, jnp.inexact)
        if isinstance(kind, Angle):
            lo, hi = kind.bounds
            ok = ok & (v >= lo) & (v <= hi)  # NaN compares False; infinities are outside
        elif isinstance(kind, Flag):
            if v.dtype != jnp.bool_:
                ok = ok & ((v == 0) | (v == 1))
        elif isinstance(kind, Category):
            ok = ok & (v >= 0) & (v <= kind.n - 1)
            if inexact:
                ok = ok & (v == jnp.round(v))
        elif isinstance(kind, Load):
            ok = ok & (v >= 0)
            if inexact:
                ok = ok & jnp.isfinite(v)
        else:  # pragma: no cover - the tables hold only the kinds above
            raise TypeError(f"unknown domain kind {kind!r} for {name}")
    return ok


@jax.jit  # one program (eagerly, a where and a cast per score)
def mask_result(result, ok):
    """``result`` (a dataclass of (*batch,) scores and ``valid``) with rows not ``ok`` zeroed."""
    ok = jnp.broadcast_to(ok, jnp.shape(result.valid)) & result.valid
    fields = {f.name: jnp.where(ok, getattr(result, f.name), 0).astype(jnp.int32)
              for f in dataclasses.fields(result) if f.name != "valid"}
    return type(result)(**fields, valid=ok)


def describe(domain: dict[str, Kind]) -> dict[str, str]:
    """Field -> the domain written out (the notation of ``docs/contracts.md``)."""
    out = {}
    for name, kind in domain.items():
        if isinstance(kind, Angle):
            out[name] = f"[{kind.low_deg:g}, {kind.high_deg:g}] deg"
        elif isinstance(kind, Flag):
            out[name] = "{0, 1}"
        elif isinstance(kind, Category):
            out[name] = "{" + ", ".join(str(i) for i in range(kind.n)) + "}"
        else:
            out[name] = "[0, inf) kg"
    return out
