"""Ctrl-C with a real subprocess and SIGINT: one line, exit 130, consistent outputs."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _start(args: list[str]) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.Popen([sys.executable, "-m", "prts_verify.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT, preexec_fn=_default_sigint)


def _default_sigint() -> None:
    """Start the child with SIGINT's default disposition: a suite run in the background of a
    non-interactive shell (``cmd &``, ``nohup``) inherits SIGINT *ignored*, Python then installs no
    KeyboardInterrupt handler, and every Ctrl-C test would see a command that cannot be
    interrupted -- a fact about the harness, not about the command."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait_for_sigint_handler(proc: subprocess.Popen, timeout: float = 60) -> None:
    """Wait until the child catches SIGINT (Linux ``SigCgt`` mask): a SIGINT that arrives while
    the interpreter is still starting kills it by the default action (exit -2) before any code
    of ours can answer, which says nothing about the command's Ctrl-C handling."""
    status = Path(f"/proc/{proc.pid}/status")
    t0 = time.time()
    while time.time() - t0 < timeout and proc.poll() is None:
        try:
            caught = next(line for line in status.read_text().splitlines() if line.startswith("SigCgt:"))
        except (OSError, StopIteration):
            return  # no /proc: fall back to the caller's own delay
        if int(caught.split()[1], 16) & (1 << (signal.SIGINT - 1)):
            return
        time.sleep(0.05)


def _interrupt_after(proc: subprocess.Popen, needle: str, timeout: float = 60) -> tuple[str, str]:
    t0 = time.time()
    seen = []
    while time.time() - t0 < timeout:
        line = proc.stdout.readline()
        if not line and proc.poll() is not None:
            break
        seen.append(line)
        if needle in line:
            time.sleep(0.3)
            proc.send_signal(signal.SIGINT)
            break
    out, err = proc.communicate(timeout=60)
    return "".join(seen) + out, err


@pytest.mark.slow
def test_ctrl_c_in_a_mission_writes_the_log_so_far(tmp_path):
    out = tmp_path / "m"
    proc = _start(["mission", "paper", "--out", str(out)])
    # at the first iteration line: the rest of the mission (some 40 iterations) is the margin a
    # loaded machine's reader needs; a reader that lagged past the whole mission proves nothing
    stdout, err = _interrupt_after(proc, "[  0]")
    if proc.returncode == 0:
        pytest.skip("the mission finished before the interrupt")
    assert proc.returncode == 130, (stdout[-2000:], err)
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1 and "interrupted" in err
    d = json.loads((out / "mission.json").read_text())
    assert d["status"] == "interrupted" and d["ending"]["status"] == "interrupted" and len(d["cells"]) >= 1
    assert (out / "trajectory.npz").is_file()


@pytest.mark.slow
def test_ctrl_c_in_a_sweep_writes_sweep_json_and_resumes(tmp_path):
    out = tmp_path / "s"
    proc = _start(["sweep", "corridor", "--pairs", "2", "--bounds", "tight", "--out", str(out)])
    # interrupt once the first mission's row is on disk
    t0 = time.time()
    while time.time() - t0 < 90 and not list((out / "rows").glob("*.json")) and proc.poll() is None:
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    _o, err = proc.communicate(timeout=60)
    if proc.returncode == 0:
        pytest.skip("the sweep finished before the interrupt")
    assert proc.returncode == 130 and "Traceback" not in err
    d = json.loads((out / "sweep.json").read_text())
    assert d["status"] == "interrupted" and d["schema"] == "prts-verify/1" and len(d["rows"]) >= 1
    done = len(d["rows"])
    proc = _start(["sweep", "corridor", "--pairs", "2", "--bounds", "tight", "--out", str(out), "--resume"])
    _o, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    d = json.loads((out / "sweep.json").read_text())
    assert len(d["rows"]) == 2 >= done and d["schema"] == "prts-verify/1"


def test_ctrl_c_before_any_output_is_one_line(tmp_path):
    # a command that runs several seconds (predict alone now ends in under two, and a SIGINT
    # that lands during interpreter shutdown kills by the default action)
    proc = _start(["predict", "paper", "--formulation", "socp", "--json", str(tmp_path / "p.json")])
    _wait_for_sigint_handler(proc)
    time.sleep(1.5)
    proc.send_signal(signal.SIGINT)
    _o, err = proc.communicate(timeout=60)
    if proc.returncode == 0:
        pytest.skip("predict finished before the interrupt")
    assert proc.returncode == 130 and "Traceback" not in err
    assert not (tmp_path / "p.json.part").exists()
