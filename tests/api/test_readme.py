"""The Python API page's first example (docs/api.md, linked from the README) runs as written,
from a copy of the repository's layout."""

from __future__ import annotations

import re
import shutil

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import xarray as xr  # noqa: E402

from .conftest import REPO, SMOKE  # noqa: E402


def readme_api_example() -> str:
    """The first Python code block of docs/api.md, the page the README's "Where to go next" links."""
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    assert "](docs/api.md)" in readme.split("\n## Where to go next\n", 1)[1]
    text = (REPO / "docs" / "api.md").read_text(encoding="utf-8")
    assert text.startswith("# Python API\n")
    section = text.split("\n## ", 1)[0]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_readme_example_runs(api_run, tmp_path, monkeypatch, capfd):
    """Run in a directory laid out like the repository, where results/smoke already holds the run.

    So ``rotorpipe.run`` resumes (nothing to compute, report rewritten) and must print nothing itself.
    """
    (tmp_path / "jobs").mkdir()
    shutil.copy(SMOKE, tmp_path / "jobs" / "smoke.yaml")
    shutil.copytree(api_run.out, tmp_path / "results" / "smoke")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    try:
        exec(compile(readme_api_example(), "docs/api.md", "exec"), namespace)  # noqa: S102 - the README's own code
    finally:
        plt.close("all")
    out, err = capfd.readouterr()
    assert out == "0 segments computed, 8 already stored\n"
    assert err == ""
    assert isinstance(namespace["ds"], xr.Dataset)
    assert namespace["ds"].motion.sel(zeta0=0.05, p=1.0, s=0.5).item() == "period-2"
    assert namespace["orbit"].dims == ("step", "var")
    assert (tmp_path / "fig03.png").stat().st_size > 0


def test_readme_is_short_and_its_pages_exist():
    """The README stays a newcomer's page (at most 200 lines) and every page it links exists."""
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    assert len(readme.splitlines()) <= 200
    links = re.findall(r"\]\((docs/[^)#]+)", readme)
    assert {"docs/commands.md", "docs/api.md", "docs/store.md", "docs/faults.md", "docs/scaling.md",
            "docs/numerics.md"} <= set(links)
    assert [link for link in links if not (REPO / link).is_file()] == []


def test_ci_runs_the_readme_test_command():
    """.ci/run calls the tests exactly as the README tells a user to."""
    text = (REPO / "README.md").read_text(encoding="utf-8")
    commands = re.findall(r"(python -m pytest[^\n`]*)", text.split("Install the test extras", 1)[1].split("```", 2)[1])
    assert len(commands) == 1, commands
    ci = [line.strip() for line in (REPO / ".ci" / "run").read_text(encoding="utf-8").splitlines()]
    assert commands[0].strip() in ci, f"{commands[0]!r} is not a line of .ci/run"
