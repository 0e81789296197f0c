"""The loop's ROS-free logic: the instructor's sequencing, the teacher's episode bookkeeping
and the sim's stepping rule (no DDS)."""
import pytest

from mirrorbot_sim.arena import Arena
from mirrorbot_sim.stepper import Stepper, step_to_ns
from mirrorbot_teacher.behaviours import STEP_CAP, fast_teacher_action
from mirrorbot_teacher.instructor import Instructor, Note, Reset, Tell
from mirrorbot_teacher.performer import Performer


def tells(actions):
    return [a.word for a in actions if isinstance(a, Tell)]


def notes(actions):
    return [a.cause for a in actions if isinstance(a, Note)]


def st(state, episode, word="", teacher="T1", **kw):
    return {"teacher": teacher, "episode": episode, "word": word, "state": state, **kw}


# ---------------------------------------------------------------- instructor
def test_instructor_follows_the_teachers_reports():
    ins = Instructor(p_restart=0.0, now=0.0)
    assert tells(ins.on_status(st("idle", 0), 0.1)) == ["go"]
    assert tells(ins.on_status(st("running", 1, "go", cap=60), 0.2)) == []
    assert tells(ins.on_status(st("ended", 1, "go"), 1.0)) == ["pick"]
    assert tells(ins.on_status(st("ended", 1, "go"), 1.1)) == []          # duplicate report
    ins.on_status(st("running", 2, "pick"), 1.2)
    assert tells(ins.on_status(st("ended", 2, "pick"), 2.0)) == ["lift"]
    ins.on_status(st("running", 3, "lift"), 2.1)
    assert tells(ins.on_status(st("ended", 3, "lift"), 3.0)) == ["go"]


def test_a_word_from_elsewhere_is_accepted_and_the_loop_goes_on_after_it():
    ins = Instructor(p_restart=0.0)
    ins.on_status(st("idle", 0), 0.0)
    ins.on_status(st("ended", 1, "go"), 1.0)                               # told pick
    assert ins.told == "pick"
    out = ins.on_status(st("running", 2, "pick"), 1.1)
    assert not notes(out)
    out = ins.on_status(st("running", 3, "go"), 1.5)                       # a rogue 'go'
    assert notes(out) == ["word_from_elsewhere"] and not tells(out)
    assert tells(ins.on_status(st("ended", 3, "go"), 3.0)) == ["pick"]     # after *its* word


def test_restarted_teacher_and_restarted_instructor_resume_at_once():
    ins = Instructor(p_restart=0.0)
    ins.on_status(st("idle", 0), 0.0)
    ins.on_status(st("ended", 1, "go"), 1.0)
    ins.on_status(st("running", 2, "pick"), 1.1)
    out = ins.on_status(st("idle", 0, teacher="T2"), 2.0)                  # teacher restarted
    assert tells(out) == ["pick"] and "teacher_restarted" in notes(out)
    assert tells(ins.on_status(st("ended", 1, "pick", teacher="T2"), 3.0)) == ["lift"]
    # a fresh instructor meets a teacher mid-behaviour: it follows, tells nothing yet
    fresh = Instructor(p_restart=0.0, now=10.0)
    assert tells(fresh.on_status(st("running", 7, "lift", teacher="T2"), 10.1)) == []
    assert tells(fresh.tick(10.5)) == []
    assert tells(fresh.on_status(st("ended", 7, "lift", teacher="T2"), 11.0)) == ["go"]
    # nobody reports: words[0] after start_wait
    alone = Instructor(start_wait=1.0, now=0.0)
    assert tells(alone.tick(0.5)) == [] and tells(alone.tick(1.0)) == ["go"]


def test_a_restarted_instructor_waits_for_a_known_teachers_late_report():
    """The race seen under load: the restarted instructor heard the teacher's latched report
    (holding after 'pick') only after start_wait and had told 'go' blind: pick -> go."""
    ins = Instructor(p_restart=0.0, rate_hz=20.0, margin=2.0, start_wait=1.0, now=0.0)
    assert tells(ins.tick(0.5, teacher_known=False)) == []
    for t in (1.0, 1.5, 6.9):                          # known: no blind word before timeout()
        assert tells(ins.tick(t, teacher_known=True)) == [], t
    assert tells(ins.on_status(st("ended", 5, "pick"), 7.0)) == ["lift"]   # the cycle holds
    # a known teacher whose report never comes: words[0] after the watchdog's timeout
    lost = Instructor(rate_hz=20.0, margin=2.0, start_wait=1.0, now=0.0)
    assert lost.timeout() == pytest.approx(max(STEP_CAP.values()) / 20.0 + 2.0)
    assert tells(lost.tick(6.9, teacher_known=True)) == []
    assert tells(lost.tick(7.1, teacher_known=True)) == ["go"]
    # a teacher that reported 'running' first: followed; its word re-issued if the end
    # report is lost (the teacher ignores the copy while it still performs it)
    mid = Instructor(p_restart=0.0, rate_hz=10.0, margin=2.0, start_wait=1.0, now=0.0)
    mid.on_status(st("running", 5, "pick", cap=100), 0.2)
    assert tells(mid.tick(12.1)) == []
    assert tells(mid.tick(12.3)) == ["pick"]
    assert tells(mid.on_status(st("ended", 5, "pick"), 12.5)) == ["lift"]


def test_timeout_reissues_the_word_after_the_step_cap_plus_margin():
    ins = Instructor(p_restart=0.0, rate_hz=10.0, margin=2.0)
    ins.on_status(st("idle", 0), 0.0)
    ins.on_status(st("running", 1, "go", cap=60), 0.1)
    assert ins.timeout() == pytest.approx(6.0 + 2.0)
    assert tells(ins.tick(8.0)) == []
    out = ins.tick(8.2)
    assert tells(out) == ["go"] and notes(out) == ["no_progress"]
    ins.on_status(st("ended", 1, "go"), 9.0)                               # told pick: lost
    assert ins.timeout() == pytest.approx(2.0)                             # holding: margin
    assert tells(ins.tick(10.9)) == [] and tells(ins.tick(11.1)) == ["pick"]


def test_reset_before_a_new_cycle_and_episode_limit():
    ins = Instructor(words=["go"], p_restart=1.0, episodes=3)
    ins.on_status(st("idle", 0), 0.0)
    out = ins.on_status(st("ended", 1, "go"), 1.0)
    assert any(isinstance(a, Reset) for a in out) and not tells(out)
    assert tells(ins.tick(100.0)) == []                                    # waits for the sim
    assert tells(ins.after_reset(1.2, ok=False)) == ["go"]
    ins.after_reset(1.3)                                                   # late answer: nothing
    ins.on_status(st("ended", 2, "go"), 2.0)
    ins.after_reset(2.1)
    out = ins.on_status(st("ended", 3, "go"), 3.0)
    assert ins.stopped and not tells(out) and not tells(ins.tick(100.0))
    with pytest.raises(ValueError):
        Instructor(words=[])
    with pytest.raises(ValueError):
        Instructor(words=["go", "dance"])
    assert notes(ins.on_status("garbage", 4.0)) == ["bad_status"]


# ---------------------------------------------------------------- performer
def drive(perf, arena, n, k0=0):
    """Feed ``n`` poses of a live arena to the performer, applying its answers."""
    k, replies = k0, []
    for _ in range(n):
        reply = perf.on_pose(k, arena.pose_)
        replies.append(reply)
        if reply.answer is not None:
            arena.step(reply.answer.action)
        k += 1
    return k, replies


def test_performer_holds_interrupts_and_ignores_duplicates():
    arena = Arena()
    arena.reset(seed=4)
    perf = Performer(session="S")
    assert perf.status() == {"teacher": "S", "episode": 0, "word": "", "state": "idle"}
    k, replies = drive(perf, arena, 3)
    assert all(r.answer is None for r in replies)                          # holding
    r = perf.on_word("go")                                                 # answers at once
    assert r.answer is not None and r.answer.stamp_ns == 2 and r.statuses[0]["state"] == "running"
    arena.step(r.answer.action)
    assert perf.on_word("go").duplicate                                    # same word: ignored
    k, _ = drive(perf, arena, 2, k0=3)
    r = perf.on_word("pick")                                               # interrupts go
    assert r.interrupted == ("go", "pick") and r.answer is None and not r.ended
    assert perf.on_word("pick").duplicate                                  # pending: duplicate
    k, replies = drive(perf, arena, 1, k0=k)
    assert replies[0].statuses[0]["word"] == "pick" and replies[0].statuses[0]["episode"] == 2
    # a re-published pose gets the same answer again
    again = perf.on_pose(k - 1, arena.pose_)
    assert again.answer == replies[0].answer
    with pytest.raises(ValueError):
        perf.on_word("dance")


def test_performer_restarts_go_where_a_late_held_pose_shows_the_reset_moved_it():
    """The instructor resets the teacher before 'go'; if the pose it held was delivered late
    (the reset's pose right behind it), its first answer never moved the robot.  That first
    pose after the word must not count as a step (it was: 'go' ended at once, 1 step, since
    the old pose is near a wall); the episode is the offline one from the reset's pose."""
    from mirrorbot_teacher.behaviours import run_episode, teacher_action
    from mirrorbot_teacher.teacher_eval import loop_start_poses_all

    starts = loop_start_poses_all(5, seed=101)["go"]
    for before, reset in zip(starts[:-1], starts[1:]):
        old = tuple(run_episode("go", tuple(before), teacher_action).poses[-1])
        offline = run_episode("go", tuple(reset), teacher_action)
        perf = Performer(session="S")
        perf.on_pose(0, old)                        # held: delivered late
        first = perf.on_word("go").answer           # answered at once, at the old pose
        assert first is not None and first.pose == old
        arena, k, reply = Arena(), 1, None
        arena.reset(pose=tuple(reset))
        while not (reply and reply.ended):
            reply = perf.on_pose(k, arena.pose_)
            if reply.answer is not None:
                arena.step(reply.answer.action)
            k += 1
        (tracker,) = reply.ended
        assert (tracker.steps, tracker.success) == (offline.steps, offline.success)
        assert offline.steps > 10 and perf.status()["episode"] == 1


def test_performer_ends_episodes_with_one_report_each_and_applies_a_new_cap():
    arena = Arena()
    arena.reset(seed=1)
    perf = Performer(session="S")
    perf.on_pose(0, arena.pose_)
    r = perf.on_word("go")
    arena.step(r.answer.action)
    perf.set_cap(3)                                                        # applies at once
    k, replies = drive(perf, arena, 10, k0=1)
    ended = [s for rep in replies for s in rep.statuses if s["state"] == "ended"]
    assert len(ended) == 1 and ended[0]["steps"] <= 3 and ended[0]["episode"] == 1
    assert sum(len(rep.ended) for rep in replies) == 1
    assert all(rep.answer is None for rep in replies[3:])                  # holding after it
    assert perf.status()["state"] == "ended"
    perf.set_cap(None)
    r = perf.on_word("lift")
    assert r.statuses[0]["cap"] == STEP_CAP["lift"]


def _answers_with_perturbations(perf, n, seed=2):
    """Drive ``perf`` through ``n`` poses of a live arena, telling the loop's words in turn."""
    arena = Arena()
    arena.reset(seed=seed)
    words = ["go", "pick", "lift"]
    perf.on_word(words[0])
    answers, told = [], 1
    for k in range(n):
        reply = perf.on_pose(k, arena.pose_)
        if reply.ended:
            reply = perf.on_word(words[told % 3]) if reply.answer is None else reply
            told += 1
        if reply.answer is not None:
            answers.append(reply.answer)
            arena.step(reply.answer.action)
    return answers


def test_performer_injects_recovery_perturbations_in_runs_and_flags_them():
    plain = _answers_with_perturbations(Performer(session="S"), 400)
    assert all(a.demonstrated for a in plain)
    answers = _answers_with_perturbations(
        Performer(session="S", perturb=0.2, perturb_run=3.0, seed=7), 1500)
    injected = [a for a in answers if not a.demonstrated]
    assert 0.2 < len(injected) / len(answers) < 0.6      # runs of mean 3 at 0.2 per step
    # a demonstrated step is the behaviour's rule; an injected one is often not
    assert all(a.action == fast_teacher_action(a.word, a.pose) for a in answers
               if a.demonstrated)
    assert sum(a.action != fast_teacher_action(a.word, a.pose) for a in injected) > 0.3 * len(
        injected)
    # injected steps come in runs of one action (counted within an episode)
    runs, cur = [], None
    for a in answers:
        key = (a.episode, a.action)
        if not a.demonstrated and cur is not None and cur[0] == key:
            cur[1] += 1
        else:
            if cur is not None:
                runs.append(cur[1])
            cur = [key, 1] if not a.demonstrated else None
    assert max(runs) >= 5 and 2.0 < sum(runs) / len(runs) < 5.0
    # the same seed gives the same perturbations
    again = _answers_with_perturbations(
        Performer(session="S", perturb=0.2, perturb_run=3.0, seed=7), 1500)
    assert [(a.action, a.demonstrated) for a in again] == [
        (a.action, a.demonstrated) for a in answers]
    with pytest.raises(ValueError, match="perturb"):
        Performer(perturb=1.5)
    with pytest.raises(ValueError, match="perturb_run"):
        Performer(perturb=0.1, perturb_run=0.5)


# ---------------------------------------------------------------- stepper
def test_lockstep_steps_when_every_robot_in_the_loop_answered():
    s = Stepper(("teacher", "student"), True, 10.0, 0.25, {"teacher": "auto",
                                                           "student": "always"})
    s.sent(0.0)
    assert s.command("teacher", s.stamp_ns, 0, 0.01) is None               # student missing
    assert s.command("student", step_to_ns(5, 10.0), 1, 0.01) is None      # stale: ignored
    assert s.stale == 1
    assert s.command("student", s.stamp_ns, 1, 0.02) == {"teacher": 0, "student": 1}
    s.advanced(0.02)
    assert s.k == 1
    # all "stay": the step waits for 0.9 / rate_hz
    s.command("teacher", s.stamp_ns, None, 0.03)
    assert s.command("student", s.stamp_ns, None, 0.03) is None
    assert s.tick(0.05) is None and s.tick(0.12) == {"teacher": None, "student": None}
    s.advanced(0.12)
    # a lost answer: re-publish after the timeout; a robot that left the loop is not awaited
    assert s.watchdog(0.2, {"teacher": True}) is None
    assert s.watchdog(0.4, {"teacher": True}) == ("republish", ["teacher", "student"])
    s.command("student", s.stamp_ns, 2, 0.5)
    assert s.watchdog(0.8, {"teacher": False}) == ("step", {"student": 2})


def test_timer_mode_applies_the_latest_command_and_a_move_starts_a_fresh_step():
    s = Stepper(("teacher", "student"), False, 10.0, 0.25, {})
    s.command("teacher", 123, 0, 0.0)
    s.command("teacher", 456, 3, 0.0)
    assert s.tick(0.1) == {"teacher": 3} and s.tick(0.2) == {}
    lock = Stepper(("teacher", "student"), True, 10.0, 0.25, {"teacher": "always"})
    lock.command("student", lock.stamp_ns, 1, 0.0)
    assert lock.moved("teacher") == {"student": 1, "teacher": None}
    with pytest.raises(ValueError):
        lock.set_wait("teacher", "sometimes")


def test_lockstep_teleport_keeps_the_other_robots_step():
    # the demo's one live/offline mismatch: the teacher reset while the student had not yet
    # answered; the fresh step left the student a step behind (its answer then stale)
    both = {"teacher": "always", "student": "always"}
    s = Stepper(("teacher", "student"), True, 10.0, 0.25, both)
    s.sent(0.0)
    old = s.stamp_ns
    s.command("teacher", old, 2, 0.01)
    assert s.moved("teacher") == {"teacher": None}             # at once: the new pose goes out
    s.advanced(0.02)
    assert s.carry == {"student"}                           # ... the student's is not re-sent
    assert s.command("teacher", old, 0, 0.03) is None and s.stale == 1   # the old pose's
    assert s.command("teacher", s.stamp_ns, 0, 0.03) is None
    assert s.command("student", old, 1, 0.04) == {"teacher": 0, "student": 1}  # still counts
    s.advanced(0.04)
    assert s.carry == set()
    assert s.command("student", step_to_ns(s.k - 1, 10.0), 3, 0.05) is None    # stale again
    # everyone had answered "stay" (waiting for the tick): the teleport steps at once too
    s.command("teacher", s.stamp_ns, None, 0.5)
    assert s.command("student", s.stamp_ns, None, 0.5) is None and s.idle is not None
    assert s.moved("teacher") == {"teacher": None, "student": None}
    s.advanced(0.5)
    assert s.carry == set()


def test_lockstep_an_answer_during_an_all_stay_step_joins_it_not_the_next():
    # CI's one failure: a slow robot's pose was re-published, so it answered an all-"stay" step
    # twice; the second answer was kept for the next step, which then went on without the
    # robot's real answer (its move lost, and its own tracker counted a wall hit)
    s = Stepper(("s1", "s2", "s3"), True, 10.0, 0.25, {"s1": "always", "s2": "always"})
    s.sent(0.0)
    s.command("s1", s.stamp_ns, None, 0.01)
    assert s.command("s2", s.stamp_ns, None, 0.3) is None and s.idle is not None
    assert s.command("s2", s.stamp_ns, None, 0.31) is None      # the re-published pose's
    assert s.tick(0.35) == {"s1": None, "s2": None}
    s.advanced(0.35)
    assert s.answers == {}
    assert s.command("s1", s.stamp_ns, 1, 0.36) is None          # s2's answer is awaited
    assert s.command("s2", s.stamp_ns, 2, 0.37) == {"s1": 1, "s2": 2}
    s.advanced(0.37)
    # a robot joining the loop while the others' "stay" waits for the tick: its move goes at once
    s.command("s1", s.stamp_ns, None, 0.38)
    assert s.command("s2", s.stamp_ns, None, 0.38) is None and s.idle is not None
    assert s.command("s3", s.stamp_ns, 3, 0.39) == {"s1": None, "s2": None, "s3": 3}
    s.advanced(0.39)
    assert s.idle is None and s.answers == {} and s.in_loop["s3"]


def test_lockstep_capped_holds_a_step_until_its_gap_and_an_answer_meanwhile_joins_it():
    # at most 2 sim s per wall s at 10 Hz: a step no sooner than 0.05 s after the last
    s = Stepper(("teacher", "student"), True, 10.0, 0.25, {"teacher": "always",
                                                           "student": "never"}, 2.0)
    assert s.min_gap == pytest.approx(0.05)
    s.sent(0.0)
    assert s.command("teacher", s.stamp_ns, 0, 0.001) == {"teacher": 0}    # the first: at once
    s.advanced(0.001)
    assert s.command("teacher", s.stamp_ns, 1, 0.002) is None and s.held == {"teacher": 1}
    assert s.due == pytest.approx(0.051)
    assert s.watchdog(0.3, {}) is None                     # all answered: nothing re-published
    assert s.command("student", s.stamp_ns, 3, 0.01) is None     # joins the held step
    assert s.tick(0.05) is None
    assert s.tick(0.0515) == {"teacher": 1, "student": 3}
    s.advanced(0.0515)
    assert s.held is None and s.due is None
    assert s.command("teacher", s.stamp_ns, 2, 0.2) == {"teacher": 2}    # late: no hold
    s.advanced(0.2)
    s.command("teacher", s.stamp_ns, 0, 0.21)
    assert s.moved("student") == {"teacher": 0, "student": None}   # a teleport goes at once
    s.advanced(0.21)
    assert s.held is None
    # uncapped (0): never held
    free = Stepper(("teacher",), True, 10.0, 0.25, {"teacher": "always"})
    free.sent(0.0)
    for k in range(3):
        assert free.command("teacher", free.stamp_ns, 0, 0.001 * k) == {"teacher": 0}
        free.advanced(0.001 * k)
    with pytest.raises(ValueError, match="max_real_time_factor"):
        Stepper(("teacher",), True, 10.0, 0.25, {}, -1.0)


def test_lockstep_a_robot_whose_answers_arrive_stays_in_the_loop_before_the_graph_shows_it():
    # across a lossy link the student's answers came for a second before the graph counted its
    # cmd_vel publisher; the watchdog took it out of the loop at every check, so the sim went
    # on without it, and a capped step took its answer only when it came in time: a 'go' of
    # 60 steps against 2 offline (3 runs of 20, scripts/lossy_link.py --shape-from-start)
    s = Stepper(("teacher", "student"), True, 10.0, 0.25, {"teacher": "always"})
    s.sent(0.0)
    assert s.command("student", s.stamp_ns, None, 0.01) is None and s.in_loop["student"]
    assert s.watchdog(0.1, {"student": False}) is None
    assert s.in_loop["student"]                     # answered 0.09 s ago: still waited for
    assert s.command("teacher", s.stamp_ns, 1, 0.12) == {"teacher": 1, "student": None}
    s.advanced(0.12)
    assert s.command("teacher", s.stamp_ns, 1, 0.13) is None          # the student's awaited
    assert s.watchdog(0.2, {"student": False}) is None and s.in_loop["student"]
    # no answer for answer_timeout and no publisher: it left (a robot that died)
    assert s.watchdog(0.4, {"student": False}) == ("step", {"teacher": 1})
    assert not s.in_loop["student"]


def _policy(robot, pose):
    """A robot's deterministic answer to a pose (an int id): an action or None (stay)."""
    v = (pose * 31 + len(robot)) % 7
    return None if v == 0 else v


def _lossy_loop(seed, factor, events=6000, p_drop=0.01):
    """The sim's use of a Stepper on a simulated clock: poses and answers delayed 0.2-6 ms and
    lost at ``p_drop``, the student sometimes silent and out of the loop (auto), random
    teleports; asserts every applied action is the robot's answer to its pose right then, and
    that no answer that reached the sim for the step is left out of it."""
    import heapq
    import random

    rng, robots = random.Random(seed), ("teacher", "student")
    s = Stepper(robots, True, 10.0, 0.25, {"teacher": "always", "student": "auto"}, factor)
    pose = {r: rng.randrange(1000) for r in robots}
    queue, now, delivered = [], 0.0, {}     # delivered: the answers to this step so far

    def push(t, *ev):
        heapq.heappush(queue, (t, rng.random(), ev))

    def publish(only=None):
        for r in robots:
            if (only is None or r in only) and rng.random() > p_drop:
                push(now + rng.uniform(2e-4, 6e-3), "pose", r, s.stamp_ns, pose[r])
        s.sent(now)

    def advance(actions, teleported=None):
        if actions is None:
            if s.due is not None:
                push(s.due, "release")
            return
        for r in set(delivered) - {teleported}:
            assert actions.get(r, "left out") == delivered[r], (seed, factor, s.k, r)
        delivered.clear()
        for r, a in actions.items():
            if a is not None:
                assert a == _policy(r, pose[r]), (seed, factor, s.k, r)
                pose[r] = (pose[r] * 13 + a) % 1000
        s.advanced(now)
        publish([r for r in robots if r not in s.carry] if s.carry else None)

    publish()
    for t, ev in ((0.0, "tick"), (0.0, "watchdog"), (0.05, "teleport")):
        push(t, ev)
    for _ in range(events):
        now, _, ev = heapq.heappop(queue)
        if ev[0] == "pose" and not (ev[1] == "student" and rng.random() < 0.01) \
                and rng.random() > p_drop:
            push(now + rng.uniform(2e-4, 6e-3), "cmd", ev[1], ev[2], _policy(ev[1], ev[3]))
        elif ev[0] == "cmd":
            r, stamp = ev[1], ev[2]
            if stamp == s.stamp_ns or (r in s.carry and stamp == step_to_ns(s.k - 1, 10.0)):
                delivered[r] = ev[3]
            advance(s.command(r, stamp, ev[3], now))
        elif ev[0] in ("tick", "release"):
            advance(s.tick(now))
            if ev[0] == "tick":
                push(now + 0.1, "tick")
        elif ev[0] == "watchdog":
            d = s.watchdog(now, {"teacher": True, "student": rng.random() < 0.8})
            if d is not None:
                advance(d[1]) if d[0] == "step" else publish(d[1] or None)
            push(now + 0.125, "watchdog")
        elif ev[0] == "teleport":
            r = rng.choice(robots)
            pose[r] = rng.randrange(1000)
            advance(s.moved(r), teleported=r)
            push(now + rng.uniform(0.01, 0.3), "teleport")
    return s.k / now


@pytest.mark.parametrize("factor", [0.0, 20.0, 2.0], ids=["uncapped", "cap-200", "cap-20"])
def test_lockstep_applies_each_answer_to_the_pose_it_answers_under_loss_and_teleports(factor):
    rates = [_lossy_loop(seed, factor) for seed in range(4)]    # steps per simulated second
    assert min(rates) > 10, rates          # it goes on: a held step is released, never lost
    if factor:      # sim time never runs faster than the factor (teleports step at once)
        assert max(rates) <= factor * 10.0 * 1.05 + 5, rates


SYNONYMS = "go=go,run;pick=pick,fetch;lift=lift,raise"


def test_performer_performs_a_synonym_as_its_behaviour_and_reports_the_word():
    from mirrorbot_student.vocabulary import Vocabulary
    from mirrorbot_teacher.behaviours import fast_teacher_action

    arena = Arena()
    arena.reset(seed=4)
    perf = Performer(session="S", vocabulary=Vocabulary.from_spec(SYNONYMS))
    perf.on_pose(0, arena.pose_)
    r = perf.on_word("fetch")
    assert r.answer.word == "fetch"                                        # the marker's word
    assert r.answer.action == fast_teacher_action("pick", arena.pose_)     # pick's rule
    st = r.statuses[0]
    assert (st["word"], st["behaviour"], st["cap"]) == ("fetch", "pick", STEP_CAP["pick"])
    assert perf.on_word("pick").interrupted == ("fetch", "pick")           # another word
    with pytest.raises(ValueError, match="not in the vocabulary"):
        perf.on_word("dance")


def test_instructor_says_the_vocabulary_words_follows_behaviours_and_repeats_on_reissue():
    from mirrorbot_student.vocabulary import Vocabulary

    vocab = Vocabulary.from_spec(SYNONYMS + "@alternate")
    ins = Instructor(p_restart=0.0, rate_hz=10.0, margin=2.0, now=0.0, vocabulary=vocab)
    (tell,) = ins.on_status({"teacher": "T", "episode": 0, "word": "", "state": "idle"}, 0.0)
    assert tell.word == "go"
    said = []
    for e in range(1, 7):
        w = ins.said
        ins.on_status({"teacher": "T", "episode": e, "word": w, "state": "running"}, e)
        out = ins.on_status({"teacher": "T", "episode": e, "word": w, "state": "ended"}, e)
        said.append(out[-1].word)
    # go, pick, lift, go, pick, lift, go in turn; each behaviour's words alternate
    assert said == ["pick", "lift", "run", "fetch", "raise", "go"]
    # a re-issue after a timeout repeats the word said, not the next synonym
    again = ins.tick(100.0)
    assert again[-1].word == "go" and ins.said == "go"
    # a report names its behaviour by the word alone, too (a teacher without the field)
    assert ins.behaviour_of({"word": "raise"}) == "lift"
