"""The README's Python examples run and print what they claim."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def _blocks():
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def _run(code, tmp_path):
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_solver_example(tmp_path):
    stdout = _run(_blocks()[0], tmp_path)
    assert "12.500000000" in stdout  # the two-view example recovers the radius it was built with


@pytest.mark.rendered
def test_render_and_measure_example(tmp_path):
    stdout = _run(_blocks()[1], tmp_path)
    assert "(480, 640) uint8" in stdout
    assert (tmp_path / "out" / "example_frame" / "truth.json").is_file()


@pytest.mark.rendered
def test_other_examples_import(tmp_path):
    for code in _blocks()[2:]:
        _run(code, tmp_path)
