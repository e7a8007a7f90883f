"""A shipped scenario copied with a shorter run, for tests that must stay cheap."""

from __future__ import annotations

from pathlib import Path

from sbtwb_sim.sim.scenario import load_scenario


def short_scenario(tmp_path: Path, name: str, duration: float, extra: str = "") -> Path:
    """Write ``tmp_path/NAME.toml``: scenario ``name`` with ``[simulation] duration_s = duration``.

    Only the run's duration changes (a push's ``duration_s`` is left alone); ``settle_hold_s``
    becomes 0.2 s so that a short run can still settle. ``extra`` is appended as TOML text.
    """
    lines = []
    table = ""
    for line in load_scenario(name).text.splitlines():
        if line.startswith("["):
            table = line.strip()
        if table == "[simulation]" and line.startswith("duration_s ="):
            line = f"duration_s = {duration}"
        elif line.startswith("settle_hold_s ="):
            line = "settle_hold_s = 0.2"
        lines.append(line)
    path = tmp_path / f"{name}.toml"
    path.write_text("\n".join(lines) + "\n" + extra, encoding="utf-8")
    return path
