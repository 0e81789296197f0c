"""Synonyms through the live system (issue 17), over real DDS in separate processes.

The teacher and the language node take a vocabulary (``go=go,run;pick=pick,fetch;
lift=lift,raise``); the language node says ``run``, ``fetch``, ``raise``; the teacher
performs each as its behaviour (``fetch`` docks); a student trained offline with the
synonyms (its weights carry the vocabulary) recognises the behaviours episode by episode;
``mirrorbot say raise`` makes it lift, as the offline episode with the word ``raise``.
"""
import json

import pytest

from mirrorbot_ros import contract

pytestmark = pytest.mark.ros

SYNONYMS = "go=go,run;pick=pick,fetch;lift=lift,raise"
#: what the language node says: the second word of each behaviour, always
SAYS = "go=run,go;pick=fetch,pick;lift=raise,lift@fixed"


def lift_start(model, word):
    """A start (perceptual) near the table from which ``model`` lifts when told ``word``."""
    from mirrorbot_sim.frame import perceived_to_world
    from mirrorbot_student.evaluate import student_policy
    from mirrorbot_teacher.behaviours import run_episode

    for x in (0.25, 0.3, 0.35, 0.4):
        for y in (0.0, 0.1, -0.1):
            for phi in (0.0, 10.0, -10.0):
                X, Y, th = perceived_to_world(x, y, phi)
                res = run_episode("lift", (float(X), float(Y), float(th)),
                                  student_policy(model, word))
                if res.success and res.steps >= 3:
                    return [x, y, phi], res
    pytest.fail(f"the synonym model lifts on {word!r} from none of the candidate starts")


def status_history(depth=100):
    """The latched status profile with a reader history deep enough to keep every transition."""
    from mirrorbot_ros.rosutil import deeper, topic_qos

    return deeper(topic_qos("/teacher/status"), depth)


def test_the_live_loop_speaks_synonyms_and_the_student_understands_them(system, probe,
                                                                        tmp_path):
    from std_msgs.msg import String
    from visualization_msgs.msg import Marker

    from mirrorbot_ros.processes import episode_answers
    from mirrorbot_student.models import load_model
    from mirrorbot_student.vocabulary import Vocabulary

    vocab = Vocabulary.from_spec(SYNONYMS)
    weights = tmp_path / "synonyms.npz"
    res = system.run("train", "--model", "single", "--config", "best", "--steps", "60000",
                     "--seed", "2", "--vocabulary", SYNONYMS + "@random", "--no-progress",
                     "--set", "candidates=1",     # one layer: the choice is not tested here
                     "--out", str(weights), timeout=300)
    assert res.returncode == 0, res.stderr
    model = load_model(weights)
    assert model.training_["vocabulary"]["words"]["lift"] == ["lift", "raise"]
    start, offline = lift_start(model, "raise")

    t_words = probe.listen(Marker, "/teacher/behaviour")
    # every transition: the contract's latched depth 1 keeps only the newest, and an 'ended'
    # followed at once by the next 'running' would be coalesced in a busy probe's reader
    t_status = probe.listen(String, "/teacher/status", qos=status_history())
    recog_ep = probe.listen(String, "/student/recognised_behaviour")
    s_done = probe.listen(String, "/student/behaviour_done")
    # no vocabulary parameter: the student knows the words of its weights
    system.start("student", mode="recognise", weights=str(weights), publish_activations=False)
    system.start("sim", lockstep=True, seed=3, student_start=start, log_every=0.0)
    system.start("teacher", vocabulary=SYNONYMS)
    system.wait_log("student", "vocabulary of the weights", 120)
    probe.wait_matched(contract.merged(                         # the probe: words, answers
        contract.watching_matched(["/student"]),
        {"teacher": {"subscribers/teacher/behaviour": 2},
         "student": {"subscribers/student/recognised_behaviour": 1}}))
    system.start("language", seed=3, vocabulary=SAYS, p_restart=0.0)

    def ended():
        out = []
        for m in t_status:
            s = json.loads(m.data)
            if s["state"] == "ended" and s not in out:
                out.append(s)
        return out
    assert probe.spin_until(lambda: len(recog_ep) >= 7, 120, system), system.report()
    said = {m.text for m in t_words}
    assert said == {"run", "fetch", "raise"}, said              # the language node's words
    fetches = [s for s in ended() if s["word"] == "fetch"]
    assert fetches and all(s["behaviour"] == "pick" for s in fetches)
    assert any(s["success"] for s in fetches)                   # the teacher docked on 'fetch'
    pairs = episode_answers(t_words, recog_ep)
    right = [vocab.behaviour_of(t) == vocab.behaviour_of(a) for t, a in pairs]
    assert len(pairs) >= 5 and sum(right) >= 0.8 * len(pairs), pairs
    assert any(t == "fetch" and vocab.behaviour_of(a) == "pick" for t, a in pairs), pairs

    assert probe.set_param("student", "mode", "perform").successful
    out = system.run("say", "raise", "--timeout", "10")
    assert out.returncode == 0, out.stderr
    assert probe.spin_until(lambda: s_done, 60, system), system.report()
    result = json.loads(s_done[-1].data)
    assert result["word"] == "raise" and result["success"], result
    assert result["steps"] == offline.steps                     # the offline 'raise' episode
    bad = system.run("say", "hoist", "--timeout", "10")
    assert bad.returncode == 0                                  # delivered, then refused:
    assert probe.spin_until(lambda: "not performed" in system.log("student"), 10)
    assert "'hoist'" in system.log("student") and system.alive("student", "teacher")
