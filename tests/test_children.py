"""Every child process ends with cosim, even when cosim gets SIGKILL (`cosim.children`): the web server of
`--rerun serve` lets go of its port, the busy workers of a local pool and of a Dask LocalCluster exit, and
the fallback for systems without prctl (a thread that watches the parent) does the same.

The 2 s bound is the issue's: a death signal arrives at once, the fallback polls every 0.2 s, and the rest is
the scheduling of a loaded machine."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from cosim import children
from cosim.sinks import rerun_target

GONE_WITHIN_S = 2.0
linux_only = pytest.mark.skipif(children._PRCTL is None, reason="no prctl here: children are tied by the "
                                "watching thread only, and a foreign program not at all (the stated limit)")


def _gone(pid: int) -> bool:
    """True when `pid` no longer runs: no such process, or a zombie left for its new parent to reap (this
    test's reaper, or a container's init, which may never reap it)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return True
    return state in ("Z", "X")


def _wait_gone(pids: list[int], timeout_s: float) -> float:
    """Seconds until every pid of `pids` is gone; fails past `timeout_s`."""
    start = time.monotonic()
    while not all(_gone(pid) for pid in pids):
        assert time.monotonic() - start < timeout_s, f"still running after {timeout_s} s: " + \
            str([pid for pid in pids if not _gone(pid)])
        time.sleep(0.02)
    return time.monotonic() - start


def _children_of(pid: int) -> list[int]:
    """The child pids of `pid` (Linux /proc: every thread's list)."""
    found = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        found += [int(child) for child in (task / "children").read_text().split()]
    return found


def _free_port_pair() -> int:
    """A port P with P and P + 1 free on 127.0.0.1 (`--rerun serve=P` serves P and its data on P + 1)."""
    for _ in range(50):
        with socket.socket() as probe:
            probe.bind(("127.0.0.1", 0))
            port = probe.getsockname()[1]
        if port < 65535 and _bindable(port) and _bindable(port + 1):
            return port
    pytest.skip("no pair of free ports found")


def _bindable(port: int) -> bool:
    with socket.socket() as probe:
        try:
            probe.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def _serving(port: int) -> bool:
    try:
        socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
        return True
    except OSError:
        return False


@linux_only
@pytest.mark.slow
def test_a_killed_cosim_leaves_no_web_server_behind(tmp_path):
    viewer = rerun_target.find_viewer()
    if viewer is None:
        pytest.skip("no rerun binary: --rerun serve cannot start its web server here")
    port = _free_port_pair()
    cosim = subprocess.Popen([sys.executable, "-c", "import sys; from cosim.cli import main; sys.exit(main())",
                              "fly", "--plant", "paper", "--duration", "60", "--mavlink", "off",
                              "--rerun", f"serve={port}"],
                             cwd=tmp_path, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120  # the import of rerun and a first compile, on a loaded machine
        while not _serving(port):
            if cosim.poll() is not None:
                pytest.fail(f"cosim ended before serving: {cosim.stderr.read().decode()[-500:]}")
            assert time.monotonic() < deadline, "the web viewer never served its port"
            time.sleep(0.1)
        web = [pid for pid in _children_of(cosim.pid)
               if b"--serve-web" in Path(f"/proc/{pid}/cmdline").read_bytes()]
        assert len(web) == 1, _children_of(cosim.pid)
        cosim.kill()  # SIGKILL: no clean-up of cosim's runs
        cosim.wait(timeout=10)
        took = _wait_gone(web, GONE_WITHIN_S)
        assert not _serving(port) and _bindable(port)  # the next --rerun serve on this port can start
        print(f"web server gone {took:.3f} s after cosim's SIGKILL")
    finally:
        if cosim.poll() is None:
            cosim.kill()
            cosim.wait()


def _kill_owner(code: str) -> tuple[list[str], float]:
    """Run `code` in an owner process that prints one line (its children's pids first), SIGKILL the owner,
    and return the line's words and how long its children took to be gone (at most `GONE_WITHIN_S`)."""
    owner = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        words = owner.stdout.readline().split()
        pids = [int(word) for word in words if word.isdigit()]
        assert pids and not any(_gone(pid) for pid in pids) and set(pids) <= set(_children_of(owner.pid))
        owner.kill()
        owner.wait(timeout=10)
        return words, _wait_gone(pids, GONE_WITHIN_S)
    finally:
        if owner.poll() is None:
            owner.kill()
            owner.wait()


POOL = textwrap.dedent("""
    import sys, time
    from cosim.campaign.executors import LocalPool

    pool = LocalPool(2)
    futures = [pool.submit(time.sleep, 600) for _ in range(2)]  # both busy: an idle one would see its pipe close
    time.sleep(0.5)
    print(" ".join(str(p.pid) for p in pool._processes), flush=True)
    time.sleep(600)
""")


@linux_only
@pytest.mark.slow
def test_a_killed_pool_owner_leaves_no_busy_worker_behind():
    workers, took = _kill_owner(POOL)
    assert len(workers) == 2
    print(f"pool workers gone {took:.3f} s after their owner's SIGKILL")


DASK = textwrap.dedent("""
    import os, time
    from cosim.campaign.executors import open_pool

    with open_pool("dask", None, 2) as pool:
        futures = [pool.executor.submit(time.sleep, 600) for _ in range(2)]
        time.sleep(1.0)
        client = pool.executor._client
        print(" ".join(str(pid) for pid in client.run(os.getpid).values()), flush=True)
        time.sleep(600)
""")


@linux_only
@pytest.mark.slow
def test_a_killed_dask_cluster_owner_leaves_no_worker_behind():
    """distributed ties a LocalCluster's worker processes itself (`cosim.children`): checked, not assumed."""
    pytest.importorskip("distributed")
    workers, took = _kill_owner(DASK)
    assert len(workers) == 2
    print(f"Dask workers gone {took:.3f} s after their owner's SIGKILL")


TIED_CHILD = textwrap.dedent("""
    import os, subprocess, sys, time
    code = ("import os, sys, time; from cosim import children; children._PRCTL = {prctl}; "
            "print(children.tie_to_parent(int(sys.argv[1])), flush=True); time.sleep(600)")
    child = subprocess.Popen([sys.executable, "-c", code, str(os.getpid())], stdout=subprocess.PIPE, text=True)
    print(child.pid, child.stdout.readline().strip(), flush=True)
    time.sleep(600)
""")


@pytest.mark.parametrize("prctl, how", [("children._PRCTL", "prctl"), ("None", "watch")])
def test_a_tied_python_child_ends_with_its_killed_parent(prctl, how):
    if how == "prctl" and children._PRCTL is None:
        pytest.skip("no prctl here")
    (_, said), _ = _kill_owner(TIED_CHILD.format(prctl=prctl))
    assert said == how


def test_a_child_whose_parent_died_before_it_was_tied_ends_at_once():
    """The race prctl leaves: the parent already gone (here: a pid that is not the parent's) at the call."""
    code = "import os, time; from cosim import children; children.tie_to_parent(os.getppid() + 1); time.sleep(60)"
    done = subprocess.run([sys.executable, "-c", code], timeout=30)
    assert done.returncode in (-signal.SIGTERM, 128 + signal.SIGTERM)
