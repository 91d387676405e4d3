"""Run one of the package's nodes as a child process: --ros-args in, SIGINT to stop it."""

from contextlib import contextmanager
import os
import signal
import subprocess
import sys
import tempfile
import time


@contextmanager
def node_process(module, *ros_args, params_file=None, namespace=None, env=None,
                 stop_timeout_s=10.0, log_dir=None):
    """
    Run ``python -m a_star_mpc_planner.ros.<module> --ros-args ...``; stop it on exit.

    ``ros_args`` are extra ``--ros-args`` items, e.g. ``'-p', 'mpc_rate_hz:=20.0'``;
    ``env``: extra environment variables. On exit a live process gets SIGINT, and SIGKILL
    after ``stop_timeout_s``. Yields the Popen; its combined output (kept in a file in
    ``log_dir``) is readable while it runs with ``.read_output()``, and after exit as
    ``.output``.
    """
    cmd = [sys.executable, '-m', f'a_star_mpc_planner.ros.{module}', '--ros-args']
    if params_file:
        cmd += ['--params-file', params_file]
    if namespace:
        cmd += ['-r', f'__ns:={namespace}']
    cmd += list(ros_args)
    log_dir = log_dir or tempfile.gettempdir()
    os.makedirs(log_dir, exist_ok=True)
    log = open(os.path.join(log_dir, f'{module}_{os.getpid()}_{time.time_ns()}.log'), 'w+')
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                            env={**os.environ, 'PYTHONUNBUFFERED': '1', **(env or {})})

    def read_output():
        with open(log.name) as f:
            return f.read()
    proc.read_output = read_output
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=stop_timeout_s)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        log.seek(0)
        proc.output = log.read()
        log.close()
