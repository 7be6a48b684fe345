"""The ``dula`` command line.

``dula score FILE.csv`` reads postures, one per row, and writes the same rows with every step
score of RULA (or REBA, ``--method reba``) appended as ``rula_<step>`` / ``reba_<step>`` columns.
Columns are the fields of ``RulaInputs`` (or ``RebaInputs``), angles in degrees with a ``_deg``
suffix (``upper_arm_flexion_deg``), flags as 0/1; or, for RULA, the model's joint angles
(``shoulder_flexion_deg`` ... in ``kinematics.JOINT_NAMES``, all ten required) plus any
``TaskParams`` columns (``neck_flexion_deg``, ``load_kg``, ...). Missing columns take the neutral
defaults. A cell ``nan`` is allowed and gives ``valid`` 0 and zero scores for that row.

Every error (missing file, unknown column, non-numeric cell) is one line on stderr and exit
status 2; the output is written whole (through a temporary file and a rename) or not at all.

Heavy imports are inside the commands so that ``dula --help`` stays fast; other subcommands
register themselves in ``_build_parser``.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import os
import sys
import tempfile


class CliError(Exception):
    """An error reported as one line and a non-zero exit."""


_TASK_ANGLES = ("neck_flexion", "neck_twist", "neck_side_bend")


def _columns(fields, angles) -> dict[str, tuple[str, bool]]:
    """CSV column name -> (field name, is an angle in degrees)."""
    return {(f + "_deg" if f in angles else f): (f, f in angles) for f in fields}


def _read_csv(path: str) -> tuple[list[str], list[list[str]]]:
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise CliError(f"input file not found: {path}") from None
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise CliError(f"cannot read {path}: {err}") from None
    if not rows:
        raise CliError(f"{path} is empty (expected a header row)")
    header = [h.strip() for h in rows[0]]
    body = [r for r in rows[1:] if any(cell.strip() for cell in r)]
    for i, r in enumerate(body):
        if len(r) != len(header):
            raise CliError(f"{path}: row {i + 2} has {len(r)} cells, the header has {len(header)}")
    return header, body


def _parse(path, header, body, columns) -> dict:
    import numpy as np

    for name in header:
        if name not in columns:
            hint = f" (did you mean {name}_deg?)" if name + "_deg" in columns else ""
            raise CliError(f"{path}: unknown column '{name}'{hint}")
    if len(set(header)) != len(header):
        raise CliError(f"{path}: duplicate column names in the header")
    values = {}
    for j, name in enumerate(header):
        field, is_angle = columns[name]
        col = np.empty(len(body))
        for i, r in enumerate(body):
            try:
                col[i] = float(r[j])
            except ValueError:
                raise CliError(
                    f"{path}: row {i + 2}, column '{name}': '{r[j]}' is not a number"
                ) from None
        values[field] = np.radians(col) if is_angle else col
    return values


def _score_rows(path: str, method: str, header, body):
    """The result dataclass (numpy leaves) for the rows, choosing body or joint columns."""
    import jax

    jax.config.update("jax_enable_x64", True)
    import numpy as np

    from kinematics import JOINT_NAMES

    joint_only = set(JOINT_NAMES) - {"trunk_flexion", "wrist_flexion", "wrist_deviation"}
    is_joints = any(h.removesuffix("_deg") in joint_only for h in header)
    if method == "rula":
        from .rula import ANGLE_FIELDS, RulaInputs, score
        from .task import TaskParams, score_joints

        if is_joints:
            task_fields = [f.name for f in dataclasses.fields(TaskParams)]
            columns = _columns(JOINT_NAMES, JOINT_NAMES)
            columns.update(_columns(task_fields, _TASK_ANGLES))
            values = _parse(path, header, body, columns)
            missing = [j + "_deg" for j in JOINT_NAMES if j not in values]
            if missing:
                raise CliError(f"{path}: joint-angle input lacks columns {', '.join(missing)}")
            q = np.stack([values.pop(j) for j in JOINT_NAMES], axis=-1)
            result = jax.jit(score_joints)(q, None, TaskParams(**values))
        else:
            fields = [f.name for f in dataclasses.fields(RulaInputs)]
            values = _parse(path, header, body, _columns(fields, ANGLE_FIELDS))
            result = jax.jit(score)(RulaInputs(**values))
    else:
        from .reba import ANGLE_FIELDS, RebaInputs, score

        if is_joints:
            raise CliError(f"{path}: joint-angle columns are supported with --method rula only")
        fields = [f.name for f in dataclasses.fields(RebaInputs)]
        values = _parse(path, header, body, _columns(fields, ANGLE_FIELDS))
        result = jax.jit(score)(RebaInputs(**values))
    return {f.name: np.asarray(getattr(result, f.name)).astype(int)
            for f in dataclasses.fields(result)}


def write_atomic(out_path: str, text: str) -> None:
    """Write ``text`` to ``out_path`` whole (a temporary file beside it, then a rename) or not at
    all; an ``OSError`` becomes a ``CliError`` naming the path."""
    directory = os.path.dirname(os.path.abspath(out_path))
    try:
        fd, tmp = tempfile.mkstemp(prefix=".dula-", suffix=".csv.tmp", dir=directory)
    except OSError as err:
        raise CliError(f"cannot write {out_path}: {err}") from None
    try:
        with os.fdopen(fd, "w", newline="", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, out_path)
    except OSError as err:
        os.unlink(tmp)
        raise CliError(f"cannot write {out_path}: {err}") from None


def _cmd_score(args) -> int:
    header, body = _read_csv(args.file)
    scores = _score_rows(args.file, args.method, header, body)
    names = list(scores)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header + [f"{args.method}_{n}" for n in names])
    for i, r in enumerate(body):
        writer.writerow(r + [str(scores[n][i]) for n in names])
    if args.output in (None, "-"):
        sys.stdout.write(buf.getvalue())
    else:
        write_atomic(args.output, buf.getvalue())
    return 0


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dula", description="Ergonomic assessment for physical human-robot interaction."
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    p = sub.add_parser(
        "score",
        help="add every RULA/REBA step score to a CSV of postures",
        description=__doc__.split("\n\n")[1],
    )
    p.add_argument("file", metavar="FILE.csv", help="postures, one per row")
    p.add_argument("-o", "--output", help="output CSV (default: standard output)")
    p.add_argument("--method", choices=("rula", "reba"), default="rula")
    p.set_defaults(func=_cmd_score)
    from ._cli_dula import add_commands

    add_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``dula``; returns the exit status."""
    args = _build_parser().parse_args(argv)
    try:
        return args.func(args)
    except CliError as err:
        print(f"dula: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
