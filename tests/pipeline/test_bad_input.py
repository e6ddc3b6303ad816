"""Bad input is refused cleanly: exit code 2, one line naming the field, the value and
what is allowed, no traceback, and nothing written (or an existing store left
byte for byte as it was).

Every case runs the real ``rotorpipe`` console script in a subprocess on a
study file derived from jobs/smoke.yaml.
"""

from __future__ import annotations

import copy
import hashlib
import os
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml

from pipeline.execute.cluster import CONNECT_TIMEOUT_S
from pipeline.study.schema import MAX_REFINED_STEPS_PER_REV

ROTORPIPE = Path(sys.executable).parent / "rotorpipe"
SMOKE = Path(__file__).resolve().parents[2] / "jobs" / "smoke.yaml"
#: A narrow terminal: a message that rich wraps shows up as several lines.
COLUMNS = "60"
#: Upper bound for a refusal that does not start a cluster (imports and validation only).
QUICK_TIMEOUT_S = 60
#: Upper bound for ``--scheduler`` at an address where nothing listens, beyond the
#: connect timeout and the start-up (imports) that a malformed address, refused at
#: the same point without connecting, takes in the same moment on the same machine.
SCHEDULER_MARGIN_S = 15.0
#: Hang guard for the scheduler cases.
SCHEDULER_HANG_S = 4 * (CONNECT_TIMEOUT_S + 20)
#: A local TCP port bound for the whole session but never listening: a connection is
#: refused at once, and no other process can take the port (unlike a fixed port number).
_DEAD_SOCKET = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
_DEAD_SOCKET.bind(("127.0.0.1", 0))
DEAD_ADDRESS = f"127.0.0.1:{_DEAD_SOCKET.getsockname()[1]}"


# --------------------------------------------------------------------------- helpers


def smoke() -> dict[str, Any]:
    return yaml.safe_load(SMOKE.read_text(encoding="utf-8"))


def cli(*args: str | Path, cwd: Path, timeout: float = QUICK_TIMEOUT_S,
        prefix: tuple[str, ...] = ()) -> subprocess.CompletedProcess:
    env = {**os.environ, "COLUMNS": COLUMNS, "NO_COLOR": "1", "TERM": "dumb"}
    return subprocess.run([*prefix, str(ROTORPIPE), *map(str, args)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


#: Runs a command with one directory ($RO) bind-mounted read-only onto itself, in a
#: private mount namespace: the file system refuses writes even to root, and nothing
#: outside the command sees the mount.
READ_ONLY_MOUNT = ('mount --bind "$RO" "$RO" && mount -o remount,bind,ro "$RO" '
                   '&& ! touch "$RO/.probe" 2>/dev/null && exec "$@"')


def read_only_prefix(ro: Path) -> tuple[str, ...]:
    """Command prefix that makes ``ro`` unwritable for the command, even for root.

    Without privileges a 0o555 directory is enough (no prefix). As root, where
    permissions are ignored, a read-only bind mount in a private mount namespace
    (``unshare -m``) does it; the test is skipped only where that is not allowed.
    """
    probe = ro / "probe"
    try:
        probe.mkdir()
    except PermissionError:
        return ()
    probe.rmdir()
    prefix = ("unshare", "-m", "--propagation", "private", "env", f"RO={ro}", "sh", "-c", READ_ONLY_MOUNT, "sh")
    try:
        ok = subprocess.run([*prefix, "true"], capture_output=True, timeout=30).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        ok = False
    if not ok:
        pytest.skip("running as root without the right to unshare a mount namespace: a read-only "
                    "directory cannot be made here; out-below-a-file covers an unwritable --out")
    return prefix


def describe(proc: subprocess.CompletedProcess) -> str:
    return f"exit {proc.returncode}\n--- stdout\n{proc.stdout}\n--- stderr\n{proc.stderr}"


def snapshot(root: Path) -> dict[str, str]:
    """Every path under ``root``: SHA-256 for files, 'dir' for directories."""
    out = {}
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root).as_posix()
        out[rel] = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
    return out


def assert_refused(proc: subprocess.CompletedProcess, expect: tuple[str, ...], *, one_line: bool = True) -> str:
    """Exit 2, no traceback, nothing on stdout, one 'error:' line containing every ``expect``."""
    text = proc.stdout + proc.stderr
    assert "Traceback" not in text, describe(proc)
    assert proc.returncode == 2, describe(proc)
    assert proc.stdout.strip() == "", describe(proc)
    message = proc.stderr.strip()
    assert message, describe(proc)
    if one_line:
        assert len(message.splitlines()) == 1, "refusal is not one line:\n" + describe(proc)
        assert message.startswith("error: "), describe(proc)
    for word in expect:
        assert word in message, f"{word!r} missing from the message:\n{message}"
    return message


# --------------------------------------------------------------------------- the cases


Mutation = Callable[[dict[str, Any]], Any]


@dataclass(frozen=True)
class Case:
    """One bad input.

    study : a mutation of the smoke study (returns a replacement, or None after
        changing it in place), or raw YAML text, or None for a missing file.
    args : extra command-line arguments.
    out : what --out is ("fresh": tmp/out, not there yet; "file": a regular file;
        "under-file": a path below a regular file; "read-only": inside a 0o555 directory, made
        read-only by a bind mount where the tests run as root, see :func:`read_only_prefix`).
    """

    study: Mutation | str | None
    expect: tuple[str, ...]
    command: str = "run"
    args: tuple[str, ...] = ()
    out: str = "fresh"


def setv(path: str, value: Any) -> Mutation:
    """Set a dotted key (creating sections on the way)."""
    *parents, last = path.split(".")

    def mutate(d):
        for k in parents:
            d = d.setdefault(k, {})
        d[last] = value

    return mutate


def delete(path: str) -> Mutation:
    *parents, last = path.split(".")

    def mutate(d):
        for k in parents:
            d = d[k]
        del d[last]

    return mutate


def eps(value: float) -> Mutation:
    state = [0.0] * 8 + [value, 0.0]
    return setv("initial_state", state)


def fine_s_grid(steps_per_rev: int) -> Mutation:
    """s from 0.05 (where RK4 needs the most steps) with the smoke figures still on the grid."""
    def mutate(d):
        d["grid"]["s"] = {"start": 0.05, "stop": 4.7, "step": 0.05}
        d["numerics"]["steps_per_rev"] = steps_per_rev

    return mutate


HUGE = setv("numerics.transient_revs", 10_000_000)  # 30 points x 6e9 steps: 1.8e11 > 1e11
#: Fewest steps per revolution at s = 0.05 for the default model, worked out by hand:
#: housing and disk on a rigid journal have squared frequencies (times s^2) that are the
#: eigenvalues of [[1, -1], [-1/(2 Pm), (Pk + 1/2)/Pm]] = [[1, -1], [-2.5, 5]]: 3 +- sqrt(6.5),
#: so w_max = sqrt(5.5495) / 0.05 = 47.11 per radian of tau, and h w_max <= 2.7 (RK4 on the
#: imaginary axis, with margin) needs 2 pi 47.11 / 2.7 = 109.6 -> 110 steps.
RK4_MIN_AT_005 = 110
SMOKE_TEXT = SMOKE.read_text(encoding="utf-8")

CASES = [
    # --- YAML itself
    pytest.param(Case("name: smoke\ngrid:\n  zeta0: [0.05\n  p: [1]\n", ("YAML syntax error", "line 4")),
                 id="yaml-syntax-error"),
    pytest.param(Case(SMOKE_TEXT + "name: again\n", ("duplicate key 'name'", "line 15", "once")),
                 id="yaml-duplicate-key"),
    pytest.param(Case("? [a, b]\n: 1\n", ("['a', 'b']", "line 1", "plain names")), id="yaml-unhashable-key"),
    pytest.param(Case(lambda d: [d], ("mapping", "list")), id="study-is-a-list"),
    pytest.param(Case("", ("empty", "mapping")), id="study-is-empty"),
    pytest.param(Case(None, ("no-such-study.yaml", "does not exist")), id="study-file-missing"),
    # --- keys
    pytest.param(Case(setv("colour", "red"), ("colour", "unknown key", "allowed here", "grid", "numerics")),
                 id="unknown-top-level-key"),
    pytest.param(Case(setv("numerics.steps", 600), ("numerics.steps", "unknown key", "steps_per_rev")),
                 id="unknown-nested-key"),
    pytest.param(Case(delete("grid"), ("grid", "required key is missing")), id="missing-grid"),
    pytest.param(Case(delete("name"), ("name", "required key is missing")), id="missing-name"),
    pytest.param(Case(delete("grid.p"), ("grid.p", "required key is missing")), id="missing-grid-p"),
    # --- types
    pytest.param(Case(setv("grid.zeta0", "abc"), ("grid.zeta0", "'abc'", "list of numbers")),
                 id="zeta0-string"),
    pytest.param(Case(setv("numerics.steps_per_rev", 600.5), ("numerics.steps_per_rev", "600.5", "integer")),
                 id="steps_per_rev-float"),
    pytest.param(Case(setv("numerics.steps_per_rev", True), ("numerics.steps_per_rev", "True", "integer")),
                 id="steps_per_rev-bool"),
    pytest.param(Case(setv("numerics.record_revs", "100"), ("numerics.record_revs", "'100'", "integer", "quotes")),
                 id="record_revs-string"),
    pytest.param(Case(setv("grid.s", [0.5, "x"]), ("grid.s[1]", "'x'", "must be a number")),
                 id="s-list-with-text"),
    pytest.param(Case(setv("grid.s", "abc"), ("grid.s", "'abc'", "{start, stop, step}", "list of numbers")),
                 id="s-string"),
    pytest.param(Case("name: smoke\ngrid: {zeta0: [0.05], p: [1], s: {start: 0.5, stop: 4.7, step: 1e-1}}\n",
                      ("grid.s.step", "'1e-1'", "must be a number", "write 1.0e-1")), id="s-step-yaml-text-exponent"),
    pytest.param(Case(setv("grid", 5), ("grid", "5", "mapping", "zeta0")), id="grid-not-a-mapping"),
    pytest.param(Case(setv("name", 123), ("name", "123", "string")), id="name-number"),
    # --- values
    pytest.param(Case(setv("grid.p", [1, 0]), ("grid.p[1]", "0.0", "must be > 0")), id="p-zero"),
    pytest.param(Case(setv("grid.p", [-1]), ("grid.p[0]", "-1", "must be > 0")), id="p-negative"),
    pytest.param(Case(setv("grid.zeta0", [-0.1]), ("grid.zeta0[0]", "-0.1", "must be >= 0")),
                 id="zeta0-negative"),
    pytest.param(Case(setv("grid.s.start", 0), ("grid.s.start", "0", "must be > 0")), id="s-start-zero"),
    pytest.param(Case(setv("grid.s.start", -0.5), ("grid.s.start", "-0.5", "must be > 0")),
                 id="s-start-negative"),
    pytest.param(Case(setv("grid.s.step", 0), ("grid.s.step", "0", "must be > 0")), id="s-step-zero"),
    pytest.param(Case(setv("grid.s.step", -0.3), ("grid.s.step", "-0.3", "must be > 0")), id="s-step-negative"),
    pytest.param(Case(setv("grid.s.stop", 0.2), ("grid.s.stop", "0.2", "must be >= grid.s.start", "0.5")),
                 id="s-stop-below-start"),
    pytest.param(Case(setv("grid.s.step", 1e-7), ("grid.s", "points", "at most", "larger step")),
                 id="s-grid-too-many-points"),
    pytest.param(Case(HUGE, ("grid", "RK4 steps", "exceeds", "--force")), id="grid-too-large"),
    pytest.param(Case(HUGE, ("grid", "RK4 steps", "exceeds", "--force"), command="plan"),
                 id="plan-grid-too-large"),
    pytest.param(Case(setv("grid.zeta0", []), ("grid.zeta0", "[]", "at least 1 value")), id="zeta0-empty"),
    pytest.param(Case(setv("grid.p", [1, 1]), ("grid.p[1]", "1.0", "duplicate")), id="p-duplicate"),
    pytest.param(Case(fine_s_grid(20), ("numerics.steps_per_rev", "20", f"must be >= {RK4_MIN_AT_005}",
                                        "RK4", "s = 0.05")), id="steps_per_rev-unstable"),
    pytest.param(Case(setv("numerics.record_revs", 0), ("numerics.record_revs", "0", "must be >= 1")),
                 id="record_revs-zero"),
    pytest.param(Case(setv("numerics.transient_revs", -1), ("numerics.transient_revs", "-1", "must be >= 0")),
                 id="transient_revs-negative"),
    pytest.param(Case(setv("numerics.max_steps_per_rev", 300), ("numerics.max_steps_per_rev", "300",
                                                                "must be >= numerics.steps_per_rev", "600")),
                 id="max_steps_per_rev-below-steps_per_rev"),
    pytest.param(Case(setv("numerics.max_steps_per_rev", 10**8), ("numerics.max_steps_per_rev", "100000000",
                                                                  f"<= {MAX_REFINED_STEPS_PER_REV}")),
                 id="max_steps_per_rev-too-large"),
    pytest.param(Case(setv("numerics.max_steps_per_rev", 1.5e4), ("numerics.max_steps_per_rev", "15000.0",
                                                                  "integer")),
                 id="max_steps_per_rev-float"),
    pytest.param(Case(setv("numerics.tolerance", 0), ("numerics.tolerance", "0", "must be > 0")),
                 id="tolerance-zero"),
    pytest.param(Case(setv("numerics.tolerance", -1e-4), ("numerics.tolerance", "-0.0001", "must be > 0")),
                 id="tolerance-negative"),
    pytest.param(Case(setv("numerics.tolerance", "1e-4"), ("numerics.tolerance", "'1e-4'", "number")),
                 id="tolerance-string"),
    pytest.param(Case(setv("numerics.after_divergence", "restart"), ("numerics.after_divergence", "'restart'",
                                                                     "'continue'", "'initial'")),
                 id="after_divergence-unknown"),
    pytest.param(Case(setv("initial_state", [0.1, 0.2, 0.3]), ("initial_state", "3 values", "10 numbers")),
                 id="initial_state-short"),
    pytest.param(Case(setv("initial_state", "resting"), ("initial_state", "'resting'", "'static'")),
                 id="initial_state-unknown-word"),
    pytest.param(Case(eps(1.5), ("initial_state", "eps", "1.5", "(0, 1)")), id="initial_state-eps-above-1"),
    pytest.param(Case(eps(0.0), ("initial_state", "eps", "0.0", "(0, 1)")), id="initial_state-eps-zero"),
    pytest.param(Case(setv("grid.zeta0", [float("nan")]), ("grid.zeta0[0]", "nan", "finite")), id="zeta0-nan"),
    pytest.param(Case(setv("grid.zeta0", [0.05, float("inf")]), ("grid.zeta0[1]", "inf", "finite")),
                 id="zeta0-inf"),
    pytest.param(Case(setv("model.b", float("inf")), ("model.b", "inf", "finite")), id="model-b-inf"),
    pytest.param(Case(setv("report.s_window", [4.7, 2.3]), ("report.s_window", "4.7", "<=")),
                 id="s_window-reversed"),
    pytest.param(Case(setv("report.s_window", [2.3]), ("report.s_window", "[2.3]", "two numbers, low then high")),
                 id="s_window-one-value"),
    pytest.param(Case(setv("execution.cluster.kind", "kubernetes"),
                      ("execution.cluster.kind", "'kubernetes'", "must be one of", "local", "slurm")),
                 id="cluster-kind-unknown"),
    pytest.param(Case(setv("figures.detail.s", [0.51]), ("figures.detail.s[0]", "0.51", "not on the grid",
                                                         "nearest", "0.5")), id="figure-point-off-grid"),
    # --- census and its settings
    pytest.param(Case(setv("census.directions", ["down"]), ("census.directions", "['down']", "'up'")),
                 id="census-without-up"),
    pytest.param(Case(setv("census.directions", ["up", "sideways"]), ("census.directions", "sideways")),
                 id="census-direction-unknown"),
    pytest.param(Case(setv("census.ensemble.size", -1), ("census.ensemble.size", "-1", ">= 0")),
                 id="census-ensemble-negative"),
    pytest.param(Case(setv("census.box.eps_range", [0.5, 1.0]), ("census.box", "eps_range", "0 < lo < hi < 1")),
                 id="census-box-eps-at-the-wall"),
    pytest.param(Case(setv("census.seeds", 3), ("census.seeds", "unknown")), id="census-unknown-key"),
    # --- orbits
    pytest.param(Case(setv("orbits.periods", [1, 3]), ("orbits.periods", "[1, 3]", "must list 1 and optionally 2")),
                 id="orbits-period-3"),
    pytest.param(Case(setv("orbits.periods", [2]), ("orbits.periods", "[2]", "must list 1")), id="orbits-without-1"),
    pytest.param(Case(setv("orbits.s_range", [0.9, 0.3]), ("orbits.s_range", "[0.9, 0.3]", "0 < s_start < s_end")),
                 id="orbits-s-range-reversed"),
    pytest.param(Case(setv("orbits", {"steps_per_rev": 1200, "max_steps_per_rev": 600}),
                      ("orbits.max_steps_per_rev", "600", ">= steps_per_rev")), id="orbits-max-below-steps"),
    pytest.param(Case(setv("orbits.tolerance", 1e-9), ("orbits.tolerance", "unknown")), id="orbits-unknown-key"),
    pytest.param(Case(setv("orbits.chart", {"zeta0_range": [0.3, 0.005]}),
                      ("orbits.chart.zeta0_range", "[0.3, 0.005]", "0 < zeta0_min < zeta0_max")),
                 id="chart-zeta0-range-reversed"),
    pytest.param(Case(setv("orbits.chart", {"zeta0_range": [0.01, 0.1], "max_step": 0.5}),
                      ("orbits.chart.max_step", "0.5", "at most the zeta0 range's width")), id="chart-step-too-large"),
    pytest.param(Case(setv("orbits.chart", {"max_step": -0.01}), ("orbits.chart.max_step", "-0.01", "> 0")),
                 id="chart-step-negative"),
    pytest.param(Case(setv("orbits.chart", {"step": 0.01}), ("orbits.chart.step", "unknown")), id="chart-unknown-key"),
    pytest.param(Case(setv("classify.band_fraction", 1.5), ("classify.band_fraction", "1.5", "(0, 1)")),
                 id="band-fraction-out-of-range"),
    pytest.param(Case(setv("report.published", "no-such-table.json"), ("report.published", "no-such-table.json",
                                                                       "no such file",
                                                                       "study file's folder")),
                 id="published-table-missing"),
    pytest.param(Case(setv("name", "a/b"), ("name", "'a/b'", "letters, digits")), id="name-with-slash"),
    pytest.param(Case(setv("name", "[/]"), ("name", "'[/]'", "letters, digits")), id="name-markup-closing-tag"),
    pytest.param(Case(setv("name", "[red]x"), ("name", "'[red]x'", "letters, digits")), id="name-markup-style"),
    # --- flags and the output directory
    pytest.param(Case(lambda d: None, ("is a file", "out.txt", "directory"), out="file"), id="out-is-a-file"),
    pytest.param(Case(lambda d: None, ("cannot be written", "not-a-dir", "another --out"), out="under-file"),
                 id="out-below-a-file"),
    pytest.param(Case(lambda d: None, ("cannot be written", "read-only", "another --out"), out="read-only"),
                 id="out-in-read-only-dir"),
    pytest.param(Case(lambda d: None, ("--workers", "0", ">= 1"), args=("--workers", "0")), id="workers-zero"),
]


def make_study(case: Case, tmp_path: Path) -> Path:
    path = tmp_path / "study.yaml"
    if case.study is None:
        return tmp_path / "no-such-study.yaml"
    if isinstance(case.study, str):
        path.write_text(case.study, encoding="utf-8")
        return path
    data = copy.deepcopy(smoke())
    replaced = case.study(data)
    path.write_text(yaml.safe_dump(replaced if replaced is not None else data, sort_keys=False), encoding="utf-8")
    return path


def make_out(kind: str, tmp_path: Path) -> Path:
    if kind == "fresh":
        return tmp_path / "out"
    if kind == "file":
        f = tmp_path / "out.txt"
        f.write_text("not a directory\n")
        return f
    if kind == "under-file":
        f = tmp_path / "not-a-dir"
        f.write_text("a regular file\n")
        return f / "out"
    if kind == "read-only":
        ro = tmp_path / "read-only"
        ro.mkdir()
        ro.chmod(0o555)
        return ro / "out"
    raise AssertionError(kind)


@dataclass(frozen=True)
class Outcome:
    """What one refused command did: its process (None if it hung), wall time, and the files around it."""

    proc: subprocess.CompletedProcess | None
    seconds: float
    before: dict[str, str]
    after: dict[str, str]
    out: Path
    skip: str | None = None


def attempt(case: Case, root: Path, timeout: float = QUICK_TIMEOUT_S) -> Outcome:
    """Write the case's files under ``root``, run the command there, and record what happened."""
    root.mkdir(parents=True)
    study = make_study(case, root)
    out = make_out(case.out, root)
    try:
        prefix = read_only_prefix(out.parent) if case.out == "read-only" else ()
    except pytest.skip.Exception as exc:
        return Outcome(None, 0.0, {}, {}, root, skip=str(exc))
    args = [case.command, study, *(["--out", out] if case.command == "run" else []), *case.args]
    before = snapshot(root)
    t0 = time.monotonic()
    try:
        proc = cli(*args, cwd=root, timeout=timeout, prefix=prefix)
    except subprocess.TimeoutExpired:
        proc = None
    finally:
        if case.out == "read-only":
            (root / "read-only").chmod(0o755)
    return Outcome(proc, time.monotonic() - t0, before, snapshot(root), out)


def attempt_on_store(case: Case, root: Path, out: Path) -> Outcome:
    """Run the case with --out at an existing output; before/after are of its store.zarr."""
    root.mkdir(parents=True)
    study = make_study(case, root)
    store = out / "store.zarr"
    before = snapshot(store)
    t0 = time.monotonic()
    try:
        proc = cli("run", study, "--out", out, *case.args, cwd=root)
    except subprocess.TimeoutExpired:
        proc = None
    return Outcome(proc, time.monotonic() - t0, before, snapshot(store), out)


def finished_smoke(root: Path, smoke_run: Path) -> Path:
    """A copy of the session's finished smoke run (tests/pipeline/conftest.py) under ``root``; its
    output directory (store, tables, figures, manifest), which the refusals below must leave alone."""
    root.mkdir(parents=True)
    out = root / "out"
    shutil.copytree(smoke_run, out)
    assert (out / "store.zarr" / "zarr.json").is_file()
    return out


SCHEDULER_CASES = [
    pytest.param(Case(lambda d: None, ("scheduler", f"tcp://{DEAD_ADDRESS}", "within"),
                      args=("--scheduler", f"tcp://{DEAD_ADDRESS}")), id="nothing-listens"),
    pytest.param(Case(lambda d: None, ("--scheduler", "'notaurl'", "tcp://HOST:"), args=("--scheduler", "notaurl")),
                 id="no-port"),
    pytest.param(Case(lambda d: None, ("--scheduler", f"'foo://{DEAD_ADDRESS}'", "tcp://HOST:"),
                      args=("--scheduler", f"foo://{DEAD_ADDRESS}")), id="unknown-scheme"),
]

#: Bad studies and flags pointed at a finished store (--out is the smoke run's output).
STORE_CASES = [
    pytest.param(Case(setv("numerics.steps", 600), ("numerics.steps", "unknown key")), id="unknown-key"),
    pytest.param(Case("name: smoke\ngrid: [\n", ("YAML syntax error", "line")), id="yaml-syntax-error"),
    pytest.param(Case(setv("grid.p", [1, 1]), ("grid.p[1]", "duplicate")), id="p-duplicate"),
    pytest.param(Case(setv("grid.zeta0", [float("nan")]), ("grid.zeta0[0]", "nan", "finite")), id="zeta0-nan"),
    pytest.param(Case(setv("numerics.record_revs", 0), ("numerics.record_revs", "0", ">= 1")),
                 id="record_revs-zero"),
    pytest.param(Case(setv("execution.cluster.kind", "kubernetes"), ("execution.cluster.kind", "'kubernetes'")),
                 id="cluster-kind-unknown"),
    pytest.param(Case(setv("numerics.record_revs", 25), ("different study", "numerics.record_revs", "24", "25",
                                                         "--overwrite")), id="valid-but-different-study"),
    pytest.param(Case(lambda d: None, ("--workers",), args=("--workers", "0")), id="workers-zero"),
]

#: Subprocesses run at once: the refusals are short and mostly start-up, and the
#: scheduler cases mostly wait, so overlapping them keeps the module fast.
PARALLEL = max(4, 2 * (os.cpu_count() or 1))


@dataclass(frozen=True)
class Outcomes:
    cases: dict[str, Outcome]
    scheduler: dict[str, Outcome]
    store: dict[str, Outcome]
    finished: Path
    finished_before: dict[str, str]
    plan_force: Outcome


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory, smoke_run) -> Outcomes:
    """Every command of this module run once, concurrently; the tests below judge the results.

    The finished store is a copy of the session's smoke run. The scheduler cases run last,
    among themselves only, because they are timed against each other.
    """
    from concurrent.futures import ThreadPoolExecutor

    base = tmp_path_factory.mktemp("bad-input")
    finished = finished_smoke(base / "finished", smoke_run)
    finished_before = snapshot(finished)
    with ThreadPoolExecutor(max_workers=PARALLEL) as pool:
        cases = {p.id: pool.submit(attempt, p.values[0], base / "cases" / p.id) for p in CASES}
        plan_force = pool.submit(attempt, Case(HUGE, (), command="plan", args=("--force",)), base / "plan-force")
        store = {p.id: pool.submit(attempt_on_store, p.values[0], base / "store" / p.id, finished)
                 for p in STORE_CASES}
        cases = {k: f.result() for k, f in cases.items()}
        store = {k: f.result() for k, f in store.items()}
        plan_force = plan_force.result()
        sched = {p.id: pool.submit(attempt, p.values[0], base / "scheduler" / p.id, SCHEDULER_HANG_S)
                 for p in SCHEDULER_CASES}
        sched = {k: f.result() for k, f in sched.items()}
        return Outcomes(cases, sched, store, finished, finished_before, plan_force)


@pytest.mark.parametrize("case", CASES)
def test_bad_input_is_refused(case: Case, outcomes: Outcomes, request) -> None:
    got = outcomes.cases[request.node.callspec.id]
    if got.skip:
        pytest.skip(got.skip)
    assert got.proc is not None, f"hung for more than {QUICK_TIMEOUT_S} s"
    assert_refused(got.proc, case.expect)
    assert got.after == got.before, "a refused run wrote something"


def test_workers_zero_is_refused_before_anything_runs(outcomes: Outcomes) -> None:
    """--workers 0 is refused by rotorpipe itself (not typer's usage box): exit 2, names the option."""
    got = outcomes.cases["workers-zero"]
    assert got.proc is not None
    proc = got.proc
    assert "Traceback" not in proc.stdout + proc.stderr, describe(proc)
    assert proc.returncode == 2, describe(proc)
    assert "--workers" in proc.stderr and "1" in proc.stderr, describe(proc)
    assert got.after == got.before


def test_plan_force_accepts_a_large_grid(outcomes: Outcomes) -> None:
    got = outcomes.plan_force
    assert got.proc is not None
    proc = got.proc
    assert proc.returncode == 0, describe(proc)
    assert "Traceback" not in proc.stdout + proc.stderr
    assert "1.8e+11" in " ".join(proc.stdout.split()), describe(proc)
    assert got.after == got.before, "plan wrote something"


@pytest.mark.parametrize("case", SCHEDULER_CASES)
def test_unusable_scheduler_fails_fast(case: Case, outcomes: Outcomes, request) -> None:
    got = outcomes.scheduler[request.node.callspec.id]
    assert got.proc is not None, f"rotorpipe run {' '.join(case.args)} hung for more than {SCHEDULER_HANG_S:g} s"
    assert_refused(got.proc, case.expect)
    assert got.after == got.before, "a refused run left files behind"
    # timed against the malformed addresses, refused without connecting, run at the same moment
    malformed = [outcomes.scheduler[k].seconds for k in ("no-port", "unknown-scheme")]
    if request.node.callspec.id == "nothing-listens":
        bound = CONNECT_TIMEOUT_S + max(malformed) + SCHEDULER_MARGIN_S
        assert got.seconds < bound, f"took {got.seconds:.1f} s (bound {bound:.1f} s)"
    else:
        # a malformed address is refused without waiting for any connection
        waited = outcomes.scheduler["nothing-listens"].seconds
        assert got.seconds < waited - 0.5 * CONNECT_TIMEOUT_S, (got.seconds, waited)


@pytest.mark.parametrize("case", STORE_CASES)
def test_bad_input_leaves_a_finished_store_untouched(case: Case, outcomes: Outcomes, request) -> None:
    got = outcomes.store[request.node.callspec.id]
    assert "zarr.json" in got.before
    assert got.proc is not None, f"hung for more than {QUICK_TIMEOUT_S} s"
    assert_refused(got.proc, case.expect)
    assert got.after == got.before, "the store changed"


def test_finished_output_is_byte_identical_after_all_refusals(outcomes: Outcomes) -> None:
    """The whole output directory (store, tables, figures, manifest), not just the store."""
    assert snapshot(outcomes.finished) == outcomes.finished_before


#: What a refused study must not import: the kernels' compiler and the machinery of a run. A
#: refusal is then answered in the time of the imports of the command line and the study schema.
HEAVY_PACKAGES = ("numba", "dask", "distributed", "zarr", "matplotlib")
#: The command line run in-process, then the heavy packages it imported printed after its exit code.
IMPORTS_PROBE = """
import sys
heavy = sys.argv.pop(1).split(",")
sys.argv[0] = "rotorpipe"
from pipeline.cli import main
try:
    main()
except SystemExit as exc:
    print("exit", exc.code)
print("imported", *sorted(name for name in heavy if name in sys.modules))
"""


@pytest.mark.parametrize("command", ["run", "plan"])
def test_a_refused_study_imports_no_kernel_dask_zarr_or_matplotlib(command: str, tmp_path: Path) -> None:
    study = tmp_path / "study.yaml"
    mutated = smoke()
    setv("grid.p", [1, 0])(mutated)
    study.write_text(yaml.safe_dump(mutated, sort_keys=False), encoding="utf-8")
    args = [command, str(study), *(["--out", str(tmp_path / "out")] if command == "run" else [])]
    proc = subprocess.run([sys.executable, "-c", IMPORTS_PROBE, ",".join(HEAVY_PACKAGES), *args], cwd=tmp_path,
                          env={**os.environ, "COLUMNS": COLUMNS, "NO_COLOR": "1", "TERM": "dumb"},
                          capture_output=True, text=True, timeout=QUICK_TIMEOUT_S)
    assert "grid.p[1]" in proc.stderr and "must be > 0" in proc.stderr, describe(proc)
    assert proc.stdout.splitlines()[-2:] == ["exit 2", "imported"], describe(proc)
