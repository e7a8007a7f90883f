"""Names the subcommands share, re-exported from the neutral modules that define them.

JSON output lives in :mod:`sbtwb_sim.formatting`, file output in :mod:`sbtwb_sim.fileio`; the
library uses those modules directly (imports run one way: commands use the library).
"""

from __future__ import annotations

from ..fileio import prepare_out_dir, staged_folder, write_atomic
from ..formatting import dumps, to_jsonable

__all__ = ["dumps", "prepare_out_dir", "staged_folder", "to_jsonable", "write_atomic"]
