"""mirrorbot figures: every figure rendered from small trained models, checked as PNGs."""
import json
import os

import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402

from mirrorbot_student import figures  # noqa: E402
from mirrorbot_student.codes import language_code  # noqa: E402
from mirrorbot_student.models import (  # noqa: E402
    WORDS, HierarchicalStudent, HMAreaStudent, SingleLayerStudent, encode_demos)
from mirrorbot_teacher.sequencer import demonstrations  # noqa: E402

STEPS = 3000


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    """Small trained single-layer, hierarchical and hm-pick models saved to .npz."""
    d = tmp_path_factory.mktemp("weights")
    demos = demonstrations(STEPS, seed=4242)
    Z, changed = encode_demos(demos)
    paths = {}
    m = SingleLayerStudent(total_steps=STEPS, seed=0).fit((Z, changed))
    paths["single"] = m.save(d / "single.npz")
    # small areas keep the hierarchical read-outs fast; the figures follow the model's grids
    h = HierarchicalStudent(total_steps=STEPS, seed=0, grid_shape=(12, 12), som_grid=(6, 6)).fit(
        (Z, changed)
    )
    paths["hierarchical"] = h.save(d / "hier.npz")
    p = HMAreaStudent(total_steps=STEPS // 3, seed=0, grid_shape=(12, 12)).fit(demos)
    paths["hm-pick"] = p.save(d / "hm.npz")
    return paths


@pytest.fixture(scope="module")
def rendered(weights, tmp_path_factory):
    out = tmp_path_factory.mktemp("figs")
    entries = figures.load_entries(
        [weights["single"], weights["hierarchical"], weights["hm-pick"]]
    )
    ctx = figures.Context(
        seed=3, episodes=4, curve_steps=1200, curve_points=2, words=("dock", "xqzzy")
    )
    results = figures.render_figures(entries, str(out), ctx, progress=False)
    return out, entries, results


def _expected_names(kinds):
    names = []
    for f in figures.FIGURES:
        if not f.needs:
            names.append(f.stem)
        elif not f.per_model:
            names.append(f.stem)
        else:
            names += [f"{f.stem}_{k}" for k in kinds if k in f.needs]
    return names


def test_every_figure_is_written(rendered):
    out, entries, results = rendered
    skipped = [r for r in results if r.skipped]
    assert not skipped, [(r.name, r.skipped) for r in skipped]
    written = sorted(r.name for r in results if r.path)
    assert written == sorted(_expected_names([e.kind for e in entries]))
    assert {
        "fig04_arena_trace", "fig06_phoneme_codes", "fig07_traces_single",
        "fig08_wtd_language_single", "fig09_wtd_motor_single",
        "fig10a_hm_innervation_hierarchical", "fig10b_som_receptive_fields_hierarchical",
        "fig11_observe_go_hierarchical", "fig12_perform_go_hierarchical",
        "fig13_mirror_summed_single", "fig14_training_curve_single", "fig15_confusion_single"
    } <= set(written)


def test_pngs_have_the_expected_size_and_are_not_blank(rendered):
    out, _, results = rendered
    by_stem = {f.stem: f for f in figures.FIGURES}
    for r in results:
        assert os.path.exists(r.path), r.name
        img = mpimg.imread(r.path)
        stem = next(s for s in by_stem if r.name == s or r.name.startswith(s + "_"))
        w, h = by_stem[stem].size
        assert img.shape[:2] == (round(h * figures.DPI), round(w * figures.DPI)), r.name
        grey = img[..., :3].mean(axis=2)
        # a drawn figure has ink: grey-level spread and a share of non-white pixels
        assert grey.std() > 0.05, f"{r.name} looks blank (std {grey.std():.3f})"
        assert (grey < 0.9).mean() > 0.01, f"{r.name} has almost no ink"


def test_index_lists_every_png_with_its_caption(rendered):
    out, _, results = rendered
    text = (out / "index.html").read_text()
    for r in results:
        assert f'src="{os.path.basename(r.path)}"' in text
        assert r.caption and r.caption[:40].replace("'", "&#x27;") in text
        assert "Compared with the paper" in text


def test_fig06_codes_extra_words_and_reports_uncodable(rendered):
    _, _, results = rendered
    r = next(r for r in results if r.name == "fig06_phoneme_codes")
    assert "'dock'" in r.caption
    assert "xqzzy" in r.caption and "Not coded" in r.caption


def test_language_units_selected_as_the_paper_describes(weights):
    m = figures.load_entries([weights["single"]])[0].model
    from mirrorbot_student.models import L
    sel = figures._select_language_units(np.asarray(m.w_td_[L], float))
    codes = np.stack([np.asarray(language_code(w)) > 0 for w in WORDS])
    assert len(sel) == 4
    for i, (u, desc) in enumerate(sel[:3]):
        assert codes[:, u].sum() == 1 and codes[i, u], (u, desc)
    u, _ = sel[3]
    assert codes[:, u].sum() == codes.sum(axis=0).max()


def test_cli_single_model_skips_hierarchical_figures(weights, tmp_path, capsys):
    out = tmp_path / "figs"
    rc = figures.main(["--weights", str(weights["single"]), "--model", "single", "--out", str(out),
                       "--episodes", "3", "--no-curves", "--no-progress", "--seed", "2"])
    assert rc == 0
    cap = capsys.readouterr()
    summary = [ln for ln in cap.out.splitlines() if ln.startswith("figures: wrote")]
    assert len(summary) == 1
    for name in (
        "fig10a_hm_innervation", "fig10b_som_receptive_fields", "fig11_observe_go",
        "fig12_perform_go"
    ):
        assert f"skipped {name}" in cap.err
        assert not list(out.glob(f"{name}*.png"))
    assert (out / "fig13_mirror_summed_single.png").exists()
    text = (out / "index.html").read_text()
    assert "Skipped" in text and "fig11_observe_go" in text


def test_cli_rejects_a_model_mismatch_and_missing_file(weights, tmp_path, capsys):
    rc = figures.main(
        ["--weights", str(weights["single"]), "--model", "hierarchical", "--out", str(tmp_path)]
    )
    assert rc == 2
    assert "holds a 'single' model" in capsys.readouterr().err
    rc = figures.main(["--weights", str(tmp_path / "nope.npz"), "--out", str(tmp_path)])
    assert rc == 2
    with pytest.raises(SystemExit):
        figures.main(
            ["--weights", str(weights["single"]), "--episodes", "0", "--out", str(tmp_path)]
        )


def test_training_curve_read_from_a_saved_curve_file(weights, tmp_path, monkeypatch):
    src = weights["single"]
    w = tmp_path / "single.npz"
    w.write_bytes(open(src, "rb").read())
    curve = {"steps": [100, 200, 300], "recognition": [0.4, 0.5, 0.6],
             "success": {"go": [0.0, 0.2, 0.3]}, "source": "saved by the trainer"}
    (tmp_path / "single.curve.json").write_text(json.dumps(curve))

    def no_training(*a, **k):
        raise AssertionError("the saved curve must be used, not a new training run")
    monkeypatch.setattr(figures, "training_curve", no_training)
    entries = figures.load_entries([str(w)])
    ctx = figures.Context(episodes=3, curves=True)
    only = [f for f in figures.FIGURES if f.stem == "fig14_training_curve"]
    monkeypatch.setattr(figures, "FIGURES", only)
    res = figures.render_figures(entries, str(tmp_path / "out"), ctx, progress=False)
    assert [r.name for r in res if r.path] == ["fig14_training_curve_single"]
    assert "recognition 0.60" in res[0].caption and "go 0.30" in res[0].caption
    assert "single.curve.json" in res[0].caption


def test_maps_with_a_tiny_range_are_stretched_and_flat_maps_labelled():
    import matplotlib.pyplot as plt
    fig, (a1, a2) = plt.subplots(1, 2)
    try:
        # an HM area near the transfer function's floor: range 1e-6 on an offset of 0.02
        figures._imshow(a1, 0.02 + 1e-6 * np.arange(16), (4, 4))
        img = np.asarray(a1.images[0].get_array())
        assert img.min() == 0.0 and img.max() == 1.0
        figures._imshow(a2, np.full(16, 0.02), (4, 4))
        assert np.all(np.asarray(a2.images[0].get_array()) == 0.5)
        assert any("uniform" in t.get_text() for t in a2.texts)
        assert not any("uniform" in t.get_text() for t in a1.texts)
    finally:
        plt.close(fig)


def test_traces_and_curve_show_the_network_alone_beside_the_memory(tmp_path, monkeypatch):
    """A model with controller memories: fig07 and fig14 lead with the network-only figures."""
    demos = demonstrations(2000, seed=4243)
    m = SingleLayerStudent(config="best", total_steps=2000, seed=0, grid_shape=(8, 12),
                           candidate_validation_episodes=3)    # a short practice
    assert m.params["cycle_escape"] and m.params["no_turn_reversal"]
    path = m.fit(demos).save(tmp_path / "best.npz")
    only = [f for f in figures.FIGURES if f.stem in ("fig07_traces", "fig14_training_curve")]
    monkeypatch.setattr(figures, "FIGURES", only)
    ctx = figures.Context(seed=3, episodes=4, curve_steps=1000, curve_points=1)
    res = {r.name: r for r in figures.render_figures(
        figures.load_entries([str(path)]), str(tmp_path / "out"), ctx, progress=False)}
    traces = res["fig07_traces_single"].caption
    assert "the network alone" in traces
    assert traces.count("with the controller memories") == 3      # one per word
    curve = res["fig14_training_curve_single"].caption
    assert "network only;" in curve and "with the controller memories" in curve
    # the network-only figures are what the memoryless controller gives
    from mirrorbot_student.evaluate import network_only
    from mirrorbot_student.models import load_model
    model = load_model(path)
    with network_only(model):
        assert not model.params["cycle_escape"] and not model.params["no_turn_reversal"]
    assert model.params["cycle_escape"] and model.params["no_turn_reversal"]
