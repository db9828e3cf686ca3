"""Shared test machinery: the fault ledger printed by ``pytest -m faults``.

Fault tests record what they try in the session's :class:`FaultLedger`: the
bad inputs given to constructors and the command line, the faults injected
(kills, failed writes, damaged files, runaway steps), and every result found
lost after a fault. A loss also fails the test that found it; the summary
line at the end of the run gives the three counts.
"""

import pytest


class FaultLedger:
    def __init__(self):
        self.bad_inputs = 0
        self.faults = 0
        self.lost = 0
        self.losses: list[str] = []

    def bad_input(self, count=1):
        self.bad_inputs += count

    def fault(self, count=1):
        self.faults += count

    def intact(self, ok, what):
        """Record (and fail on) a result lost after a fault."""
        if not ok:
            self.lost += 1
            self.losses.append(what)
        assert ok, f"result lost after a fault: {what}"

    def summary(self) -> str:
        return (f"bad inputs tried: {self.bad_inputs}, faults injected: {self.faults}, "
                f"results lost: {self.lost}")


LEDGER = FaultLedger()


@pytest.fixture(scope="session")
def ledger():
    return LEDGER


def pytest_terminal_summary(terminalreporter):
    if LEDGER.bad_inputs or LEDGER.faults or LEDGER.lost:
        terminalreporter.section("faults")
        terminalreporter.write_line(LEDGER.summary())
        for what in LEDGER.losses:
            terminalreporter.write_line(f"  lost: {what}")
