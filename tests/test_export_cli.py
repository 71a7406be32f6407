"""Tests for app/export/cli.py and app/export/pack.py: ``rpr-lab export``."""

from __future__ import annotations

import io
import json
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from app.export import pack
from app.export.cli import main
from rpr_core import RPRParams, energy, gravity_vector, inertia_matrix, inverse_dynamics
from rpr_core.lab_state import Camera, LabState

ROOT = Path(__file__).resolve().parents[1]
HUGE = "1" + "0" * 400  # a JSON integer too large for a float
FILES = ("arm.svg", "arm.pdf", "arm.png", "dynamics.tex", "simulation.svg", "simulation.pdf",
         "simulation.png", "simulation.csv", "state.json")
# Floats that do not survive a careless round trip (0.1 + 0.2, a long mantissa, a tiny value).
STATE = LabState(
    q=(0.1 + 0.2, 0.123456789012345678, -2.0 / 3.0), qd=(1e-17, -0.75, 1.25),
    qdd=(0.5, -1.0 / 7.0, 2.0),
    params=RPRParams(m1=2.25, m2=1.1, m3=0.9, l1=0.55, lc1=0.3, lc3=0.21, l3=0.45, I1z=0.041,
                     I2z=0.017, I3z=0.013, g=9.80665, q2_min=-0.05, q2_max=0.35),
    view={"show_frames": False, "show_velocities": True, "theme": "dark"},
    camera=Camera(position=(0.3, 0.1, 2.2), look_at=(0.3, 0.0, 0.0), up=(0.0, 1.0, 0.0)),
)


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """One full export of STATE (1 s of simulation), done twice into two directories."""
    base = tmp_path_factory.mktemp("export")
    state_file = base / "in.json"
    state_file.write_text(STATE.to_json())
    outs = []
    for name in ("a", "b"):
        out = base / name
        assert main(["--state", str(state_file), "--out", str(out), "--duration", "1",
                     "--zip"]) == 0
        outs.append(out)
    return outs[0], outs[1]


def test_files_exist_and_are_well_formed(exported: tuple[Path, Path]) -> None:
    out, _ = exported
    assert sorted(p.name for p in out.iterdir()) == sorted((*FILES, "figure-pack.zip"))
    for name in ("arm.svg", "simulation.svg"):
        assert ET.parse(out / name).getroot().tag == "{http://www.w3.org/2000/svg}svg"
    for name in ("arm.pdf", "simulation.pdf"):
        assert (out / name).read_bytes().startswith(b"%PDF-")
    for name in ("arm.png", "simulation.png"):
        assert (out / name).read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
    lines = (out / "simulation.csv").read_text().splitlines()
    assert lines[0] == "t,q1,q2,q3,qd1,qd2,qd3,tau1,tau2,tau3,T,V"
    first = [float(x) for x in lines[1].split(",")]
    assert first[:7] == [0.0, *STATE.q, *STATE.qd]  # the simulation starts at the state
    assert float(lines[-1].split(",")[0]) == 1.0
    # T and V of the first row are the energies of the exported state (seed eq. 23).
    T, V = energy(np.array(STATE.q), np.array(STATE.qd), STATE.params)
    assert first[10:12] == pytest.approx([T, V], rel=1e-12, abs=1e-12)


def test_pack_holds_the_same_files(exported: tuple[Path, Path]) -> None:
    out, _ = exported
    with zipfile.ZipFile(out / "figure-pack.zip") as zf:
        names = zf.namelist()
        assert names == [f"rpr-lab-export/{n}" for n in FILES]
        for n in FILES:
            assert zf.read(f"rpr-lab-export/{n}") == (out / n).read_bytes(), n
            assert zf.getinfo(f"rpr-lab-export/{n}").date_time == (1980, 1, 1, 0, 0, 0)


def test_state_round_trip_is_exact(exported: tuple[Path, Path]) -> None:
    out, _ = exported
    back = LabState.from_json((out / "state.json").read_text())
    assert back == STATE
    assert back.q == STATE.q and back.params.to_dict() == STATE.params.to_dict()
    assert json.loads((out / "state.json").read_text()) == STATE.to_dict()


def test_same_state_gives_byte_identical_files(exported: tuple[Path, Path]) -> None:
    a, b = exported
    for name in (*FILES, "figure-pack.zip"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def _numeric_vectors(tex: str) -> list[np.ndarray]:
    m = re.search(r"% numeric tau\b.*?\\begin\{equation\}(.*?)\\end\{equation\}", tex, re.S)
    assert m is not None
    vecs = []
    for body in re.findall(r"\\begin\{bmatrix\}(.*?)\\end\{bmatrix\}", m.group(1), re.S):
        if "\\tau_1" not in body:
            vecs.append(np.array([float(x) for x in body.replace("\\\\", " ").split()]))
    return vecs


def test_latex_numbers_are_rpr_cores(exported: tuple[Path, Path]) -> None:
    tex = (exported[0] / "dynamics.tex").read_text()
    q, qd, qdd, p = (np.array(STATE.q), np.array(STATE.qd), np.array(STATE.qdd), STATE.params)
    Dqdd, Cqd, g, tau = _numeric_vectors(tex)
    rel = 5.1e-4  # 4 significant digits
    np.testing.assert_allclose(g, gravity_vector(q, p), rtol=rel)
    np.testing.assert_allclose(Dqdd, inertia_matrix(q, p) @ qdd, rtol=rel)
    np.testing.assert_allclose(tau, inverse_dynamics(q, qd, qdd, p), rtol=rel)
    np.testing.assert_allclose(Dqdd + Cqd + g, tau, rtol=2e-3)
    assert "\\tag{25}" in tex and "% q = [0.30000000000000004," in tex


def test_default_state_without_simulation(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "default"
    code, stdout, _ = run(["--out", str(out), "--no-simulation", "--digits", "6"], capsys)
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["arm.svg", "arm.pdf", "arm.png", "dynamics.tex", "state.json"])
    assert LabState.from_json((out / "state.json").read_text()) == LabState()
    assert str(out / "arm.svg") in stdout
    assert "6 significant digits" in (out / "dynamics.tex").read_text()


def _bad_states(tmp: Path) -> list[tuple[str, str]]:
    cases = {
        "invalid.json": ('{"q": [0, 0, 0],', "not valid JSON"),
        "unknown.json": ('{"q": [0, 0, 0], "colour": "red"}', "unknown state field(s): 'colour'"),
        "mass.json": ('{"params": {"m2": -1.5}}', "m2 must be > 0"),
        "unknown_param.json": ('{"params": {"mass": 1}}', "unknown parameter(s): 'mass'"),
        "stroke.json": ('{"q": [0, 0.9, 0]}', "outside the stroke"),
        "short_q.json": ('{"q": [0, 0]}', "q must be a list of 3 numbers"),
        "nan.json": ('{"qd": [0, NaN, 0]}', "qd must hold 3 finite numbers"),
        "list.json": ("[1, 2, 3]", "a state must be a JSON object"),
        "binary.json": ("\udcff", "not valid JSON"),
        # integers too large for a float: the same message as other bad numbers
        "huge_q.json": (f'{{"q": [0, {HUGE}, 0]}}', "q must hold 3 finite numbers"),
        "huge_param.json": (f'{{"params": {{"m1": {HUGE}}}}}', "m1 is too large"),
        "huge_camera.json": (f'{{"camera": {{"position": [{HUGE}, 0, 0], "look_at": [0, 0, 0]}}}}',
                             "camera.position must hold 3 finite numbers"),
        "digits.json": ('{"q": [1' + "0" * 5000 + ', 0, 0]}', "a number has too many digits"),
        "deep.json": ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
        "newline_name.json": ('{"params": {"m\\nx": 1}}', "unknown parameter(s): 'm\\nx'"),
        "long_theme.json": (json.dumps({"view": {"theme": "<b>" + "x" * 100_000}}),
                            "view option theme must be one of"),
    }
    out = []
    for name, (text, message) in cases.items():
        path = tmp / name
        path.write_bytes(text.encode("utf-8", "surrogateescape"))
        out.append((str(path), message))
    out.append((str(tmp / "missing.json"), "not found"))
    out.append((str(tmp), "is a directory"))
    return out


def test_bad_state_files_fail_cleanly(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    inputs = tmp_path / "inputs"
    inputs.mkdir()
    work = tmp_path / "work"
    work.mkdir()
    keep = work / "existing"
    keep.mkdir()
    (keep / "notes.txt").write_text("mine")
    for path, message in _bad_states(inputs):
        for out in (work / "new", keep):
            code, stdout, err = run(["--state", path, "--out", str(out)], capsys)
            assert code == 2, path
            assert message in err and path in err, (path, err)
            assert err.count("\n") == 1 and err.endswith("\n"), err  # one line
            assert len(err) < 400 + len(path), err  # an excerpt of a bad value, never all of it
            assert stdout == ""
            assert sorted(p.name for p in work.iterdir()) == ["existing"], path
            assert [p.name for p in keep.iterdir()] == ["notes.txt"]


def test_bad_options(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "a-file"
    f.write_text("x")
    code, _, err = run(["--out", str(f)], capsys)
    assert code == 2 and "is not a directory" in err
    for opt, msg in ((["--duration", "0"], "--duration"), (["--duration", "nan"], "--duration"),
                     (["--digits", "0"], "--digits")):
        code, _, err = run(["--out", str(tmp_path / "x"), *opt], capsys)
        assert code == 2 and msg in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]
    with pytest.raises(SystemExit):  # argparse: --out is required
        main([])


def test_failure_while_building_leaves_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    from app.export import figures

    real = figures.figure_bytes

    def broken(fig: object, fmt: str, **kw: object) -> bytes:
        if fmt == "pdf":
            raise RuntimeError("no PDF today")
        return real(fig, fmt, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(figures, "figure_bytes", broken)
    code, _, err = run(["--out", str(tmp_path / "out"), "--no-simulation"], capsys)
    assert code == 1 and "no PDF today" in err
    assert list(tmp_path.iterdir()) == []


def test_failure_while_writing_leaves_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    written: list[str] = []
    real = Path.write_bytes

    def flaky(self: Path, data: bytes) -> int:
        if len(written) == 2:
            raise OSError(28, "No space left on device")
        written.append(self.name)
        return real(self, data)

    monkeypatch.setattr(Path, "write_bytes", flaky)
    code, _, err = run(["--out", str(tmp_path / "out"), "--no-simulation"], capsys)
    assert code == 2 and "No space left on device" in err
    assert len(written) == 2
    assert list(tmp_path.iterdir()) == []


def test_zip_bytes_is_reproducible() -> None:
    files = {"a.txt": b"alpha", "b/c.bin": bytes(range(256))}
    z = pack.zip_bytes(files)
    assert z == pack.zip_bytes(dict(files))
    with zipfile.ZipFile(io.BytesIO(z)) as zf:
        assert zf.read("rpr-lab-export/b/c.bin") == bytes(range(256))


def test_rpr_lab_export_command(tmp_path: Path) -> None:
    """The console entry point dispatches ``export`` (``python -m app export``)."""
    bad = tmp_path / "bad.json"
    bad.write_text('{"params": {"l1": 0}}')
    r = subprocess.run([sys.executable, "-m", "app", "export", "--state", str(bad), "--out",
                        str(tmp_path / "out")], check=False, cwd=ROOT, capture_output=True,
                       text=True,
                       timeout=120)
    assert r.returncode == 2
    assert "l1 must be > 0" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.json"]
    bad.write_text(f'{{"q": [{HUGE}, 0, 0], "qd": [0, 0, 0]}}')
    r = subprocess.run([sys.executable, "-m", "app", "export", "--state", str(bad), "--out",
                        str(tmp_path / "out")], check=False, cwd=ROOT, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.startswith("rpr-lab export: error: ") and r.stderr.count("\n") == 1, r.stderr
    assert "q must hold 3 finite numbers" in r.stderr and "Traceback" not in r.stderr


# --- an arm other than the seed's ------------------------------------------------------------

@pytest.mark.parametrize("name, q", [("planar-rr", (0.3, -0.4)),
                                     ("cylindrical-rpp", (0.5, 0.25, 0.1))])
def test_an_arm_other_than_the_seeds_exports_what_can_be_drawn(name, q, tmp_path, capsys):
    from rpr_core import Arm

    arm = Arm.preset(name)
    n = arm.n
    state = LabState(arm=arm, q=q, qd=tuple(0.5 - 0.25 * i for i in range(n)),
                     qdd=tuple(1.0 + i for i in range(n)))
    path = tmp_path / "state.json"
    path.write_text(state.to_json())
    code, out, err = run(["--state", str(path), "--out", str(tmp_path / "out"),
                          "--duration", "0.5"], capsys)
    assert code == 0, err
    out_dir = tmp_path / "out"
    assert LabState.from_json((out_dir / "state.json").read_text()) == state
    tex = (out_dir / "dynamics.tex").read_text()
    assert "\\tag{derived}" in tex and "\\tag{25}" not in tex and f"'{name}'" in tex
    Dqdd, Cqd, g, tau = _numeric_vectors(tex)
    x = np.array(state.q), np.array(state.qd), np.array(state.qdd)
    rel = 5.1e-4
    np.testing.assert_allclose(tau, arm.inverse_dynamics(*x), rtol=rel, atol=1e-12)
    np.testing.assert_allclose(g, arm.gravity_vector(x[0]), rtol=rel, atol=1e-12)
    np.testing.assert_allclose(Dqdd, arm.inertia_matrix(x[0]) @ x[2], rtol=rel)
    header = (out_dir / "simulation.csv").read_text().splitlines()[0].split(",")
    assert header[:1 + n] == ["t", *(f"q{i + 1}" for i in range(n))]
    for figure in ("arm", "simulation"):  # drawn, or said why not (stderr and a file)
        drawn = (out_dir / f"{figure}.svg").exists()
        if not drawn:
            notes = (out_dir / pack.NOTES).read_text()
            assert f"{figure}.{{svg,pdf,png}}" in notes and "note:" in err
