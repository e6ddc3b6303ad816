"""One text of the s-window: every artefact of a report states the window the study gives, exactly."""

from __future__ import annotations

import csv
import json
import re
import shutil

import numpy as np
import pytest
import yaml

from pipeline.report import table as T
from pipeline.report.write import report_study
from pipeline.study.study import load_study

from tests.pipeline.conftest import REPO, SMOKE

#: A window written as the text does: "[lo, hi]" with decimal numbers.
WINDOW_RE = re.compile(r"\[\d+(?:\.\d+)?, \d+(?:\.\d+)?\]")


@pytest.mark.parametrize(("window", "decimals", "text"), [
    ((2.35, 6.0), 1, "[2.35, 6.00]"),  # more decimals than the grid's where the window needs them
    ((2.35, 6.0), 2, "[2.35, 6.00]"),
    ((2.0, 6.0), 0, "[2, 6]"),
    ((0.125, 1.5), 2, "[0.125, 1.500]"),
])
def test_window_text_is_exact(window, decimals, text):
    assert T.window_text(window, decimals) == text
    lo, hi = (float(x) for x in text.strip("[]").split(", "))
    assert (lo, hi) == window


def test_table1_writers_agree_on_a_window_finer_than_the_grid():
    s = np.round(np.arange(2.0, 2.61, 0.1), 1)
    periodic = np.zeros((1, 1, s.size), dtype=bool)
    periodic[0, 0, 4:] = True
    tab = T.table1(s, np.array([0.05]), np.array([3.0]), periodic, (2.35, 6.0))
    assert tab.decimals == 1
    assert "[2.35, 6.00]" in T.table1_markdown(tab).splitlines()[0]
    assert "[2.35, 6.00]" in T.table1_latex(tab).splitlines()[0]
    assert next(csv.reader(T.table1_csv(tab).splitlines()))[0] == "zeta0 (s in [2.35, 6.00])"
    assert json.loads(T.table1_json(tab))["s_window"] == [2.35, 6.0]


def _windows(text: str) -> set[str]:
    return set(WINDOW_RE.findall(text))


def test_every_artefact_of_one_report_states_the_same_window(smoke_run, tmp_path):
    """A window with more decimals than the grid (step 0.3) and a published table: md, tex, csv, html,
    json, the layers and the comparison all give the study's window, and the comparison the table's."""
    copy = tmp_path / "copy"
    shutil.copytree(smoke_run, copy)
    data = yaml.safe_load(SMOKE.read_text())
    data["report"] = {"s_window": [2.35, 4.7], "published": str(REPO / "jobs" / "paper-table1.json")}
    study_file = tmp_path / "window.yaml"
    study_file.write_text(yaml.safe_dump(data))
    report_study(copy, load_study(study_file))
    study_w, published_w = "[2.35, 4.70]", "[2.35, 6.00]"

    for name in ("table1.md", "table1.tex", "table1.csv", "table1_layers.md", "table1_layers.tex",
                 "table1_layers.csv"):
        assert _windows((copy / name).read_text(encoding="utf-8")) == {study_w}, name
    compare = [line for line in (copy / "compare.md").read_text(encoding="utf-8").splitlines()
               if not line.startswith("Published: ")]  # that line quotes the published table's own source text
    assert _windows("\n".join(compare)) == {published_w}
    page = (copy / "index.html").read_text(encoding="utf-8")
    assert _windows(page) == {study_w, published_w}
    assert f"Table 1: periodic ranges of s in {study_w}</h2>" in page
    assert f"Jaccard index over grid points of s in {published_w}" in page

    assert json.loads((copy / "table1.json").read_text())["s_window"] == [2.35, 4.7]
    layers = json.loads((copy / "table1_layers.json").read_text())["tables"]
    assert layers and all(t["s_window"] == [2.35, 4.7] for t in layers)
    assert json.loads((copy / "compare.json").read_text())["s_window"] == [2.35, 6.0]
