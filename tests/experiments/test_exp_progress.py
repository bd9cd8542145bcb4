"""The progress display of a batch: an updating bar on a terminal, one plain line per completed
run otherwise (what CI logs show)."""

import io

from quadhil import experiments as ex


def test_progress_tty_and_plain():
    s = io.StringIO()
    p = ex.Progress(2, "sweep kx", stream=s, tty=True)
    p.update("a")
    p.update("b")
    out = s.getvalue()
    assert out.count("\r") == 2 and "2/2" in out and out.endswith("\n")
    s = io.StringIO()
    p = ex.Progress(2, "sweep kx", stream=s, tty=False)
    p.update("kx=1")
    p.update("kx=2", failed=True)
    assert s.getvalue().splitlines()[0].startswith("sweep kx: 1/2 done kx=1")
    assert "2/2 FAILED kx=2" in s.getvalue()
