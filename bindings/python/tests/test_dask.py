"""#17 item 4: colinear's batches under Dask. The example
(``examples/dask/colinear_dask.py``) runs on a two-worker LocalCluster of
processes: its resections and intersections of DataFrame partitions and its
bag of adjusted projects equal the serial results."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

import colinear

distributed = pytest.importorskip("dask.distributed")
pytest.importorskip("dask.dataframe")

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "dask" / "colinear_dask.py"


def test_the_dask_example_equals_the_serial_results(tmp_path: Path) -> None:
    spec = importlib.util.spec_from_file_location("colinear_dask", EXAMPLE)
    assert spec is not None and spec.loader is not None
    example = importlib.util.module_from_spec(spec)
    sys.modules["colinear_dask"] = example
    spec.loader.exec_module(example)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            # The workers import the example as the test does.
            client.upload_file(str(EXAMPLE))
            r = example.run(client, photos=120, partitions=6, work=tmp_path)
            assert len(client.scheduler_info()["workers"]) == 2
    assert len(r["resected"]) == 120
    np.testing.assert_allclose(r["resected"].to_numpy(), r["serial_resected"].to_numpy(), rtol=0, atol=1e-9)
    assert (r["resected"].index == r["serial_resected"].index).all()
    np.testing.assert_allclose(r["intersected"].to_numpy(), r["serial_intersected"].to_numpy(), rtol=0, atol=1e-9)
    # Two copies of each bundled example but the projection one.
    assert r["adjusted"] == r["serial_adjusted"] and len(r["adjusted"]) == 2 * (len(colinear.examples.names()) - 1)
    # And right: σ0 of the resections near 1 (0.005 mm noise, sigma 0.005).
    assert 0.7 < float(np.nanmedian(r["resected"]["sigma0"])) < 1.3
