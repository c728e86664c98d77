"""Every command answers a user's error with one line on stderr,
``circlepose: error: ...``, and exit status 2 (never a traceback), refuses an
unknown job or scheduler before any work, and shows the traceback only with
``--debug``."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

SCRIPT = [sys.executable, "-c", "import sys; from experiments.cli import main; sys.argv[0] = 'circlepose'; main()"]


def run_cli(args: list[str], cwd) -> subprocess.CompletedProcess:
    env = dict(os.environ, CIRCLEPOSE_CACHE=str(cwd / "cache"), COLUMNS="200")
    return subprocess.run(SCRIPT + args, cwd=cwd, capture_output=True, text=True, timeout=120, env=env)


def _files(tmp_path):
    (tmp_path / "corrupt.toml").write_text("[plate\nrows = 5")
    (tmp_path / "binary.toml").write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe")
    (tmp_path / "unknown.toml").write_text("[plate]\nrowz = 5\n")
    (tmp_path / "readonly").mkdir()
    (tmp_path / "readonly").chmod(0o500)
    (tmp_path / "notanimage.png").write_text("hello")


CASES = [
    (["render", "missing.toml", "--out", "o"], "missing.toml"),
    (["render", "corrupt.toml", "--out", "o"], "corrupt.toml"),
    (["render", "binary.toml", "--out", "o"], "binary.toml"),
    (["render", "unknown.toml", "--out", "o"], "plate.rowz"),
    (["render", "--out", "o", "--spp", "10"], "perfect square"),
    (["paper", "--job", "nonexistent", "--out", "p"], "unknown job 'nonexistent'"),
    (["budget", "--quick", "--out", "b", "--scheduler", "bogus"], "unknown scheduler 'bogus'"),
    (["budget", "--quick", "--out", "b", "--scheduler", "tcp://127.0.0.1:1"], "cannot reach the Dask scheduler"),
    (["calibrate", "missing_view", "--plate", "default", "--out", "c.json"], "missing_view"),
    (["calibrate", "notanimage.png", "--plate", "default", "--out", "c.json"], "notanimage.png"),
]


@pytest.mark.parametrize("args, fragment", CASES, ids=[" ".join(a[:2]) + f" [{f}]" for a, f in CASES])
def test_user_errors_answer_one_line_and_exit_2(tmp_path, args, fragment):
    _files(tmp_path)
    out = run_cli(args, tmp_path)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2, out.stderr[-3000:]
    assert "Traceback" not in out.stderr and len(lines) == 1, out.stderr[-3000:]
    assert lines[0].startswith("circlepose: error: ") and fragment in lines[0], lines[0]


@pytest.mark.rendered
def test_render_into_a_read_only_folder_is_one_line(tmp_path):
    _files(tmp_path)
    out = run_cli(["render", "--out", "readonly/frame", "--spp", "1"], tmp_path)
    if os.geteuid() == 0:  # root writes anywhere: the folder is not read-only to it
        assert out.returncode == 0, out.stderr[-3000:]
        return
    assert out.returncode == 2 and "Traceback" not in out.stderr and "readonly" in out.stderr


def test_debug_shows_the_traceback(tmp_path):
    out = run_cli(["--debug", "render", "missing.toml", "--out", "o"], tmp_path)
    assert out.returncode != 0 and "Traceback" in out.stderr and "SceneFileError" in out.stderr


def test_a_bad_option_is_clicks_usage_message_exit_2(tmp_path):
    out = run_cli(["render", "--out", "o", "--spp", "zero"], tmp_path)
    assert out.returncode == 2 and "Traceback" not in out.stderr and "--spp" in out.stderr
