"""Parallel sweeps write exactly what serial sweeps write."""

import pandas as pd

from nlp.case import parse_case
from nlp.execute import run_sweep

CASE = {
    "name": "par",
    "particle": {"reduced_area": [1.0, 0.8], "stiffness_ratio": ["rigid"]},
    "membrane": {"tension": [1.0, 2.0]},
    "wrapping": {"f_step": 0.1},
    "numerics": {"modes": 12},
}


def test_process_pool_matches_serial():
    case = parse_case(CASE)
    serial = run_sweep(case, None, workers=1)
    parallel = run_sweep(case, None, workers=2)
    assert [r.point for r in parallel] == case.sweep() == \
        [r.point for r in serial]
    for a, b in zip(serial, parallel, strict=True):
        cols = [c for c in a.table.columns if c != "solve_s"]   # wall times differ
        pd.testing.assert_frame_equal(a.table[cols], b.table[cols])
        pd.testing.assert_frame_equal(a.shapes, b.shapes)
