"""scripts/standing.py: the kept layer's and kept map's cells are pooled, the others not."""
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import standing  # noqa: E402


def _word(success, contacts=0.0, steps=1.0):
    return {"success_rate": success, "collisions_per_episode": contacts, "steps_ratio": steps}


def _row(success, **kw):
    return {**kw, **{w: _word(success) for w in standing.WORDS}}


def _jsonl(path, rows):
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))


def _results(tmp_path):
    """Training seed 1: layers 0 and 2 measured on evaluation seed 9, the model keeps 2;
    seed 2: a whole-model file.  Hierarchical seed 5: maps tie at the top, the earlier wins;
    seed 6: the option's kept map."""
    (tmp_path / "single_best_candidates5_2.eval9.json").write_text(json.dumps(
        {"performance_network_only": {w: {**_word(0.91, 0.3, 1.3), "steps_ratio_successful": 1.1}
                                      for w in standing.WORDS},
         "performance": {w: _word(1.0) for w in standing.WORDS}}))
    _jsonl(tmp_path / "single_best_candidates5.practice.jsonl",
           [{"training_seed": 1, "kept_of_5": 2}])
    _jsonl(tmp_path / "single_best_candidates5.jsonl",
           [_row(0.5, training_seed=1, draw=0, seed=9),
            _row(0.95, training_seed=1, draw=2, seed=9)])
    for name in ("single_best_r3_candidates_40to42.jsonl",
                 "single_best_r3_candidates_80to82.jsonl",
                 "single_best_r3_candidates_90to92.eval6007.jsonl",
                 "hierarchical_best_som_maps_option_sixth70to72.jsonl",
                 "hierarchical_best_som_maps_fresh50to52.jsonl"):
        _jsonl(tmp_path / name, [])
    _jsonl(tmp_path / "hierarchical_best_som_maps_option_fresh60to62.jsonl",
           [_row(0.2, training_seed=6, seed=9, kept=False),
            _row(0.97, training_seed=6, seed=9, kept=True)])
    val = {"trainer": 0.9, "1": 0.95, "2": 0.95}
    _jsonl(tmp_path / "hierarchical_best_som_maps.jsonl",
           [_row(v, training_seed=5, som=k, role="validation", seed=100005)
            for k, v in val.items()]
           + [_row(s, training_seed=5, som=k, role="evaluation", seed=9)
              for k, s in (("trainer", 0.1), ("1", 0.99), ("2", 0.3))])
    return tmp_path


def test_the_kept_layer_and_the_kept_map_make_the_cells(tmp_path):
    d = _results(tmp_path)
    single = standing.single_best_kept_cells(str(d))
    assert {k: v["go"][0] for k, v in single.items()} == {(1, 9): 0.95, (2, 9): 0.91}
    hier = standing.hierarchical_best_kept_cells(str(d))
    assert {k: v["pick"][0] for k, v in hier.items()} == {(5, 9): 0.99, (6, 9): 0.97}
    s = standing.summary(single)
    assert s["go"]["cells_at_bar"] == 2 and s["go"]["success_min"] == 0.91
    assert s["go"]["cells_within_contact_aim"] == 1 and s["go"]["cells_within_steps_aim"] == 1
    assert s["go"]["cells_with_completed_ratio"] == 1
    assert s["go"]["completed_steps_ratio_max"] == 1.1


def test_a_retrained_file_adds_its_new_cells_and_leaves_the_earlier_files(tmp_path):
    d = _results(tmp_path)
    for name, success in (("hierarchical_best_som3_7.eval9.json", 0.9),
                          ("hierarchical_best_som3_retrained_7.eval9.json", 0.1),
                          ("hierarchical_best_som3_retrained_7.eval11.json", 0.96)):
        (d / name).write_text(json.dumps({"performance_network_only": {
            w: _word(success) for w in standing.WORDS}}))
    hier = standing.hierarchical_best_kept_cells(str(d))
    assert {k: v["go"][0] for k, v in hier.items() if k[0] == 7} == {(7, 9): 0.9, (7, 11): 0.96}


def test_the_union_row_takes_the_learners_maps_first_and_best_the_practised(tmp_path):
    for name, success in (("hierarchical_best_staggered_union_3.eval9.json", 0.97),
                          ("hierarchical_best_som_staggered_union_3.eval9.json", 0.5),
                          ("hierarchical_best_som_staggered_union_3.eval11.json", 0.93)):
        (tmp_path / name).write_text(json.dumps({"performance_network_only": {
            w: _word(success) for w in standing.WORDS}}))
    hier = standing.hierarchical_best_union_cells(str(tmp_path))
    assert {k: v["lift"][0] for k, v in hier.items()} == {(3, 9): 0.97, (3, 11): 0.93}
    # the `best` row now: the practised read-out's files only
    assert standing.hierarchical_best_cells(str(tmp_path)) == {}
    (tmp_path / "hierarchical_best_staggered_practised_3.eval13.json").write_text(json.dumps(
        {"performance_network_only": {w: _word(0.99) for w in standing.WORDS}}))
    assert list(standing.hierarchical_best_cells(str(tmp_path))) == [(3, 13)]


def test_a_row_without_cells_says_so(tmp_path, capsys):
    assert standing.main(["--results", str(_results(tmp_path))]) == 0
    out = capsys.readouterr().out
    assert "hierarchical `paper`: no cells" in out and "| go | 0.930 (0.910) | 2 / 2 |" in out
    assert "single `best` (five staggered layers, their union answering): no cells" in out


def test_a_missing_results_directory_is_one_line(tmp_path, capsys):
    assert standing.main(["--results", str(tmp_path / "none")]) == 2
    out, err = capsys.readouterr()
    assert not out and err.count("\n") == 1 and err.startswith("standing: cannot read"), err


def test_held_out_drops_the_seeds_that_informed_a_choice(capsys):
    assert standing.main(["--json", "--held-out"]) == 0
    out = json.loads(capsys.readouterr().out)
    for name, seeds in standing.CHOSEN_ON.items():
        assert out[name]["cells"] > 0 and not seeds & set(out[name]["evaluation_seeds"])


def test_the_shipped_results_pool_every_seed_once(capsys):
    assert standing.main(["--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"single_best", "single_best_kept", "hierarchical_best",
                        "hierarchical_best_union", "hierarchical_best_kept",
                        *standing.PAPER_STEMS}
    assert out["hierarchical_paper"]["bar"] == 0.80 and out["single_best"]["bar"] == 0.90
    for model in ("single_best", "single_best_kept", "hierarchical_best_kept"):
        s = out[model]
        assert s["cells"] >= len(s["training_seeds"]) >= 15
        assert 0.9 <= s["go"]["success_mean"] <= 1.0
    # every whole-model file is one cell, with its own figures
    results = str(ROOT / "docs" / "results" / "issue16")
    for pool, stem in ((standing.single_best_kept_cells, "single_best_candidates5"),
                       (standing.hierarchical_best_kept_cells, "hierarchical_best_som3")):
        cells, files = pool(results), standing._whole_models(results, stem)
        assert len(files) >= 18 and all(cells[k] == v for k, v in files.items())
