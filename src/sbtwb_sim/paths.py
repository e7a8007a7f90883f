"""Where the project's data folders are: ``controllers/``, ``models/``, ``scenarios/``.

The package is installed editable from its source tree (see the README), so the folders sit two
levels above this file. ``SBTWB_ROOT`` overrides the location.
"""

from __future__ import annotations

import os
from pathlib import Path

from .errors import InputError

__all__ = ["controllers_dir", "models_dir", "project_root", "resolve_named_file", "scenarios_dir"]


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
        ``"controller"`` or ``"scenario"``: the key named in errors.

    Raises
    ------
    InputError
        A folder ("is a folder"), a path that is not a file, or a name with no file in
        ``folder`` (the message lists the available names).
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
        names = ", ".join(sorted(p.stem for p in folder.glob("*.toml")))
        raise InputError(
            f"unknown {kind} (available: {names}, or a path to a .toml file)",
            key=kind,
            value=str(name_or_path),
        )
    return path
