"""Ctrl-C interrupts the long native calls (issue: hardening).

Each call runs in a subprocess; SIGINT is sent once it is under way and the
subprocess must end promptly with a KeyboardInterrupt traceback (not a
PanicException, not a hang).
"""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")

# Calls that run for many seconds (or forever) with these arguments.
LONG_CALLS = {
    "formation.monte_carlo": (
        "from shoal import formation\n"
        "formation.monte_carlo(formation.diamond([20, 21] * 10), 2000, t_end=1000.0)"
    ),
    "formation.simulate": (
        "from shoal import formation\n"
        "formation.simulate(formation.diamond([30, 31] * 15), t_end=1e5, sample_interval=100.0)"
    ),
    "formation.simulate adaptive": (
        "from shoal import formation\n"
        "formation.simulate(formation.diamond([30, 31] * 15), t_end=1e5, sample_interval=1e4,"
        " adaptive_tol=1e-12)"
    ),
    "sim.run": (
        "from shoal import sim\n"
        "sim.run(sim.swim(duration=3000.0))"
    ),
    "link.simulate": (
        "from shoal import link\n"
        "link.simulate(14, 3600)"
    ),
}

READY = "READY"


def _start(body: str) -> subprocess.Popen:
    script = "import sys\nprint('%s', flush=True)\n%s\nprint('FINISHED', flush=True)\n" % (
        READY,
        body,
    )
    return subprocess.Popen(
        [sys.executable, "-c", script],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.mark.parametrize("name", sorted(LONG_CALLS))
def test_sigint_interrupts_promptly(name):
    p = _start(LONG_CALLS[name])
    try:
        assert p.stdout.readline().strip() == READY
        time.sleep(1.0)
        assert p.poll() is None, "the call ended before the signal: make it longer"
        sent = time.monotonic()
        os.kill(p.pid, signal.SIGINT)
        out, err = p.communicate(timeout=2.0)
        elapsed = time.monotonic() - sent
    except subprocess.TimeoutExpired:
        p.kill()
        p.communicate()
        pytest.fail("%s did not stop within 2 s of SIGINT" % name)
    assert "FINISHED" not in out
    assert "PanicException" not in err, err
    assert "KeyboardInterrupt" in err, err
    assert p.returncode != 0
    assert elapsed < 2.0


def test_pending_sigint_before_first_numpy_call():
    """A KeyboardInterrupt pending at the first call returning arrays stays a
    KeyboardInterrupt (the NumPy API is fetched at import, not then)."""
    script = textwrap.dedent(
        """
        import signal
        from shoal import formation
        try:
            signal.raise_signal(signal.SIGINT)
            formation.random_phases(5, 1)
        except KeyboardInterrupt:
            print("KI")
        except BaseException as e:
            print("OTHER", type(e).__module__, type(e).__name__, e)
        else:
            print("NONE")
        # And the API works afterwards.
        print(formation.random_phases(3, 1).shape)
        """
    )
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert "PanicException" not in r.stderr + r.stdout, r.stderr
    lines = r.stdout.split()
    assert lines[0] in ("KI", "NONE"), r.stdout + r.stderr
    assert "(3,)" in r.stdout, r.stdout + r.stderr


def test_sigint_pending_when_first_arrays_are_made():
    """SIGINT arrives while a native call (not polling signals, GIL released)
    runs; the call then makes the process's first NumPy arrays with the
    KeyboardInterrupt pending: KeyboardInterrupt, not PanicException (the
    numpy crate used to import its API capsule right then, and panic)."""
    script = textwrap.dedent(
        """
        import os, signal, threading
        from shoal import _shoal, formation
        g = formation._graph(formation.diamond([10, 11] * 5))
        threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGINT)).start()
        try:
            _shoal.formation_coupled_cpgs(g, [0.0] * 105, 200.0, sample=50.0)
        except KeyboardInterrupt:
            print("KI")
        except BaseException as e:
            print("OTHER", type(e).__module__, type(e).__name__, e)
        else:
            print("NONE")
        """
    )
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert "PanicException" not in r.stderr + r.stdout, r.stderr
    assert r.stdout.split()[:1] == ["KI"], r.stdout + r.stderr


def test_short_calls_return_at_once():
    """A short call returns as soon as its work is done (no fixed wait)."""
    from shoal import formation

    g = formation.diamond([2, 3])
    formation.simulate(g, t_end=0.01)
    t0 = time.perf_counter()
    for _ in range(50):
        formation.simulate(g, t_end=0.01)
    assert (time.perf_counter() - t0) / 50 < 0.015
