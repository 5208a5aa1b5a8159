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

SLOW_CFG = """
[scene]
model = "halfspace"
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


def start_sweep(tmp_path, workers=2):
    cfg = tmp_path / "slow.toml"
    cfg.write_text(SLOW_CFG)
    out = tmp_path / "slow.nc"
    p = subprocess.Popen([sys.executable, "-m", "leidensweep.cli", "run", str(cfg), "-o", str(out),
                          "--workers", str(workers), "--quiet"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, start_new_session=True)
    pdir = part_dir(out)
    t0 = time.time()
    while time.time() - t0 < 120 and not list(pdir.glob("chunk-*.npz")):
        time.sleep(0.05)
    assert p.poll() is None, "the sweep finished before it could be interrupted"
    kids = children(p.pid)
    assert len(kids) >= workers, kids
    return p, kids, out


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
    _, err = p.communicate(timeout=30)
    assert p.returncode == 143
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "terminated" in lines[0] and "re-run" in lines[0], err
    assert not wait_dead(kids)
    assert not out.exists() and list(part_dir(out).glob("chunk-*.npz"))


def test_ctrl_c_to_the_group_prints_no_worker_traceback(tmp_path):
    p, kids, out = start_sweep(tmp_path)
    os.killpg(p.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
    _, err = p.communicate(timeout=30)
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
