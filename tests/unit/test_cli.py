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
