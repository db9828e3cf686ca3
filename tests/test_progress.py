"""The progress bar of integrate() tells the truth (issue 20, item 3): one
bar per stage, labelled with its name; a stage that ends at equilibrium
counts the way to the tolerance and ends at 100 %, never showing t_end as
its total; a time-bounded stage counts simulated time; off when asked or
when stderr is not a terminal."""

import re

import numpy as np
import pytest

from spectralcell import setups
from spectralcell.integration import _Progress, integrate


@pytest.fixture(scope="module")
def quick_run():
    """The adhered disk at grid 64 (a quick look: its width widened), whose
    default t_end is 20 s and which reaches equilibrium at about 0.2 s."""
    return setups.get("adhered-disk")(grid=64)


def frames(text: str) -> list[str]:
    """The bar's successive renderings (tqdm rewrites its line after \\r)."""
    return [frame.strip() for frame in re.split(r"[\r\n]", text) if frame.strip()]


def test_equilibrium_stage_ends_at_100_percent_never_showing_t_end(quick_run, capsys):
    run = quick_run
    assert run.t_end == 20.0
    state, history = integrate(run.stepper, run.state, run.t_end, until_equilibrium=True,
                               progress=True, label="relax")
    assert history.converged and state.time < 0.01 * run.t_end
    shown = frames(capsys.readouterr().err)
    assert shown, "no progress bar was drawn"
    assert all(frame.startswith("relax:") for frame in shown)
    assert any(re.match(r"relax:\s*100%", frame) for frame in shown), shown[-3:]
    percents = [int(m.group(1)) for frame in shown
                if (m := re.match(r"relax:\s*(\d+)%", frame))]
    assert percents == sorted(percents) and percents[-1] == 100
    # the total is the tolerance, not t_end = 20 s
    assert not any(re.search(r"/\s*20(\.0*)?\s*s", frame) for frame in shown)
    assert any("→0.002" in frame for frame in shown)  # the tolerance it heads for


def test_time_bounded_stage_counts_simulated_time(quick_run, capsys):
    run = quick_run
    integrate(run.stepper, run.state, 0.05, until_equilibrium=False, progress=True,
              label="load")
    shown = frames(capsys.readouterr().err)
    assert shown and all(frame.startswith("load:") for frame in shown)
    assert re.search(r"0\.05/0\.05 s", shown[-1]), shown[-1]


@pytest.mark.parametrize("progress", [False, None])   # None: stderr is not a terminal here
def test_no_bar_when_off_or_not_a_terminal(quick_run, capsys, progress):
    run = quick_run
    integrate(run.stepper, run.state, 0.02, until_equilibrium=True, progress=progress,
              label="relax")
    assert capsys.readouterr().err == ""


def test_equilibrium_fraction_is_the_log_of_the_residual_toward_the_tolerance():
    class At:
        time = 0.0

    bar = _Progress(False, "relax", At, 20.0, True, 1e-3)
    bar.start_residual = 1e-1
    assert bar.fraction(0.0, 1e-1) == 0.0
    assert bar.fraction(0.0, 1e-2) == pytest.approx(0.5)
    assert bar.fraction(0.0, 1e-3) == 1.0
    assert bar.fraction(0.0, 1.0) == 0.0                 # a residual that grew: no progress
    assert bar.fraction(15.0, 1e-1) == pytest.approx(0.75)  # near t_end: time wins
    assert bar.fraction(20.0, np.nan) == 1.0             # the stage ends at t_end
    bar.close(True)
