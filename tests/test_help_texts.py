"""Help texts and the README say what the commands do (the issue's slips, checked as text)."""

from __future__ import annotations

import re
from pathlib import Path

from sbtwb_sim.cli import build_parser
from sbtwb_sim.task.result import OUTCOMES

ROOT = Path(__file__).resolve().parents[1]


def _help(command: str) -> str:
    parser = build_parser()
    action = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return " ".join(action.choices[command].format_help().split())


def test_commands_without_a_scenario_name_no_scenario_default() -> None:
    for command in ("capture", "validate"):
        text = _help(command)
        assert "scenario's" not in text and "[bike] current_limit_a" not in text, command
        assert "(default 'conditioning')" in text, command  # settings.DEFAULT_ANTI_WINDUP
    text = _help("run")  # run reads a scenario: its values are the defaults
    assert "the scenario's [simulation] anti_windup" in text


def test_readme_lists_every_outcome() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    line = next(ln for ln in readme.splitlines() if "`balanced`, " in ln)
    assert re.findall(r"`(\w+)`", line)[: len(OUTCOMES)] == list(OUTCOMES)


def test_reduce_method_is_optional_wherever_the_command_is_shown() -> None:
    for path in [ROOT / "README.md", *(ROOT / "docs").glob("*.md"), *ROOT.glob("*/README.md")]:
        for line in path.read_text(encoding="utf-8").splitlines():
            if "sbtwb reduce CONTROLLER" in line:
                assert "[--method M]" in line or "--method" not in line, (path, line)
