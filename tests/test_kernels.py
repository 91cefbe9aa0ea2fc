"""The serial and parallel twins of a kernel keep separate on-disk caches (numba keys a cache by function name
and signature only, so twins of one function would load each other's code)."""

import subprocess
import sys
import textwrap


def test_twins_do_not_share_a_cache(tmp_path):
    (tmp_path / "twin_mod.py").write_text(textwrap.dedent("""
        import numba
        import numpy as np
        from fishmotion.kernels import serial_and_parallel

        def total(x, out):
            for i in numba.prange(x.shape[0]):
                out[i] = x[i] * 2.0

        serial, parallel = serial_and_parallel(total)
        fast_serial, fast_parallel = serial_and_parallel(total, fastmath={"nnan", "ninf", "nsz"})
    """))
    run = textwrap.dedent("""
        import sys, numpy as np, twin_mod
        first = getattr(twin_mod, sys.argv[1])
        x = np.arange(8.0); out = np.empty(8)
        first(x, out)
        assert (out == 2 * x).all()
        print(sum(first.stats.cache_hits.values()), sum(first.stats.cache_misses.values()))
    """)
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin"}

    def first_call(name):
        out = subprocess.run([sys.executable, "-c", run, name], cwd=tmp_path, env=env, capture_output=True,
                             text=True, check=True)
        hits, misses = out.stdout.split()
        return int(hits), int(misses)

    assert first_call("serial") == (0, 1)  # compiled and cached
    # the parallel twin finds no entry of the serial one (with one shared cache it would load it: a hit)
    assert first_call("parallel") == (0, 1)
    assert first_call("parallel") == (1, 0)  # its own entry, from the run before
    assert first_call("serial") == (1, 0)
    assert first_call("fast_serial") == (0, 1)  # other options: not the plain twin's entry
    assert first_call("fast_serial") == (1, 0)  # and its own name is the same in the next process
