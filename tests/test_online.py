"""The student node's ROS-free logic (mirrorbot_student.online), without DDS."""
import numpy as np
import pytest

from mirrorbot_student.models import load_model, make_model
from mirrorbot_student.online import (
    EpisodeAnswers, PerformLoop, Readout, StampPairer, StreamLearner, WinnerRule,
)
from mirrorbot_teacher.sequencer import demonstrations


@pytest.fixture(scope="module")
def demos():
    return demonstrations(7000, seed=3)


def _steps(d, a, b):
    return [(tuple(d["pose"][i]), int(d["action"][i]), str(d["word"][i])) for i in range(a, b)]


def _arrays(m):
    return [np.asarray(getattr(m, k)).copy() for k in m.ARRAYS]


@pytest.mark.parametrize("name,config,total,extra", [
    # the choice among five layers when total_steps end: a short practice
    ("single", "best", 6000, {"candidate_validation_episodes": 3}), ("single", "paper", 6000, {}),
    # three SOM maps ('best'), the map choice after the last SOM step: a short practice
    ("hierarchical", "best", 3000, {"som_steps": 3000, "som_validation_episodes": 3}),
])
def test_steps_one_by_one_equal_the_offline_stream(demos, name, config, total, extra):
    from mirrorbot_student.models import encode_demos

    online = make_model(name, config=config, seed=2, total_steps=total,
                        **extra)
    learner = StreamLearner(online, block=700)
    for step in _steps(demos, 0, online.n_training_steps):
        learner.add(*step)
    learner.flush()
    offline = make_model(name, config=config, seed=2, total_steps=total,
                         **extra)
    Z, changed = encode_demos(demos, offline.n_training_steps)
    StreamLearner(offline, block=700).add_encoded(Z, changed).flush()
    assert online.n_steps_seen_ == offline.n_steps_seen_ == online.n_training_steps
    for a, b in zip(_arrays(online), _arrays(offline)):
        assert np.array_equal(a, b)


def test_injected_steps_are_counted_alike_one_by_one_and_encoded(demos):
    """The teacher's injected perturbations watched before learned steps: the same count in
    training_ online (one by one) and offline (encoded), none for steps past the total, and
    the weights those of the demonstrations alone."""
    from mirrorbot_student.models import encode_demos

    rng = np.random.default_rng(0)
    before = rng.integers(0, 3, 2500)
    online = make_model("single", config="paper", seed=2, total_steps=2000)
    learner = StreamLearner(online, block=700)
    for step, k in zip(_steps(demos, 0, 2500), before):    # 500 past the total: ignored
        learner.add(*step, injected_before=int(k))
    learner.flush()
    offline = make_model("single", config="paper", seed=2, total_steps=2000)
    Z, changed = encode_demos(demos, 2500)
    StreamLearner(offline, block=700).add_encoded(Z, changed, injected_before=before).flush()
    plain = make_model("single", config="paper", seed=2, total_steps=2000)
    StreamLearner(plain, block=700).add_encoded(Z, changed).flush()
    want = int(before[:2000].sum())
    assert online.training_["teacher_injected_steps"] == want
    assert offline.training_["teacher_injected_steps"] == want
    assert "teacher_injected_steps" not in plain.training_
    for a, b, c in zip(_arrays(online), _arrays(offline), _arrays(plain)):
        assert np.array_equal(a, b) and np.array_equal(a, c)


def test_a_student_restarted_from_its_save_ends_as_one_never_stopped(demos, tmp_path):
    """Resume exactly: step count, rate schedule, random generator and motor-change state."""
    def fresh():
        # the five candidate layers too, and their choice at the end (a short practice)
        return make_model("single", config="best", seed=4, total_steps=6000,
                          candidate_validation_episodes=3)

    straight = fresh()
    learner = StreamLearner(straight, block=500)
    for step in _steps(demos, 0, 6000):
        learner.add(*step)
    first = fresh()
    learner = StreamLearner(first, block=500)
    for step in _steps(demos, 0, 5500):          # saves happen after a learned block
        learner.add(*step)
    assert learner.learned == 5500 and learner.pending == 0
    first.save(tmp_path / "s.npz")
    resumed = load_model(tmp_path / "s.npz")
    learner = StreamLearner(resumed, block=500)
    for step in _steps(demos, 5500, 6000):
        learner.add(*step)
    for a, b in zip(_arrays(straight), _arrays(resumed)):
        assert np.array_equal(a, b)


def test_block_boundaries_and_init_block():
    m = make_model("single", config="best", seed=0, total_steps=12000, candidate_start="first")
    learner = StreamLearner(m, block=1000)
    assert learner.init_block == 5000            # init_from_data draws the units from it
    assert learner._boundary() == 5000
    # 'best' staggers its five layers: each layer's start is a block of init_block steps;
    # a run too short for the last start (here 20,000) starts them all in the first block
    best = StreamLearner(make_model("single", config="best", total_steps=1_000_000), block=1000)
    assert best.init_block == 5000 and best._leading_ends == (5000, 10000, 15000, 20000, 25000)
    short = StreamLearner(make_model("single", config="best", total_steps=12000), block=1000)
    assert short.init_block == 5000 and short._leading_ends == (5000,)
    paper = StreamLearner(make_model("single", config="paper", total_steps=3500), block=1000)
    assert paper.init_block == 1000 and paper._boundary() == 1000
    with pytest.raises(ValueError, match="block"):
        StreamLearner(m, block=0)


def test_init_block_draws_the_units_from_a_longer_first_block(demos, monkeypatch):
    """``init_block`` sets the first block online and in ``fit``; the units come from it."""
    from mirrorbot_student.models import SingleLayerStudent, encode_demos

    Z, changed = encode_demos(demos, 7000)
    seen = []
    init = SingleLayerStudent._init_from_block
    monkeypatch.setattr(SingleLayerStudent, "_init_from_block",
                        lambda self, block: (seen.append(len(block)), init(self, block)))

    def fresh():
        # one layer: each of 'best''s five candidates draws its units from the same block
        return make_model("single", config="best", seed=1, total_steps=7000, init_block=6500,
                          candidates=1)

    online = fresh()
    learner = StreamLearner(online, block=1000)
    assert learner.init_block == 6500 and learner._boundary() == 6500
    for step in _steps(demos, 0, 7000):
        learner.add(*step)
    learner.flush()
    offline = fresh().fit((Z, changed))          # 6500 + 500 steps, as the learner cut them
    assert seen == [6500, 6500]                  # the units drawn from 6500 steps, both ways
    for a_, b_ in zip(_arrays(online), _arrays(offline)):
        assert np.array_equal(a_, b_)
    default = make_model("single", config="best", seed=1, total_steps=7000, candidates=1)
    default.fit((Z, changed))
    assert seen[-1] == 5000                      # the default, as before the option
    fresh().fit((Z, changed), chunk=1000)
    assert seen[-1] == 1000                      # an explicit chunk cuts the first block too
    assert not np.array_equal(default.w_td_, online.w_td_)
    with pytest.raises(ValueError, match="init_block"):
        make_model("single", config="best", init_block=0)._initialise()


def test_pairer_pairs_by_stamp_drops_repeats_and_stale():
    p = StampPairer(buffer=3)
    assert p.put("pose", 10, (0, 0, 0), True) is None
    assert p.put("cmd", 10, 1, True) is None                  # waits for the word
    step = p.put("word", 10, "go", True)
    assert (step.stamp, step.action, step.word) == (10, 1, "go")
    assert p.put("pose", 10, (0, 0, 0), True) is None         # the sim re-published it
    assert p.dropped["repeated"] == 1
    assert p.put("cmd", 5, 0, True) is None and p.dropped["stale"] == 1
    for k in range(20, 26):
        p.put("pose", k, (0, 0, 0), True)
    assert p.dropped["overflow"] == 3 and len(p.tables["pose"]) == 3
    step = p.put("cmd", 25, 2, False)                         # recognition: no word needed
    assert step.stamp == 25 and step.word is None
    assert not p.tables["pose"] and p.dropped["stale"] == 3


def test_episode_answers_one_per_teacher_episode():
    from mirrorbot_student.codes import language_code

    e = EpisodeAnswers()
    go, lift = language_code("go"), language_code("lift")
    for stamp, ep in ((1, 1), (2, 1), (3, 3)):
        e.marker(stamp, ep)
    assert e.step(1, go) == [] and e.step(2, go) == []
    assert e.step(3, lift) == ["go", ""]                      # episode 2 had no step
    assert e.recognise(0) == ("lift", pytest.approx(e.recognise(0)[1]), 1)
    assert e.recognise(3)[2] == 3
    un = EpisodeAnswers()
    un.marker(7, 0)
    un.step(7, lift)
    assert un.done() == ["lift"]
    with pytest.raises(ValueError, match="no teacher step"):
        EpisodeAnswers().recognise()


def test_answer_pairing_places_answers_a_late_listener_hears():
    from mirrorbot_ros.processes import AnswerPairing

    words = {1: "go", 2: "pick", 3: "lift", 4: "go"}

    def listen(lost):
        """Episodes of 3 steps; the student joins at stamp 4 (episode 2): '' for episode 1
        at once, then each answer on the next episode's first step; ``lost`` answers unheard."""
        pair, out, said = AnswerPairing(), [], 0
        for stamp in range(1, 13):
            episode = (stamp - 1) // 3 + 1
            pair.teacher_marker(stamp, episode, words[episode])
            if stamp < 4:
                continue
            pair.recognised_step(stamp)
            answer = "" if stamp == 4 else words[episode - 1] if stamp in (7, 10) else None
            if answer is not None:
                said += 1
                if said > lost:
                    out.append((answer, pair.answer(answer)))
        return out

    # all heard: the '' is not placed, then episode 2 and 3 with their teacher's words
    assert listen(0) == [("", None), ("pick", (2, "pick")), ("lift", (3, "lift"))]
    # the first answer lost (the failure seen): by count alone 'pick' would meet episode 1
    assert listen(1) == [("pick", (2, "pick")), ("lift", (3, "lift"))]
    assert listen(2) == [("lift", (3, "lift"))]
    assert AnswerPairing().answer("go") == (1, None)   # no stamps known: by count


def test_perform_loop_answers_every_pose_and_ends_by_the_teachers_criteria():
    from mirrorbot_sim.arena import Arena

    from mirrorbot_student.evaluate import student_policy
    from mirrorbot_teacher.behaviours import run_episode

    model = load_model("bags/weights/single.npz")
    start = (0.0, 0.3, np.pi / 2)
    offline = run_episode("pick", start, student_policy(model))
    loop = PerformLoop(model)
    assert loop.on_pose(0, start) == (None, [])               # nothing to do: stay
    assert loop.instruct("pick", ("go", "pick", "lift")) == []
    arena, pose, results, k = Arena(), start, [], 1
    arena.reset(pose=start)
    while not results:
        action, results = loop.on_pose(k, pose)
        assert not loop.repeated
        assert loop.on_pose(k, pose) == (action, [])          # a repeated pose: same answer
        assert loop.repeated                                  # ... reported once by the node
        if action is not None:
            pose, _ = arena.step(action)
        k += 1
    (r,) = results
    assert (r["success"], r["steps"], r["task"]) == (offline.success, offline.steps, 1)
    with pytest.raises(ValueError, match="unknown word"):
        loop.instruct("dance", ("go", "pick", "lift"))


def test_perform_loop_read_out_override_applies_to_the_next_word_and_not_to_the_model():
    """``motor_readout``: None performs with the model's own read-out; a value is used by the
    behaviours started after it is set, and the model (what is saved) keeps its own."""
    model = load_model("bags/weights/single.npz")
    assert model.params["motor_readout"] == "argmax"
    loop = PerformLoop(model, motor_readout="sample")
    loop.on_pose(0, (0.0, 0.3, np.pi / 2))
    loop.instruct("pick", ("go", "pick", "lift"))
    loop.on_pose(1, (0.0, 0.3, np.pi / 2))
    assert loop.task[2].rng_ is not None                       # this behaviour samples
    assert model.params["motor_readout"] == "argmax"           # the model is unchanged
    loop.motor_readout = None
    loop.instruct("go", ("go", "pick", "lift"))
    loop.on_pose(2, (0.0, 0.3, np.pi / 2))
    assert loop.task[2].rng_ is None                           # back to the model's argmax


def _drive(loop, start, k=1):
    """Feed ``loop`` the poses of an arena from ``start`` (stamps k, k+1, ...) until a result:
    ``(results, last pose, next stamp)``."""
    from mirrorbot_sim.arena import Arena
    arena, pose, results = Arena(), start, []
    arena.reset(pose=start)
    while not results:
        action, results = loop.on_pose(k, pose)
        if action is not None:
            pose, _ = arena.step(action)
        k += 1
    return results, pose, k


def _perform(loop, word, start, t0=0, **instruct):
    """Run ``word`` through ``loop`` in an arena from ``start``; its result dict."""
    from mirrorbot_sim.arena import Arena
    arena, pose, results, k = Arena(), start, [], t0
    arena.reset(pose=start)
    loop.on_pose(k, pose)
    loop.instruct(word, ("go", "pick", "lift"), **instruct)
    while not results:
        k += 1
        action, results = loop.on_pose(k, pose)
        if action is not None:
            pose, _ = arena.step(action)
    return results[0]


def test_perform_loop_starts_where_the_robot_first_acts_after_a_teleport():
    """The newest pose when the word comes can be out of date (a teleport whose new pose is
    still on its way): the episode starts, and its goal is judged, at the pose of its first
    action, as the offline episode from there."""
    from mirrorbot_student.evaluate import network_only, student_policy
    from mirrorbot_teacher.behaviours import run_episode

    model = load_model("bags/weights/single.npz")
    docked = run_episode("pick", (0.0, 0.3, np.pi / 2), student_policy(model)).poses[-1]
    start = (0.1, 0.2, 2.0)                              # where the sim put the robot since
    with network_only(model):
        offline = run_episode("pick", start, student_policy(model))
    assert offline.success and offline.steps > 5
    loop = PerformLoop(model, network_only=True)
    loop.on_pose(0, tuple(docked))                        # the last pose heard: docked
    assert loop.instruct("pick", ("go", "pick", "lift")) == []   # not "goal met at the start"
    (r,), pose, k = _drive(loop, start)
    assert (r["success"], r["steps"]) == (offline.success, offline.steps)
    # not moved since the word: a goal met where it stands is judged once the robot is seen
    # to stay there (it answers "stay"), 0 steps
    loop.instruct("pick", ("go", "pick", "lift"))
    assert loop.on_pose(k, pose) == (None, [])
    action, (r,) = loop.on_pose(k + 1, pose)
    assert action is None and (r["steps"], r["end_reason"]) == (0, "goal")


@pytest.mark.parametrize("word,trial", [("go", 4), ("lift", 3)])
def test_perform_loop_restarts_where_a_late_pose_shows_the_robot_was_moved(word, trial):
    """The failure seen in demo runs: a pose sample held back by the transport (a lost
    sample of a reliable topic is re-sent later, and the ones after it wait for it) arrives
    after the word, with the teleport's pose just behind it.  The old pose must neither end
    the behaviour ('lift': "goal met at the start", 0 steps) nor be its start ('go': 1 step
    from there to the new pose); the behaviour is the offline episode from the new pose."""
    from mirrorbot_student.evaluate import student_policy
    from mirrorbot_teacher.behaviours import run_episode
    from mirrorbot_teacher.teacher_eval import loop_start_poses_all

    model = load_model("bags/weights/single.npz")
    starts = loop_start_poses_all(5, seed=101)[word]     # the demo's starts and trials
    old = tuple(run_episode(word, tuple(starts[trial - 1]), student_policy(model)).poses[-1])
    new = tuple(starts[trial])
    offline = run_episode(word, new, student_policy(model))
    assert offline.success and offline.steps > 5
    loop = PerformLoop(model)
    loop.on_pose(0, old)                        # the previous behaviour's end: answered
    loop.instruct(word, ("go", "pick", "lift"))
    action, results = loop.on_pose(1, old)      # held back, delivered after the word
    assert results == []
    (r,), _, _ = _drive(loop, new, k=2)         # the teleport's pose and the steps from it
    assert (r["success"], r["steps"], r["collisions"]) == (
        offline.success, offline.steps, offline.collisions)


def test_perform_loop_restarts_once_so_a_robot_moved_by_something_else_reaches_its_cap():
    """Every pose unexplained by the answer before it (another controller drives the robot):
    the behaviour restarts once, then counts each pose as a step and ends at its step cap."""
    from mirrorbot_sim.arena import random_pose

    rng = np.random.default_rng(2)
    loop = PerformLoop(load_model("bags/weights/single.npz"), cap=6)
    loop.on_pose(0, tuple(random_pose(rng)))
    loop.instruct("pick", ("go", "pick", "lift"))    # (docked by chance: not on this seed)
    results, k = [], 1
    while not results and k < 20:
        _, results = loop.on_pose(k, tuple(random_pose(rng)))
        k += 1
    (r,) = results
    assert (r["steps"], r["end_reason"], k) == (6, "cap", 9)   # 1 restart + 1 start + 6 steps


@pytest.mark.parametrize("word", ["go", "pick", "lift"])
@pytest.mark.parametrize("lost_at", [0, 3], ids=["first answer", "mid-episode"])
def test_perform_loop_counts_no_step_the_sim_took_without_its_answer(word, lost_at):
    """A goal sent before the sim hears the robot (its reader of cmd_vel not matched yet), or
    a robot out of the sim's loop for a while: the sim steps without its answers, the robot
    stands still under new stamps.  Those poses are no steps and get the same answer again;
    the behaviour is the offline episode (before, each was counted: a 'go' of 2 steps ran to
    its cap)."""
    from mirrorbot_sim.arena import Arena
    from mirrorbot_student.evaluate import network_only, student_policy
    from mirrorbot_teacher.behaviours import run_episode
    from mirrorbot_teacher.teacher_eval import loop_start_poses_all

    model = load_model("bags/weights/single.npz")
    start = tuple(loop_start_poses_all(3, seed=7)[word][1])
    with network_only(model):
        offline = run_episode(word, start, student_policy(model))
    assert offline.steps > lost_at + 1
    loop, arena, pose = PerformLoop(model, network_only=True), Arena(), start
    arena.reset(pose=start)
    loop.on_pose(0, pose)
    loop.instruct(word, ("go", "pick", "lift"))
    results, i = [], 0
    while not results:
        action, results = loop.on_pose(i + 1, pose)
        if action is not None and not lost_at <= i < lost_at + 30:   # 30 answers not applied
            pose, _ = arena.step(action)
        i += 1
    (r,) = results
    assert (r["success"], r["steps"], r["collisions"]) == (
        offline.success, offline.steps, offline.collisions)
    assert i == offline.steps + 30 + 1      # each lost answer given again; the last pose ends it


def test_perform_loop_whose_answers_never_move_the_robot_ends_saying_so():
    """No answer ever applied (the sim does not hear this robot): once the robot has stood
    still for the movement time allowance (seconds, not poses: the sim runs at hundreds of
    poses a second with the teacher) the behaviour ends, unsuccessful, with 0 steps and a
    reason naming cmd_vel; a move blocked by a wall still counts as a step (the robot was
    stepped, the wall held it)."""
    from mirrorbot_sim.arena import LIMIT, answer_not_applied
    from mirrorbot_sim.frame import FORWARD, TURN_LEFT

    now = [0.0]
    loop = PerformLoop(load_model("bags/weights/single.npz"), cap=3,    # poses don't end it
                       movement_time_allowance=2.0, clock=lambda: now[0])
    start = (0.1, -0.2, 1.0)
    loop.on_pose(0, start)
    loop.instruct("pick", ("go", "pick", "lift"))
    results, k = [], 1
    while not results and k < 100:
        _, results = loop.on_pose(k, start)     # 2 poses a second
        now[0] += 0.5
        k += 1
    (r,) = results
    assert (r["success"], r["steps"], k) == (False, 0, 8)     # the start, 6 still from 0.5 s
    assert r["end_reason"].startswith("no answer applied: the robot stood still for 2.5 s")
    assert "cmd_vel" in r["end_reason"]
    at_wall = (LIMIT, 0.0, 0.0)
    assert not answer_not_applied(at_wall, FORWARD, at_wall)   # blocked: stepped, held
    assert answer_not_applied(at_wall, TURN_LEFT, at_wall)     # a turn always moves it
    assert not answer_not_applied(start, None, start)          # a stay moves nothing


def test_perform_loop_network_only_performs_as_the_network_only_figures():
    """``network_only``: the behaviours started after it is set run without the controller
    memories, step for step as ``mirrorbot evaluate``'s network-only episodes; the model's
    options (what is saved) are unchanged and False gives the controller's episode again."""
    from mirrorbot_student.evaluate import network_only, student_policy
    from mirrorbot_teacher.behaviours import run_episode
    from mirrorbot_teacher.teacher_eval import loop_start_poses

    model = load_model("bags/weights/single.npz")
    assert model.params["cycle_escape"] and model.params["no_turn_reversal"]
    start = tuple(loop_start_poses("go", 20, 5)[3])   # a start where the memories decide
    helped = run_episode("go", start, student_policy(model))
    with network_only(model):
        alone = run_episode("go", start, student_policy(model))
    assert (helped.success, helped.steps) != (alone.success, alone.steps)
    loop = PerformLoop(model, network_only=True)
    r = _perform(loop, "go", start)
    assert (r["success"], r["steps"]) == (alone.success, alone.steps)
    assert r["network_only"] and r["motor_readout"] == "argmax"      # the result says how
    assert model.params["cycle_escape"] and model.params["no_turn_reversal"]
    loop.network_only = False
    r = _perform(loop, "go", start, t0=1000)
    assert (r["success"], r["steps"]) == (helped.success, helped.steps)
    assert not r["network_only"]
    # one instruction network only (an action goal's field), the loop's own setting after it
    r = _perform(loop, "go", start, t0=2000, network_only=True)
    assert (r["success"], r["steps"], r["network_only"]) == (alone.success, alone.steps, True)
    r = _perform(loop, "go", start, t0=3000)
    assert (r["success"], r["steps"], r["network_only"]) == (helped.success, helped.steps, False)


def test_perform_loop_judges_a_synonym_by_its_behaviour():
    from mirrorbot_student.models import load_model
    from mirrorbot_student.online import PerformLoop
    from mirrorbot_student.vocabulary import Vocabulary

    model = load_model("bags/weights/single.npz")
    vocab = Vocabulary.from_spec("pick=pick,fetch")
    loop = PerformLoop(model, vocabulary=vocab)
    start = (0.0, 0.3, np.pi / 2)
    loop.on_pose(0, start)
    with pytest.raises(ValueError, match="unknown word 'grab'"):
        loop.instruct("grab", vocab.all_words)
    loop.instruct("fetch", vocab.all_words)
    assert loop.task[1].word == "pick" and loop.task[0] == "fetch"   # pick's criteria
    results, _, _ = _drive(loop, start)
    assert results[0]["word"] == "fetch" and results[0]["steps"] > 0


def test_episode_answers_decode_among_the_given_words():
    from mirrorbot_student.codes import language_code
    from mirrorbot_student.online import EpisodeAnswers

    ans = EpisodeAnswers(words=("go", "run", "pick", "fetch", "lift", "raise"))
    ans.marker(1, 1)
    ans.step(1, np.asarray(language_code("fetch"), np.float32))
    ans.marker(2, 2)
    assert ans.step(2, np.asarray(language_code("go"), np.float32)) == ["fetch"]
    assert ans.recognise(0)[0] == "go"
    assert "fetch" not in EpisodeAnswers().words                     # default: the behaviours


def test_winner_rule_applies_at_once_and_the_saved_model_keeps_its_own(demos, tmp_path):
    """The student's ``winner_rule`` parameter: recognition uses the rule set from the next
    call, ``'model'`` restores the model's own, a save writes the model's own; the
    hierarchical model refuses any rule (one line)."""
    from mirrorbot_student.models import encode_demos

    model = load_model("bags/weights/single.npz")
    assert model.params["winner_rule"] == "reconstruction"         # best's own
    Z, _ = encode_demos(demos)
    v, m = Z[:500, :96], Z[:500, 96:100]
    own = model.hidden_activation(vision=v, motor=m).argmax(axis=1)
    winner = WinnerRule(model)
    winner.set("dot")
    dot = model.hidden_activation(vision=v, motor=m).argmax(axis=1)
    z, _ = model._input(v, m, None, n=500)                   # weighted, language zero
    assert np.array_equal(dot, np.argmax(z @ model.w_bu_.T, axis=1))   # the printed winner
    assert np.mean(dot != own) > 0.05                                  # a different rule
    with winner.as_loaded():
        model.save(tmp_path / "w.npz")
    assert model.params["winner_rule"] == "dot"                        # still in use
    assert load_model(tmp_path / "w.npz").params["winner_rule"] == "reconstruction"
    winner.set("model")
    assert np.array_equal(model.hidden_activation(vision=v, motor=m).argmax(axis=1), own)
    with pytest.raises(ValueError, match="winner_rule='cosine' is not valid: expected one of"):
        winner.set("cosine")
    hier = WinnerRule(make_model("hierarchical", config="paper"))
    hier.set("model")
    with pytest.raises(ValueError, match="not valid for the hierarchical model"):
        hier.check("dot_present")


def test_readout_applies_at_once_and_the_saved_model_keeps_its_own(demos, tmp_path):
    """The student's ``readout`` parameter: the hierarchical union answers with the kept map
    from the next call after 'kept', ``'model'`` restores the union, a save writes the
    model's own; a value the model has no option for is refused in one line."""
    from mirrorbot_student.models import HierarchicalStudent, encode_demos

    model = HierarchicalStudent(config="best", total_steps=1500, grid_shape=(8, 8),
                                som_grid=(5, 5), som_validation_episodes=2, seed=1,
                                som_readout="union")
    model.fit(demos, n_steps=3000, chunk=500)
    assert model.params["som_readout"] == "union" and len(model.answering_maps()) == 3
    Z, _ = encode_demos(demos)
    v, la = Z[:500, :96], Z[:500, 100:]
    union = model.perform(v, la)
    readout = Readout(model)
    readout.set("kept")
    kept = model.perform(v, la)
    k = model.som_area_.winner(la, model.hm_activation(v), "both", keyed=True)
    np.testing.assert_array_equal(kept, model.hm_area_.motor(model.som_area_.hm_pattern(k)))
    assert not np.array_equal(kept, union)                   # the other maps answer somewhere
    with readout.as_loaded():
        model.save(tmp_path / "h.npz")
    assert model.params["som_readout"] == "kept"                     # still in use
    assert load_model(tmp_path / "h.npz").params["som_readout"] == "union"
    readout.set("model")
    np.testing.assert_array_equal(model.perform(v, la), union)
    with pytest.raises(ValueError, match="readout='all' is not valid: expected one of"):
        readout.set("all")
    readout.set("mean")                          # the hierarchical model's own read-outs
    assert model.som_readout_in_use() == "mean"
    readout.set("model")
    single = Readout(load_model("bags/weights/single.npz"))
    assert single.option == "candidate_readout"
    with pytest.raises(ValueError, match=r"readout='mean' is not valid for the single model "
                                         r"\(candidate_readout\): expected one of"):
        single.check("mean")
    hm = Readout(make_model("hm-pick", config="best"))
    hm.set("model")
    with pytest.raises(ValueError, match="not valid for the hm-pick model"):
        hm.check("union")
