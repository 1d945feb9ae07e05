"""A sweep on a local Dask cluster writes exactly what a serial run writes."""

import pandas as pd
import pytest

from nlp.case import parse_case
from nlp.execute import run_sweep

distributed = pytest.importorskip("distributed")

CASE = {
    "name": "dask",
    "particle": {"reduced_area": [1.0, 0.8], "stiffness_ratio": ["rigid"]},
    "membrane": {"tension": [1.0, 2.0]},
    "wrapping": {"f_step": 0.1},
    "numerics": {"modes": 12},
}


def test_local_cluster_matches_serial(tmp_path):
    case = parse_case(CASE)
    serial = run_sweep(case, None, workers=1)
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    with cluster, distributed.Client(cluster) as client:
        remote = run_sweep(case, tmp_path / "cache", scheduler=client)
    assert [r.point for r in remote] == [r.point for r in serial]
    for a, b in zip(serial, remote, strict=True):
        cols = [c for c in a.table.columns if c != "solve_s"]
        pd.testing.assert_frame_equal(a.table[cols].reset_index(drop=True),
                                      b.table[cols].reset_index(drop=True))
    # finished profiles are cached and not recomputed
    again = run_sweep(case, tmp_path / "cache", workers=1)
    assert all(r.cached for r in again)


def test_scheduler_address_from_the_case_and_cli(tmp_path):
    import yaml

    from nlp import cli

    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    with cluster:
        data = CASE | {"execution": {"scheduler": cluster.scheduler_address}}
        data["particle"] = {"reduced_area": [1.0], "stiffness_ratio": ["rigid"]}
        path = tmp_path / "c.yaml"
        path.write_text(yaml.safe_dump(data))
        assert cli.main(["run", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    prof = pd.read_csv(tmp_path / "o" / "profiles.csv")
    assert len(prof) > 0 and prof["converged"].all()
