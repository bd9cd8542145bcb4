"""bench/bench_torn_saves.py in short: saves cut at random instants (mostly mid-save) and
`pid set --save` killed at random instants; every image is the old one or the new one."""

import benches


def load_bench():
    return benches.load("bench_torn_saves")


def test_a_cut_or_killed_save_leaves_the_old_image_or_the_new_one(tmp_path):
    out = load_bench().run(cuts=80, kills=4, folder=tmp_path, seed=7)
    assert out["cuts"]["torn"] == 0 and out["kills"]["torn"] == 0, out
    assert out["cut_during_save"] > 40                 # the cuts did land inside the save
    assert out["cuts"]["old"] > 0 and out["cuts"]["new"] > 0, out
    assert out["temporaries_left"] == []
