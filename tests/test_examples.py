"""Every ``docs/examples/*.py`` runs as a test (STYLE example 9).

The contract for an example script:

- it runs as ``python docs/examples/<name>.py --out PATH`` from any working directory and writes its
  (main) output file, if it has one, to ``PATH`` and nowhere else (a default under ``docs/`` is fine
  for people; the test always passes a path inside a temporary directory);
- it works headless (the test sets ``MPLBACKEND=Agg``) and with warnings turned into errors
  (``python -W error``, like ``filterwarnings = error`` in pytest);
- it finishes in seconds and ends with a sanity check (``assert``), so a wrong result fails here.
"""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "docs" / "examples").glob("*.py"))
#: Seconds an example may take here before it counts as hung (they should need only a few).
TIMEOUT_S = 120.0
#: Examples that must write their ``--out`` file.
WRITES_OUTPUT = {"paper_figures"}


def test_examples_exist():
    assert EXAMPLES, "docs/examples holds no example scripts"


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs(script, tmp_path):
    out = tmp_path / f"{script.stem}.png"
    env = dict(os.environ, MPLBACKEND="Agg", MPLCONFIGDIR=str(tmp_path / "mplconfig"))
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH", "")]))
    result = subprocess.run(
        [sys.executable, "-W", "error", str(script), "--out", str(out)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
        check=False,
    )
    assert result.returncode == 0, f"{script.name} failed:\n{result.stdout}\n{result.stderr}"
    if script.stem in WRITES_OUTPUT:
        assert out.is_file() and out.stat().st_size > 0, f"{script.name} did not write {out}"
    strays = sorted(p.name for p in tmp_path.iterdir() if p.name not in {out.name, "mplconfig"})
    assert not strays, f"{script.name} wrote into its working directory: {strays}"
