"""Tests of rpr_core.trajectory: CSV and JSON export and their exact round trips."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from rpr_core import RPRParams, SimulationResult, simulate
from rpr_core.trajectory import CSV_COLUMNS, from_json, read_csv, to_csv, to_json


@pytest.fixture(scope="module")
def result() -> SimulationResult:
    # Bounces on the stops, so the events and the dissipated energy are not empty.
    return simulate([1.2, 0.2, 0.5], [-3.0, 2.0, 4.0], 1.5, RPRParams(m3=1.3),
                    torque=lambda t, q, qd: [np.sin(t), 0.5, -0.2], sample_rate=50)


def test_csv_header_and_rows(result: SimulationResult) -> None:
    text = result.to_csv()
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[0] == ["t", "q1", "q2", "q3", "qd1", "qd2", "qd3", "tau1", "tau2", "tau3", "T",
                       "V"]
    assert list(CSV_COLUMNS) == rows[0]
    assert len(rows) == 1 + result.t.size
    # Row k, typed back from the text by the csv module, is sample k.
    k = 17
    values = [float(x) for x in rows[1 + k]]
    expected = [result.t[k], *result.q[k], *result.qd[k], *result.tau[k], result.kinetic[k],
                result.potential[k]]
    assert values == expected


def test_csv_round_trip_is_exact(result: SimulationResult, tmp_path) -> None:
    path = tmp_path / "run.csv"
    text = to_csv(result, path)
    assert path.read_text() == text
    for back in (read_csv(text), read_csv(path), read_csv(str(path))):
        for name in ("t", "q", "qd", "tau", "kinetic", "potential"):
            np.testing.assert_array_equal(back[name], getattr(result, name))


def test_json_round_trip_is_exact(result: SimulationResult, tmp_path) -> None:
    assert result.events and result.dissipated[-1] > 0
    path = tmp_path / "run.json"
    text = result.to_json(path)
    assert path.read_text() == text
    back = SimulationResult.from_json(text)
    for name in ("t", "q", "qd", "qdd", "tau", "kinetic", "potential", "work", "dissipated"):
        np.testing.assert_array_equal(getattr(back, name), getattr(result, name))
    assert back.events == result.events
    assert back.params == result.params
    assert back.info == result.info
    doc = json.loads(text)
    assert doc["format"] == "rpr-lab-trajectory" and doc["params"]["m3"] == 1.3


@pytest.mark.parametrize("bad", [
    "t,q1\n0,1\n",
    ",".join(CSV_COLUMNS) + "\n1,2,3\n",
    ",".join(CSV_COLUMNS) + "\n" + ",".join(["x"] * 12) + "\n",
])
def test_read_csv_rejects_malformed(bad: str) -> None:
    with pytest.raises(ValueError, match="trajectory CSV"):
        read_csv(bad)


def test_from_json_rejects_malformed(result: SimulationResult) -> None:
    doc = json.loads(to_json(result))
    for change, message in (({"format": "other"}, "rpr-lab-trajectory"),
                            ({"version": 99}, "version"),
                            ({"q": [[1.0, 2.0]]}, "shape"),
                            ({"params": {"m1": -1.0}}, "m1")):
        with pytest.raises(ValueError, match=message):
            from_json(json.dumps({**doc, **change}))
    with pytest.raises(ValueError, match="JSON"):
        from_json("{not json")
    missing = dict(doc)
    del missing["work"]
    with pytest.raises(ValueError, match="malformed"):
        from_json(json.dumps(missing))
