"""numba's cache folder follows the kernel sources (rotorkernel.cache): an edit of a module that a
kernel calls, with the kernel's own file untouched, must not load the kernel compiled before it."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from rotorkernel import cache

REPO = Path(__file__).resolve().parents[2]

#: Prints numba's cache folder and the folder of one cached kernel of rotorkernel.integrate, which
#: calls rotorkernel.model's right-hand side.
PROBE = """
from numba.core import config
from numba.core.registry import CPUDispatcher
import rotorkernel
from rotorkernel import integrate
k = next(f for f in vars(integrate).values() if isinstance(f, CPUDispatcher) and f._cache._cache_path)
print(rotorkernel.__file__)
print(config.CACHE_DIR)
print(k._cache._cache_path)
"""


@pytest.mark.parametrize("base, digest, expected", [
    ("/c", "abc", "/c/rotorkernel-abc"),
    ("/c/rotorkernel-abc", "abc", "/c/rotorkernel-abc"),            # set by a parent process: kept
    ("/c/rotorkernel-old", "abc", "/c/rotorkernel-old/rotorkernel-abc"),
])
def test_kernel_cache_dir_of_a_base_and_a_digest(base, digest, expected):
    assert cache.kernel_cache_dir(base, digest) == expected


def test_without_a_base_the_folder_is_under_the_default_base():
    assert cache.kernel_cache_dir(None, "abc") == os.path.join(cache.default_base(), "rotorkernel-abc")
    assert cache.kernel_cache_dir("", "abc") == cache.kernel_cache_dir(None, "abc")


def _probe(package_root: Path, cache_dir: Path) -> list[str]:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir), PYTHONPATH=str(package_root))
    res = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True,
                         cwd=package_root, timeout=300)
    assert res.returncode == 0, res.stderr
    return res.stdout.split("\n")[:3]


def test_an_edit_of_a_called_module_gives_the_kernels_a_new_cache_folder(tmp_path):
    root = tmp_path / "src"
    shutil.copytree(REPO / "rotorkernel", root / "rotorkernel", ignore=shutil.ignore_patterns("__pycache__"))
    before = _probe(root, tmp_path / "numba")
    assert before[0] == str(root / "rotorkernel" / "__init__.py")  # the copy, not the checkout
    assert Path(before[1]) == tmp_path / "numba" / f"rotorkernel-{cache.source_hash(root / 'rotorkernel')}"
    assert before[2].startswith(before[1])
    model = root / "rotorkernel" / "model.py"
    stamp = model.stat()
    os.utime(model, ns=(stamp.st_atime_ns, stamp.st_mtime_ns + 10**9))  # a new time stamp alone
    assert _probe(root, tmp_path / "numba") == before
    model.write_text(model.read_text() + "\n# an edit of the right-hand side's module\n")
    after = _probe(root, tmp_path / "numba")
    assert after[1] != before[1] and after[2].startswith(after[1])  # integrate.py itself is unchanged
