"""scripts/summarise_runs.py: the table of evaluation JSON files, and its refusals."""
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import summarise_runs  # noqa: E402

RESULTS = ROOT / "docs" / "results" / "issue16"


def test_the_table_gives_mean_and_min_over_the_files(capsys):
    files = sorted(RESULTS.glob("single_best_1m_2?.eval2311.json"))
    assert summarise_runs.main([str(RESULTS / "single_best_1m_2?.eval2311.json")]) == 0
    cells = {row.split("|")[1].strip(): row.split("|")[2].strip()
             for row in capsys.readouterr().out.splitlines()[2:]}
    go = [json.loads(f.read_text())["performance_network_only"]["go"]["success_rate"]
          for f in files]
    assert len(files) == 3
    assert cells["network-only success go"] == f"{sum(go) / 3:.3f} ({min(go):.2f})"


@pytest.mark.parametrize("text,expect", [
    ('{"a":', "is not an evaluation JSON file (Expecting value"),
    ("[1, 2]", "is not an evaluation JSON file (expected a JSON object, got list)"),
])
def test_a_file_that_is_no_evaluation_is_one_line(tmp_path, capsys, text, expect):
    bad = tmp_path / "bad.json"
    bad.write_text(text)
    assert summarise_runs.main([str(bad)]) == 2
    out, err = capsys.readouterr()
    assert not out and err.count("\n") == 1, err
    assert err.startswith(f"summarise_runs: {bad} {expect}"), err
