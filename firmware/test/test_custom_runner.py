"""Offline test runner (test_framework = custom, set by scripts/pio_offline.py): PlatformIO's
doctest runner, with Debian's doctest-dev header instead of the registry's doctest library."""

import click
from platformio.test.result import TestStatus
from platformio.test.runners.doctest import DoctestTestRunner

DOCTEST_INCLUDE_DIR = "/usr/include/doctest"  # Debian package doctest-dev


class CustomTestRunner(DoctestTestRunner):
    EXTRA_LIB_DEPS = None  # nothing to install

    def configure_build_env(self, env):
        env.Append(CPPPATH=[DOCTEST_INCLUDE_DIR])
        return env

    def teardown(self):
        # CI counts tests from a plain "N passed, N failed" line, not PlatformIO's summary.
        suite = self.test_suite
        failed = suite.get_status_nums(TestStatus.FAILED) + suite.get_status_nums(TestStatus.ERRORED)
        click.echo(f"{suite.get_status_nums(TestStatus.PASSED)} passed, {failed} failed")
