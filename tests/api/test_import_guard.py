"""`import rotorpipe` refuses a foreign top-level `pipeline` package that would shadow its own."""

from __future__ import annotations

import os
import subprocess
import sys


def _import_rotorpipe(cwd, extra_path=None) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    if extra_path is not None:
        env["PYTHONPATH"] = str(extra_path)
    return subprocess.run([sys.executable, "-c", "import rotorpipe; print(rotorpipe.__version__)"],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=120)


def test_foreign_pipeline_package_is_refused(tmp_path):
    foreign = tmp_path / "site"
    (foreign / "pipeline").mkdir(parents=True)
    (foreign / "pipeline" / "__init__.py").write_text('"""Someone else\'s pipeline."""\n')
    proc = _import_rotorpipe(tmp_path, foreign)
    assert proc.returncode != 0
    assert "another package named 'pipeline' shadows it" in proc.stderr
    assert str(foreign / "pipeline" / "__init__.py") in proc.stderr


def test_import_works_without_one(tmp_path):
    proc = _import_rotorpipe(tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == __import__("importlib.metadata").metadata.version("rotorpipe")
