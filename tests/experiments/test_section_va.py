"""Section V-A through the solver: computed values against the paper's printed ones."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from experiments import section_va as va
from experiments.cli import app


@pytest.fixture(scope="module")
def paper_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    result = CliRunner().invoke(app, ["paper", "--out", str(out), "--job", "section_va"])
    assert result.exit_code == 0, result.output
    return out, result.output


def _rows(out):
    return {(r["experiment"], r["quantity"]): r for r in json.loads((out / "section_va.json").read_text())["comparisons"]}


def test_paper_writes_report_tables_and_versions(paper_out):
    out, stdout = paper_out
    for name in ("section_va.md", "section_va.json", "report.md", "versions.json", "config.json"):
        assert (out / name).is_file(), name
    report = (out / "report.md").read_text()
    assert "[section_va.md](section_va.md)" in report and "numpy" in report
    versions = json.loads((out / "versions.json").read_text())
    assert versions["numpy"] == np.__version__
    assert "P_c[z]" in stdout and "27.811" in stdout


def test_every_printed_value_is_reproduced_except_the_documented_typos(paper_out):
    rows = _rows(paper_out[0])
    assert len(rows) > 120
    assert [k for k, r in rows.items() if r["status"] == "MISMATCH"] == []
    typos = {k for k, r in rows.items() if r["status"] == "typo"}
    assert typos == {("V-A-1", "eq. 3 2v"), ("V-A-1", "V11 = T1 (+l, 0, n)[x]"), ("V-A-1", "V11 = T1 (+l, 0, n)[y]"),
                     ("V-A-1", "V11 = T1 (+l, 0, n)[z]"), ("V-A-2", "world cone 2w"), ("V-A-2", "eq. 3 2g"),
                     ("V-A-2", "eq. 3 2w"), ("V-A-3", "camera cone b"), ("V-A-3", "sphere equation's y centre")}


@pytest.mark.parametrize("key, value, decimals", [
    (("V-A-1", "P_c[x]"), 11.830, 3), (("V-A-1", "P_c[y]"), 13.660, 3), (("V-A-1", "P_c[z]"), 27.811, 3),
    (("V-A-1", "lambda1"), 274.281, 3), (("V-A-1", "lambda3"), -3.281, 3), (("V-A-1", "l"), 0.421367, 6),
    (("V-A-2", "r1 (accepted root of eq. 48)"), 4.000, 3), (("V-A-2", "r2 (rejected root: s1 != s2)"), 1.623, 3),
    (("V-A-2", "K = 1/N_z"), -1.154701, 6), (("V-A-2", "z''_o1 (r = 4, T4 frame)"), -30.000, 3),
    (("V-A-3", "z'_o (eq. 56)"), 43.875, 3),
    (("V-A-3", "P_c (sphere centre)[y]"), 25.000, 3), (("V-A-3", "lambda1"), 380.0, 3),
])
def test_exact_setup_rounds_to_the_printed_value(paper_out, key, value, decimals):
    r = _rows(paper_out[0])[key]
    assert round(r["from_setup"], decimals) == pytest.approx(value, abs=1e-12)


def test_typo_values_are_the_consistent_ones():
    rows = {(r.experiment, r.quantity): r for r in va.recompute_section_va()}
    assert rows[("V-A-1", "eq. 3 2v")].from_setup == pytest.approx(-177.452, abs=5e-4)
    assert rows[("V-A-2", "eq. 3 2g")].from_setup == pytest.approx(-37.0615, abs=1e-4)
    assert rows[("V-A-2", "eq. 3 2w")].from_printed == pytest.approx(535.808, abs=1e-9)
    assert rows[("V-A-2", "world cone 2w")].from_setup == pytest.approx(32 * (30 - 10 * np.sqrt(3)), abs=1e-9)
    assert rows[("V-A-3", "camera cone b")].from_setup == pytest.approx(255.0, abs=1e-9)
    assert all(va.typo_checks().values())


def test_the_printed_step4_sign_gives_the_other_normal():
    T1 = np.array([[-0.413957, 0.836516, -0.358998], [0.875989, 0.258819, -0.407009], [-0.247554, -0.482963, -0.839919]])
    np.testing.assert_allclose(T1 @ [-0.421367, 0, 0.906890], [-0.1511, -0.7382, -0.6574], atol=5e-5)
    np.testing.assert_allclose(T1 @ [0.421367, 0, 0.906890], [-0.5, 0, -0.866025], atol=2e-6)


def test_comparison_rejects_a_wrong_value():
    c = va.Comparison("X", "q", 4.000, 3, 4.0004, 4.0006)
    assert c.agrees(4.0004) and not c.agrees(4.0006) and c.status == "MISMATCH"


def test_the_former_call_experiments_section_va_still_runs_and_warns():
    # ``experiments.section_va`` is the package now; calling it is the former function's spelling
    code = ("import warnings, experiments; warnings.simplefilter('error', DeprecationWarning)\n"
            "try:\n    experiments.section_va()\nexcept DeprecationWarning as w:\n    print('warned:', w)\n"
            "warnings.simplefilter('ignore', DeprecationWarning)\n"
            "rows = experiments.section_va()\n"
            "assert [r.to_dict() for r in rows] == [r.to_dict() for r in experiments.recompute_section_va()]\n"
            "print(len(rows) > 120, callable(experiments.section_va))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "warned: experiments.section_va() is experiments.recompute_section_va() now" in out.stdout
    assert out.stdout.split()[-2:] == ["True", "True"]
