"""Where the studies' real data come from: a local copy, or the public source with checksums.

The UE_ADL recordings (Mia Huang, San Francisco State University; MIT licence, see
``docs/data.md``) are read from, in this order:

1. the folder given by the caller (a study's ``--data`` option),
2. the folder named by the environment variable ``DULA_DATA_DIR`` (a folder holding
   ``mocap/ue_adl/ADL001/...``, the layout of the shared data copy),
3. the user cache (``pooch.os_cache("dula-jax")``), downloaded on first use from the UE_ADL
   database's GitHub repository at the pinned commit ``UE_ADL_COMMIT``, each file checked
   against its SHA-256 below (a corrupted or changed file is an error, never used).

The participants table (``ADLinfo_participants_1-16.csv``: heights and measured segment
lengths) is the source's ``ADLinfo.xlsx`` saved as CSV with no value changed; it ships with
the experiments so that reading it needs no spreadsheet library.

When none of the three is available (no folder, no network), ``ue_adl_dir`` raises
``DataUnavailable`` with one line naming the variable to set.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

ENV_VAR = "DULA_DATA_DIR"
UE_ADL_COMMIT = "d196e59b49d60e57e6ae2199bc6a266a804aac10"
UE_ADL_URL = f"https://raw.githubusercontent.com/MiaH-kin/UE_ADLdatabase/{UE_ADL_COMMIT}/"
PARTICIPANTS_CSV = "ADLinfo_participants_1-16.csv"
_BUNDLED_PARTICIPANTS = Path(__file__).resolve().parent / "ue_adl_participants.csv"

_REGISTRY_FILE = Path(__file__).resolve().parent / "ue_adl_sha256.txt"
# SHA-256 of every file the studies read, as published at UE_ADL_COMMIT (``name digest`` lines,
# pooch's registry format).
UE_ADL_REGISTRY = dict(line.split() for line in _REGISTRY_FILE.read_text().splitlines() if line)
UE_ADL_PARTICIPANTS = ("ADL001", "ADL002", "ADL003")


class DataUnavailable(RuntimeError):
    """The recordings are neither in a local copy nor downloadable."""


def _is_complete(folder: Path, participants) -> bool:
    return (folder / PARTICIPANTS_CSV).is_file() and all(
        (folder / name).is_file() for name in _needed(participants))


def _needed(participants) -> list[str]:
    return [n for n in UE_ADL_REGISTRY if "/" not in n or n.split("/")[0] in participants]


def ue_adl_dir(data: str | os.PathLike | None = None,
               participants: tuple[str, ...] = UE_ADL_PARTICIPANTS,
               *, download: bool = True) -> Path:
    """The ``ue_adl`` folder holding ``participants``' recordings and the participants table.

    Args:
        data: a ``ue_adl`` folder, or a data folder holding ``mocap/ue_adl``; None to use
            ``$DULA_DATA_DIR`` or the user cache.
        participants: the participants whose recordings are needed.
        download: fetch missing files into the user cache (False: only look).

    Raises:
        DataUnavailable: the folder given lacks files, or nothing is found and the download
            failed (or was not allowed); the message names ``DULA_DATA_DIR``.
    """
    participants = tuple(dict.fromkeys(participants))
    unknown = set(participants) - set(UE_ADL_PARTICIPANTS)
    if unknown:
        raise ValueError(
            f"participants must be among {UE_ADL_PARTICIPANTS}, got {sorted(unknown)}")
    explicit = data if data is not None else os.environ.get(ENV_VAR) or None
    if explicit is not None:
        root = Path(explicit).expanduser()
        for folder in (root, root / "mocap" / "ue_adl", root / "ue_adl"):
            if _is_complete(folder, participants):
                return folder
        source = "the --data folder" if data is not None else f"${ENV_VAR}"
        raise DataUnavailable(
            f"{source} ({root}) does not hold the UE_ADL recordings of {', '.join(participants)} "
            "(expected mocap/ue_adl/ADL001/ADL001FR1.csv and the rest below it)")
    return _fetch(participants, download)


def _fetch(participants, download: bool) -> Path:
    try:
        import pooch
    except ImportError as err:  # pragma: no cover - pooch is a dependency
        raise DataUnavailable(f"cannot download the UE_ADL recordings ({err}); set {ENV_VAR} "
                              "to a local copy") from None
    cache = pooch.os_cache("dula-jax") / "ue_adl" / UE_ADL_COMMIT[:7]
    if _is_complete(cache, participants):
        return cache
    if not download:
        raise DataUnavailable(f"the UE_ADL recordings are not in {cache}; set {ENV_VAR} to a "
                              "local copy or allow the download")
    fetcher = pooch.create(path=cache, base_url=UE_ADL_URL,
                           registry={k: f"sha256:{v}" for k, v in UE_ADL_REGISTRY.items()})
    try:
        for name in _needed(participants):
            fetcher.fetch(name)
    except Exception as err:  # network errors come as many types (requests, OSError, ...)
        raise DataUnavailable(
            f"cannot download the UE_ADL recordings from {UE_ADL_URL} ({type(err).__name__}: "
            f"{err}); set {ENV_VAR} to a folder holding mocap/ue_adl") from None
    shutil.copyfile(_BUNDLED_PARTICIPANTS, cache / PARTICIPANTS_CSV)
    return cache
