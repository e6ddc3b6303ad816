"""Command-line conventions: --version, -h, shell completion, --quiet/--verbose, flag help, cell help."""

from __future__ import annotations

import subprocess
from importlib.metadata import version

from conftest import REPO, ROTORPIPE, TINY, cli_env, describe, flat, run_cli, write_study


def test_version():
    proc = run_cli("--version")
    assert proc.returncode == 0, describe(proc)
    assert proc.stdout.strip() == f"rotorpipe {version('rotorpipe')}"


def test_short_help_on_every_command_and_no_bool_metavar():
    for args in ((), ("plan",), ("run",), ("report",), ("cell",)):
        proc = run_cli(*args, "-h")
        assert proc.returncode == 0, describe(proc)
        assert proc.stdout.startswith("Usage: rotorpipe"), describe(proc)
        assert "<bool>" not in proc.stdout, describe(proc)
    assert "--force" in run_cli("run", "-h").stdout


def test_cell_help_says_the_whole_cell_runs_without_s():
    assert "without --s and --s-range, the whole cell runs" in flat(run_cli("cell", "-h").stdout)


def test_shell_completion_script():
    # Without a shell among its parent processes (a detached or batch run) typer cannot detect
    # one and prints "Shell  not supported"; its own tests' switch makes the option take the
    # shell by name, so the script is checked wherever the suite runs.
    env = {**cli_env(), "_TYPER_COMPLETE_TEST_DISABLE_SHELL_DETECTION": "1"}
    proc = subprocess.run([str(ROTORPIPE), "--show-completion", "bash"], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, describe(proc)
    assert "_ROTORPIPE_COMPLETE" in proc.stdout and "complete -o default -F" in proc.stdout, describe(proc)


def test_quiet_and_verbose_exclude_each_other():
    proc = run_cli("-q", "-v", "plan", "jobs/smoke.yaml")
    assert proc.returncode == 2 and "--quiet and --verbose exclude each other" in proc.stderr, describe(proc)


def test_quiet_run_prints_no_progress(tmp_path):
    study = write_study(tmp_path / "tiny.yaml", TINY)
    proc = run_cli("--quiet", "run", study, "--out", tmp_path / "out", "--workers", "2")
    assert proc.returncode == 0, describe(proc)
    assert "computed 6 segments" in flat(proc.stdout), describe(proc)
    assert "segments to compute" not in proc.stderr and "dashboard" not in proc.stderr, describe(proc)
