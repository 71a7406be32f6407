"""app/sim_history.py: the samples of the running simulation for the live plots."""

from __future__ import annotations

import pytest

from app.sim_history import HISTORY_LEN, SimHistory


def test_a_full_history_still_tells_that_it_changed() -> None:
    h = SimHistory()
    for k in range(HISTORY_LEN + 5):
        h.append(0.1 * k, (0.0, 0.0, 0.0), 0.0, 0.0, (0.0, 0.0, 0.0))
    assert len(h) == HISTORY_LEN and h.appended == HISTORY_LEN + 5  # the plots key on both
    assert h.arrays()["t"][-1] == pytest.approx(0.1 * (HISTORY_LEN + 4))
