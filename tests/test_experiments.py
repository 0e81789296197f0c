"""mirrorbot experiment synonyms (issue 17): the grid, R and the verdict on synthetic cells, and a
tiny grid run through a Dask LocalCluster that a rerun skips."""
import json
import os

import numpy as np
import pytest

from mirrorbot_student import experiments as X


def test_grid_shapes_and_sizes():
    for model, sizes in X.SIZES.items():
        for u in sizes:
            (key, shape), = X.size_overrides(model, u).items()
            assert shape[0] * shape[1] == u
            assert key == ("grid_shape" if model == "single" else "som_grid")
    cells = X.make_grid(seeds=(0, 1, 2))
    # single: paper + best, hierarchical: best; 2 conditions, 4 sizes, 3 seeds
    assert len(cells) == (2 + 1) * 2 * 4 * 3
    assert len({X.cell_id(c) for c in cells}) == len(cells)
    with pytest.raises(ValueError, match="size 100 belongs to none"):
        X.make_grid(sizes=(192, 100))
    with pytest.raises(ValueError, match="no single size of 144"):
        X.size_overrides("single", 144)
    # the smaller sizes below the grid: run only when asked for, never by default
    for model, sizes in X.EXTRA_SIZES.items():
        for u in sizes:
            (_, shape), = X.size_overrides(model, u).items()
            assert shape[0] * shape[1] == u
    assert not {c["units"] for c in cells} & {48, 96, 36, 81}
    small = X.make_grid(models=("single",), configs=("best",), sizes=(48, 96), seeds=(0,))
    assert sorted({c["units"] for c in small}) == [48, 96] and len(small) == 2 * 2


def test_units_needed():
    u = [100, 200, 400, 800]
    needed = 2 ** (np.log2(200) + (0.9 - 0.8) / 0.15)
    assert X.units_needed(u, [0.5, 0.8, 0.95, 1.0]) == (pytest.approx(needed), False)
    assert X.units_needed(u, [0.95, 1.0, 1.0, 1.0]) == (100.0, True)
    assert X.units_needed(u, [0.1, 0.2, 0.3, 1.0])[0] == pytest.approx(2 ** (np.log2(400) + 6 / 7))


def _fake(model, condition, units, seed, value, winners):
    return {"cell": {"model": model, "config": "best", "condition": condition, "units": units,
                     "seed": seed},
            "recognition": {"step_accuracy": value}, "success_network_only_mean": value,
            "success_network_only": {"go": value}, "winning_units": winners,
            "synonym_agreement": None if condition == "control" else {"mean": 0.9}}


def _curve(sizes, shift):
    # a saturating curve in log2(units), shifted by `shift` octaves
    return [min(1.0, max(0.0, 0.5 + 0.5 * (i - shift))) for i in range(len(sizes))]


def test_summary_and_verdict_on_synthetic_cells():
    results = []
    for model, shift_syn in (("single", 1.0), ("hierarchical", 0.0)):
        sizes = X.SIZES[model]
        for cond, shift in (("control", 0.0), ("synonyms", shift_syn)):
            vals = _curve(sizes, shift)
            for seed in (0, 1, 2):
                for u, v in zip(sizes, vals):
                    w = u // 4 * (2 if (cond == "synonyms" and model == "single") else 1)
                    results.append(_fake(model, cond, u, seed, v + 0.001 * seed, w))
    s = X.summarise(results)
    assert s["models"]["single"]["R"] == pytest.approx(2.0, rel=0.05)
    assert s["models"]["hierarchical"]["R"] == pytest.approx(1.0, rel=0.05)
    lo, hi = s["models"]["single"]["R_ci"]
    assert lo <= s["models"]["single"]["R"] <= hi
    assert s["models"]["single"]["winning_unit_ratio"] == pytest.approx(2.0)
    assert s["verdict"].startswith("holds")
    assert set(s["code_distances"]["within"]) == {"go-run", "pick-fetch", "lift-raise"}
    json.dumps(s)                                                 # serialisable
    # R_single about 1: refuted
    flat = [dict(r, cell=dict(r["cell"])) for r in results if r["cell"]["model"] == "hierarchical"]
    for r in list(flat):
        r2 = json.loads(json.dumps(r))
        r2["cell"]["model"] = "single"
        r2["cell"]["units"] = X.SIZES["single"][X.SIZES["hierarchical"].index(r["cell"]["units"])]
        flat.append(r2)
    assert X.summarise(flat)["verdict"].startswith("refuted")


@pytest.mark.slow
def test_tiny_grid_on_a_local_cluster_resumes(tmp_path, capsys):
    out = str(tmp_path / "exp")
    argv = ["synonyms", "--out", out, "--json", "--steps", "3000", "--seeds", "0",
            "--sizes", "192,384", "--models", "single", "--configs", "best",
            "--episodes", "2", "--workers", "2", "--no-weights"]
    assert X.main(argv) == 0
    cap = capsys.readouterr()
    assert "4 cells, 0 finished already, 4 to run" in cap.err
    summary = json.loads(cap.out)
    files = sorted(os.listdir(os.path.join(out, "cells")))
    assert len(files) == 4 and all(f.endswith(".json") for f in files)
    cell = json.load(open(os.path.join(out, "cells", files[0])))
    assert cell["complete"] is True
    for key in ("recognition", "success_network_only", "winning_units", "synonym_agreement"):
        assert key in cell
    syn = [json.load(open(os.path.join(out, "cells", f))) for f in files if f.startswith("syn")]
    assert set(syn[0]["success_network_only"]) == {"go", "run", "pick", "fetch", "lift", "raise"}
    assert 0.0 <= syn[0]["synonym_agreement"]["mean"] <= 1.0
    m = summary["models"]["single"]
    assert "R" in m and "R_ci" in m and set(m["winning_units"]) == {"control", "synonyms"}
    assert isinstance(summary["verdict"], str) and summary["verdict"]
    assert os.path.exists(os.path.join(out, "summary.json"))
    assert os.path.getsize(os.path.join(out, "synonyms.png")) > 0
    mtimes = {f: os.path.getmtime(os.path.join(out, "cells", f)) for f in files}
    # a rerun skips every finished cell; a partial cell file is recomputed
    assert X.main(argv) == 0
    assert "4 cells, 4 finished already, 0 to run" in capsys.readouterr().err
    assert mtimes == {f: os.path.getmtime(os.path.join(out, "cells", f)) for f in files}
    broken = os.path.join(out, "cells", files[0])
    with open(broken, "w") as f:
        f.write('{"complete": fal')
    assert X.main(argv) == 0
    assert "4 cells, 3 finished already, 1 to run" in capsys.readouterr().err
    assert json.load(open(broken))["complete"] is True
