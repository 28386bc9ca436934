"""Generated worlds: every family draws a valid problem with proved constants, deterministically,
and the benchmark runs on them into one table."""

from __future__ import annotations

import json

import pytest

from prts_verify.campaigns.bench import run_planner_bench
from prts_verify.cli import main
from prts_verify.dynamics.lipschitz import check_lipschitz
from prts_verify.errors import OptionError
from prts_verify.problems import load_problem
from prts_verify.problems.generate import FAMILIES, SPLITS, generate_problem, generated_toml, split_seed


@pytest.mark.parametrize("family", list(FAMILIES))
def test_every_family_draws_a_valid_problem_with_proved_constants(family, tmp_path) -> None:
    doc = generate_problem(family, 7)
    path = tmp_path / f"{family}.toml"
    path.write_text(generated_toml(doc), encoding="utf-8")
    prob = load_problem(path)
    assert prob.name == f"{family}-7" and family in prob.description
    lo, hi = prob.partition.domain.box_float
    report = check_lipschitz(prob.system(), lo, hi, prob.L_df, prob.L_g, samples=300, seed=0)
    assert report.ok and report.proven, report.format()
    assert prob.partition.locate(prob.mission.start_float) != prob.partition.locate(prob.mission.target_float)


def test_a_seed_gives_one_world_and_the_splits_are_disjoint() -> None:
    a, b = generated_toml(generate_problem("barrier", 3)), generated_toml(generate_problem("barrier", 3))
    assert a == b
    assert generated_toml(generate_problem("barrier", 4)) != a
    assert split_seed("dev", 0) == SPLITS["dev"] and split_seed("test", 0) == SPLITS["test"]
    assert split_seed("dev", 999_999) < split_seed("test", 0)
    with pytest.raises(OptionError, match="split"):
        split_seed("train", 0)
    with pytest.raises(OptionError, match="unknown family"):
        generate_problem("tornado", 0)
    with pytest.raises(OptionError, match="seed"):
        generate_problem("sink", -1)


def test_problem_generate_command_writes_a_checkable_file(tmp_path, capsys) -> None:
    out = tmp_path / "w.toml"
    assert main(["problem", "generate", "shear", "--seed", "2", "--out", str(out)]) == 0
    assert "shear" in capsys.readouterr().out and out.is_file()
    assert main(["problem", "check", str(out), "--samples", "200"]) == 0
    assert "PROVED" in capsys.readouterr().out


@pytest.mark.slow
def test_the_benchmark_runs_worlds_into_one_table_and_resumes(tmp_path) -> None:
    kw = dict(worlds=1, split="dev", pairs=1, kinds=("random",), planners=("paper",), soundness=("pwa",),
              out=tmp_path / "b")
    res = run_planner_bench(["shear"], **kw)
    assert len(res.rows) == 1 and res.rows[0]["family"] == "shear" and res.rows[0]["world"] == "shear-0"
    table = res.table(by_family=True)
    assert "split dev" in table and "shear" in table
    data = json.loads((tmp_path / "b" / "bench.json").read_text())
    assert data["split"] == "dev" and len(data["rows"]) == 1 and data["summary"][0]["missions"] == 1
    again = run_planner_bench(["shear"], resume=True, **kw)
    assert [r["success"] for r in again.rows] == [r["success"] for r in res.rows]
    with pytest.raises(OptionError, match="unknown families"):
        run_planner_bench(["tornado"], **kw)


def test_the_command_line_names_the_same_families() -> None:
    from prts_verify.cli.support import GENERATED_FAMILIES

    assert GENERATED_FAMILIES == tuple(FAMILIES)
