"""The prts-verify command line: help, problem show, and typed errors as exit code 2."""

from __future__ import annotations

import pytest

from prts_verify.cli import main


def test_help_lists_commands(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    assert "problem" in capsys.readouterr().out


def test_problem_show_prints_the_paper_setting(capsys):
    assert main(["problem", "show", "prts_verify/problems/paper.toml"]) == 0
    out = capsys.readouterr().out
    for needle in ("x1", "sin", "20x20", "L_df = 0.03", "[-5, 5] x [-5, 5]", "(18, 1)", "(1, 18)"):
        assert needle in out


def test_problem_show_bad_file_is_a_clear_error(capsys, tmp_path):
    bad = tmp_path / "p.toml"
    bad.write_text('name = "x"\n[system]\nstate = ["x"]\n')
    assert main(["problem", "show", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "ProblemFileError" in err and "system.control: missing key" in err


def test_ground_truth_and_predict_write_spec_json(tmp_path, capsys):
    import json

    gt = tmp_path / "gt.json"
    assert main(["ground-truth", "paper", "--json", str(gt)]) == 0
    d = json.loads(gt.read_text())
    assert {"problem", "cells", "candidate_edges", "existing_edges", "edges"} <= set(d)
    assert d["cells"] == 400 and d["candidate_edges"] == 1520 and len(d["edges"]) == d["existing_edges"]
    pr = tmp_path / "pr.json"
    assert main(["predict", "paper", "--bounds", "tight", "--soundness", "pwa", "--json", str(pr)]) == 0
    d = json.loads(pr.read_text())
    for key in ("bounds", "soundness", "classifications", "certain", "absent", "uncertain", "unsound", "combined"):
        assert key in d
    assert d["unsound"] == 0 and d["certain"] > 0


def test_mission_and_figures_commands(tmp_path, capsys):
    import json

    problem = tmp_path / "small.toml"
    problem.write_text(
        """
name = "small"
[system]
state = ["x1", "x2"]
control = ["u1", "u2"]
f = ["-0.5", "-0.5"]
g = [["1", "0"], ["0", "1"]]
L_df = 0.0
L_g = 0.0
[partition]
lower = [0, 0]
upper = [4, 4]
shape = [4, 4]
[control_set]
lower = [-2, -2]
upper = [2, 2]
[mission]
start = [0.5, 0.5]
target = [3.5, 3.5]
sysid_samples = 30
"""
    )
    out = tmp_path / "run"
    assert main(["mission", str(problem), "--env", "ode", "--out", str(out), "--quiet"]) == 0
    d = json.loads((out / "mission.json").read_text())
    assert d["status"] == "reached" and d["log"] == str(out)
    for name in ("fig1.png", "fig1.pdf", "fig2.png", "trajectory.npz", "problem.toml", "versions.json"):
        assert (out / name).exists()
    assert json.loads((out / "versions.json").read_text()) == d["software"]
    (out / "fig1.png").unlink()
    assert main(["figures", "--log", str(out)]) == 0
    assert (out / "fig1.png").exists()


def test_soundness_and_sweep_commands(tmp_path, capsys):
    import json

    out = tmp_path / "camp.json"
    assert main(["soundness", "--systems", "2", "--cases", "1", "--dim", "2", "--soundness", "pwa", "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert {"cases", "verdicts", "violations", "violation_cases"} <= set(d) and d["violations"] == 0
    assert main(["sweep", "paper", "--pairs", "1", "--bounds", "tight", "--out", str(tmp_path / "sw")]) == 0
    assert (tmp_path / "sw" / "sweep.json").exists() and (tmp_path / "sw" / "sweep.png").exists()
    assert "success" in capsys.readouterr().out


def test_bad_campaign_option_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as e:
        main(["soundness", "--bounds", "loose"])
    assert e.value.code == 2 and "--bounds" in capsys.readouterr().err


def test_building_the_parser_imports_no_heavy_library():
    # `prts-verify --help` took 1.0-1.5 s because building the parser imported the problem
    # loader and with it sympy; a command imports what it needs when it runs.
    import subprocess
    import sys

    code = ("import sys; from prts_verify.cli import build_parser; build_parser(); "
            "print(sorted(m for m in ('sympy', 'scipy', 'cvxpy', 'mujoco', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[]"


def test_a_closed_pipe_ends_quietly() -> None:
    """`prts-verify problem check paper | head -1`: the reader closes the pipe; no traceback."""
    import subprocess
    import sys
    from pathlib import Path

    exe = str(Path(sys.executable).with_name("prts-verify"))
    p = subprocess.Popen([exe, "problem", "check", "paper"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.readline()
    p.stdout.close()
    err = p.stderr.read().decode()
    rc = p.wait(timeout=120)
    assert "Traceback" not in err, err
    assert rc == 141


def test_problem_check_says_early_whether_the_mission_can_work(tmp_path, capsys) -> None:
    import json

    js = tmp_path / "c.json"
    assert main(["problem", "check", "paper", "--samples", "200", "--json", str(js)]) == 0
    out = capsys.readouterr().out
    assert "is reachable from the start cell [18, 1]" in out and "34 hops" in out
    assert json.loads(js.read_text())["mission"]["hops"] == 34
    assert main(["problem", "check", "vortex", "--samples", "200"]) == 0
    assert "CANNOT WORK" in capsys.readouterr().out
    # inputs that only push one way, a drift the other way: the start corner has no exit at all
    stuck = tmp_path / "stuck.toml"
    stuck.write_text('name = "stuck"\n[system]\nstate = ["x1", "x2"]\ncontrol = ["u1", "u2"]\nf = ["-1", "-1"]\n'
                     'g = [["1", "0"], ["0", "1"]]\nL_df = 0\nL_g = 0\n[partition]\nlower = [0, 0]\nupper = [4, 4]\n'
                     'shape = [4, 4]\n[control_set]\nlower = [0, 0]\nupper = [0.5, 0.5]\n[mission]\n'
                     'start = [0.5, 0.5]\ntarget = [3.5, 3.5]\nsysid_samples = 20\n', encoding="utf-8")
    assert main(["problem", "check", str(stuck), "--samples", "200"]) == 0
    out = capsys.readouterr().out
    assert "CANNOT WORK" in out and "has no exit at all" in out


def test_per_edge_files_have_one_compact_record_per_line():
    # issue 25 point 10: an 80x80 predict file was 43 MB of indented fields; the per-edge lists
    # are now a record per line (same JSON value, a third smaller, grep-able)
    import json

    from prts_verify.cli.support import dumps_records

    doc = {"problem": "p", "combined": {"edges": 2, "certain": 1},
           "verdicts": [{"source": [0, i], "target": [1, i], "class": "certain", "margin": 0.5 * i} for i in range(50)],
           "empty": []}
    text = dumps_records(doc, ("verdicts", "empty", "absent_key"))
    assert json.loads(text) == doc
    assert sum(1 for line in text.splitlines() if line.strip().startswith('{"source"')) == 50
    assert len(text) < 0.75 * len(json.dumps(doc, indent=2))
    assert dumps_records(doc) == json.dumps(doc, indent=2) + "\n"  # nothing named: indented as before
