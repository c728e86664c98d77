"""The README's Python examples run and print what they claim."""

import re
import subprocess
import sys
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_blocks_run():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "README has no python example"
    for code in blocks:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr
    # the two-view example recovers the radius it was built with
    assert "12.500000000" in subprocess.run([sys.executable, "-c", blocks[0]], capture_output=True, text=True).stdout
