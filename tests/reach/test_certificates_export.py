"""Per-edge JSON, the exact certificate export and its independent re-check (tampering rejected)."""

from __future__ import annotations

import copy
import json
from fractions import Fraction

import pytest

from prts_verify.cli import main
from prts_verify.reach.recheck import check_record


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    d = tmp_path_factory.mktemp("certs")
    assert main(["ground-truth", "pendulum", "--json", str(d / "gt.json"), "--certificates", str(d / "gt")]) == 0
    assert main(["predict", "corridor", "--json", str(d / "pr.json"), "--certificates", str(d / "pr")]) == 0
    return d


def test_ground_truth_json_has_a_record_per_candidate_edge(exported):
    d = json.loads((exported / "gt.json").read_text())
    assert d["schema"] == "prts-verify/1"
    recs = d["edge_verdicts"]
    assert len(recs) == d["candidate_edges"] == 48
    for r in recs:
        assert {"source", "target", "facet", "class", "reason", "margin", "certificate"} <= set(r)
        assert r["certificate"] == {"certain": "vertex controls", "absent": "farkas", "uncertain": None}[r["class"]]
    assert sum(r["class"] == "certain" for r in recs) == d["existing_edges"]


def test_predict_json_has_a_record_per_verdict(exported):
    d = json.loads((exported / "pr.json").read_text())
    assert d["schema"] == "prts-verify/1" and len(d["verdicts"]) == d["classifications"]
    assert len(d["combined_edges"]) == d["combined"]["edges"]
    assert all(v["reference"] is not None and v["truth"] in ("certain", "absent", "uncertain") for v in d["verdicts"])


def test_exported_numbers_are_exact_strings(exported):
    doc = json.loads((exported / "gt" / "certificates.json").read_text())
    rec = doc["certificates"][0]
    assert isinstance(rec["model"]["A"][0][0], str) and Fraction(rec["model"]["A"][0][0]) is not None
    assert isinstance(rec["delta"][0], str)


@pytest.mark.parametrize("which", ["gt", "pr"])
def test_check_certificates_accepts_the_export(exported, which, capsys):
    assert main(["check-certificates", str(exported / which)]) == 0
    assert "re-verified exactly" in capsys.readouterr().out


def _first(doc, kind):
    return next(r for r in doc["certificates"] if r["kind"] == kind)


def test_tampered_certificates_are_rejected(exported, tmp_path, capsys):
    pr = json.loads((exported / "pr" / "certificates.json").read_text())
    gt = json.loads((exported / "gt" / "certificates.json").read_text())
    vc, fk = _first(gt, "vertex controls"), _first(pr, "farkas")
    assert check_record(vc) and check_record(fk)
    tampered = []
    r = copy.deepcopy(vc)
    r["controls"][0] = [str(-Fraction(x) * 1000) for x in r["controls"][0]]  # outside P_u or wrong sign
    tampered.append(r)
    r = copy.deepcopy(vc)
    r["delta"] = [str(Fraction(x) + 1000) for x in r["delta"]]  # a larger perturbation voids Prop. 1
    tampered.append(r)
    r = copy.deepcopy(vc)
    r["norm_upper"][0] = "0"  # not an upper bound of ||n_0||
    tampered.append(r)
    r = copy.deepcopy(vc)
    r["cell"]["vertices"][0] = [str(Fraction(x) + 1) for x in r["cell"]["vertices"][0]]
    tampered.append(r)
    r = copy.deepcopy(fk)
    r["pieces"][0]["y"] = [str(-abs(Fraction(y)) - 1) for y in r["pieces"][0]["y"]]  # negative multipliers
    tampered.append(r)
    r = copy.deepcopy(fk)
    r["pieces"] = r["pieces"][:1] if len(r["pieces"]) > 1 else []  # a piece left uncovered
    tampered.append(r)
    r = copy.deepcopy(fk)
    r["kind"] = "vertex controls"
    tampered.append(r)
    r = copy.deepcopy(fk)
    r["eps_B"] = 0.5  # a float, not an exact string
    tampered.append(r)
    for t in tampered:
        assert not check_record(t), t
    bad = tmp_path / "certificates.json"
    doc2 = {"certificates": [vc, tampered[0]]}
    bad.write_text(json.dumps(doc2))
    assert main(["check-certificates", str(bad)]) == 1
    out = capsys.readouterr().out
    assert "REJECTED certificates[1]" in out and "1 of 2" in out
