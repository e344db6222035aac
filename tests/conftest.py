"""Print what the science checks measured at the end of the run (also from
xdist workers: the figures travel as the tests' user properties)."""

from __future__ import annotations

_MEASURED: list[tuple[str, str, object]] = []


def pytest_runtest_logreport(report):
    if report.when == "call":
        _MEASURED.extend((report.nodeid.split("::")[-1], k, v) for k, v in report.user_properties)


def pytest_terminal_summary(terminalreporter):
    if _MEASURED:
        terminalreporter.section("science: measured medians")
        for test, key, value in sorted(_MEASURED, key=lambda m: (m[0], m[1])):
            terminalreporter.write_line(f"{test}: {key} = {value}")
