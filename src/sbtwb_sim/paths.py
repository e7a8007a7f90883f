"""Where the project's data folders are: ``controllers/``, ``models/``, ``scenarios/``.

The package is installed editable from its source tree (see the README), so the folders sit two
levels above this file. ``SBTWB_ROOT`` overrides the location.
"""

from __future__ import annotations

import os
from pathlib import Path

from .errors import InputError

__all__ = [
    "campaigns_dir",
    "controllers_dir",
    "designs_dir",
    "models_dir",
    "nearest_names",
    "project_root",
    "resolve_named_file",
    "scenarios_dir",
]


def project_root() -> Path:
    """The source tree's root: ``$SBTWB_ROOT`` if set, else the folder holding ``src/``."""
    env = os.environ.get("SBTWB_ROOT")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2]


def controllers_dir() -> Path:
    """The folder of the controller files (``controllers/``)."""
    return project_root() / "controllers"


def models_dir() -> Path:
    """The folder of the MJCF models (``models/``)."""
    return project_root() / "models"


def scenarios_dir() -> Path:
    """The folder of the scenario files (``scenarios/``)."""
    return project_root() / "scenarios"


def campaigns_dir() -> Path:
    """The folder of the shipped campaign files (``campaigns/``)."""
    return project_root() / "campaigns"


def designs_dir() -> Path:
    """The folder of the design specifications (``designs/``)."""
    return project_root() / "designs"


def nearest_names(name: str, names: list[str]) -> list[str]:
    """The names closest to a misspelt one, nearest first (``difflib.get_close_matches``).

    Parameters
    ----------
    name : str
        What was asked for.
    names : list of str
        What exists.

    Returns
    -------
    list of str
        At most three, each with a similarity ratio of at least 0.6, ties in alphabetical
        order; empty when none is close.
    """
    import difflib

    close = difflib.get_close_matches(name, names, n=3, cutoff=0.6)
    ratio = {c: difflib.SequenceMatcher(None, name, c).ratio() for c in close}
    return sorted(close, key=lambda c: (-ratio[c], c))


def _did_you_mean(close: list[str]) -> str:
    if not close:
        return ""
    if len(close) == 1:
        return f"; did you mean {close[0]}?"
    return f"; did you mean {', '.join(close[:-1])} or {close[-1]}?"


def resolve_named_file(name_or_path: str | Path, folder: Path, kind: str) -> Path:
    """A data file by bare name (``folder/NAME.toml``) or by path.

    Parameters
    ----------
    name_or_path : str or Path
        A bare name such as ``"paper_r15"``, or a path (anything with a ``.toml`` suffix, a
        folder part, or that exists).
    folder : Path
        Where bare names are looked up.
    kind : str
        ``"controller"``, ``"scenario"``, ``"campaign"`` or ``"design"``: the key named in
        errors.

    Raises
    ------
    InputError
        A folder ("is a folder"), a path that is not a file, or a name with no file in
        ``folder`` (the message suggests the nearest names, :func:`nearest_names`, and lists
        the available ones).
    """
    candidate = Path(name_or_path)
    if candidate.suffix == ".toml" or candidate.exists() or len(candidate.parts) > 1:
        if candidate.is_dir():
            raise InputError(f"is a folder, not a {kind} file", file=str(candidate))
        if not candidate.is_file():
            raise InputError(f"no such {kind} file", file=str(candidate))
        return candidate
    path = folder / f"{name_or_path}.toml"
    if not path.is_file():
        stems = sorted(p.stem for p in folder.glob("*.toml"))
        hint = _did_you_mean(nearest_names(str(name_or_path), stems))
        raise InputError(
            f"unknown {kind}{hint} (available: {', '.join(stems)}, or a path to a .toml file)",
            key=kind,
            value=str(name_or_path),
        )
    return path
