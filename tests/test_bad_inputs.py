"""The bad-input catalogue of issue 15: every case a typed one-line error (exit 2) or its defined
behaviour, under a time limit, never a traceback or a hang.

Each case runs the real command line in-process (``main(argv)``) on a small problem: the
shipped pendulum with one key changed. Ctrl-C is tested in tests/cli/test_interrupts.py with a
real subprocess and SIGINT.
"""

from __future__ import annotations

import json
import signal
import time
from pathlib import Path

import pytest

from prts_verify.cli import main
from prts_verify.problems import BUILTIN_DIR

PENDULUM = (BUILTIN_DIR / "pendulum.toml").read_text(encoding="utf-8")
LIMIT_S = 20


def _variant(old: str, new: str) -> str:
    assert old in PENDULUM, old
    return PENDULUM.replace(old, new, 1)


F1 = 'f = ["om", "-9.81*sin(th) - 0.5*om"]'


def _f(expr: str) -> str:
    return _variant(F1, f"f = [\"om\", {json.dumps(expr)}]")


LONG_SUM = "+".join(["om"] * 100_000)

# (id, problem text, expected error class or None for exit-2 argparse errors, needle in the message)
FILE_CASES = [
    ("power-tower", _f("10**10**10"), "ProblemFileError", "exponent"),
    ("div-zero", _f("om/0"), "ProblemFileError", "divides by zero"),
    ("zero-neg-power", _f("0**-1"), "ProblemFileError", "divides by zero"),
    ("float-overflow", _f("1e308*1e308"), "ProblemFileError", "out of range"),
    ("huge-literal", _f("1e400"), "ProblemFileError", "out of range"),
    ("tiny-literal-exponent", _f("1e-9999999"), "ProblemFileError", "out of range"),
    ("long-sum", _f(LONG_SUM), "ProblemFileError", "limit"),
    ("deep-nesting", _f("(" * 300 + "om" + ")" * 300), "ProblemFileError", "nested"),
    ("big-exponent", _f("om**101"), "ProblemFileError", "exponent"),
    ("big-power-constant", _f("2**1000"), "ProblemFileError", "exponent"),
    ("constant-overflow", _f("(1e50)**3"), "ProblemFileError", "1e100"),
    ("abs", _f("abs(om)"), "ProblemFileError", "sqrt(x**2 + 0.01)"),
    ("min", _f("min(om, 1)"), "ProblemFileError", "kink"),
    ("max", _f("max(om, 1)"), "ProblemFileError", "kink"),
    ("sign", _f("sign(om)"), "ProblemFileError", "discontinuous"),
    ("caret", _f("om^2"), "ProblemFileError", "write om**2"),
    ("singular-grid-line", _f("1/th"), "ProblemFileError", "non-zero"),
    ("singular-interior", _f("1/(th - 0.3)"), "ProblemFileError", "non-zero"),
    ("negative-power", _f("om**-3"), "ProblemFileError", "non-zero"),
    ("log-nonpositive", _f("log(th)"), "ProblemFileError", "positive"),
    ("sqrt-nonpositive", _f("sqrt(om)"), "ProblemFileError", "positive"),
    ("fractional-power", _f("om**0.5"), "ProblemFileError", "positive"),
    ("tan-pole", _f("tan(2*th)"), "ProblemFileError", "non-zero"),
    ("overflowing-exp", _f("exp(exp(exp(om)))"), "ProblemFileError", "overflows"),
    ("complex", _f("sqrt(-1)"), "ProblemFileError", "finite real"),
    ("log-zero", _f("log(0)"), "ProblemFileError", "finite real"),
    ("import", _f("__import__('os').system('true')"), "ProblemFileError", "not allowed"),
    ("attribute", _f("om.real"), "ProblemFileError", "not allowed"),
    ("subscript", _f("om[0]"), "ProblemFileError", "not allowed"),
    ("comparison", _f("om == 1"), "ProblemFileError", "not allowed"),
    ("conditional", _f("om if th else 0"), "ProblemFileError", "not allowed"),
    ("lambda", _f("lambda: 0"), "ProblemFileError", "not allowed"),
    ("list", _f("[om]"), "ProblemFileError", "not allowed"),
    ("string-constant", _f("'om'"), "ProblemFileError", "not a number"),
    ("two-arguments", _f("sin(om, th)"), "ProblemFileError", "exactly one"),
    ("keyword-argument", _f("sin(x=om)"), "ProblemFileError", "exactly one"),
    ("unknown-symbol", _f("x1"), "ProblemFileError", "unknown symbol"),
    ("unknown-function", _f("erf(om)"), "ProblemFileError", "not allowed"),
    ("syntax", _f("om*"), "ProblemFileError", "not a formula"),
    ("empty-formula", _f(""), "ProblemFileError", "empty"),
    ("too-long", _f("om" + " " * 30_000), "ProblemFileError", "characters"),
    ("bool-formula", _variant(F1, 'f = ["om", true]'), "ProblemFileError", "bool"),
    ("missing-system", PENDULUM.split("[system]")[0], "ProblemFileError", "missing table [system]"),
    ("state-not-list", _variant('state = ["th", "om"]', 'state = "th"'), "ProblemFileError", "system.state"),
    ("duplicate-symbols", _variant('state = ["th", "om"]', 'state = ["th", "th"]'), "ProblemFileError", "distinct"),
    ("reserved-symbol", _variant('state = ["th", "om"]', 'state = ["pi", "om"]'), "ProblemFileError", "not a valid symbol"),
    ("state-control-clash", _variant('control = ["tau"]', 'control = ["om"]'), "ProblemFileError", "both state and control"),
    ("f-length", _variant(F1, 'f = ["om"]'), "ProblemFileError", "one per state"),
    ("g-shape", _variant('g = [["0"], ["1"]]', 'g = [["0", "1"]]'), "ProblemFileError", "system.g"),
    ("L_df-negative", _variant("L_df = 9.81", "L_df = -1"), "ProblemFileError", ">= 0"),
    ("L_df-string", _variant("L_df = 9.81", 'L_df = "abc"'), "ProblemFileError", "L_df"),
    ("L_df-nan", _variant("L_df = 9.81", "L_df = nan"), "ProblemFileError", "finite"),
    ("L_g-missing", _variant("L_g = 0\n", "\n"), "ProblemFileError", "system.L_g: missing key"),
    ("unknown-top-key", "extra = 1\n" + PENDULUM, "ProblemFileError", "unknown top-level key"),
    ("mission-typo", _variant("gamma = 100", "gama = 100"), "ProblemFileError", "gama"),
    ("shape-zero", _variant("shape = [4, 4]", "shape = [0, 4]"), "ProblemFileError", "shape"),
    ("shape-float", _variant("shape = [4, 4]", "shape = [4.5, 4]"), "ProblemFileError", "shape"),
    ("shape-length", _variant("shape = [4, 4]", "shape = [4]"), "ProblemFileError", "shape"),
    ("lower-above-upper", _variant("lower = [-1, -2]", "lower = [1, -2]"), "ProblemFileError", "smaller"),
    ("grid-missing-upper", _variant("upper = [1, 2]\n", "\n"), "ProblemFileError", "partition.upper"),
    ("grid-unknown-key", _variant("shape = [4, 4]", "shape = [4, 4]\ncell = 3"), "ProblemFileError", "unknown key"),
    ("P_u-empty", _variant("lower = [-12]", "lower = [13]"), "ProblemFileError", "control_set"),
    ("P_u-degenerate", _variant("lower = [-12]", "lower = [12]"), "ProblemFileError", "control_set"),
    ("P_u-hrep-unbounded", _variant("lower = [-12]\nupper = [12]", "A = [[1]]\nb = [12]"), "ProblemFileError", "control_set"),
    ("P_u-hrep-empty", _variant("lower = [-12]\nupper = [12]", "A = [[1], [-1]]\nb = [-1, -1]"), "ProblemFileError",
     "control_set"),
    ("P_u-hrep-b-length", _variant("lower = [-12]\nupper = [12]", "A = [[1], [-1]]\nb = [1]"), "ProblemFileError",
     "control_set.b"),
    ("start-outside", _variant("start = [-0.75, 1.5]", "start = [-5, 1.5]"), "ProblemFileError", "outside"),
    ("start-equals-target", _variant("start = [-0.75, 1.5]", "start = [0.75, 1.5]"), "ProblemFileError", "same point"),
    ("start-length", _variant("start = [-0.75, 1.5]", "start = [-0.75]"), "ProblemFileError", "mission.start"),
    ("sysid-too-small", _variant("sysid_samples = 50", "sysid_samples = 2"), "ProblemFileError", "sysid_samples"),
    ("seed-negative", _variant("seed = 0", "seed = -1"), "ProblemFileError", "non-negative"),
    ("bounds-unknown", _variant("seed = 0", 'seed = 0\nbounds = "loose"'), "ProblemFileError", "mission.bounds"),
    ("gamma-zero", _variant("gamma = 100", "gamma = 0"), "ProblemFileError", "positive"),
    ("not-toml", "name = \n[system", "ProblemFileError", "not valid TOML"),
    ("label-undeclared", PENDULUM + '\n[labels]\nobstacle = { cells = [[0, 0]] }\n[specification]\nformula = "G !wall"\n',
     "ProblemFileError", "wall"),
    ("overlapping-cells",
     _variant('[partition]\nlower = [-1, -2]\nupper = [1, 2]\nshape = [4, 4]',
              "[partition]\ncells = [[[-1, -2], [1, -2], [1, 2], [-1, 2]], [[-1, -2], [0, -2], [0, 2], [-1, 2]]]"),
     "ProblemFileError", "partition"),
    # the identification-bound keys
    ("L_dg-negative", _variant("L_g = 0\n", "L_g = 0\nL_dg = -1\n"), "ProblemFileError", "system.L_dg"),
    ("L_dg-string", _variant("L_g = 0\n", 'L_g = 0\nL_dg = "zero"\n'), "ProblemFileError", "system.L_dg"),
    ("L_dg-nan", _variant("L_g = 0\n", "L_g = 0\nL_dg = nan\n"), "ProblemFileError", "finite"),
    ("model-bounds-unknown", _variant("seed = 0", 'seed = 0\nmodel_bounds = "yes"'), "ProblemFileError",
     "mission.model_bounds"),
    ("model-bounds-bool", _variant("seed = 0", "seed = 0\nmodel_bounds = true"), "ProblemFileError",
     "mission.model_bounds"),
]


def _spec(labels: str, formula: str) -> str:
    return PENDULUM + f"\n[labels]\n{labels}\n[specification]\nformula = {json.dumps(formula, ensure_ascii=False)}\n"


def _u(expr: str) -> str:  # a formula with non-ASCII characters, written as the user typed it
    return _variant(F1, 'f = ["om", ' + json.dumps(expr, ensure_ascii=False) + "]")


# The second day's catalogue (issue of a new user's second day): encodings, reserved names, units,
# specifications that cannot hold. Same contract: one typed line naming the key, exit 2.
FILE_CASES_2 = [
    ("unicode-minus-formula", _u("\u22129.81*sin(th) \u2212 0.5*om"), "ProblemFileError", "U+2212"),
    ("unicode-minus-number", _variant("lower = [-1, -2]", "lower = [\u22121, \u22122]"), "ProblemFileError",
     "not valid TOML"),
    ("superscript-square", _u("-9.81*sin(th) - 0.5*om\u00b2"), "ProblemFileError", "U+00B2"),
    ("times-sign", _u("-9.81\u00d7sin(th)"), "ProblemFileError", "U+00D7"),
    ("middle-dot", _u("-9.81\u00b7sin(th)"), "ProblemFileError", "U+00B7"),
    ("no-break-space", _u("-9.81*sin(th)\u00a0- 0.5*om"), "ProblemFileError", "U+00A0"),
    ("zero-width-space", _u("-9.81*sin(th)\u200b - 0.5*om"), "ProblemFileError", "U+200B"),
    ("fullwidth-parenthesis", _u("-9.81*sin\uff08th\uff09"), "ProblemFileError", "U+FF08"),
    ("greek-pi", _u("-9.81*sin(th - \u03c0)"), "ProblemFileError", "unknown symbol"),
    ("decimal-comma", _u("-9,81*sin(th)"), "ProblemFileError", "not allowed"),
    ("state-named-E", PENDULUM.replace('"th"', '"E"').replace("sin(th)", "sin(E)"), "ProblemFileError",
     "not a valid symbol"),
    ("state-named-sin", _variant('state = ["th", "om"]', 'state = ["sin", "om"]'), "ProblemFileError", "function name"),
    ("state-named-abs", _variant('state = ["th", "om"]', 'state = ["abs", "om"]'), "ProblemFileError", "function name"),
    ("state-python-keyword", _variant('state = ["th", "om"]', 'state = ["if", "om"]'), "ProblemFileError",
     "not a valid symbol"),
    ("state-empty-name", _variant('state = ["th", "om"]', 'state = ["", "om"]'), "ProblemFileError", "not a valid symbol"),
    ("state-leading-digit", _variant('state = ["th", "om"]', 'state = ["1x", "om"]'), "ProblemFileError",
     "not a valid symbol"),
    ("state-dunder", _variant('state = ["th", "om"]', 'state = ["__class__", "om"]'), "ProblemFileError",
     "not a valid symbol"),
    ("control-empty-list", _variant('control = ["tau"]', "control = []"), "ProblemFileError", "non-empty array"),
    ("state-empty-list", _variant('state = ["th", "om"]', "state = []"), "ProblemFileError", "non-empty array"),
    ("name-int", _variant('name = "pendulum"', "name = 3"), "ProblemFileError", "name: expected a string"),
    ("name-empty", _variant('name = "pendulum"', 'name = ""'), "ProblemFileError", "name: empty"),
    ("sysid-dt-zero", _variant("seed = 0", "seed = 0\nsysid_dt = 0"), "ProblemFileError", "mission.sysid_dt"),
    ("sysid-dt-negative", _variant("seed = 0", "seed = 0\nsysid_dt = -0.01"), "ProblemFileError", "mission.sysid_dt"),
    ("sysid-dt-nan", _variant("seed = 0", "seed = 0\nsysid_dt = nan"), "ProblemFileError", "finite"),
    ("sysid-dt-with-unit", _variant("seed = 0", 'seed = 0\nsysid_dt = "10 ms"'), "ProblemFileError", "exact number"),
    ("control-period-in-mission", _variant("seed = 0", "seed = 0\ncontrol_period = 0.02"), "ProblemFileError",
     "control_period"),
    ("gamma-negative", _variant("gamma = 100", "gamma = -5"), "ProblemFileError", "positive"),
    ("gamma-inf", _variant("gamma = 100", "gamma = inf"), "ProblemFileError", "finite"),
    ("max-iterations-zero", _variant("seed = 0", "seed = 0\nmax_iterations = 0"), "ProblemFileError", "positive integer"),
    ("max-iterations-float", _variant("seed = 0", "seed = 0\nmax_iterations = 10.5"), "ProblemFileError",
     "positive integer"),
    ("seed-float", _variant("seed = 0", "seed = 0.5"), "ProblemFileError", "non-negative integer"),
    ("seed-bool", _variant("seed = 0", "seed = true"), "ProblemFileError", "non-negative integer"),
    ("sysid-samples-float", _variant("sysid_samples = 50", "sysid_samples = 50.0"), "ProblemFileError", "bilinear"),
    ("sysid-samples-below-bilinear", _variant("sysid_samples = 50", "sysid_samples = 4"), "ProblemFileError",
     "bilinear"),
    ("planner-unknown", _variant("seed = 0", 'seed = 0\nplanner = "greedy"'), "ProblemFileError", "mission.planner"),
    ("soundness-unknown", _variant("seed = 0", 'seed = 0\nsoundness = "exact"'), "ProblemFileError", "mission.soundness"),
    ("L_df-inf", _variant("L_df = 9.81", "L_df = inf"), "ProblemFileError", "finite"),
    ("L_df-bool", _variant("L_df = 9.81", "L_df = true"), "ProblemFileError", "bool"),
    ("lower-nan", _variant("lower = [-1, -2]", "lower = [nan, -2]"), "ProblemFileError", "partition.lower[0]"),
    ("upper-inf", _variant("upper = [1, 2]", "upper = [inf, 2]"), "ProblemFileError", "partition.upper[0]"),
    ("P_u-nan", _variant("lower = [-12]", "lower = [nan]"), "ProblemFileError", "control_set.lower[0]"),
    ("P_u-wrong-dimension", _variant("lower = [-12]\nupper = [12]", "lower = [-12, -1]\nupper = [12, 1]"),
     "ProblemFileError", "control_set.lower"),
    ("start-nan", _variant("start = [-0.75, 1.5]", "start = [nan, 1.5]"), "ProblemFileError", "mission.start[0]"),
    ("target-missing", _variant("target = [0.75, 1.5]\n", ""), "ProblemFileError", "mission.target"),
    ("mission-as-key-in-control-set", PENDULUM.split("[mission]")[0] + "mission = 3\n", "ProblemFileError",
     "unknown key(s) mission"),
    ("system-array-of-tables", PENDULUM.replace("[system]", "[[system]]"), "ProblemFileError", "expected a table"),
    ("shape-three-axes", _variant("shape = [4, 4]", "shape = [4, 4, 4]"), "ProblemFileError", "partition.shape"),
    ("shape-negative", _variant("shape = [4, 4]", "shape = [-4, 4]"), "ProblemFileError", "shape[0]"),
    ("shape-bool", _variant("shape = [4, 4]", "shape = [true, 4]"), "ProblemFileError", "partition.shape"),
    ("duplicate-key", _variant("L_df = 9.81", "L_df = 9.81\nL_df = 10"), "ProblemFileError", "not valid TOML"),
    ("empty-file", "", "ProblemFileError", "missing table [system]"),
    ("only-comments", "# nothing here\n", "ProblemFileError", "missing table [system]"),
    ("label-cell-outside", _spec("wall = { cells = [[9, 9]] }", "G !wall"), "ProblemFileError", "not a cell"),
    ("label-no-cell", _spec("wall = { cells = [] }", "G !wall"), "ProblemFileError", "labels no cell"),
    ("formula-unbalanced", _spec("wall = { cells = [[0, 0]] }", "F (wall"), "ProblemFileError", "does not parse"),
    ("formula-empty", _spec("wall = { cells = [[0, 0]] }", ""), "ProblemFileError", "non-empty"),
    ("formula-unicode-diamond", _spec("wall = { cells = [[0, 0]] }", "\u25c7wall"), "ProblemFileError", "does not parse"),
    ("label-named-like-an-operator", _spec("F = { cells = [[0, 0]] }", "F F"), "ProblemFileError", "label name"),
    ("label-named-true", _spec("true = { cells = [[0, 0]] }", "F true"), "ProblemFileError", "label name"),
    ("formula-unsatisfiable", _spec("wall = { cells = [[0, 0]] }", "F wall & G !wall"), "ProblemFileError",
     "unsatisfiable"),
    ("formula-false", _spec("wall = { cells = [[0, 0]] }", "false"), "ProblemFileError", "unsatisfiable"),
    ("formula-two-labels-never-together", _spec("a = { cells = [[0, 0]] }\nb = { cells = [[1, 1]] }", "F (a & b)"),
     "ProblemFileError", "unsatisfiable"),
    # [world] velocity_error: a bound in state units per second, a number >= 0
    ("velocity-error-negative", PENDULUM + "\n[world]\nvelocity_error = -0.1\n", "ProblemFileError",
     "world.velocity_error"),
    ("velocity-error-string", PENDULUM + '\n[world]\nvelocity_error = "0.1 m/s"\n', "ProblemFileError",
     "state units per second"),
    ("velocity-error-bool", PENDULUM + "\n[world]\nvelocity_error = true\n", "ProblemFileError",
     "world.velocity_error"),
    ("velocity-error-inf", PENDULUM + "\n[world]\nvelocity_error = inf\n", "ProblemFileError",
     "world.velocity_error"),
    ("velocity-error-typo", PENDULUM + "\n[world]\nvelocity_eror = 0.1\n", "ProblemFileError", "velocity_eror"),
]

# Defined behaviours, not errors: (id, problem text, a line `problem show` prints)
ACCEPTED_FILES = [
    ("byte-order-mark", "\ufeff" + PENDULUM, "problem 'pendulum'"),
    ("velocity-error-zero", PENDULUM + "\n[world]\nvelocity_error = 0\n", "problem 'pendulum'"),
    ("crlf-line-ends", PENDULUM.replace("\n", "\r\n"), "problem 'pendulum'"),
    ("cr-line-ends", PENDULUM.replace("\n", "\r"), "problem 'pendulum'"),
    ("greek-state-name", PENDULUM.replace("th", "\u03b8"), "\u03b8"),
    ("state-named-I", PENDULUM.replace('"th"', '"I"').replace("sin(th)", "sin(I)"), "problem 'pendulum'"),
    ("control-named-e", _variant('control = ["tau"]', 'control = ["e"]'), "problem 'pendulum'"),
    ("exact-number-as-string", _variant("gamma = 100", 'gamma = "100"'), "gamma = 100"),
    ("start-as-rational-string", _variant("start = [-0.75, 1.5]", 'start = ["-3/4", 1.5]'), "problem 'pendulum'"),
    ("start-on-the-box-face", _variant("start = [-0.75, 1.5]", "start = [-1, 1.5]"), "problem 'pendulum'"),
    ("start-on-a-grid-line", _variant("start = [-0.75, 1.5]", "start = [-0.5, 1.5]"), "problem 'pendulum'"),
    ("number-for-a-formula", _variant(F1, 'f = ["om", -9.81]'), "problem 'pendulum'"),
    ("huge-seed", _variant("seed = 0", "seed = 123456789012345678901"), "seed 123456789012345678901"),
]


class _HangError(Exception):
    pass


def _run(argv: list[str], capsys) -> tuple[int, str, str, float]:
    def on_alarm(*_a):
        raise _HangError(f"over {LIMIT_S} s: {argv}")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(LIMIT_S)
    t0 = time.perf_counter()
    try:
        try:
            rc = main(argv)
        except SystemExit as e:  # argparse's own usage errors
            rc = int(e.code or 0)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    out, err = capsys.readouterr()
    return rc, out, err, time.perf_counter() - t0


def _one_line_error(err: str, cls: str | None, needle: str) -> None:
    assert "Traceback" not in err
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert lines, "no message"
    last = lines[-1]
    if cls is not None:
        assert len(lines) == 1, err
        assert last.startswith(f"prts-verify: error: {cls}: "), last
    assert needle.lower() in last.lower(), (needle, last)


@pytest.mark.parametrize(("text", "cls", "needle"), [c[1:] for c in FILE_CASES + FILE_CASES_2],
                         ids=[c[0] for c in FILE_CASES + FILE_CASES_2])
def test_bad_problem_file_is_one_typed_line(tmp_path, capsys, text, cls, needle):
    f = tmp_path / "p.toml"
    f.write_text(text, encoding="utf-8", newline="")  # as written: line ends are part of some cases
    rc, _out, err, _t = _run(["problem", "show", str(f)], capsys)
    assert rc == 2
    _one_line_error(err, cls, needle)


@pytest.mark.parametrize(("text", "needle"), [c[1:] for c in ACCEPTED_FILES], ids=[c[0] for c in ACCEPTED_FILES])
def test_files_the_guide_accepts_are_read(tmp_path, capsys, text, needle):
    f = tmp_path / "p.toml"
    f.write_text(text, encoding="utf-8", newline="")
    rc, out, err, _t = _run(["problem", "show", str(f)], capsys)
    assert rc == 0 and "Traceback" not in err, err
    assert needle in out, out


def test_other_encodings_and_special_files(tmp_path, capsys):
    for raw in (PENDULUM.encode("utf-16"), PENDULUM.replace("damped", "d\u00e4mped").encode("latin-1")):
        b = tmp_path / "enc.toml"
        b.write_bytes(raw)
        rc, _o, err, _t = _run(["problem", "show", str(b)], capsys)
        assert rc == 2
        _one_line_error(err, "ProblemFileError", "UTF-8")
    for path in (str(tmp_path), "/dev/null", "pendulumm"):
        rc, _o, err, _t = _run(["problem", "show", path], capsys)
        assert rc == 2
        _one_line_error(err, "ProblemFileError", "no problem file")


def test_binary_and_missing_files(tmp_path, capsys):
    b = tmp_path / "b.toml"
    b.write_bytes(b"\xff\xfe\x00name")
    rc, _o, err, _t = _run(["problem", "show", str(b)], capsys)
    assert rc == 2
    _one_line_error(err, "ProblemFileError", "UTF-8")
    rc, _o, err, _t = _run(["problem", "show", str(tmp_path / "none.toml")], capsys)
    assert rc == 2
    _one_line_error(err, "ProblemFileError", "no problem file")


def _cli_cases(tmp: Path) -> list[tuple[str, list[str], str | None, str]]:
    afile = tmp / "a.txt"
    afile.write_text("x")
    big = tmp / "big.toml"
    big.write_text(_variant("shape = [4, 4]", "shape = [2000, 2000]"))
    refuted = tmp / "refuted.toml"
    refuted.write_text(_variant("L_df = 9.81", "L_df = 0.1"))
    notjson = tmp / "certs.json"
    notjson.write_text("{")
    huge_samples = tmp / "huge_samples.toml"
    huge_samples.write_text(_variant("sysid_samples = 50", "sysid_samples = 10000000"))
    huge_iterations = tmp / "huge_iterations.toml"
    huge_iterations.write_text(_variant("seed = 0", "seed = 0\nmax_iterations = 100000000"))
    return [
        ("json-is-directory", ["ground-truth", "pendulum", "--json", str(tmp)], "OutputPathError", "is a directory"),
        ("json-under-file", ["ground-truth", "pendulum", "--json", str(afile / "x.json")], "OutputPathError", "is a file"),
        ("lipschitz-json-under-file", ["lipschitz", "pendulum", "--json", str(afile / "x.json")], "OutputPathError",
         "is a file"),
        ("predict-json-dir", ["predict", "pendulum", "--json", str(tmp)], "OutputPathError", "is a directory"),
        ("certificates-under-file", ["ground-truth", "pendulum", "--certificates", str(afile / "c")], "OutputPathError",
         "is a file"),
        ("mission-out-is-file", ["mission", "pendulum", "--out", str(afile)], "OutputPathError", "is a file"),
        ("mission-out-under-file", ["mission", "pendulum", "--out", str(afile / "m")], "OutputPathError", "is a file"),
        ("mission-seed-negative", ["mission", "pendulum", "--out", str(tmp / "m"), "--seed", "-1"], None, "non-negative"),
        ("sweep-pairs-zero", ["sweep", "pendulum", "--pairs", "0"], None, "positive integer"),
        ("sweep-pairs-negative", ["sweep", "pendulum", "--pairs", "-3"], None, "positive integer"),
        ("sweep-pairs-huge", ["sweep", "paper", "--pairs", "100000"], "BudgetExceededError", "--force"),
        ("sweep-seeds-zero", ["sweep", "pendulum", "--seeds", "0"], None, "positive integer"),
        ("sweep-out-is-file", ["sweep", "pendulum", "--out", str(afile)], "OutputPathError", "is a file"),
        ("soundness-systems-zero", ["soundness", "--systems", "0"], None, "positive integer"),
        ("lipschitz-samples-zero", ["lipschitz", "pendulum", "--samples", "0"], None, "positive integer"),
        ("big-grid-ground-truth", ["ground-truth", str(big)], "BudgetExceededError", "estimated"),
        ("big-grid-predict", ["predict", str(big)], "BudgetExceededError", "estimated"),
        ("big-grid-mission", ["mission", str(big), "--out", str(tmp / "mb")], "BudgetExceededError", "estimated"),
        ("refuted-predict", ["predict", str(refuted)], "AssumptionRefutedError", "--allow-unproved"),
        ("refuted-mission", ["mission", str(refuted), "--out", str(tmp / "mr")], "AssumptionRefutedError",
         "--allow-unproved"),
        ("check-certificates-missing", ["check-certificates", str(tmp / "nothing")], "CertificateError", "no certificate"),
        ("check-certificates-not-json", ["check-certificates", str(notjson)], "CertificateError", "not a readable JSON"),
        ("unknown-command", ["frobnicate"], None, "invalid choice"),
        ("unknown-env", ["mission", "pendulum", "--out", str(tmp / "m"), "--env", "gazebo"], None, "invalid choice"),
        # empty output paths (an unset shell variable) would write into the current directory
        ("mission-out-empty", ["mission", "pendulum", "--out", ""], "OutputPathError", "empty"),
        ("mission-out-blank", ["mission", "pendulum", "--out", "  "], "OutputPathError", "empty"),
        ("sweep-out-empty", ["sweep", "pendulum", "--out", ""], "OutputPathError", "empty"),
        ("ground-truth-json-empty", ["ground-truth", "pendulum", "--json", ""], "OutputPathError", "empty"),
        ("check-json-empty", ["problem", "check", "pendulum", "--json", ""], "OutputPathError", "empty"),
        ("model-bounds-unknown", ["mission", "pendulum", "--out", str(tmp / "m"), "--model-bounds", "maybe"], None,
         "invalid choice"),
        ("soundness-family-unknown", ["soundness", "--family", "identifed"], None, "invalid choice"),
        # generated worlds and the benchmark
        ("generate-family-unknown", ["problem", "generate", "tornado", "--out", str(tmp / "w.toml")], None,
         "invalid choice"),
        ("generate-seed-negative", ["problem", "generate", "sink", "--seed", "-1", "--out", str(tmp / "w.toml")], None,
         "non-negative"),
        ("generate-out-missing", ["problem", "generate", "sink"], None, "--out"),
        ("generate-out-empty", ["problem", "generate", "sink", "--out", ""], "OutputPathError", "empty"),
        ("generate-out-directory", ["problem", "generate", "sink", "--out", str(tmp)], "OutputPathError",
         "is a directory"),
        ("generate-out-under-file", ["problem", "generate", "sink", "--out", str(afile / "w.toml")], "OutputPathError",
         "is a file"),
        ("bench-family-unknown", ["bench", "planners", "--family", "tornado", "--out", str(tmp / "b")], None,
         "comma-separated subset"),
        ("bench-worlds-zero", ["bench", "planners", "--worlds", "0", "--out", str(tmp / "b")], None, "positive integer"),
        ("bench-split-unknown", ["bench", "planners", "--split", "train", "--out", str(tmp / "b")], None,
         "invalid choice"),
        ("bench-pairs-kind-starts", ["bench", "planners", "--pairs-kind", "starts", "--out", str(tmp / "b")], None,
         "comma-separated subset"),
        ("bench-out-is-file", ["bench", "planners", "--out", str(afile)], "OutputPathError", "is a file"),
        ("bench-out-empty", ["bench", "planners", "--out", ""], "OutputPathError", "empty"),
        ("bench-no-subcommand", ["bench"], None, "required"),
        # budgets the cost estimate now counts: the identification's samples and the iteration cap
        ("mission-huge-sysid-samples", ["mission", str(huge_samples), "--out", str(tmp / "mh")], "BudgetExceededError",
         "10,000,000 samples per identification"),
        ("mission-huge-iteration-cap", ["mission", str(huge_iterations), "--out", str(tmp / "mi")], "BudgetExceededError",
         "up to 100,000,000 iterations"),
    ]



@pytest.mark.parametrize("k", range(46))
def test_bad_command_line_is_one_typed_line(tmp_path, capsys, k):
    cases = _cli_cases(tmp_path)
    assert len(cases) == 46
    _name, argv, cls, needle = cases[k]
    rc, _out, err, _t = _run(argv, capsys)
    assert rc == 2, (argv, err)
    _one_line_error(err, cls, needle)


# ------------------------------------------------------------------ defined behaviours (not errors)
def test_big_grid_problem_show_is_quick(tmp_path, capsys):
    big = tmp_path / "big.toml"
    big.write_text(_variant("shape = [4, 4]", "shape = [2000, 2000]"))
    rc, out, _err, t = _run(["problem", "show", str(big)], capsys)
    assert rc == 0 and "4000000 cells" in out and t < 10
    rc, out, _err, t = _run(["problem", "check", str(big), "--samples", "200"], capsys)
    assert rc == 0 and "over budget (need --force): ground-truth, predict, mission" in out and t < 15


def test_refuted_constants_run_with_allow_unproved_and_say_so(tmp_path, capsys):
    refuted = tmp_path / "refuted.toml"
    refuted.write_text(_variant("L_df = 9.81", "L_df = 0.1"))
    js = tmp_path / "pr.json"
    rc, out, err, _t = _run(["predict", str(refuted), "--allow-unproved", "--json", str(js)], capsys)
    assert rc in (0, 1) and "WARNING" in out and "Traceback" not in err
    d = json.loads(js.read_text())
    assert d["constants"] == "refuted" and d["allow_unproved"] is True and d["schema"] == "prts-verify/1"
    rc, out, err, _t = _run(["problem", "check", str(refuted), "--samples", "500"], capsys)
    assert rc == 1 and "REFUTED" in out.upper()


def test_one_dimensional_mission_keeps_its_status(tmp_path, capsys):
    one = tmp_path / "line.toml"
    one.write_text('name = "line"\n[system]\nstate = ["x"]\ncontrol = ["u"]\nf = ["-0.5"]\ng = [["1"]]\nL_df = 0\nL_g = 0\n'
                   "[partition]\nlower = [0]\nupper = [4]\nshape = [4]\n[control_set]\nlower = [-1]\nupper = [1]\n"
                   "[mission]\nstart = [0.5]\ntarget = [3.5]\nsysid_samples = 20\n")
    rc, out, err, _t = _run(["mission", str(one), "--out", str(tmp_path / "m"), "--quiet"], capsys)
    assert rc in (0, 3) and "Traceback" not in err and "no figures" in out
    d = json.loads((tmp_path / "m" / "mission.json").read_text())
    assert d["status"] in ("reached", "no_path", "stuck", "budget_exhausted") and d["schema"] == "prts-verify/1"


def test_reused_mission_folder_has_no_stale_figures(tmp_path, capsys):
    out = tmp_path / "m"
    out.mkdir()
    stale = out / "fig2_terrain.png"
    stale.write_bytes(b"old")
    rc, _o, _err, _t = _run(["mission", "pendulum", "--out", str(out), "--quiet"], capsys)
    assert rc in (0, 3) and not stale.exists() and (out / "fig1.png").is_file()


# ------------------------------------------------------------------ saved outputs read back, options that cannot apply
@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A real mission log and a real two-pair sweep of the shipped pendulum, to damage."""
    d = tmp_path_factory.mktemp("saved")
    assert main(["mission", "pendulum", "--out", str(d / "m"), "--quiet"]) in (0, 3)
    assert main(["sweep", "pendulum", "--pairs", "2", "--bounds", "tight", "--out", str(d / "s")]) == 0
    return d


def _copy(src: Path, dst: Path, edit) -> str:
    import shutil

    shutil.copytree(src, dst)
    edit(dst)
    return str(dst)


def _json_edit(fn):
    def edit(d: Path) -> None:
        p = d / "mission.json"
        data = json.loads(p.read_text())
        fn(data)
        p.write_text(json.dumps(data))
    return edit


def _cli_cases_2(tmp: Path, saved: Path) -> list[tuple[str, list[str], str | None, str]]:
    m0, s0 = saved / "m", saved / "s"
    afile = tmp / "a.txt"
    afile.write_text("x")

    def log(name, edit):
        return _copy(m0, tmp / name, edit)

    def sweep(name, edit=lambda d: None):
        return _copy(s0, tmp / name, edit)

    def rows_garbage(d: Path) -> None:
        next(iter(sorted((d / "rows").iterdir()))).write_text("{bad")

    unsat = tmp / "unsat.toml"
    unsat.write_text(_spec("wall = { cells = [[0, 0]] }", "F wall & G !wall"))
    return [
        # special and failing output paths
        ("ground-truth-json-dev-full", ["ground-truth", "pendulum", "--json", "/dev/full"], "OutputPathError",
         "no space left"),
        ("predict-json-dev-full", ["predict", "pendulum", "--json", "/dev/full"], "OutputPathError", "no space left"),
        ("lipschitz-json-dev-full", ["lipschitz", "pendulum", "--json", "/dev/full", "--samples", "100"],
         "OutputPathError", "no space left"),
        ("spec-json-dev-full", ["spec", "paper_reach_avoid", "--json", "/dev/full"], "OutputPathError", "no space left"),
        ("check-json-dev-full", ["problem", "check", "pendulum", "--json", "/dev/full", "--samples", "100"],
         "OutputPathError", "no space left"),
        ("generate-out-dev-full", ["problem", "generate", "sink", "--out", "/dev/full"], "OutputPathError",
         "--out /dev/full"),
        ("soundness-json-dev-full", ["soundness", "--systems", "1", "--cases", "1", "--dim", "2", "--json", "/dev/full"],
         "OutputPathError", "no space left"),
        ("json-dash", ["ground-truth", "pendulum", "--json", "-"], "OutputPathError", "/dev/stdout"),
        ("mission-out-dash", ["mission", "pendulum", "--out", "-"], "OutputPathError", "not standard output"),
        ("mission-out-dev-null", ["mission", "pendulum", "--out", "/dev/null"], "OutputPathError", "not a directory"),
        ("mission-out-under-proc", ["mission", "pendulum", "--out", "/proc/prts-verify"], "OutputPathError",
         "cannot be written"),
        ("sweep-out-dev-null", ["sweep", "pendulum", "--pairs", "1", "--out", "/dev/null"], "OutputPathError",
         "not a directory"),
        ("certificates-dev-null", ["ground-truth", "pendulum", "--certificates", "/dev/null"], "OutputPathError",
         "not a directory"),
        ("figures-out-is-file", ["figures", "--log", str(m0), "--out", str(afile)], "OutputPathError", "is a file"),
        ("generate-out-not-toml", ["problem", "generate", "sink", "--out", str(tmp / "w.json")], "OutputPathError",
         ".toml"),
        # truncated or tampered mission logs
        ("figures-log-missing", ["figures", "--log", str(tmp / "nolog")], "PrtsError", "no mission log"),
        ("figures-log-is-a-plain-file", ["figures", "--log", str(afile)], "PrtsError", "no mission log"),
        ("figures-log-truncated", ["figures", "--log", log("trunc", lambda d: (d / "mission.json").write_text(
            (d / "mission.json").read_text()[:500]))], "LogFormatError", "truncated"),
        ("figures-log-a-list", ["figures", "--log", log("alist", lambda d: (d / "mission.json").write_text("[1, 2]"))],
         "LogFormatError", "expected a JSON object"),
        ("figures-log-future-schema", ["figures", "--log", log("future", _json_edit(lambda x: x.update(
            schema="prts-verify/99")))], "LogFormatError", "prts-verify/99"),
        ("figures-log-no-schema", ["figures", "--log", log("noschema", _json_edit(lambda x: x.pop("schema")))],
         "LogFormatError", "not a prts-verify mission log"),
        ("figures-log-no-cells", ["figures", "--log", log("nocells", _json_edit(lambda x: x.pop("cells")))],
         "LogFormatError", "'cells' is missing"),
        ("figures-log-iterations-a-string", ["figures", "--log", log("itstr", _json_edit(lambda x: x.update(
            iterations="x")))], "LogFormatError", "wrong type"),
        ("figures-log-unknown-status", ["figures", "--log", log("status", _json_edit(lambda x: x.update(
            status="flying")))], "LogFormatError", "flying"),
        ("figures-log-cell-outside", ["figures", "--log", log("cellout", _json_edit(lambda x: x["cells"].__setitem__(
            0, [99, 99])))], "PartitionError", "not a cell"),
        ("figures-log-problem-missing", ["figures", "--log", log("noprob", lambda d: (d / "problem.toml").unlink())],
         "LogFormatError", "problem.toml"),
        ("figures-log-problem-damaged", ["figures", "--log", log("badprob", lambda d: (d / "problem.toml").write_text(
            "x = "))], "LogFormatError", "not valid TOML"),
        ("figures-log-trajectory-missing", ["figures", "--log", log("notraj", lambda d: (d / "trajectory.npz").unlink())],
         "LogFormatError", "trajectory"),
        ("figures-log-trajectory-garbage", ["figures", "--log", log("badtraj", lambda d: (d / "trajectory.npz")
                                                                       .write_bytes(b"garbage"))],
         "LogFormatError", "not a readable trajectory"),
        # resumes with changed options
        ("resume-other-problem", ["sweep", "saddle", "--pairs", "2", "--bounds", "tight", "--out", sweep("other"),
                                  "--resume"], "OptionError", "other settings"),
        ("resume-other-pairs-kind", ["sweep", "pendulum", "--pairs", "2", "--bounds", "tight", "--pairs-kind", "detour",
                                     "--out", sweep("kind"), "--resume"], None, ""),
        ("resume-other-base-seed", ["sweep", "pendulum", "--pairs", "2", "--bounds", "tight", "--seed", "5", "--out",
                                    sweep("seed"), "--resume"], "OptionError", "seed"),
        # options that cannot apply
        ("mission-drift-ode", ["mission", "pendulum", "--out", str(tmp / "md"), "--drift"], "OptionError", "--drift"),
        ("mission-robot-ode", ["mission", "pendulum", "--out", str(tmp / "mr"), "--robot", "servo"], "OptionError",
         "--robot"),
        ("mission-no-ground-truth-ode", ["mission", "pendulum", "--out", str(tmp / "mg"), "--no-ground-truth"],
         "OptionError", "--no-ground-truth"),
        ("lipschitz-grid-ode", ["lipschitz", "pendulum", "--grid", "3"], "OptionError", "--grid"),
        ("lipschitz-safety-ode", ["lipschitz", "pendulum", "--safety", "3"], "OptionError", "--safety"),
        ("lipschitz-drift-ode", ["lipschitz", "pendulum", "--drift"], "OptionError", "--drift"),
        ("workers-zero", ["sweep", "pendulum", "--workers", "0", "--out", str(tmp / "w0")], None, "positive integer"),
        ("workers-negative", ["sweep", "pendulum", "--workers", "-2", "--out", str(tmp / "w1")], None, "positive integer"),
        ("workers-thousands", ["sweep", "pendulum", "--workers", "10000", "--out", str(tmp / "w2")], None, "at most"),
        ("soundness-pairs-zero", ["soundness", "--pairs", "0"], None, "positive integer"),
        ("soundness-starts-negative", ["soundness", "--starts", "-1"], None, "non-negative"),
        ("soundness-chunk-size-zero", ["soundness", "--chunk-size", "0"], None, "positive integer"),
        # huge budgets
        ("lipschitz-samples-huge", ["lipschitz", "pendulum", "--samples", "10000000000"], "BudgetExceededError", "GiB"),
        ("soundness-systems-huge", ["soundness", "--systems", "1000000000"], "BudgetExceededError", "--seed"),
        # impossible tasks named before any work
        ("mission-unsatisfiable-formula", ["mission", str(unsat), "--out", str(tmp / "mu")], "ProblemFileError",
         "unsatisfiable"),
        ("sweep-unsatisfiable-formula", ["sweep", "paper_reach_avoid", "--pairs", "1", "--formula",
                                         "F target & G !target", "--out", str(tmp / "su")], "ProblemFileError",
         "unsatisfiable"),
        ("spec-unsatisfiable-formula", ["spec", "pendulum", "--formula", "F target & G !target"], "ProblemFileError",
         "unsatisfiable"),
    ]


_N_CLI_2 = 49


@pytest.mark.parametrize("k", range(_N_CLI_2))
def test_bad_command_line_second_day_is_one_typed_line(tmp_path, capsys, saved, k):
    cases = _cli_cases_2(tmp_path, saved)
    assert len(cases) == _N_CLI_2
    name, argv, cls, needle = cases[k]
    if name == "resume-other-pairs-kind":
        # detour pairs of the pendulum: none exist, and that is said before the resume check
        rc, _out, err, _t = _run(argv, capsys)
        assert rc == 2 and "Traceback" not in err
        _one_line_error(err, None, "pairs")
        return
    rc, _out, err, _t = _run(argv, capsys)
    assert rc == 2, (argv, err)
    _one_line_error(err, cls, needle)


def test_resume_runs_a_damaged_row_again_and_keeps_the_rest(tmp_path, capsys, saved):
    import shutil

    d = tmp_path / "s"
    shutil.copytree(saved / "s", d)
    rows = sorted((d / "rows").glob("*.json"))
    rows[0].write_text("{bad")
    rc, _out, err, _t = _run(["sweep", "pendulum", "--pairs", "2", "--bounds", "tight", "--out", str(d), "--resume"], capsys)
    assert rc == 0 and "runs again" in err and "Traceback" not in err
    assert json.loads(rows[0].read_text())["pair"] in (0, 1)  # rewritten by the run
    res = json.loads((d / "sweep.json").read_text())
    assert len(res["rows"]) == 2  # two pairs (the default soundness level, pwa), each once


def test_a_byte_order_mark_in_a_saved_log_is_read(tmp_path, capsys, saved):
    d = Path(_copy(saved / "m", tmp_path / "bom", lambda d: (d / "mission.json").write_bytes(
        b"\xef\xbb\xbf" + (d / "mission.json").read_bytes())))
    rc, _out, err, _t = _run(["figures", "--log", str(d)], capsys)
    assert rc == 0 and (d / "fig1.png").is_file(), err


def test_duplicate_axis_values_run_once(tmp_path, capsys):
    rc, _out, err, _t = _run(["sweep", "pendulum", "--pairs", "1", "--bounds", "tight", "--soundness", "pwa,pwa",
                              "--out", str(tmp_path / "s")], capsys)
    assert rc == 0, err
    assert len(json.loads((tmp_path / "s" / "sweep.json").read_text())["rows"]) == 1


def test_the_log_reader_knows_every_status_the_loop_writes():
    from prts_verify.planning.algorithm1 import MissionStatus
    from prts_verify.planning.log import _STATUSES

    assert {s.value for s in MissionStatus} == set(_STATUSES)


def test_catalogue_size():
    # the second day's issue asks for at least two hundred catalogued bad inputs, each a test
    first = len(FILE_CASES) + 2 + len(_cli_cases(Path("/tmp")))
    second = len(FILE_CASES_2) + len(ACCEPTED_FILES) + 5 + _N_CLI_2 + 3
    assert first + second >= 200, (first, second)


def test_piece_box_names_a_non_box_P_u_and_a_bad_sign_vector():
    from prts_verify.errors import DimensionError
    from prts_verify.geometry import Polytope
    from prts_verify.reach import ControlSet

    box = ControlSet.box([-1, -1], [1, 1])
    assert box.piece_box((1, -1)) == ((0, -1), (1, 0))
    with pytest.raises(DimensionError, match="sigma must be 2 signs"):
        box.piece_box((1,))
    with pytest.raises(DimensionError, match="sigma must be 2 signs"):
        box.piece_box((1, 0))
    tri = ControlSet.from_polytope(Polytope.from_vrep([[0, 0], [1, 0], [0, 1]]))
    with pytest.raises(DimensionError, match="not a box"):
        tri.piece_box((1, 1))


def test_a_control_period_in_the_wrong_unit_is_named(tmp_path, capsys):
    """control_period = 20 meant as ms: refused when it exceeds the identification step, and
    noted by problem check when it is long but consistent."""
    text = (BUILTIN_DIR / "pendulum_mujoco.toml").read_text(encoding="utf-8")
    (tmp_path / "pendulum_mujoco.xml").write_text((BUILTIN_DIR / "pendulum_mujoco.xml").read_text(encoding="utf-8"))
    bad = tmp_path / "ms.toml"
    bad.write_text(text.replace("control_period = 0.01", "control_period = 20"), encoding="utf-8")
    rc, _out, err, _t = _run(["problem", "show", str(bad)], capsys)
    assert rc == 2
    _one_line_error(err, "ProblemFileError", "longer than mission.sysid_dt")
    slow = tmp_path / "slow.toml"
    slow.write_text(text.replace("control_period = 0.01", "control_period = 2").replace("sysid_dt = 0.02", "sysid_dt = 2"),
                    encoding="utf-8")
    rc, out, _err, _t = _run(["problem", "check", str(slow), "--samples", "100"], capsys)
    assert "control_period = 2 s: the period is in seconds" in out


def test_a_scheduler_that_does_not_answer_is_named(tmp_path, capsys, monkeypatch):
    # Dask's own wait is 30 s with a traceback at its end; the wait is shortened here only to keep
    # the suite quick (the command's is 10 s)
    import prts_verify.campaigns.distributed as distributed

    monkeypatch.setattr(distributed, "_CONNECT_TIMEOUT_S", 1)
    rc, _out, err, _t = _run(["sweep", "pendulum", "--pairs", "1", "--scheduler", "tcp://127.0.0.1:9",
                              "--out", str(tmp_path / "s")], capsys)
    assert rc == 2
    _one_line_error(err, "OptionError", "no Dask scheduler answered")


def test_two_runs_on_one_folder_the_second_is_refused_and_a_stale_lock_is_taken_over(tmp_path, capsys):
    import subprocess
    import sys

    from prts_verify.cli.support import LOCK_NAME

    out = tmp_path / "m"
    out.mkdir()
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])  # a live writer
    try:
        (out / LOCK_NAME).write_text(f"{other.pid} prts-verify mission\n")
        for argv in (["mission", "pendulum", "--out", str(out), "--quiet"],
                     ["sweep", "pendulum", "--pairs", "1", "--out", str(out)]):
            rc, _o, err, _t = _run(argv, capsys)
            assert rc == 2
            _one_line_error(err, "OutputPathError", f"process {other.pid}")
        assert not (out / "mission.json").exists()
    finally:
        other.kill()
        other.wait()
    # the writer is gone (killed, say): its lock is stale and the next run takes the folder
    rc, _o, err, _t = _run(["mission", "pendulum", "--out", str(out), "--quiet"], capsys)
    assert rc in (0, 3), err
    assert (out / "mission.json").is_file() and not (out / LOCK_NAME).exists()


def test_predict_says_why_it_decides_nothing(capsys):
    # the pendulum's predictions decide 0 of 48 edges; the run says what the margin is against
    rc, out, _err, _t = _run(["predict", "pendulum"], capsys)
    assert rc == 0 and "(0% decided)" in out
    assert "why so little" in out and "margin of up to" in out and "|B| |u|" in out
    rc, out, _err, _t = _run(["predict", "saddle"], capsys)
    assert rc == 0 and "why so little" not in out
