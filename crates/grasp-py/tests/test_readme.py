"""The README's Python session runs as it stands (from the repository's root)."""

import os
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]
YCB = ROOT.parent / "shared" / "fixtures" / "objects" / "ycb_mustard_bottle.obj"


def readme_session():
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Python\n") :]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_readme_python_session_runs(tmp_path):
    code = readme_session()
    assert "dexgrasp" in code
    if not YCB.is_file():
        pytest.skip(f"{YCB} is absent (the shared third-party fixtures are not checked out)")
    env = dict(os.environ, XDG_CACHE_HOME=str(tmp_path / "cache"))
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines and "fingertip units" in lines[0]
    grasps = [l for l in lines if l.startswith("Q = ")]
    assert grasps, f"the session plans at least one grasp on the mustard bottle:\n{r.stdout}"
    for l in grasps:
        # The pads the hand's own FK puts in the object's frame are the reported pads.
        errors = [float(x) for x in re.findall(r"[-\d.]+", l.split("(mm):")[1])]
        assert max(errors) < 0.01, l
