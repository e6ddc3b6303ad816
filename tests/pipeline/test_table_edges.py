"""Table 1 details that mutation testing found unchecked: the window in the Markdown title,
the shape check of a hand-built Table1."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.report import table as T

S_GRID = np.array([float(f"{0.05 * k:.2f}") for k in range(1, 121)])


def test_markdown_title_names_both_window_edges():
    t = T.table1(S_GRID, [0.05], [3.0], np.zeros((1, 1, S_GRID.size), bool), (2.35, 6.0))
    assert T.table1_markdown(t).splitlines()[0] == (
        "Table 1: intervals of s in [2.35, 6.00] where the motion is periodic.")


@pytest.mark.parametrize("rows", [((),), (((2.4, 2.5),),), ((), (), ())], ids=["one-empty", "one-interval", "three"])
def test_table1_refuses_rows_that_do_not_match_p(rows):
    with pytest.raises(ValueError, match="nested 1 x 2 like zeta0 x p"):
        T.Table1((2.35, 6.0), (0.05,), (1.0, 3.0), (rows,), 2)
