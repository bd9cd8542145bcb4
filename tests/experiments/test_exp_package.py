"""The package's exports: every name the CLI and the tests import from quadhil.experiments
resolves, and what a pool or cluster worker imports stays the run machinery alone."""

import subprocess
import sys

from quadhil import experiments as ex


def test_every_export_resolves():
    for name in ex.__all__:
        assert getattr(ex, name) is not None, name
    assert ex.run_sweep.__module__ == "quadhil.experiments.sweep"


def test_a_worker_imports_only_the_run_machinery():
    code = ("import sys, quadhil.experiments.tasks; print(*sorted(m for m in sys.modules if "
            "m.startswith(('quadhil.experiments', 'quadhil.analysis', 'scipy.signal'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    # the trace reader, to read the logs back, but not the metrics and their scipy
    assert out == ["quadhil.analysis", "quadhil.analysis.traces", "quadhil.experiments",
                   "quadhil.experiments.tasks"]
