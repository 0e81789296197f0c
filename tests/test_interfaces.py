"""The mirrorbot_interfaces package: generated types, and the Perform action over real DDS.

scripts/_env.sh builds the package from the PyPI wheels (scripts/build_interfaces.sh) into the
venv; the DDS tests run a Perform action server (and a Recognise service) in a separate process
of their own domain and talk to it with an ActionClient in this process (loopback only).
"""
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

try:
    from mirrorbot_interfaces.action import Perform
    from mirrorbot_interfaces.srv import Recognise
except ImportError as exc:   # the set-up builds it; a missing build is a failure, not a skip
    pytest.fail(f"mirrorbot_interfaces is not importable ({exc}); run scripts/build_interfaces.sh "
                "(scripts/_env.sh does)", pytrace=False)

# ------------------------------------------------------------------ the generated types


def test_perform_action_has_the_fields_and_constants():
    assert Perform.Goal.get_fields_and_field_types() == {"word": "string", "step_cap": "uint32",
                                                         "network_only": "boolean"}
    assert Perform.Result.get_fields_and_field_types() == {
        "success": "boolean", "steps": "uint32", "collisions": "uint32", "end_reason": "string",
        "network_only": "boolean"}
    assert Perform.Feedback.get_fields_and_field_types() == {
        "step": "uint32", "pose": "geometry_msgs/Pose", "action": "uint8"}
    from mirrorbot_sim import frame
    F = Perform.Feedback
    assert (F.ACTION_FORWARD, F.ACTION_BACKWARD, F.ACTION_TURN_RIGHT, F.ACTION_TURN_LEFT) == (
        frame.FORWARD, frame.BACKWARD, frame.TURN_RIGHT, frame.TURN_LEFT)
    assert F.ACTION_NONE == 255
    goal = Perform.Goal(word="pick")
    assert goal.step_cap == 0            # 0 = the behaviour's default cap
    fb = Perform.Feedback(step=3, action=F.ACTION_TURN_LEFT)
    fb.pose.position.x = 0.5
    assert (fb.step, fb.action, fb.pose.position.x, fb.pose.orientation.w) == (3, 3, 0.5, 1.0)


def test_recognise_service_has_the_fields():
    assert Recognise.Request.get_fields_and_field_types() == {"last_n": "uint32"}
    assert Recognise.Response.get_fields_and_field_types() == {
        "success": "boolean", "message": "string", "word": "string", "confidence": "float",
        "steps": "uint32"}
    assert Recognise.Request().last_n == 0   # 0 = all steps of the current/last episode


# ------------------------------------------------------------------ over DDS

SERVER = textwrap.dedent('''
    """A Perform action server and a Recognise service: steps every 0.1 s, one feedback a step."""
    import sys
    import threading
    import time

    import rclpy
    from rclpy.action import ActionServer, CancelResponse, GoalResponse
    from rclpy.callback_groups import ReentrantCallbackGroup
    from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
    from mirrorbot_interfaces.action import Perform
    from mirrorbot_interfaces.srv import Recognise

    DEFAULT_CAP = 600

    def execute(goal_handle):
        goal = goal_handle.request
        cap = goal.step_cap or DEFAULT_CAP
        # publish no feedback before the client's feedback subscription is matched
        end = time.monotonic() + 10
        while node.count_subscribers("/perform/_action/feedback") < 1 and time.monotonic() < end:
            time.sleep(0.02)
        fb = Perform.Feedback()
        for step in range(1, cap + 1):
            if goal_handle.is_cancel_requested:
                goal_handle.canceled()
                return Perform.Result(success=False, steps=step - 1, end_reason="canceled")
            fb.step = step
            fb.pose.position.x = 0.1 * step
            fb.action = (step - 1) % 4
            goal_handle.publish_feedback(fb)
            time.sleep(0.1)
        goal_handle.succeed()
        return Perform.Result(success=True, steps=cap, collisions=1, end_reason="success")

    def recognise(request, response):
        response.success, response.message = True, "ok"
        response.word, response.confidence = "pick", 0.75
        response.steps = request.last_n or 42
        return response

    rclpy.init()
    node = rclpy.create_node("perform_server")
    group = ReentrantCallbackGroup()
    ActionServer(node, Perform, "perform", execute, callback_group=group,
                 goal_callback=lambda g: (GoalResponse.ACCEPT if g.word in ("go", "pick", "lift")
                                          else GoalResponse.REJECT),
                 cancel_callback=lambda h: CancelResponse.ACCEPT)
    node.create_service(Recognise, "recognise", recognise, callback_group=group)
    executor = MultiThreadedExecutor(num_threads=3)
    executor.add_node(node)
    print("READY", flush=True)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
''')


@pytest.fixture
def server(ros_env, tmp_path):
    """The server process (own process group, the test's domain); yields its log path."""
    script = tmp_path / "perform_server.py"
    script.write_text(SERVER)
    log_path = tmp_path / "perform_server.log"
    with open(log_path, "w") as log:
        proc = subprocess.Popen([sys.executable, str(script)], env=ros_env, stdout=log,
                                stderr=subprocess.STDOUT, start_new_session=True, cwd=tmp_path)
    end = time.monotonic() + 30
    while "READY" not in log_path.read_text() and proc.poll() is None and time.monotonic() < end:
        time.sleep(0.05)
    try:
        assert "READY" in log_path.read_text(), log_path.read_text()[-3000:]
        yield log_path
    finally:
        for sig, wait in ((signal.SIGINT, 5), (signal.SIGKILL, 5)):
            if proc.poll() is not None:
                break
            os.killpg(proc.pid, sig)
            try:
                proc.wait(wait)
            except subprocess.TimeoutExpired:
                pass


@pytest.fixture
def client(ros_env):
    """An ActionClient for 'perform' and a Recognise client in this process, own context."""
    import rclpy
    from rclpy.action import ActionClient
    from rclpy.executors import SingleThreadedExecutor

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("perform_client", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)

    class Client:
        action = ActionClient(node, Perform, "perform")
        recognise = node.create_client(Recognise, "recognise")

        @staticmethod
        def wait(future, timeout=20.0):
            executor.spin_until_future_complete(future, timeout_sec=timeout)
            assert future.done(), "no answer in time"
            return future.result()

        @staticmethod
        def spin_until(pred, timeout):
            end = time.monotonic() + timeout
            while not pred() and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.05)
            return pred()

    try:
        assert Client.action.wait_for_server(timeout_sec=20.0), "no Perform server"
        yield Client
    finally:
        Client.action.destroy()
        node.destroy_node()
        executor.shutdown()
        rclpy.shutdown(context=ctx)


@pytest.mark.ros
def test_perform_sends_feedback_and_result_across_processes(server, client):
    from action_msgs.msg import GoalStatus

    feedback = []
    handle = client.wait(
        client.action.send_goal_async(
            Perform.Goal(word="go", step_cap=3),
            feedback_callback=lambda m: feedback.append(m.feedback)
        )
    )
    assert handle.accepted
    res = client.wait(handle.get_result_async())
    assert res.status == GoalStatus.STATUS_SUCCEEDED
    assert (
        res.result.success, res.result.steps, res.result.collisions, res.result.end_reason
    ) == (True, 3, 1, "success")
    # the result is a service answer, the feedback a topic: let the last one land
    assert client.spin_until(lambda: len(feedback) >= 3, timeout=5), feedback
    assert [f.step for f in feedback] == [1, 2, 3]
    assert [f.action for f in feedback] == [0, 1, 2]
    assert [round(f.pose.position.x, 6) for f in feedback] == [0.1, 0.2, 0.3]
    assert all(f.pose.orientation.w == 1.0 for f in feedback)

    # an unknown word is rejected by the server's goal callback
    assert not client.wait(client.action.send_goal_async(Perform.Goal(word="dance"))).accepted

    # the Recognise service answers across the processes too
    assert client.recognise.wait_for_service(timeout_sec=20.0)
    answer = client.wait(client.recognise.call_async(Recognise.Request(last_n=7)))
    assert (answer.success, answer.word, answer.steps) == (True, "pick", 7)
    assert answer.confidence == pytest.approx(0.75)


@pytest.mark.ros
def test_perform_goal_can_be_canceled(server, client):
    from action_msgs.msg import GoalStatus
    from action_msgs.srv import CancelGoal

    feedback = []
    handle = client.wait(client.action.send_goal_async(   # step_cap 0: the server's 600 steps
        Perform.Goal(word="lift"), feedback_callback=lambda m: feedback.append(m.feedback)))
    assert handle.accepted
    assert client.spin_until(lambda: len(feedback) >= 2, timeout=20), "no feedback"
    cancel = client.wait(handle.cancel_goal_async())
    assert cancel.return_code == CancelGoal.Response.ERROR_NONE
    assert [bytes(g.goal_id.uuid) for g in cancel.goals_canceling] == [bytes(handle.goal_id.uuid)]
    res = client.wait(handle.get_result_async())
    assert res.status == GoalStatus.STATUS_CANCELED
    assert not res.result.success and res.result.end_reason == "canceled"
    assert 2 <= res.result.steps < 100
