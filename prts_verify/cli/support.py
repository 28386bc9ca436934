"""Helpers shared by the ``prts-verify`` subcommands: output paths checked before any work,
the budget and constants gates, progress lines, and consistent outputs on Ctrl-C.

Kept apart from the command modules of :mod:`prts_verify.cli` so that every subcommand uses
the same rules and the argument lists there stay short.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from prts_verify.errors import AssumptionRefutedError, OptionError, OutputPathError

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_INTERRUPTED",
    "JSON_SCHEMA",
    "GENERATED_FAMILIES",
    "PLANNER_NAMES",
    "add_gate_flags",
    "check_output_dir",
    "check_output_file",
    "claim_output_dir",
    "release_output_dirs",
    "write_text_checked",
    "gate_constants",
    "heartbeat",
    "non_negative_float",
    "non_negative_int",
    "positive_int",
    "worker_count",
    "csv_choice",
    "domain_box",
    "json_default",
    "load_problem_lazily",
    "refuse_mujoco_only",
    "write_json",
]

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT, what shells report for a command stopped by Ctrl-C
# Version of every JSON object the command line writes (its "schema" key); bump on a change
# of meaning or a removed key, not on an added one.
JSON_SCHEMA = "prts-verify/1"


# ----------------------------------------------------------------------------- argument types
def positive_int(value: str) -> int:
    """argparse type: an integer >= 1 (``--pairs 0`` would run nothing and report success).

    Parameters
    ----------
    value : str
        The command-line text.
    """
    return _int_at_least(value, 1, "a positive integer")


def worker_count(value: str) -> int:
    """argparse type for ``--workers``: ``value`` as an integer from 1 to four per core of this
    machine (a local cluster of thousands of processes exhausts the memory before it does any work)."""
    k = _int_at_least(value, 1, "a positive integer")
    cap = max(8, 4 * (os.cpu_count() or 1))
    if k > cap:
        raise argparse.ArgumentTypeError(
            f"{k} workers on a machine with {os.cpu_count()} cores; give at most {cap} (use --scheduler for a cluster)")
    return k


def non_negative_int(value: str) -> int:
    """argparse type: an integer >= 0 (seeds of numpy's generators are non-negative).

    Parameters
    ----------
    value : str
        The command-line text.
    """
    return _int_at_least(value, 0, "a non-negative integer")


def non_negative_float(value: str) -> float:
    """argparse type: a number >= 0, ``inf`` allowed (a radius in cell widths: 0 = off, inf = everywhere).

    Parameters
    ----------
    value : str
        The command-line text.
    """
    try:
        v = float(value)
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {value!r}") from e
    if not v >= 0:  # also NaN
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {value!r}")
    return v


def _int_at_least(value: str, low: int, what: str) -> int:
    try:
        k = int(value)
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"expected {what}, got {value!r}") from e
    if k < low:
        raise argparse.ArgumentTypeError(f"expected {what}, got {value!r}")
    return k


def add_gate_flags(p: argparse.ArgumentParser, *, constants: bool = True) -> None:
    """``--force`` (run beyond the cost budget) and ``--allow-unproved`` (run on refuted constants).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    constants : bool
        Also add ``--allow-unproved`` (commands that rely on ``L_df``, ``L_g``).
    """
    p.add_argument("--force", action="store_true", help="run even when the cost estimate exceeds the budget")
    if constants:
        p.add_argument("--allow-unproved", action="store_true",
                       help="run even when `lipschitz` refutes L_df or L_g (the result then says so)")


# ----------------------------------------------------------------------------- output paths
def _writable_ancestor(p: Path) -> None:
    """The deepest existing ancestor of ``p`` must be a writable directory."""
    a = p.parent
    while not a.exists():
        if a == a.parent:
            break
        a = a.parent
    if a.exists() and not a.is_dir():
        raise OutputPathError(f"{p}: cannot be created, {a} is a file, not a directory")
    if not os.access(a, os.W_OK | os.X_OK):
        raise OutputPathError(f"{p}: cannot be created, no write permission in {a}")


def _refuse_empty(path: str | os.PathLike, flag: str, what: str) -> None:
    # Path("") is ".": an empty value (an unset shell variable) would silently write here
    if not str(path).strip():
        raise OutputPathError(f"{flag}: the path is empty; give {what}")


def check_output_file(path: str | os.PathLike | None, *, flag: str = "--json") -> Path | None:
    """Check, before any work, that a file can be written at ``path`` (``None``: no output).

    Parameters
    ----------
    flag : str
        The option that named it, for the error message.
    """
    if path is None:
        return None
    _refuse_empty(path, flag, "a file name such as result.json")
    if str(path).strip() == "-":
        # "-" would be a file named "-" in the current directory; the report itself goes to stdout
        raise OutputPathError(f"{flag} -: '-' is not standard output here (the report is printed there); "
                              "give a file name such as result.json, or /dev/stdout for the JSON alone")
    p = Path(path)
    if str(path).endswith(os.sep) or p.is_dir():
        raise OutputPathError(f"{flag} {path}: is a directory; give a file name such as {p / 'result.json'}")
    if p.exists() and not os.access(p, os.W_OK):
        raise OutputPathError(f"{flag} {path}: the file exists and is not writable")
    if p.exists() and not p.is_file():
        return p  # /dev/stdout and the like: written in place
    _writable_ancestor(p)
    _probe(p.parent, f"{flag} {path}")
    return p


#: The lock file a run keeps in the folder it writes (``mission``, ``sweep``, ``bench`` ``--out``).
LOCK_NAME = ".prts-verify.lock"
_HELD: list[Path] = []


def claim_output_dir(path: Path | None, *, flag: str = "--out") -> None:
    """Mark ``path`` as written by this run, or refuse it when another live run writes there.

    Two runs into one folder leave a mix (one run's log, the other's figures) that nothing
    flags afterwards. The lock holds the writer's process id; a lock whose process has ended
    (a run killed with ``kill -9``) is taken over. Released by :func:`release_output_dirs`.
    ``None``: no output folder, nothing to claim. ``flag`` names the option in the message.
    """
    if path is None:
        return
    path.mkdir(parents=True, exist_ok=True)
    lock = path / LOCK_NAME
    for _attempt in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            try:
                pid = int(lock.read_text().split()[0])
            except (OSError, ValueError, IndexError):
                pid = None
            if pid is not None and pid != os.getpid() and _alive(pid):
                raise OutputPathError(f"{flag} {path}: another prts-verify run (process {pid}) is writing into this "
                                      "folder; wait for it to end or give another folder") from None
            lock.unlink(missing_ok=True)  # stale, or this process's own
            continue
        with os.fdopen(fd, "w") as fh:
            fh.write(f"{os.getpid()} {' '.join(sys.argv[:3])}\n")
        _HELD.append(lock)
        return


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's process
    return True


def release_output_dirs() -> None:
    """Remove the locks :func:`claim_output_dir` took (at the end of a command, whatever its end)."""
    while _HELD:
        _HELD.pop().unlink(missing_ok=True)


def write_text_checked(path: Path, text: str, *, what: str) -> None:
    """Write ``text`` to ``path``; a failing write (a full disk, ``/dev/full``, a vanished
    folder) is an :class:`OutputPathError` naming ``what``, never a traceback."""
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as e:
        if path.name.endswith(".part"):
            path.unlink(missing_ok=True)
        raise OutputPathError(f"{what}: cannot be written ({e.strerror or e})") from e


def check_output_dir(path: str | os.PathLike | None, *, flag: str = "--out") -> Path | None:
    """Check, before any work, that ``path`` is (or can be created as) a writable directory.

    Parameters
    ----------
    path : path or None
        The directory (``None``: no output, nothing to check).
    flag : str
        The option that named it, for the error message.
    """
    if path is None:
        return None
    _refuse_empty(path, flag, "a directory such as runs/paper (use . for the current directory)")
    if str(path).strip() == "-":
        raise OutputPathError(f"{flag} -: a folder is needed here, not standard output; give a directory such as runs/x")
    p = Path(path)
    if p.exists():
        if not p.is_dir():
            raise OutputPathError(f"{flag} {path}: is a file, not a directory")
        if not os.access(p, os.W_OK | os.X_OK):
            raise OutputPathError(f"{flag} {path}: the directory is not writable")
        _probe(p, f"{flag} {path}")
        return p
    _writable_ancestor(p)
    _probe(p, f"{flag} {path}")
    return p


def _probe(d: Path, what: str) -> None:
    """Create ``d`` and a scratch file in it: permission bits do not tell (root, /proc, full disks)."""
    import tempfile

    try:
        d.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=d, prefix=".prts-verify-probe-"):
            pass
    except OSError as e:
        raise OutputPathError(f"{what}: cannot be written ({e.strerror or e})") from e


# ----------------------------------------------------------------------------- constants gate
def gate_constants(problem: Any, *, allow: bool, say: Any = print, samples: int = 1000) -> dict[str, Any]:
    """Check ``L_df``, ``L_g`` before a command builds on them.

    Refuted (a rigorous lower bound above a stated constant): :class:`AssumptionRefutedError`
    unless ``allow``; not proved: one warning line. Returns what the result should record.

    Parameters
    ----------
    problem : Problem
        The problem whose stated constants are checked.
    allow : bool
        Run on even when a constant is refuted (``--allow-unproved``).
    say : callable
        Where the warning line goes (``print`` by default).
    samples : int
        Random samples of the sampled lower estimate.
    """
    from prts_verify.dynamics.lipschitz import check_lipschitz

    lo, hi = problem.partition.domain.box_float
    rep = check_lipschitz(problem.system(), lo, hi, problem.L_df, problem.L_g,
                          samples=samples, seed=0)
    status = "proved" if rep.proven else ("refuted" if not rep.ok else "not proved")
    if not rep.ok:
        msg = (f"the stated constants of {problem.name!r} are refuted (L_df = {rep.stated_L_df:g} vs a lower "
               f"bound {rep.sampled_L_df:.4g}, L_g = {rep.stated_L_g:g} vs {rep.sampled_L_g:.4g}): every guarantee "
               "would be void")
        if not allow:
            raise AssumptionRefutedError(msg + "; fix L_df/L_g (see `prts-verify lipschitz`) or pass --allow-unproved")
        say(f"WARNING: {msg}; running anyway (--allow-unproved)")
    elif not rep.proven:
        say(f"warning: L_df = {rep.stated_L_df:g}, L_g = {rep.stated_L_g:g} are not proved on the state box "
            "(not refuted either; see `prts-verify lipschitz`)")
    return {"constants": status, "allow_unproved": bool(allow)}


# ----------------------------------------------------------------------------- progress
@contextmanager
def heartbeat(label: str, estimate_s: float | None = None, *, every: float = 5.0,
              stream: Any = None) -> Iterator[None]:
    """Print ``label: N s elapsed, about M s left`` every ``every`` seconds while the block runs.

    For the batch computations that have no progress hook of their own (the whole ground truth is
    one vectorized call); on a terminal and in a log file alike, to stderr so that ``--json``-less
    stdout stays the result.

    Parameters
    ----------
    label : str
        What is running.
    estimate_s : float, optional
        Expected duration in seconds (adds the "about M s left" part).
    every : float
        Seconds between lines.
    stream : file, optional
        Where to print (default ``sys.stderr``).
    """
    out = stream if stream is not None else sys.stderr
    stop = threading.Event()
    t0 = time.perf_counter()

    def run() -> None:
        while not stop.wait(every):
            el = time.perf_counter() - t0
            if estimate_s is not None and estimate_s > el:
                left = f", about {estimate_s - el:.0f} s left (estimate)"
            elif estimate_s is not None:
                left = ", past the estimate"
            else:
                left = ""
            print(f"  {label}: {el:.0f} s elapsed{left}", file=out, flush=True)

    th = threading.Thread(target=run, daemon=True)
    th.start()
    try:
        yield
    finally:
        stop.set()
        th.join(timeout=1.0)


#: The planners of ``--planner`` (``PlannerKind``'s values, kept equal by a test: the parser is
#: built without importing the planners).
PLANNER_NAMES: tuple[str, ...] = ("cautious", "informed", "recoverable", "paper")

#: The generated-world families (prts_verify.problems.generate.FAMILIES), named here so that building
#: the parser imports no problem loader (sympy); a test keeps the two equal.
GENERATED_FAMILIES: tuple[str, ...] = ("barrier", "sink", "corridor", "vortex_ring", "fading", "limit_cycle", "shear",
                                       "mixture", "box3d")


# ----------------------------------------------------------------------------- shared by the commands
def write_json(path: str | None, payload: dict, *, records: tuple[str, ...] = ()) -> None:
    """Write ``payload`` (with the ``schema`` key) as JSON to ``path`` (``None`` or empty: nothing),
    written then renamed so that an interrupted write leaves no half file; a special file
    (``/dev/stdout``) is written in place.

    The lists named in ``records`` (one record per edge or verdict) are written one compact record
    per line: the file stays readable line by line, ``grep``-able, and about 40 % smaller than
    indenting every field (a per-edge file of a large grid runs to tens of megabytes otherwise).
    """
    if path:
        p = Path(path)
        payload = {"schema": JSON_SCHEMA, **payload}
        text = dumps_records(payload, records)
        if p.exists() and not p.is_file():  # /dev/stdout and the like
            write_text_checked(p, text, what=str(p))
            return
        p.parent.mkdir(parents=True, exist_ok=True)
        # write then rename: an interrupted write never leaves half a JSON file behind
        tmp = p.with_name(p.name + ".part")
        write_text_checked(tmp, text, what=str(p))
        tmp.replace(p)
        print(f"wrote {p}")


def dumps_records(payload: dict, records: tuple[str, ...] = ()) -> str:
    """``payload`` as JSON text: indented, except that each list named in ``records`` has one
    compact record per line (the same JSON value either way).

    Parameters
    ----------
    payload : dict
        The document.
    records : tuple of str
        Top-level keys whose lists are written a record per line.
    """
    if not any(k in payload for k in records):
        return json.dumps(payload, indent=2, default=json_default) + "\n"
    parts = []
    for k, v in payload.items():
        key = json.dumps(k)
        if k in records and isinstance(v, list):
            rows = ",\n".join("    " + json.dumps(r, separators=(", ", ": "), default=json_default) for r in v)
            parts.append(f"  {key}: [\n{rows}\n  ]" if v else f"  {key}: []")
        else:
            parts.append(f"  {key}: " + json.dumps(v, indent=2, default=json_default).replace("\n", "\n  "))
    return "{\n" + ",\n".join(parts) + "\n}\n"


def json_default(obj: object) -> object:
    """``json.dumps``'s ``default``: numpy arrays and scalars and tuples ``obj`` as JSON values."""
    import numpy as np

    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, tuple):
        return list(obj)
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")



def domain_box(problem) -> tuple[list[float], list[float]]:
    """The state box of ``problem``'s partition as two float lists (lower, upper)."""
    lo, hi = problem.partition.domain.box_float
    return lo.tolist(), hi.tolist()


def refuse_mujoco_only(args: argparse.Namespace, names: tuple[str, ...]) -> None:
    """Options of the MuJoCo world given with ``--env ode`` would do nothing: say so, run nothing
    (``args``: the parsed command line; ``names``: its attributes that only the MuJoCo world reads)."""
    if args.env == "mujoco":
        return
    given = [n for n in names if getattr(args, n) not in (None, False)]
    if given:
        flags = ", ".join("--" + n.replace("_", "-") for n in given)
        raise OptionError(f"{flags}: only with --env mujoco (the ODE world integrates the file's f, g; "
                          "it has no terrain, robot or probe)")



def csv_choice(value: str, allowed: tuple[str, ...], name: str) -> tuple[str, ...]:
    """argparse type: ``value`` as a comma-separated subset of ``allowed``, each value once
    (``name``: the option, for the message)."""
    # each axis value once: "pwa,pwa" would run every mission twice under one name
    items = tuple(dict.fromkeys(v.strip() for v in value.split(",") if v.strip()))
    bad = [v for v in items if v not in allowed]
    if bad or not items:
        raise argparse.ArgumentTypeError(f"--{name}: expected a comma-separated subset of {', '.join(allowed)}, got {value!r}")
    return items



def load_problem_lazily(source: str):  # -> Problem
    """``load_problem(source)``, imported when a command runs (the loader pulls in sympy, and
    building the parser for ``--help`` should not wait for it)."""
    # imported when a command runs, not when the parser is built: the loader pulls in sympy,
    # and `prts-verify --help` should not wait for it
    from prts_verify.problems import load_problem

    return load_problem(source)


