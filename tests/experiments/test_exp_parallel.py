"""Parallel runs equal serial runs exactly: the metric rows and the bytes of every CSV log, on a
local process pool and on a Dask cluster; with the model of the loop and, once it flies, with
the firmware under the emulator."""

import pytest

import fakeloop
from quadhil import experiments as ex

PITCH = ex.default_gains()["pitch"]


def run(tmp_path, name, executor, text="kx=0.65,1.25,2", runner=fakeloop.fake_runner,
        window=2.0, elf=None, axis=None):
    return ex.run_sweep(ex.parse_sweep_spec(text), axis=axis, out_dir=tmp_path / name,
                        runner=runner, executor=executor, window=window, progress=False,
                        plot=False, elf=elf)


def assert_same(a, b):
    assert ex.sweep_rows_equal_key(a) == ex.sweep_rows_equal_key(b)
    logs_a = sorted(p.name for p in a.out_dir.glob("*.csv") if p.name != "sweep.csv")
    logs_b = sorted(p.name for p in b.out_dir.glob("*.csv") if p.name != "sweep.csv")
    assert logs_a == logs_b and len(logs_a) >= 3
    for name in logs_a:
        assert (a.out_dir / name).read_bytes() == (b.out_dir / name).read_bytes(), name
    assert a.table_text == b.table_text


def test_pool_equals_serial(tmp_path):
    serial = run(tmp_path, "serial", ex.SerialExecutor())
    with ex.PoolExecutor(2) as pool:
        parallel = run(tmp_path, "pool", pool)
        assert pool.workers == 2
    assert parallel.executor.startswith("process pool")
    assert_same(serial, parallel)


@pytest.fixture(scope="module")
def dask_address():
    import distributed
    import cloudpickle
    # The model of the loop lives in this test folder, which the workers cannot import.
    cloudpickle.register_pickle_by_value(fakeloop)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        yield cluster.scheduler_address


def test_dask_local_cluster_equals_serial(tmp_path, dask_address):
    serial = run(tmp_path, "serial", ex.SerialExecutor())
    with ex.DaskExecutor(dask_address) as dask:
        assert dask.workers == 2
        on_dask = run(tmp_path, "dask", dask)
    assert on_dask.executor.startswith("Dask cluster")
    assert_same(serial, on_dask)


def test_dask_tuning_equals_serial(tmp_path, dask_address):
    kw = dict(start={"kp": PITCH["kp"] / 3, "kd": PITCH["kd"] * 3}, budget=10, method="de", window=1.5,
              runner=fakeloop.fake_runner, progress=False, report=lambda s: None)
    serial = ex.tune_gains("pitch", out_dir=tmp_path / "s", executor=ex.SerialExecutor(), **kw)
    with ex.DaskExecutor(dask_address) as dask:
        on_dask = ex.tune_gains("pitch", out_dir=tmp_path / "d", executor=dask, **kw)
    strip = lambda h: [{k: v for k, v in r.items() if k != "logs"} for r in h]  # noqa: E731
    assert strip(serial.stages[0].history) == strip(on_dask.stages[0].history)
    assert serial.best == on_dask.best
    assert (tmp_path / "s" / "best.csv").read_bytes() == (tmp_path / "d" / "best.csv").read_bytes()


def test_firmware_dask_equals_serial(tmp_path, dask_address, firmware):
    kw = dict(text="cy=0.1,0.165,0.3", runner=None, window=1.5, elf=firmware)
    serial = run(tmp_path, "serial", ex.SerialExecutor(), **kw)
    with ex.DaskExecutor(dask_address) as dask:
        on_dask = run(tmp_path, "dask", dask, **kw)
    assert not serial.failures
    assert_same(serial, on_dask)


def test_firmware_pool_equals_serial(tmp_path, firmware):
    serial = run(tmp_path, "serial", ex.SerialExecutor(), text="cy=0.1,0.165,0.3",
                 runner=None, window=1.5, elf=firmware)
    with ex.PoolExecutor(2) as pool:
        parallel = run(tmp_path, "pool", pool, text="cy=0.1,0.165,0.3", runner=None,
                       window=1.5, elf=firmware)
    assert not serial.failures
    assert_same(serial, parallel)


def test_jobs_and_dask_exclude_each_other():
    with pytest.raises(ex.ExperimentError, match="exclude each other"):
        ex.make_executor(2, "tcp://127.0.0.1:8786")
    with pytest.raises(ex.ExperimentError, match="--jobs must be >= 1"):
        ex.make_executor(0)
    assert isinstance(ex.make_executor(1), ex.SerialExecutor)


def test_pool_with_relative_paths_after_chdir(tmp_path, monkeypatch):
    """Workers (forked from a server started earlier) keep their own working directory: tasks
    carry absolute paths, the manifest file names."""
    import json
    monkeypatch.chdir(tmp_path)
    with ex.PoolExecutor(2) as pool:
        res = ex.run_sweep(ex.parse_sweep_spec("kx=1,1.25"), out_dir="rel", executor=pool,
                           runner=fakeloop.fake_runner, window=1.0, progress=False, plot=False)
    assert not res.failures and (tmp_path / "rel" / "kx-1.csv").exists()
    manifest = json.loads((tmp_path / "rel" / "sweep.json").read_text())
    assert manifest["rows"][0]["log"] == "kx-1.csv" and manifest["reference_log"] == "kx-1.25.csv"
