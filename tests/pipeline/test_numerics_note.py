"""The note under Table 1: diverged, unconverged and refined points per cell, from the store's arrays."""

from __future__ import annotations

import numpy as np

from conftest import TINY, study_data
from pipeline.report.numerics_note import numerics_note
from pipeline.study.study import study_from_data
from rotorkernel.status import CONTINUED, DIVERGED, OK


def test_note_lists_each_kind_of_point_per_cell():
    study = study_from_data(study_data(TINY, numerics={"max_steps_per_rev": 800}))  # 2 cells x 9 s
    shape = (1, 2, 9)
    status = np.full(shape, OK, dtype=np.int8)
    steps = np.full(shape, 200, dtype=np.int32)
    err = np.full(shape, 1e-6)
    assert numerics_note(study, status, steps, err) == ""
    status[0, 1, 6], err[0, 1, 6], steps[0, 1, 6] = DIVERGED, np.nan, 800
    status[0, 1, 7] = CONTINUED
    steps[0, 0, 4], steps[0, 0, 5], steps[0, 1, 8] = 400, 800, 400
    err[0, 0, 5] = 3e-4  # kept above the tolerance at the largest step count
    note = numerics_note(study, status, steps, err)
    diverged, unconverged, refined = note.split("\n\n")
    assert diverged.startswith("Diverged points") and "800 per revolution" in diverged
    assert diverged.splitlines()[1:] == ["- zeta0 = 0.05, p = 3: s = 1.00"]
    assert unconverged.startswith("Unconverged points") and unconverged.splitlines()[1:] == \
        ["- zeta0 = 0.05, p = 1: s = 0.80"]
    assert refined.startswith("Refined points") and refined.splitlines()[1:] == [
        "- zeta0 = 0.05, p = 1: 2 points (1 at 400, 1 at 800 steps per revolution): s = 0.50, 0.80",
        "- zeta0 = 0.05, p = 3: 1 points (1 at 400 steps per revolution): s = 1.50"]
    assert note.endswith("\n") and not note.endswith("\n\n")
