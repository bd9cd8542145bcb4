"""Plant parameters: the sweep specification NAME[+NAME]=V1,V2,... and its errors, which name
the parameter and the item."""

import pytest

from quadhil import experiments as ex


def test_parse_spec():
    s = ex.parse_sweep_spec("kx=0.65, 1,1.25")
    assert s.names == ("kx",) and s.values == (0.65, 1.0, 1.25) and s.label == "kx"
    tied = ex.parse_sweep_spec("kx+ky=1,2")
    assert tied.names == ("kx", "ky") and tied.overrides(2.0) == {"kx": 2.0, "ky": 2.0}


@pytest.mark.parametrize("text, match", [
    ("kx", r"expected NAME=V1,V2"),
    ("=1,2", r"expected NAME=V1,V2"),
    ("kq=1,2", r"unknown plant parameter 'kq'; valid names: kx, ky, kz, cx, cy, cz, ixx"),
    ("kx=", r"no values"),
    ("kx=1,,2", r"item 2 of 3 is empty"),
    ("kx=1,abc,2", r"item 2 of 3, 'abc', is not a number"),
    ("kx=1,nan", r"item 2 of 2, 'nan'.*not a finite number"),
    ("kx=1,-0.5", r"item 2 of 2, '-0.5': drag coefficient kx must be >= 0"),
    ("mass=1.2,0", r"item 2 of 2, '0': mass must be > 0"),
    ("kx=1,2,1.0", r"value 1.0 appears twice \(items 1 and 3\)"),
    ("kx+kx=1", r"named twice"),
])
def test_parse_spec_errors(text, match):
    with pytest.raises(ex.ExperimentError, match=match):
        ex.parse_sweep_spec(text)
