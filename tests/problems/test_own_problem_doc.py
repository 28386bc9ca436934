"""The "your own problem" path, executed: the worked example of docs/problem-format.md through
problem check, lipschitz, mission and figures, and the README's Python snippet."""

from __future__ import annotations

import json
import re
from pathlib import Path

from prts_verify.cli import main

ROOT = Path(__file__).resolve().parents[2]


def _blocks(text: str, lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", text, flags=re.S)


def test_worked_example_from_the_guide_runs_end_to_end(tmp_path, capsys):
    guide = (ROOT / "docs" / "problem-format.md").read_text(encoding="utf-8")
    assert "../shared" not in guide and "SPEC" not in guide
    toml = _blocks(guide, "toml")[0]
    f = tmp_path / "pendulum.toml"
    f.write_text(toml, encoding="utf-8")
    assert main(["problem", "check", str(f), "--samples", "500"]) == 0
    assert main(["lipschitz", str(f), "--samples", "500"]) == 0
    out = tmp_path / "out"
    assert main(["mission", str(f), "--out", str(out), "--quiet"]) == 0
    assert json.loads((out / "mission.json").read_text())["status"] == "reached"
    assert main(["figures", "--log", str(out)]) == 0
    assert (out / "fig1.png").is_file()


def test_readme_python_snippet_runs():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    part = readme.split("## Your own problem in five minutes", 1)[1]
    code = _blocks(part, "python")[0]
    exec(compile(code, "README.md", "exec"), {})
