"""The soak's checks (bench/bench_soak.py) on one minute of flight: no resets, no receive errors
or failsafes from dropped frames, gusts and load-cell noise, the log whole, memory flat."""

import benches


def load_bench():
    return benches.load("bench_soak")


def test_a_minute_of_disturbed_flight_drifts_nowhere(tmp_path):
    s = load_bench().soak(60.0, tmp_path)
    assert s["rows"] == s["steps"] == 7500 and s["rows_whole_and_ordered"]
    assert s["resets"] == 0 and s["failsafe_count"] == 0 and s["uart0_dropped"] == 0
    assert s["rx_bad"] == {"rx_bad_crc": 0, "rx_bad_size": 0, "rx_bad_value": 0, "rx_timeout": 0}
    # ~2 % of frames dropped on purpose: the board counts the ones that arrived
    assert 0.95 * 7500 < s["hil_frames_mod_65536"] < 0.995 * 7500 + 100
    assert s["rss_kb_last"] - s["rss_kb_first"] < 20_000
