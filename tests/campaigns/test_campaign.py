"""Soundness campaigns: zero violations on a tiny campaign, determinism under chunking,
resume == uninterrupted, the keys of docs/specification.md#section-4, reproducers, and a negative
control (understated Lipschitz constants) showing that every check can fail."""

from __future__ import annotations

import dataclasses
import json

import pytest

import prts_verify.campaigns.campaign as camp
import prts_verify.campaigns.checks as checks
import prts_verify.campaigns.sampling as sampling
from prts_verify.campaigns import CampaignSettings, replay_reproducer, run_case, run_soundness_campaign

TINY = dict(seed=11, dims=(2,), problems=(), pairs=6, starts=1, max_trajectories=2, oracle_checks=4)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("camp") / "tiny.json"
    return out, run_soundness_campaign(4, 1, out=out, progress=False, **TINY)


def test_tiny_campaign_has_no_violations_and_spec_keys(tiny):
    out, res = tiny
    assert res.complete and res.cases == 4
    d = json.loads(out.read_text())
    for key in ("cases", "verdicts", "violations", "violation_cases", "decided_fraction", "throughput", "settings"):
        assert key in d
    assert d["violations"] == 0 and d["violation_cases"] == []
    assert set(d["verdicts"]) == {"certain", "absent", "uncertain"}
    assert sum(d["verdicts"].values()) == d["total_verdicts"] > 0
    assert d["checks"]["certain_verified"] == d["verdicts"]["certain"]
    assert d["checks"]["absent_vs_own"] == d["verdicts"]["absent"]
    assert d["checks"]["trajectories"] > 0
    assert 0 <= d["decided_fraction"] <= 1


def test_result_does_not_depend_on_chunking(tiny):
    _out, res = tiny
    res2 = run_soundness_campaign(4, 1, progress=False, chunk_size=3, **TINY)
    a, b = res.deterministic_json(), res2.deterministic_json()
    a.pop("settings"), b.pop("settings"), a.pop("chunks"), b.pop("chunks")
    assert a == b


def test_resume_gives_the_uninterrupted_result(tiny, tmp_path):
    _out, full = tiny
    out = tmp_path / "r.json"
    part = run_soundness_campaign(4, 1, out=out, progress=False, max_chunks=2, **TINY)
    assert not part.complete and part.chunks_done == 2
    ck = camp.checkpoint_path(out)
    with ck.open("a") as fh:  # an interruption in the middle of writing a line
        fh.write('{"chunk": 3, "cas')
    res = run_soundness_campaign(4, 1, out=out, progress=False, resume=True, **TINY)
    assert res.complete
    assert res.deterministic_json() == full.deterministic_json()
    with pytest.raises(Exception, match="other settings"):
        run_soundness_campaign(5, 1, out=out, progress=False, resume=True, **TINY)


def test_understated_constants_are_caught(monkeypatch, tmp_path):
    """Negative control: with L_df = L_g = 0 the bounds are wrong and the checks must say so."""
    orig = sampling._draw_system.__wrapped__

    def understated(*args):
        return dataclasses.replace(orig(*args), L_df=0.0, L_g=0.0)

    monkeypatch.setattr(checks, "_draw_system", understated)  # where one case looks it up
    s = CampaignSettings(systems=3, cases=2, seed=5, dims=(2,), problems=(), pairs=8, bounds=("tight",),
                         soundness=("pwa",))
    out = run_case(s, 1, 1)
    kinds = {v["kind"] for v in out["violations"]}
    assert "prop1_controls_fail_true_model" in kinds
    files = camp.write_reproducers(out["violations"][:1], tmp_path)
    rec = json.loads(open(files[0]).read())
    for key in ("system_params", "source", "facet", "reference", "verdict", "seed", "system", "case"):
        assert key in rec
    # Replayed with the true constants stored in the file (0 here), the violation comes back.
    again = replay_reproducer(files[0])
    assert again["verdict"] == "certain" and again["controls_verify_true_model"] is False


def test_settings_validate():
    with pytest.raises(ValueError):
        CampaignSettings(dims=(5,))
    with pytest.raises(ValueError):
        CampaignSettings(bounds=("loose",))
    s = CampaignSettings(systems=5, chunk_size=2)
    assert s.chunks == 3 and CampaignSettings.from_json(s.to_json()) == s


def test_identified_family_holds_and_its_negative_control_fails(monkeypatch):
    """The identified family: references identified from data with their bounds, no violation;
    with understated constants (L_df = L_g = 0) the data bounds are wrong and the checks see it."""
    s = CampaignSettings(systems=4, cases=1, seed=3, dims=(2,), problems=(), pairs=8, bounds=("tight",),
                         soundness=("pwa", "nonlinear"), max_trajectories=4, family="identified")
    outs = [run_case(s, j, 0) for j in range(s.systems)]
    assert sum(o["checks"].get("identified", 0) for o in outs) > 0
    decided = sum(c["certain"] + c["absent"] for o in outs for c in o["counts"].values())
    assert decided > 0
    assert [v for o in outs for v in o["violations"]] == []
    orig = sampling._draw_system.__wrapped__

    def understated(*args):
        return dataclasses.replace(orig(*args), L_df=0.0, L_g=0.0)

    monkeypatch.setattr(checks, "_draw_system", understated)
    bad = [run_case(dataclasses.replace(s, systems=8), j, 0) for j in range(8)]
    assert any(o["violations"] for o in bad), "understated constants must break some identified bound"
