"""``midsurf_lib.parallel.map_items``: input order, failure records, dead workers, stopping."""

from __future__ import annotations

import functools
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from midsurf_lib.errors import MidSurfError
from midsurf_lib.parallel import Failure, Worker, default_jobs, map_items

REPO = Path(__file__).resolve().parent.parent


def _slow_square(x):
    """Later items finish first, so completion order differs from input order."""
    time.sleep(0.05 * (5 - x % 5))
    if x == 3:
        raise MidSurfError(f"part {x}: not a solid")
    return x * x


def _pid_and_threads(_):
    return os.getpid(), os.environ.get("OMP_NUM_THREADS")


def test_results_in_input_order_with_failure_records():
    seen = []
    serial = map_items(_slow_square, range(8), jobs=1)
    pooled = map_items(_slow_square, range(8), jobs=2, on_result=lambda k, r: seen.append(k))
    assert pooled == serial
    assert [r for k, r in enumerate(pooled) if k != 3] == [0, 1, 4, 16, 25, 36, 49]
    fail = pooled[3]
    assert isinstance(fail, Failure) and fail.index == 3 and fail.kind == "MidSurfError"
    assert str(fail) == "part 3: not a solid"
    assert sorted(seen) == list(range(8)) and seen != list(range(8))  # reported as they finish


def test_other_exceptions_are_records_too():
    out = map_items(int, ["1", "x", "3"], jobs=2)
    assert out[0] == 1 and out[2] == 3
    assert out[1].kind == "ValueError" and "invalid literal" in str(out[1]) and str(out[1]).startswith("ValueError: ")


def test_jobs_one_runs_here_and_workers_get_their_share_of_threads(monkeypatch):
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    assert map_items(_pid_and_threads, [0], jobs=1)[0][0] == os.getpid()
    out = map_items(_pid_and_threads, range(4), jobs=2)
    pids = {p for p, _ in out}
    assert os.getpid() not in pids and 1 <= len(pids) <= 2
    assert {t for _, t in out} == {str(max(1, default_jobs() // 2))}
    with pytest.raises(MidSurfError, match="jobs must be at least 1"):
        map_items(abs, [1], jobs=0)
    assert map_items(abs, [], jobs=4) == []


def test_a_worker_that_dies_fails_its_item_only():
    # os._exit(code) kills the worker running item ``code``; the others run on a fresh worker
    out = map_items(_exit_on_seven, range(10), jobs=2)
    assert out[7].kind == "WorkerDied" and "exit status 7" in out[7].error
    assert [r for k, r in enumerate(out) if k != 7] == [k for k in range(10) if k != 7]
    out = map_items(functools.partial(_kill_self_on, 2), range(4), jobs=2)
    assert out[2].kind == "WorkerDied" and "signal 9" in out[2].error and out[3] == 3


def _exit_on_seven(x):
    if x == 7:
        os._exit(7)
    return x


def _kill_self_on(bad, x):
    if x == bad:
        os.kill(os.getpid(), signal.SIGKILL)
    return x


def test_unpicklable_results_are_records():
    out = map_items(_lambda_result, [1, 2], jobs=2)
    assert all(isinstance(r, Failure) and "cannot be sent back" in r.error for r in out)


def _lambda_result(x):
    return lambda: x


_STATE = {}


def _remember(value):
    _STATE["value"] = value


def _recall(x):
    return _STATE.get("value"), x, os.getpid()


def test_one_worker_keeps_its_state_between_calls():
    with Worker(_recall, initializer=functools.partial(_remember, "loaded")) as w:
        assert w.call(1)[:2] == ("loaded", 1)
        pid = w.call(2)[2]
        assert pid == w.pid != os.getpid()
    assert not _alive(pid) or _wait_for(lambda: not _alive(pid), 5.0)
    w = Worker(_exit_on_seven)
    assert w.call(3) == 3
    dead = w.call(7)
    assert isinstance(dead, Failure) and dead.kind == "WorkerDied" and w.conn.closed


STOPPER = textwrap.dedent(
    """
    import os, sys, time
    from pathlib import Path
    from midsurf_lib.parallel import map_items

    def hold(k):
        Path(sys.argv[1], f"{os.getpid()}").write_text("")
        time.sleep(60)
        return k

    if __name__ == "__main__":
        try:
            map_items(hold, range(4), jobs=2)
        except (KeyboardInterrupt, SystemExit) as exc:
            # stay alive a while: the workers must be gone before the parent exits
            Path(sys.argv[1]).with_name("stopped").write_text(type(exc).__name__)
            time.sleep(30)
    """
)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie waiting for its reaper counts as gone
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return True


def _wait_for(cond, timeout=60.0):
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if cond():
            return True
        time.sleep(0.1)
    return False


@pytest.mark.parametrize("sig,caught", [(signal.SIGTERM, "SystemExit"), (signal.SIGINT, "KeyboardInterrupt"), (signal.SIGKILL, None)])
def test_stopping_the_parent_stops_the_workers(tmp_path, sig, caught):
    """SIGTERM and Ctrl-C: the parent kills its workers before the exception leaves the
    map (checked while the parent still lives); SIGKILL: the workers die with it."""
    script = tmp_path / "stopper.py"
    script.write_text(STOPPER)
    marks = tmp_path / "pids"
    marks.mkdir()
    proc = subprocess.Popen([sys.executable, str(script), str(marks)], cwd=REPO)
    try:
        assert _wait_for(lambda: len(list(marks.iterdir())) == 2), "the two workers did not start"
        workers = [int(p.name) for p in marks.iterdir()]
        proc.send_signal(sig)
        if caught:
            assert _wait_for(lambda: (tmp_path / "stopped").is_file(), 30.0)
            assert (tmp_path / "stopped").read_text() == caught
            assert not any(_alive(p) for p in workers), "a worker outlived the map"
            assert proc.poll() is None
        else:
            assert proc.wait(30) == -signal.SIGKILL
            assert _wait_for(lambda: not any(_alive(p) for p in workers), 10.0), "a worker outlived its parent"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)


# ----------------------------------------------------------------------------- features build


def test_features_build_uses_every_core_and_fails_files_not_the_build(tmp_path, capsys):
    """``midsurf features build`` defaults to all cores; a file whose worker raises
    something other than MidSurfError (a folder named ``.step``) fails that file only."""
    import shutil

    from midsurf_lib.cli import main
    from midsurf_lib.features import FeatureConfig
    from midsurf_lib.features.cache import build_cache

    steps = sorted((REPO / "data" / "samples").glob("*.step"))[:2]
    folder = tmp_path / "parts"
    folder.mkdir()
    for s in steps:
        shutil.copy(s, folder / s.name)
    cache = tmp_path / "cache"
    rc = main(["features", "build", str(folder), "--cache", str(cache), "--quiet", "--rays-per-face", "16"])
    out = capsys.readouterr().out
    assert rc == 0 and f"on {min(default_jobs(), 2)} local job(s)" in out and "2 model(s) cached" in out
    (folder / "odd.step").mkdir()  # not a file: reading it raises IsADirectoryError in the worker
    res = build_cache([folder / "odd.step", *steps], tmp_path / "c2", FeatureConfig(rays_per_face=16), jobs=2, progress=False)
    assert [bool(r.error) for r in res] == [True, False, False]
    assert res[0].error.startswith("IsADirectoryError") and res[1].n_faces > 0


def test_costliest_items_are_handed_out_first():
    seen = []
    out = map_items(_pid_and_threads, range(6), jobs=2, on_result=lambda k, r: seen.append(k), cost=lambda x: x)
    assert len(out) == 6 and all(isinstance(r, tuple) for r in out)  # input order kept
    assert seen[0] in (5, 4)  # only the two costliest were handed out before a first result came back
