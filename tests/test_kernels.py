"""Generated Numba kernels (leadscrew._kernels): cached on disk, compiled in memory otherwise."""

from __future__ import annotations

import numpy as np

from leadscrew import _kernels, polynomials

SOURCE = '''
def double_all(x, out):
    for i in range(x.size):
        out[i] = 2.0 * x[i]
'''


def _run(kernel):
    x = np.arange(5.0)
    out = np.empty(5)
    kernel(x, out)
    return out


def test_kernel_source_and_numba_cache_land_in_the_cache_directory(tmp_path, monkeypatch):
    monkeypatch.setenv("LEADSCREW_CACHE_DIR", str(tmp_path))
    kernel = _kernels.load(SOURCE, "double_all", nogil=True)
    assert _run(kernel).tolist() == [0.0, 2.0, 4.0, 6.0, 8.0]
    directory = tmp_path / "kernels"
    (source_file,) = directory.glob("leadscrew_kernel_*.py")
    assert source_file.read_text() == SOURCE
    assert list((directory / "__pycache__").glob("*.nbi")), "Numba wrote no cache index"


def test_unwritable_cache_directory_compiles_in_memory(tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("LEADSCREW_CACHE_DIR", str(blocker))
    kernel = _kernels.load(SOURCE.replace("2.0", "3.0"), "double_all")
    assert _run(kernel).tolist() == [0.0, 3.0, 6.0, 9.0, 12.0]


def _helper_one(x):
    return x


def _helper_two(x):
    return -x


def test_a_changed_helper_gives_a_new_kernel_file(tmp_path, monkeypatch):
    # Numba's cache of a caller does not notice a change in the functions it calls, so
    # their source is part of the hash that names the kernel file
    monkeypatch.setenv("LEADSCREW_CACHE_DIR", str(tmp_path))
    for helper in (_helper_one, _helper_two, _helper_one):
        _kernels.load(SOURCE, "double_all", (helper,))
    assert len(list((tmp_path / "kernels").glob("leadscrew_kernel_*.py"))) == 2


def test_margin_kernel_of_every_degree_matches_the_roots():
    # second method: the verdict of polynomials built from their roots, degrees 1 to 8
    rng = np.random.default_rng(5)
    for n in range(1, 9):
        z = rng.uniform(0.2, 2.0, (50, n)) * rng.choice([-1.0, 1.0], (50, n))
        a = np.array([np.poly(row) for row in z])
        expected = np.where(np.all(z < 0, axis=1), polynomials.STABLE, polynomials.UNSTABLE)
        assert polynomials.classify(a).tolist() == expected.tolist(), f"degree {n}"
