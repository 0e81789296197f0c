"""scripts/topography_pairs.py: single `best`'s word topography against `paper`'s, by pair.

Hand-made analyse files with known numbers check the pairing by training seed, the paired
difference and its direction (overlap lower is better), the three readings of a union
(kept layer, layer mean, worst layer) and the one-line refusals.
"""
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import topography_pairs as tp  # noqa: E402


def _metric(index, overlap, own):
    return {"value": index, "details": {"overlap": overlap, "own_blocks": {"mass_share": own}}}


def _file(path, seed, index, overlap=0.1, own=0.9, layers=None):
    r = {"train_seed": seed, "eval_seed": 1, "word_weights": _metric(index, overlap, own),
         "word_regions": _metric(index - 0.1, overlap, own)}
    if layers is not None:
        r["word_layers"] = {"details": {"layers": [
            {"weights": {"index": i, "overlap": o, "own_block_share": own},
             "wins": {"index": i - 0.1, "overlap": o, "own_block_share": own}}
            for i, o in layers]}}
    path.write_text(json.dumps(r))


def _rows(rows, reading, what):
    return {r["best_as"]: r for r in rows if r["reading"] == reading and r["what"] == what}


def test_pairs_by_seed_with_the_difference_and_its_direction(tmp_path):
    for seed, (b, p) in {1: (0.60, 0.65), 2: (0.70, 0.62), 3: (0.66, 0.60)}.items():
        _file(tmp_path / f"b_{seed}.json", seed, b, overlap=0.05,
              layers=[(b, 0.05), (b - 0.1, 0.2)])
        _file(tmp_path / f"p_{seed}.json", seed, p, overlap=0.15)
    _file(tmp_path / "p_9.json", 9, 0.9)                  # no `best` of seed 9: not a pair
    rows, keys = tp.pairs(tp._load(str(tmp_path / "b_*.json"), "--best"),
                          tp._load(str(tmp_path / "p_*.json"), "--paper"))
    assert keys == [(1, 1), (2, 1), (3, 1)]
    index = _rows(rows, "weights", "index")
    kept = index["kept layer"]
    assert kept["diff"] == pytest.approx((-0.05 + 0.08 + 0.06) / 3)
    assert kept["as_good"] == 2 and kept["n"] == 3 and kept["se"] > 0
    assert index["layer mean"]["best"] == pytest.approx((0.60 + 0.70 + 0.66) / 3 - 0.05)
    assert index["worst layer"]["best"] == pytest.approx((0.60 + 0.70 + 0.66) / 3 - 0.1)
    overlap = _rows(rows, "weights", "overlap")
    assert overlap["kept layer"]["as_good"] == 3             # 0.05 < 0.15: lower is better
    assert overlap["worst layer"]["best"] == pytest.approx(0.2)
    assert overlap["worst layer"]["as_good"] == 0
    assert "| weights | overlap (lower is better) | kept layer | 3 |" in tp.table(rows)


def test_files_without_layers_give_the_kept_layer_only(tmp_path):
    _file(tmp_path / "b.json", 1, 0.6)
    _file(tmp_path / "p.json", 1, 0.6)
    rows, _ = tp.pairs(tp._load(str(tmp_path / "b.json"), "--best"),
                       tp._load(str(tmp_path / "p.json"), "--paper"))
    assert {r["best_as"] for r in rows} == {"kept layer"} and len(rows) == 6
    assert all(r["as_good"] == 1 and r["se"] is None for r in rows)


@pytest.mark.parametrize("setup,expect", [
    ("none", "--best {d}/b_*.json: no file matches"),
    ("bad", "--best {d}/b_1.json: not an 'analyse --out' file with word_weights"),
    ("unpaired", "no training seed (and analysis seed) is in both --best and --paper"),
])
def test_bad_input_is_refused_in_one_line(tmp_path, capsys, setup, expect):
    _file(tmp_path / "p_1.json", 1, 0.6)
    if setup == "bad":
        (tmp_path / "b_1.json").write_text('{"train_seed": 1, "eval_seed": 1}')
    elif setup == "unpaired":
        _file(tmp_path / "b_2.json", 2, 0.6)
    code = tp.main(["--best", str(tmp_path / "b_*.json"), "--paper", str(tmp_path / "p_*.json")])
    out, err = capsys.readouterr()
    assert code == 2 and not out and err.count("\n") == 1, err
    assert expect.format(d=tmp_path) in err, err
