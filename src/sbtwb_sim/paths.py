"""Where the project's data folders are: ``controllers/``, ``models/``, ``scenarios/``.

The package is installed editable from its source tree (see the README), so the folders sit two
levels above this file. ``SBTWB_ROOT`` overrides the location.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["controllers_dir", "models_dir", "project_root", "scenarios_dir"]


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
