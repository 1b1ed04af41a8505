"""Runs commands of the tests, `python -m MODULE ARGS...`, `python -c CODE ARGS...` or `python SCRIPT ARGS...`,
each in a child process of its own, forked from this one, which has imported the heavy third-party libraries
(torch, escnn, lightning, ...) once.

A fresh interpreter spends about 10 s on those imports on 2 cores, and the tests run dozens of stages; the command
itself runs as Python runs it: in its own process (fresh module state, its own exit code, stdout and stderr, its
own working directory and environment), as ``__main__``, with sys.argv and sys.path[0] as Python sets them.
Nothing of this project (epg, pipeline) is imported here, so each child still imports those modules itself.

Protocol (tests/conftest.py: the ``python`` fixture): one JSON object a line on stdin, {"module" | "code" |
"script", "args", "cwd", "env" (the child's whole environment), "stdout", "stderr" (file paths for the child's
output)}, answered on the server's original stdout by two JSON lines: the child's pid once it runs, then its exit
code (negative: killed by that signal). The server ends when its stdin closes.
"""

import atexit
import ctypes
import json
import os
import runpy
import signal
import sys
import threading
import types

sys.path[0] = os.getcwd()  # as `python -m` has it (not this file's folder)
_reply = os.fdopen(os.dup(1), "w")
os.dup2(2, 1)  # what the libraries print to fd 1 (pybullet's banner) must not mix with the answers

import cv2  # noqa: E402, F401
import escnn.nn  # noqa: E402, F401
import lightning  # noqa: E402, F401
import matplotlib  # noqa: E402, F401
import numpy  # noqa: E402, F401
import pybullet  # noqa: E402, F401
import torch  # noqa: E402, F401
import yaml  # noqa: E402, F401
import zarr  # noqa: E402, F401

_PRELOADED = set(sys.modules)  # what the children share; what a command imports beyond it is finalised at its end
_SELF = sys.modules[__name__]  # this server (``__main__`` again once runpy has run a command): never cleared


def _serve():
    """Fork a child per command and answer with its pid and exit code; return the command in the child, None at the
    end."""
    for line in sys.stdin:
        cmd = json.loads(line)
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            return cmd
        _reply.write(json.dumps(pid) + "\n")
        _reply.flush()
        _, status = os.waitpid(pid, 0)
        _reply.write(json.dumps(os.waitstatus_to_exitcode(status)) + "\n")
        _reply.flush()
    return None


def _become(cmd: dict) -> None:
    """In the child: the command's file descriptors, directory and environment, then run it as ``__main__``. An
    exception or SystemExit propagates to ``_run``, which ends the child as `python ...` ends."""
    _reply.close()
    os.dup2(os.open(os.devnull, os.O_RDONLY), 0)
    for fd, path in ((1, cmd["stdout"]), (2, cmd["stderr"])):
        os.dup2(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644), fd)
    os.chdir(cmd["cwd"])
    os.environ.clear()
    os.environ.update(cmd["env"])
    if "module" in cmd:
        sys.path[0] = os.getcwd()
        sys.argv = [cmd["module"], *cmd["args"]]  # run_module sets sys.argv[0] to the module's file
        runpy.run_module(cmd["module"], run_name="__main__", alter_sys=True)
    elif "script" in cmd:
        sys.path[0] = os.path.dirname(os.path.abspath(cmd["script"]))
        sys.argv = [cmd["script"], *cmd["args"]]
        runpy.run_path(cmd["script"], run_name="__main__")
    else:
        sys.path[0] = ""
        sys.argv = ["-c", *cmd["args"]]
        main = types.ModuleType("__main__")
        sys.modules["__main__"] = main
        exec(compile(cmd["code"], "<string>", "exec"), main.__dict__)


def _exit_code(code) -> int:
    """The exit status `python` gives ``SystemExit(code)``, printing a message that is not a number, as CPython's
    handle_system_exit does (an int outside a C long is -1, so 255)."""
    if code is None:
        return 0
    if isinstance(code, int):
        return code & 0xFF if -2**63 <= code < 2**63 else 255
    print(code, file=sys.stderr)
    return 1


def _end(status: int, kill_with: int | None = None) -> None:
    """Leave the child as the interpreter's exit would, without its teardown of the pre-imported libraries.

    That teardown (freeing torch's, escnn's, lightning's module state) took 1.9 s per command on 2 cores, more
    than most commands themselves. What a command can notice of an exit is kept, in CPython's order: the non-daemon
    threads are waited for, the atexit handlers run, then the modules the command imported (and its ``__main__``)
    are cleared, so that what only they held is finalised (a file left open is flushed and closed, a gzip file
    gets its trailer), C stdio is flushed, and a failed flush of stdout exits 120. Not done: finalising what the
    pre-imported libraries hold, and collecting reference cycles (a full ``gc.collect()`` over their objects costs
    about 1 s). ``kill_with``: the signal to die by afterwards (an uncaught KeyboardInterrupt: SIGINT).
    ``multiprocessing`` ends its forked children with ``os._exit`` the same way."""
    try:
        threading._shutdown()
        atexit._run_exitfuncs()
        # as CPython's finalisation: __main__ first, then the other modules, the last imported first (a finaliser
        # still finds the modules it needs)
        added = [m for n, m in sys.modules.items() if n not in _PRELOADED]
        for module in [sys.modules.get("__main__"), *reversed(added)]:
            if module is not None and module is not _SELF:
                try:
                    module.__dict__.clear()
                except Exception:  # noqa: BLE001 - a module object of an odd kind: left as it is
                    pass
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                status = 120 if status == 0 and stream is sys.stdout else status
            except Exception:  # noqa: BLE001 - a stream the command replaced (None, a closed object)
                pass
        ctypes.CDLL(None).fflush(None)  # what C code (pybullet's banner, C++ logs) left in stdio's buffers
        if kill_with is not None:
            signal.signal(kill_with, signal.SIG_DFL)
            os.kill(os.getpid(), kill_with)
    finally:
        os._exit(status)


def _run(command: dict) -> None:
    kill_with = None
    try:
        _become(command)
        status = 0
    except SystemExit as e:
        status = _exit_code(e.code)
    except KeyboardInterrupt:  # as `python`: the traceback, the exit's work, then death by SIGINT
        sys.excepthook(*sys.exc_info())
        status, kill_with = 1, signal.SIGINT
    except BaseException:
        sys.excepthook(*sys.exc_info())
        status = 1
    _end(status, kill_with)


if __name__ == "__main__":
    command = _serve()
    if command is not None:
        _run(command)
