"""The code blocks of docs/environment.md, run as written (each in its own interpreter, so that
RLlib's ray and torch's threads do not leak into the rest of the suite). A block marked
``<!-- snippet: name -->`` needs the libraries listed in ``NEEDS``; it is skipped, with the
missing library and its extra named, when one is not installed."""
from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parents[2] / "docs" / "environment.md"
NEEDS = {
    "pettingzoo": (),
    "make_vec": (),
    "crowd": (),
    "tasks": (),
    "sb3-vector": (("stable_baselines3", "rl"),),
    "sb3-supersuit": (("stable_baselines3", "rl"), ("supersuit", "rl")),
    "torchrl": (("torchrl", "torchrl"),),
    "rllib": (("ray", "rllib"),),
}
TIMEOUT_S = 600


def snippets() -> dict[str, str]:
    """``{name: code}`` of the marked python blocks of the doc."""
    text = DOC.read_text()
    found = re.findall(r"<!-- snippet: ([\w-]+) -->\s*```python\n(.*?)```", text, flags=re.S)
    return dict(found)


def test_every_marked_snippet_is_tested_and_every_tested_one_is_in_the_doc():
    assert set(snippets()) == set(NEEDS)


@pytest.mark.parametrize("name", sorted(NEEDS))
def test_doc_snippet_runs(name, tmp_path):
    for module, extra in NEEDS[name]:
        if importlib.util.find_spec(module) is None:
            pytest.skip(f"{module} is not installed (pip install 'sfm_env[{extra}]', CPU build of torch first)")
    code = snippets()[name]
    scratch = tempfile.mkdtemp(prefix="sfm-")  # short: ray's socket paths must stay under 107 bytes
    env = dict(os.environ, RAY_DEDUP_LOGS="0", RAY_USAGE_STATS_ENABLED="0", OMP_NUM_THREADS="1", TMPDIR=scratch)
    try:
        done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=TIMEOUT_S)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    assert done.returncode == 0, f"snippet {name!r} failed:\n{done.stdout[-3000:]}\n{done.stderr[-6000:]}"
