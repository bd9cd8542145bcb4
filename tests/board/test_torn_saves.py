"""bench/bench_torn_saves.py in short: saves cut at random instants (mostly mid-save) and
`pid set --save` killed at random instants; every image is the old one or the new one."""

import importlib.util
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "bench" / "bench_torn_saves.py"


def load_bench():
    spec = importlib.util.spec_from_file_location("bench_torn_saves", BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_a_cut_or_killed_save_leaves_the_old_image_or_the_new_one(tmp_path):
    out = load_bench().run(cuts=80, kills=4, folder=tmp_path, seed=7)
    assert out["cuts"]["torn"] == 0 and out["kills"]["torn"] == 0, out
    assert out["cut_during_save"] > 40                 # the cuts did land inside the save
    assert out["cuts"]["old"] > 0 and out["cuts"]["new"] > 0, out
    assert out["temporaries_left"] == []
