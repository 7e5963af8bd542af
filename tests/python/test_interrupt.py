"""Training from Python releases the GIL, and Ctrl-C (a real SIGINT) stops it with a
checkpoint and KeyboardInterrupt (docs/DESIGN.md section 14)."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import gladius
from conftest import TINY

SETTINGS = dict(backend="cpu", seeds=2, verbose=False, **dict(TINY, log_every=100))

# The child trains, says when its first log point has passed, and reports how it ended.
CHILD = textwrap.dedent(
    """
    import json, sys
    import gladius
    dataset, out, settings = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])

    def tell(point):
        print("logged", point["iteration"], flush=True)

    try:
        gladius.train(dataset, out=out, callback=tell, **settings)
        print(json.dumps({"ended": "complete"}), flush=True)
    except KeyboardInterrupt as e:
        print(json.dumps({"ended": "KeyboardInterrupt", "message": str(e)}), flush=True)
    """
)


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a process is POSIX")
def test_sigint_stops_with_a_checkpoint_and_raises_keyboard_interrupt(cartpole, tmp_path):
    iters = 200_000  # far more than the run lives: the signal must end it
    out = tmp_path / "interrupted"
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, cartpole.path, str(out),
         json.dumps(dict(SETTINGS, iters=iters))],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=os.environ.copy(),
    )
    try:
        first = child.stdout.readline()
        assert first.startswith("logged 100"), first + child.stderr.read()
        child.send_signal(signal.SIGINT)  # what Ctrl-C in a terminal sends
        rest, errors = child.communicate(timeout=120)
    finally:
        child.kill()
    assert child.returncode == 0, errors
    report = json.loads(rest.strip().splitlines()[-1])
    assert report["ended"] == "KeyboardInterrupt", rest + errors
    assert "stopped by Interrupt at iteration" in report["message"]
    assert f"gladius.resume('{out}')" in report["message"]

    # A valid checkpoint where it stopped, within a poll of the signal, long before the end.
    stopped_at = int(report["message"].split("at iteration ")[1].split()[0])
    assert 100 <= stopped_at < iters
    assert (out / f"checkpoint-{stopped_at}.gckpt").exists()
    model = gladius.load(out)
    assert model.iteration == stopped_at
    assert np.all(np.isfinite(model.q(np.zeros((3, 4), dtype=np.float32))))
    assert not (out / "gladius.lock").exists() or _lock_is_free(out)


def _lock_is_free(folder):
    """A lock file may stay behind; what matters is that no process holds it."""
    import fcntl

    with open(folder / "gladius.lock") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return False
        fcntl.flock(f, fcntl.LOCK_UN)
    return True


def test_an_interrupted_run_resumes_to_the_uninterrupted_result(cartpole, tmp_path):
    """KeyboardInterrupt from the interpreter's own SIGINT handler, raised in this process
    while the run trains with the GIL released; the resumed run ends byte for byte where an
    uninterrupted one does."""
    settings = dict(SETTINGS, iters=600)
    whole = gladius.train(cartpole.path, out=tmp_path / "whole", **settings)

    def interrupt_after_the_first_log_point(point):
        if point["iteration"] == 100:
            # Delivered to the process; Python's handler runs when the training loop next
            # asks (PyErr_CheckSignals), at most 50 iterations later.
            threading.Thread(target=os.kill, args=(os.getpid(), signal.SIGINT)).start()

    with pytest.raises(KeyboardInterrupt, match="stopped by Interrupt at iteration"):
        gladius.train(cartpole.path, out=tmp_path / "cut",
                      callback=interrupt_after_the_first_log_point, **settings)
    checkpoints = sorted((tmp_path / "cut").glob("checkpoint-*.gckpt"))
    assert checkpoints and "checkpoint-600" not in checkpoints[-1].name
    resumed = gladius.resume(tmp_path / "cut", verbose=False)
    assert resumed.metrics["iteration"][-1] == 600
    assert (tmp_path / "cut" / "checkpoint-600.gckpt").read_bytes() == (
        tmp_path / "whole" / "checkpoint-600.gckpt"
    ).read_bytes()
    np.testing.assert_array_equal(resumed.metrics["mean_q"][-1], whole.metrics["mean_q"][-1])


def test_the_gil_is_released_while_training(cartpole, tmp_path):
    finished = threading.Event()
    result = {}

    def train():
        start = time.perf_counter()
        try:
            # One log point, at the end: no callback or progress line takes the GIL before.
            # 100k iterations: a second or more even on a fast idle machine, long against the
            # scheduler's time slices, so that a held GIL would show as one long wait.
            result["run"] = gladius.train(cartpole.path, out=tmp_path, iters=100_000,
                                          **dict(SETTINGS, seeds=1, log_every=100_000))
        finally:
            result["seconds"] = time.perf_counter() - start
            finished.set()

    worker = threading.Thread(target=train)
    last = time.perf_counter()
    longest_wait = 0.0
    worker.start()
    while not finished.is_set():  # Python bytecode: runs only while this thread has the GIL
        now = time.perf_counter()
        longest_wait = max(longest_wait, now - last)
        last = now
    worker.join()
    assert result["run"].metrics["iteration"][-1] == 100_000
    # Released, this loop runs all through the run, waiting only on the scheduler; held, it
    # would wait the whole run at once.
    assert result["seconds"] > 0.5
    assert longest_wait < 0.3 * result["seconds"], (longest_wait, result["seconds"])
