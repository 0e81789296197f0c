"""Vocabulary as configuration (issue 17): parsing, validation, rules, and the threading through
the sequencer, training and evaluation (the default stays bit-identical)."""
import numpy as np
import pytest

from mirrorbot_student.vocabulary import DEFAULT, SYNONYMS, Vocabulary, VocabularyError
from mirrorbot_teacher.behaviours import WORDS
from mirrorbot_teacher.sequencer import Sequencer, demonstrations

SPEC = "go=go,run;pick=pick,fetch;lift=lift,raise"


def test_default_is_todays_words():
    assert DEFAULT.words == {w: (w,) for w in WORDS}
    assert DEFAULT.rule == "fixed" and DEFAULT.is_default
    assert DEFAULT.all_words == WORDS
    assert all(DEFAULT.word_for(b, e) == b for b in WORDS for e in range(5))


def test_from_spec_and_back():
    v = Vocabulary.from_spec(SPEC)
    assert v.words == {"go": ("go", "run"), "pick": ("pick", "fetch"), "lift": ("lift", "raise")}
    assert v.rule == "fixed" and v.seed is None
    assert v.all_words == ("go", "run", "pick", "fetch", "lift", "raise")
    for s in (SPEC, SPEC + "@alternate", SPEC + "@random:7"):
        assert Vocabulary.from_spec(Vocabulary.from_spec(s).spec()) == Vocabulary.from_spec(s)
    r = Vocabulary.from_spec(SPEC + "@random:7")
    assert (r.rule, r.seed) == ("random", 7)
    # a behaviour left out keeps its own name; words are normalised
    v2 = Vocabulary.from_spec("go= Go , RUN")
    assert v2.words == {"go": ("go", "run"), "pick": ("pick",), "lift": ("lift",)}


def test_behaviour_of():
    v = Vocabulary.from_spec(SPEC)
    assert [v.behaviour_of(w) for w in v.all_words] == ["go", "go", "pick", "pick", "lift", "lift"]
    assert list(v.behaviours_of(np.array(["raise", "go", "fetch"]))) == ["lift", "go", "pick"]
    with pytest.raises(VocabularyError, match="'walk' is not in the vocabulary"):
        v.behaviour_of("walk")


@pytest.mark.parametrize("spec, message", [
    ("go=go,xyzzyq", "word 'xyzzyq' of 'go' is uncodable"),
    ("go=go,extraordinary", "word 'extraordinary' of 'go' is uncodable"),
    ("go=go,r2d2", "word 'r2d2' of 'go' is uncodable"),
    ("go=go;pick=pick,go", "word 'go' is used twice"),
    ("walk=go", "unknown behaviour 'walk'"),
    ("go=", "behaviour 'go' has no word"),
    ("go go", "is not BEHAVIOUR=WORD"),
    (SPEC + "@sometimes", "unknown rule 'sometimes'"),
    (SPEC + "@random:x", "bad seed"),
    ("go=go,rays;lift=lift,raise", "same phoneme code"),   # homophones: one code
])
def test_refused_with_one_line_reason(spec, message):
    with pytest.raises(VocabularyError, match=message) as e:
        Vocabulary.from_spec(spec)
    assert "\n" not in str(e.value)


def test_from_yaml(tmp_path):
    p = tmp_path / "v.yaml"
    p.write_text("rule: random\nseed: 3\nwords:\n  go: [go, run]\n  pick: [pick, fetch]\n"
                 "  lift: [lift, raise]\n")
    v = Vocabulary.from_yaml(p)
    assert v == Vocabulary.from_spec(SPEC + "@random:3") == Vocabulary.parse(str(p))
    assert Vocabulary.from_dict(v.to_dict()) == v
    bad = tmp_path / "bad.yaml"
    bad.write_text("words:\n  go: [go, qqqzzx]\n  pick: [pick]\n  lift: [lift]\n")
    with pytest.raises(VocabularyError, match=r"bad.yaml: vocabulary: word 'qqqzzx'"):
        Vocabulary.from_yaml(bad)
    with pytest.raises(VocabularyError, match="missing.yaml"):
        Vocabulary.from_yaml(tmp_path / "missing.yaml")


def test_rules():
    fixed = Vocabulary.from_spec(SPEC)
    assert [fixed.word_for("go", e) for e in range(4)] == ["go"] * 4
    alt = Vocabulary.from_spec(SPEC + "@alternate")
    assert [alt.word_for("pick", e) for e in range(4)] == ["pick", "fetch", "pick", "fetch"]
    rnd = Vocabulary.from_spec(SPEC + "@random:1")
    a = [rnd.word_for("lift", e, rnd.rng(5)) for e in range(1)]
    rng1, rng2 = rnd.rng(5), rnd.rng(5)
    draws1 = [rnd.word_for("lift", e, rng1) for e in range(400)]
    draws2 = [rnd.word_for("lift", e, rng2) for e in range(400)]
    assert draws1 == draws2 and a[0] == draws1[0]                  # seeded: reproducible
    assert 0.4 < draws1.count("raise") / 400 < 0.6                 # 50/50
    assert draws1 != [rnd.word_for("lift", e, rnd.rng(6)) for e in range(400)]
    with pytest.raises(VocabularyError, match="needs a generator"):
        rnd.word_for("go", 0)


def test_code_distances_distinct_inputs():
    d = SYNONYMS.code_distances()
    assert set(d["within"]) == {"go-run", "pick-fetch", "lift-raise"}
    assert len(d["between"]) == 12
    assert min(d["within"].values()) > 0 and min(d["between"].values()) > 0


def test_sequencer_same_trajectory_other_words():
    d0 = demonstrations(4000, seed=3)
    d1 = demonstrations(4000, seed=3, vocabulary=SYNONYMS)
    for k in d0:
        if k != "word":
            assert np.array_equal(d0[k], d1[k]), k
    assert np.array_equal(d1["behaviour"], d0["word"])
    assert "behaviour" not in d0 and d0["word"].dtype == np.dtype("<U4")
    assert list(SYNONYMS.behaviours_of(d1["word"])) == list(d0["word"])
    assert set(np.unique(d1["word"])) == set(SYNONYMS.all_words)
    # one word per episode
    for e in np.unique(d1["episode"]):
        assert len(set(d1["word"][d1["episode"] == e])) == 1
    # the default vocabulary gives today's stream exactly
    dd = demonstrations(4000, seed=3, vocabulary=DEFAULT)
    for k in d0:
        assert np.array_equal(d0[k], dd[k]), k
    s = Sequencer(seed=3, vocabulary=Vocabulary.from_spec(SPEC + "@alternate"))
    steps = list(s.steps(300))
    go_words = [st.word for st in steps if st.behaviour == "go" and st.t == 0]
    assert go_words[:4] == ["go", "run", "go", "run"]


def test_training_and_evaluation_take_the_vocabulary(tmp_path):
    from mirrorbot_student.evaluate import evaluate
    from mirrorbot_student.models import load_model
    from mirrorbot_student.training import train_one
    v = Vocabulary.from_spec(SPEC + "@random:0")
    out = tmp_path / "s.npz"
    s = train_one("single", "best", 3000, 0, str(out), progress=False, vocabulary=v,
                  overrides={"grid_shape": (8, 12),      # a short practice for the choice
                             "candidate_validation_episodes": 3})
    assert s["vocabulary"] == v.to_dict()
    model = load_model(out)
    r = evaluate(model, episodes=2, seed=1, with_ceiling=False, vocabulary=v)
    assert r["vocabulary"] == v.to_dict()
    perf = r["performance"]
    for w in v.all_words:
        assert perf[w]["behaviour"] == v.behaviour_of(w)
        assert 0.0 <= perf[w]["success_rate"] <= 1.0
    assert len(r["recognition"]["confusion"]) == 3                 # rows/columns: behaviours
    assert set(perf["action_agreement_by_word"]) <= set(v.all_words)
    # no vocabulary and the default vocabulary: the same figures (keys and values)
    r0 = evaluate(model, episodes=2, seed=1, with_ceiling=False)
    rd = evaluate(model, episodes=2, seed=1, with_ceiling=False, vocabulary=DEFAULT)
    for k in ("recognition", "mirror"):
        assert r0[k] == rd[k]
    strip = {w: ({kk: vv for kk, vv in e.items() if kk != "behaviour"} if isinstance(e, dict)
                 else e) for w, e in rd["performance"].items()}
    assert strip == r0["performance"]


def test_train_command_refuses_a_bad_vocabulary(capsys):
    from mirrorbot_student.train_command import main
    with pytest.raises(SystemExit):
        main(["--model", "single", "--steps", "10", "--vocabulary", "go=go,zzxqv",
              "--out", "/nonexistent/x.npz"])
    err = capsys.readouterr().err
    assert "word 'zzxqv' of 'go' is uncodable" in err
