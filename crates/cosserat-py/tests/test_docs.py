"""The README's Python example and the examples in examples/python run as written."""

from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import ROOT

EXAMPLES = ROOT / "examples" / "python"


def run(*args: str, cwd=ROOT) -> str:
    return subprocess.run([sys.executable, *args], cwd=cwd, check=True, capture_output=True,
                          text=True, timeout=300).stdout


def test_readme_example_runs_as_written(tmp_path):
    text = (ROOT / "README.md").read_text()
    code = text[text.index("## Python"):].split("```python\n")[1].split("```")[0]
    script = tmp_path / "readme.py"
    script.write_text(code)
    out = run(str(script), cwd=tmp_path).splitlines()
    assert out[0].endswith("True") and out[1] == "(1000, 4, 4) (1000, 6, 6) True"


def test_quickstart_runs():
    out = run(str(EXAMPLES / "quickstart.py"))
    assert "1000 of 1000 loads solved" in out and "stable: True" in out


def test_dataset_script_writes_every_row(tmp_path):
    pytest.importorskip("pyarrow")
    from cosserat.parquet import read_dataset

    out = run(str(EXAMPLES / "ctr_dataset.py"), "--count", "300", "--chunk", "100",
              "--out", str(tmp_path / "ds"), "--threads", "2")
    data = read_dataset(tmp_path / "ds")
    assert data["row"].tolist() == list(range(300))
    assert f"{int(data['converged'].sum())} converged" in out
    failed = ~data["converged"]
    assert all(data["reason"][failed]) and not any(data["reason"][~failed])


def test_plot_example_writes_a_figure(tmp_path):
    pytest.importorskip("matplotlib")
    run(str(EXAMPLES / "plot_ctr.py"), "--out", str(tmp_path / "ctr.png"))
    assert (tmp_path / "ctr.png").stat().st_size > 10_000
