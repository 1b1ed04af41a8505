"""The tests' ``python`` fixture (tests/stage_server.py) must end a command as `python` does: exit codes, the
traceback of an uncaught exception, atexit handlers, output still buffered in open files and streams."""

from __future__ import annotations

import pytest


@pytest.mark.parametrize(("code", "rc", "err"), [
    ("pass", 0, ""),
    ("import sys; sys.exit(3)", 3, ""),
    ("import sys; sys.exit(None)", 0, ""),
    ("import sys; sys.exit('bad input: key x')", 1, "bad input: key x"),
    ("raise ValueError('where it failed')", 1, "ValueError: where it failed"),
    ("import sys; sys.exit(True)", 1, ""),
])
def test_a_command_exits_with_pythons_code_and_message(python, code, rc, err):
    r = python("-c", code)
    assert r.returncode == rc, r.stderr[-2000:]
    assert err in r.stderr
    if rc == 1 and "raise" in code:
        assert r.stderr.startswith("Traceback (most recent call last):"), r.stderr


def test_what_a_command_left_buffered_or_registered_is_still_done_at_exit(python, tmp_path):
    out = tmp_path / "left_open.txt"
    code = ("import atexit, sys, threading, time\n"
            f"f = open({str(out)!r}, 'w'); f.write('written, never closed')\n"  # closed by the interpreter's exit
            "atexit.register(lambda: print('atexit ran', file=sys.stderr))\n"
            "print('no newline, buffered', end='')\n"
            # a non-daemon thread is waited for, as `python` waits for it
            "threading.Thread(target=lambda: (time.sleep(0.3), print(' thread done', end=''))).start()\n")
    r = python("-c", code)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout == "no newline, buffered thread done"
    assert "atexit ran" in r.stderr
    assert out.read_text() == "written, never closed"


@pytest.mark.parametrize(("code", "rc"), [("import sys; sys.exit(-1)", 255), ("import sys; sys.exit(2**64)", 255),
                                          ("import sys; sys.exit(256 + 7)", 7)])
def test_exit_codes_outside_a_byte_wrap_as_in_cpython(python, code, rc):
    assert python("-c", code).returncode == rc


def test_a_failing_atexit_handler_is_reported_and_the_status_kept(python):
    r = python("-c", "import atexit, sys\natexit.register(lambda: 1 / 0)\nsys.exit(4)")
    assert r.returncode == 4 and "ZeroDivisionError" in r.stderr


def test_an_interrupted_command_still_runs_its_exit_and_dies_by_sigint(python):
    r = python("-c", "import atexit, sys\natexit.register(lambda: print('atexit ran', file=sys.stderr))\n"
                     "raise KeyboardInterrupt")
    assert r.returncode == -2 and "atexit ran" in r.stderr and "KeyboardInterrupt" in r.stderr


def test_a_gzip_file_left_open_gets_its_trailer_and_a_module_scripts_output_arrives(python, tmp_path):
    import gzip

    out = tmp_path / "left_open.gz"
    r = python("-c", f"import gzip\nf = gzip.open({str(out)!r}, 'wt'); f.write('all of it')\n"
                     "import ctypes; ctypes.CDLL(None).printf(b'from C\\n')")
    assert r.returncode == 0, r.stderr[-2000:]
    assert gzip.open(out, "rt").read() == "all of it"
    assert "from C" in r.stdout
    script = tmp_path / "script.py"
    script.write_text("print('from a script', end='')\n")
    r = python(str(script))
    assert r.returncode == 0 and r.stdout == "from a script"
