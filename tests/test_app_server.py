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
