"""app/server.py: command line, configuration, start-up cost, serving and stopping."""

from __future__ import annotations

import subprocess
import sys
import urllib.request

import pytest

from app.config import DEFAULT_MAX_SESSIONS, ServerConfig
from app.server import LabServer, parse_args


def test_defaults():
    cfg = parse_args([])
    assert cfg == ServerConfig(host="127.0.0.1", port=8080, lesson=None, instructor_token=None,
                               presentation=False, theme="light")


def test_every_option():
    cfg = parse_args(["--host", "0.0.0.0", "--port", "9001", "--lesson", "03-inertia",
                      "--instructor-token", "s3cret-s3cret", "--presentation", "--theme", "dark",
                      "--max-sessions", "60"])
    assert cfg.host == "0.0.0.0" and cfg.port == 9001 and cfg.lesson == "03-inertia"
    assert cfg.instructor_token == "s3cret-s3cret" and cfg.presentation and cfg.theme == "dark"
    assert cfg.max_sessions == 60
    assert parse_args([]).max_sessions == DEFAULT_MAX_SESSIONS == 200


@pytest.mark.parametrize("token", ["s3cret", "12345678901", "   short   ", ""])
def test_a_weak_instructor_token_is_refused(token, capsys):
    with pytest.raises(SystemExit) as e:
        parse_args(["--instructor-token", token])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "usage: rpr-lab" in err and "at least 12 characters" in err
    assert parse_args(["--instructor-token", "123456789012"]).instructor_token == "123456789012"


@pytest.mark.parametrize("argv", [["--theme", "blue"], ["--port", "x"], ["--port", "70000"],
                                  ["--bogus"], ["--max-sessions", "0"],
                                  ["--max-sessions", "many"]])
def test_bad_arguments_exit_with_usage(argv, capsys):
    with pytest.raises(SystemExit) as e:
        parse_args(argv)
    assert e.value.code == 2
    assert "usage: rpr-lab" in capsys.readouterr().err


def test_config_validates():
    with pytest.raises(ValueError, match="theme"):
        ServerConfig(theme="sepia")


def test_startup_imports_no_sympy_and_no_scipy():
    code = ("import sys, app.server, app.session, app.scene, app.panels, app.snapshot;"
            "import app.panels.state, app.panels.params, app.panels.euler_lagrange,"
            " app.panels.newton_euler, app.panels.properties, app.panels.simulation;"
            "bad = [m for m in ('sympy', 'scipy') if m in sys.modules]; print(bad)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip().splitlines()[-1]
    assert out == "[]"


def test_serves_the_page_on_a_free_port_and_stops():
    lab = LabServer(ServerConfig(port=0)).start()
    port = lab.port
    try:
        assert port > 0
        assert lab.url == f"http://127.0.0.1:{lab.port}/"
        with urllib.request.urlopen(lab.url, timeout=10) as r:
            assert r.status == 200
            assert b"<html" in r.read(2000).lower()
        assert lab.sessions == []
    finally:
        lab.stop()
    with pytest.raises(OSError):
        urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2)


def test_python_m_app_help():
    out = subprocess.run([sys.executable, "-m", "app", "--help"], capture_output=True,
                         text=True, check=True).stdout
    for flag in ("--host", "--port", "--lesson", "--instructor-token", "--presentation",
                 "--theme", "--max-sessions"):
        assert flag in out


def test_lesson_names_are_checked_at_start_up(capsys):
    assert parse_args(["--lesson", "3"]).lesson == "3"  # lesson 03, found by number
    with pytest.raises(SystemExit):
        parse_args(["--lesson", "no-such-lesson"])
    assert "matches no lesson" in capsys.readouterr().err


def test_a_tab_that_left_before_its_session_was_made_gets_none():
    """viser runs the connect and disconnect callbacks in its thread pool: the disconnect can
    run first. Then no session is made at all (no ghost)."""

    class Client:
        client_id = 41

    lab = LabServer(ServerConfig(port=0))
    lab._on_disconnect(Client())  # type: ignore[arg-type]
    lab._on_connect(Client())  # type: ignore[arg-type]  # would fail building without viser
    assert lab.sessions == [] and lab._departed == set()


# --- the arm: --arm NAME, --arm-file ARM.json ---------------------------------------------------

def test_no_arm_option_opens_the_seeds_rpr():
    assert parse_args([]).arm is None


@pytest.mark.parametrize("name", ["rpr", "planar-rr", "scara"])
def test_arm_names_a_preset(name):
    from rpr_core import Arm

    assert parse_args(["--arm", name]).arm == Arm.preset(name)


def test_arm_file_is_read_and_validated(tmp_path):
    from rpr_core import Arm

    arm = Arm.preset("planar-rrr").replace(name="my-arm")
    path = tmp_path / "arm.json"
    path.write_text(arm.to_json())
    assert parse_args(["--arm-file", str(path)]).arm == arm


def _bad_arm_file(tmp_path, text: str) -> str:
    path = tmp_path / "bad.json"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("argv, says", [
    (["--arm", "delta-robot"], "unknown preset"),
    (["--arm-file", "/nonexistent/arm.json"], "cannot read arm file"),
    (["--arm-file", "<tmp>{not json"], "not valid JSON"),
    (["--arm-file", '<tmp>{"joints": [], "links": []}'], "joints"),
    (["--arm-file", "<tmp>" + '{"joints": [{"type": "X", "a": 0, "alpha": 0, "d": 0, '
      '"theta": 0}], "links": [{"mass": 1, "com": [0, 0, 0], "inertia": [[0, 0, 0], '
      '[0, 0, 0], [0, 0, 0]]}]}'], "joints[0].type"),
    (["--arm-file", "<tmp>" + "[" * 100_000 + "]" * 100_000], "arm-file"),
])
def test_a_bad_arm_exits_2_with_one_line_on_stderr(argv, says, tmp_path, capsys):
    if argv[1].startswith("<tmp>"):
        argv = [argv[0], _bad_arm_file(tmp_path, argv[1][5:])]
    with pytest.raises(SystemExit) as e:
        parse_args(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("rpr-lab: error: --arm") and says in err and "Traceback" not in err


def test_arm_and_arm_file_exclude_each_other(capsys):
    with pytest.raises(SystemExit) as e:
        parse_args(["--arm", "rpr", "--arm-file", "x.json"])
    assert e.value.code == 2 and "not allowed with" in capsys.readouterr().err
