"""Executors and process hygiene: workers pinned to one BLAS thread, dead with their parent,
SIGTERM handled like SIGINT, an unreachable scheduler reported in one line."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from leidensweep import threads
from leidensweep.errors import ParameterError
from leidensweep.executors import executor
from leidensweep.sweep import part_dir

#: a sweep of 40 points in chunks: the tests pause it at its first checkpoint (_paused_run.py),
#: so it need not be slow, and the fast preset keeps it cheap
SWEEP_CFG = """
[scene]
model = "halfspace"
preset = "fast"
[grid]
lam = { log = [1e-12, 1e-4], num = 40 }
"""


def children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d.name))
    return out


def alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"  # a zombie has already died


PAUSED = Path(__file__).with_name("_paused_run.py")
ROOT = Path(__file__).resolve().parent.parent


def start_sweep(tmp_path, workers=2):
    """A sweep paused (main process waiting, pool workers alive) after its first checkpoint:
    the test waits for that state, not for a time, so the run cannot finish first."""
    cfg = tmp_path / "slow.toml"
    cfg.write_text(SWEEP_CFG)
    out = tmp_path / "slow.nc"
    ready = tmp_path / "ready"
    p = subprocess.Popen([sys.executable, str(PAUSED), str(ready), "1", "run", str(cfg), "-o", str(out),
                          "--workers", str(workers), "--quiet"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, start_new_session=True)
    t0 = time.time()
    while not ready.exists() and p.poll() is None and time.time() - t0 < 300:
        time.sleep(0.05)
    assert ready.exists(), p.communicate(timeout=30)
    kids = children(p.pid)
    assert len(kids) >= 1, kids
    return p, kids, out


def finish(p, timeout=60):
    """(stdout, stderr) of a signalled run; on a hang, the run's thread dump in the failure."""
    try:
        return p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.kill(p.pid, signal.SIGUSR1)
        time.sleep(2)
        os.killpg(p.pid, signal.SIGKILL)
        out, err = p.communicate()
        pytest.fail(f"the run did not exit within {timeout} s of the signal; its threads:\n{err[-8000:]}")


def wait_dead(pids, timeout=10.0):
    t0 = time.time()
    while time.time() - t0 < timeout and any(alive(k) for k in pids):
        time.sleep(0.1)
    return [k for k in pids if alive(k)]


def test_sigkill_of_main_leaves_no_worker(tmp_path):
    p, kids, _ = start_sweep(tmp_path)
    os.kill(p.pid, signal.SIGKILL)  # the main process only: its workers must follow
    p.communicate(timeout=30)
    left = wait_dead(kids)
    for k in left:
        os.kill(k, signal.SIGKILL)
    assert not left, f"orphaned workers {left}"


def test_sigterm_is_an_interrupt(tmp_path):
    p, kids, out = start_sweep(tmp_path)
    os.kill(p.pid, signal.SIGTERM)
    _, err = finish(p)
    assert p.returncode == 143
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "terminated" in lines[0] and "re-run" in lines[0], err
    assert not wait_dead(kids)
    assert not out.exists() and list(part_dir(out).glob("chunk-*.npz"))


def test_ctrl_c_to_the_group_prints_no_worker_traceback(tmp_path):
    p, kids, out = start_sweep(tmp_path)
    os.killpg(p.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
    _, err = finish(p)
    assert p.returncode == 130
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert not wait_dead(kids)


def test_pool_workers_run_one_blas_thread():
    with executor("process", 2) as ex:
        got = [ex.submit(threads.current).result() for _ in range(4)]
    assert all(g and set(g) == {1} for g in got), got


def test_unreachable_scheduler_is_one_line(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[scene]\nmodel = \"rigid\"\n[grid]\nlam = [1.0, 2.0]\n")
    out = tmp_path / "c.nc"
    p = subprocess.run([sys.executable, "-m", "leidensweep.cli", "run", str(cfg), "-o", str(out), "--quiet",
                        "--executor", "dask", "--scheduler", "tcp://127.0.0.1:9"],
                       capture_output=True, text=True, timeout=120,
                       env={**os.environ, "LEIDENSWEEP_CONNECT_TIMEOUT_S": "2"})
    assert p.returncode == 2
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "scheduler" in lines[0], p.stderr
    assert not part_dir(out).exists() and not out.exists()


def test_malformed_scheduler_address():
    pytest.importorskip("distributed")
    with pytest.raises(ParameterError, match="scheduler"):
        with executor("dask", 1, "not an address"):
            pass


def test_sigint_stops_a_run_started_with_sigint_ignored(tmp_path):
    """A background job of a script (and some CI runners) starts with SIGINT ignored; `kill
    -INT` is then the only interrupt, and the run honours it (exit 130, chunks kept)."""
    cfg = tmp_path / "slow.toml"
    cfg.write_text(SWEEP_CFG)
    out, ready = tmp_path / "slow.nc", tmp_path / "ready"

    def ignore_sigint():
        os.setsid()
        signal.signal(signal.SIGINT, signal.SIG_IGN)

    p = subprocess.Popen([sys.executable, str(PAUSED), str(ready), "1", "run", str(cfg), "-o", str(out),
                          "--workers", "1", "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, preexec_fn=ignore_sigint)
    t0 = time.time()
    while not ready.exists() and p.poll() is None and time.time() - t0 < 300:
        time.sleep(0.05)
    assert ready.exists(), p.communicate(timeout=30)
    os.kill(p.pid, signal.SIGINT)
    _, err = finish(p)
    assert p.returncode == 130 and "re-run" in err, err
    assert list(part_dir(out).glob("chunk-*.npz"))


PAUSED_CMD = Path(__file__).with_name("_paused_cmd.py")


def _paused_command(tmp_path, name, args, preexec):
    """A command paused where it would compute (tests/_paused_cmd.py), once it is there."""
    ready = tmp_path / "ready"
    p = subprocess.Popen([sys.executable, str(PAUSED_CMD), str(ready), name, *args], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, preexec_fn=preexec, cwd=ROOT)
    t0 = time.time()
    while not ready.exists() and p.poll() is None and time.time() - t0 < 120:
        time.sleep(0.05)
    assert ready.exists(), p.communicate(timeout=30)
    return p


def _ignore_sigint():
    os.setsid()
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@pytest.mark.parametrize("name,args", [("solve", ["solve", "--R", "7e-3", "--E", "50e3"]),
                                       ("drop", ["drop"]),
                                       ("infer", ["infer", "data/synthetic_heights.csv", "--fit", "E"])])
def test_every_command_honours_sigint_started_ignored(tmp_path, name, args):
    """`solve`, `drop` and `infer`, started with SIGINT ignored (as `run` is above), stop on
    `kill -INT` with one line and exit 130 instead of computing on to the end."""
    p = _paused_command(tmp_path, name, args, _ignore_sigint)
    os.kill(p.pid, signal.SIGINT)
    _, err = finish(p)
    assert p.returncode == 130 and err.strip().splitlines() == ["leidensweep: interrupted"], err


def test_sigterm_stops_a_single_solve_as_a_termination(tmp_path):
    """SIGTERM to `solve` is a termination (exit 143), not the interrupt's 130."""
    p = _paused_command(tmp_path, "solve", ["solve", "--R", "7e-3", "--E", "50e3"], os.setsid)
    os.kill(p.pid, signal.SIGTERM)
    _, err = finish(p)
    assert p.returncode == 143 and err.strip().splitlines() == ["leidensweep: terminated"], err


def test_connect_timeout_from_the_environment_is_checked(monkeypatch):
    from leidensweep.executors import connect_timeout

    for bad in ("inf", "nan", "-1", "abc", "1e9"):
        monkeypatch.setenv("LEIDENSWEEP_CONNECT_TIMEOUT_S", bad)
        with pytest.raises(ParameterError) as e:
            connect_timeout()
        assert e.value.field == "LEIDENSWEEP_CONNECT_TIMEOUT_S"
    monkeypatch.setenv("LEIDENSWEEP_CONNECT_TIMEOUT_S", "2.5")
    assert connect_timeout() == 2.5


def test_scheduler_that_never_answers_is_refused_in_time(tmp_path):
    """A server that accepts the TCP connection and never speaks: refused with one line
    after the connect timeout (plus the handshake's grace), not a hang."""
    import socket
    import threading

    pytest.importorskip("distributed")
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    port = srv.getsockname()[1]
    held = []
    stop = threading.Event()

    def accept():
        srv.settimeout(0.2)
        while not stop.is_set():
            try:
                held.append(srv.accept()[0])   # accept, never answer
            except OSError:
                pass

    threading.Thread(target=accept, daemon=True).start()
    cfg = tmp_path / "c.toml"
    cfg.write_text("[scene]\nmodel = \"rigid\"\n[grid]\nlam = [1.0, 2.0]\n")
    try:
        p = subprocess.run([sys.executable, "-m", "leidensweep.cli", "run", str(cfg), "-o", str(tmp_path / "c.nc"),
                            "--quiet", "--executor", "dask", "--scheduler", f"tcp://127.0.0.1:{port}"],
                           capture_output=True, text=True, timeout=120,
                           env={**os.environ, "LEIDENSWEEP_CONNECT_TIMEOUT_S": "1"})
    finally:
        stop.set()
        for c in held:
            c.close()
        srv.close()
    assert p.returncode == 2, p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "scheduler" in lines[0], p.stderr


@pytest.mark.parametrize("args,field", [(["--blas-threads", "99999999999999999999"], "blas-threads"),
                                        (["--blas-threads", "1000"], "blas-threads")])
def test_thread_and_worker_knobs_are_bounded(tmp_path, args, field):
    from leidensweep.cli import main

    assert main([*args, "solve", "--lambda", "1"]) == 2


def test_bad_blas_environment_is_one_line_under_run(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[scene]\nmodel = \"rigid\"\n[grid]\nlam = [1.0, 2.0]\n")
    p = subprocess.run([sys.executable, "-m", "leidensweep.cli", "run", str(cfg), "-o", str(tmp_path / "c.nc"),
                        "--quiet", "--workers", "2"], capture_output=True, text=True, timeout=120,
                       env={**os.environ, "LEIDENSWEEP_BLAS_THREADS": "abc"})
    assert p.returncode == 2
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "LEIDENSWEEP_BLAS_THREADS" in lines[0], p.stderr


def test_worker_count_is_bounded():
    from leidensweep.executors import MAX_WORKERS_PER_CORE, check_workers, default_workers

    top = MAX_WORKERS_PER_CORE * default_workers()
    assert check_workers(top) == top
    with pytest.raises(ParameterError, match="per available core"):
        check_workers(top + 1)


def test_scheduler_without_workers_is_refused(tmp_path):
    """A reachable scheduler with no worker would take the run and never solve it: refused
    in one line after the connect timeout."""
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(n_workers=0, host="127.0.0.1", dashboard_address=None, processes=False,
                                       protocol="tcp")
    try:
        cfg = tmp_path / "c.toml"
        cfg.write_text("[scene]\nmodel = \"rigid\"\n[grid]\nlam = [1.0, 2.0]\n")
        p = subprocess.run([sys.executable, "-m", "leidensweep.cli", "run", str(cfg), "-o", str(tmp_path / "c.nc"),
                            "--quiet", "--executor", "dask", "--scheduler", cluster.scheduler_address],
                           capture_output=True, text=True, timeout=120,
                           env={**os.environ, "LEIDENSWEEP_CONNECT_TIMEOUT_S": "1"})
    finally:
        cluster.close()
    assert p.returncode == 2, p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip() and "distributed" not in ln]
    assert any("at least one worker" in ln for ln in lines), p.stderr
