"""Problem files: the shipped paper problem, the safe formula parser, and bad input."""

from __future__ import annotations

import copy
import tomllib
from fractions import Fraction
from pathlib import Path

import pytest
import sympy as sp

from prts_verify.errors import ProblemFileError
from prts_verify.partition import GridPartition, PolytopePartition
from prts_verify.problems import BUILTIN_DIR, builtin_problem, load_problem, parse_problem
from prts_verify.problems.expressions import parse_formula

PAPER = BUILTIN_DIR / "paper.toml"


def paper_doc() -> dict:
    return tomllib.loads(PAPER.read_text())


def test_paper_problem_matches_the_paper():
    p = load_problem(PAPER)
    x1, x2 = p.state_symbols
    assert (p.n, p.m) == (2, 2)
    # Sec. V: f, g exactly as printed, with exact decimals.
    assert sp.simplify(p.f_exprs[0] - (-sp.Rational(1, 2) * sp.sin(x1 / 10 - x2 / 5) - sp.Rational(9, 2))) == 0
    assert sp.simplify(p.g_exprs[1][1] - (1 - x2 / 50)) == 0
    assert p.L_df == 0.03 and p.L_g == 0.03
    assert isinstance(p.partition, GridPartition) and p.partition.shape == (20, 20)
    assert p.control_set.is_box and p.control_set.vertices[0] == (Fraction(-5), Fraction(-5))
    assert p.mission.start == (Fraction(17, 2), Fraction(-17, 2))
    assert p.partition.locate(p.mission.start) == (18, 1)
    assert p.partition.locate(p.mission.target) == (1, 18)
    assert p.mission.gamma == 100 and p.mission.sysid_samples == 100
    assert builtin_problem("paper").name == "paper"
    assert "20x20" in p.summary() and "1520 candidate edges" in p.summary()


def test_parse_formula_builds_exact_sympy():
    x, y = sp.symbols("x y", real=True)
    e = parse_formula("0.1*x**2 - sin(y)/3 + pi", [x, y], key="k")
    assert sp.simplify(e - (x**2 / 10 - sp.sin(y) / 3 + sp.pi)) == 0
    assert parse_formula(2.5, [x], key="k") == sp.Rational(5, 2)


@pytest.mark.parametrize(
    "text, needle",
    [
        ("__import__('os').system('echo pwned')", "not allowed"),
        ("os.system('x')", "not allowed"),
        ("x1 + z", "unknown symbol 'z'"),
        ("lambda: 1", "not allowed"),
        ("x1 if x1 else 2", "not allowed"),
        ("[x1]", "not allowed"),
        ("x1 +", "not a formula"),
        ("sin(x1, x1)", "exactly one"),
        ("'a'", "not a number"),
        ("", "empty"),
        ("x1.real", "not allowed"),
    ],
)
def test_parse_formula_rejects_non_formulas(text, needle, tmp_path):
    x1 = sp.Symbol("x1", real=True)
    marker = tmp_path / "ran"
    with pytest.raises(ProblemFileError, match=needle):
        parse_formula(text.replace("echo pwned", f"touch {marker}"), [x1], key="system.f[0]")
    assert not marker.exists()


def _bad(mutate, needle):
    doc = copy.deepcopy(paper_doc())
    mutate(doc)
    with pytest.raises(ProblemFileError, match=needle):
        parse_problem(doc)


def test_missing_keys_are_named():
    _bad(lambda d: d.pop("system"), r"missing table \[system\]")
    _bad(lambda d: d["system"].pop("L_df"), "system.L_df: missing key")
    _bad(lambda d: d["mission"].pop("start"), "mission.start: missing key")
    _bad(lambda d: d["partition"].pop("shape"), "partition.shape: missing key")
    _bad(lambda d: d["control_set"].pop("upper"), "control_set.upper: missing key")


def test_unknown_keys_and_symbols_are_named():
    _bad(lambda d: d["mission"].__setitem__("gama", 3), "unknown key.*gama")
    _bad(lambda d: d.__setitem__("sytem", {}), "unknown top-level key.*sytem")
    _bad(lambda d: d["system"]["f"].__setitem__(1, "x3 + 1"), r"system.f\[1\]: unknown symbol 'x3'")
    _bad(lambda d: d["system"]["g"][0].__setitem__(1, "u1"), r"system.g\[0\]\[1\]: unknown symbol 'u1'")
    _bad(lambda d: d["system"]["f"].__setitem__(0, "__import__('os')"), r"system.f\[0\].*not allowed")


def test_wrong_shapes_are_named():
    _bad(lambda d: d["system"].__setitem__("g", [["1", "0"]]), "system.g: expected an 2 x 2 array")
    _bad(lambda d: d["system"].__setitem__("g", [["1"], ["0"]]), "system.g: expected an 2 x 2 array")
    _bad(lambda d: d["system"].__setitem__("f", ["1"]), "system.f: expected 2 formulas")
    _bad(lambda d: d["partition"].__setitem__("lower", [0]), "partition.lower: expected 2 numbers")
    _bad(lambda d: d["mission"].__setitem__("target", [1, 2, 3]), "mission.target: expected 2 numbers")


def test_bad_values_are_named():
    _bad(lambda d: d["system"].__setitem__("L_g", -1), "system.L_g: a Lipschitz constant must be >= 0")
    _bad(lambda d: d["system"].__setitem__("L_g", float("nan")), "system.L_g: expected a finite number")
    _bad(lambda d: d["partition"].__setitem__("shape", [0, 20]), r"shape\[0\] must be a positive integer")
    _bad(lambda d: d["partition"].__setitem__("lower", [10, -10]), r"lower\[0\] = 10 must be smaller")
    _bad(lambda d: d["mission"].__setitem__("start", [11, 0]), "mission.start: the point .* outside")
    _bad(lambda d: d["mission"].__setitem__("target", [8.5, -8.5]), "start and target are the same")
    _bad(lambda d: d["mission"].__setitem__("gamma", 0), "mission.gamma: expected a positive")
    _bad(lambda d: d["mission"].__setitem__("sysid_samples", 3), "sysid_samples: expected an integer >= 9")
    # n + m + 1 = 5 parameters per row were the old minimum, but the fit has n m = 4 bilinear
    # terms more: 5 samples passed the loader and the mission then ended stuck
    _bad(lambda d: d["mission"].__setitem__("sysid_samples", 5), r"sysid_samples: expected an integer >= 9 \(n \+ m \+ 1 = 5")
    _bad(lambda d: d["mission"].__setitem__("bounds", "loose"), "mission.bounds")
    _bad(lambda d: d["control_set"].__setitem__("upper", [-5, 5]), "control_set")


def test_polytopic_partition_and_hrep_control_set():
    doc = paper_doc()
    doc["partition"] = {"cells": [[[-10, -10], [10, -10], [10, 10]], [[-10, -10], [10, 10], [-10, 10]]]}
    doc["control_set"] = {"A": [[1, 0], [-1, 0], [0, 1], [0, -1], [1, 1]], "b": [5, 5, 5, 5, 8]}
    p = parse_problem(doc)
    assert isinstance(p.partition, PolytopePartition) and len(p.partition.cells) == 2
    assert p.control_set.num_facets == 5
    # Two triangles that leave a gap in their convex hull (the default domain).
    doc["partition"] = {"cells": [[[-10, -10], [0, -10], [-10, 0]], [[0, 0], [10, 0], [0, 10]]]}
    with pytest.raises(ProblemFileError, match="do not cover the domain"):
        parse_problem(doc | {"mission": {"start": [-9, -9], "target": [1, 1]}})


def test_load_problem_file_errors(tmp_path: Path):
    with pytest.raises(ProblemFileError, match="no problem file"):
        load_problem(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [")
    with pytest.raises(ProblemFileError, match="not valid TOML"):
        load_problem(bad)


def test_numbers_from_python_dicts_are_read_exactly():
    # parse_problem takes dicts built in Python too: exact rationals stay exact (issue 17),
    # numpy floats are read as the decimal they print as, like TOML floats
    from decimal import Decimal
    from fractions import Fraction

    import numpy as np

    doc = copy.deepcopy(paper_doc())
    doc["mission"]["start"] = [sp.Rational(-17, 2), Decimal("8.5")]
    doc["mission"]["target"] = [np.float64(8.5), Fraction(-17, 2)]
    p = parse_problem(doc)
    assert p.mission.start == (Fraction(-17, 2), Fraction(17, 2))
    assert p.mission.target == (Fraction(17, 2), Fraction(-17, 2))
    _bad(lambda d: d["mission"].__setitem__("start", [sp.Float(1.5), 0]), r"mission.start\[0\].*inexact")
    _bad(lambda d: d["mission"].__setitem__("start", [Decimal("NaN"), 0]), r"mission.start\[0\]: expected a finite number")
    _bad(lambda d: d["mission"].__setitem__("start", [None, 0]), r"mission.start\[0\]: expected a number, got NoneType")
