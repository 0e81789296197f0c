# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""The student's ``Perform`` action (``mirrorbot_interfaces/action/Perform``).

A goal becomes a task of the node's :class:`~mirrorbot_student.online.PerformLoop`,
exactly as a word on ``/student/instruction`` does; the loop's per-pose answers are
the feedback (one per step), its end result is the action's result.

Policy (stated once, here and in docs/ros.md):

* **New goal while one runs: pre-empt.**  The running goal is aborted with
  ``end_reason`` "new instruction ..." (a word on the instruction topic pre-empts a
  goal the same way, and a goal pre-empts a word's behaviour).
* **Refused goals** (unknown or un-codable word, untrained model, a mode that does
  not perform) are accepted and aborted at once with the reason in ``end_reason``:
  a rejected ROS 2 goal carries no reason.
* **Never carried out**: a goal whose answers leave the robot standing (the sim does not
  hear the student's ``cmd_vel``) counts no step and is aborted once the robot has stood
  still for the student's ``movement_time_allowance``, ``end_reason`` "no answer applied:
  ..." (``online.NOT_APPLIED``).
* **Cancel** stops the robot at once (a zero twist) and returns the partial result
  with ``end_reason`` "canceled".
"""
from __future__ import annotations

from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.task import Future

from mirrorbot_interfaces.action import Perform

from mirrorbot_ros import conv
from mirrorbot_student.online import NOT_APPLIED

NO_ACTION = Perform.Feedback.ACTION_NONE


class PerformAction:
    """Serves ``Perform`` goals on ``name`` through the node's perform loop.

    Parameters
    ----------
    node : rclpy Node
    name : str
    start : callable ``(word, cap, network_only) -> (task_id, results)``
        Starts a task (raises ValueError with the reason if it cannot).
    cancel : callable ``() -> results``
        Stops the running task and the robot.
    """

    def __init__(self, node, name, start, cancel):
        self._start, self._cancel = start, cancel
        self.active = None    # (goal_handle, task id, Future of the result dict)
        self.server = ActionServer(node, Perform, name, execute_callback=self._execute,
                                   goal_callback=lambda _req: GoalResponse.ACCEPT,
                                   cancel_callback=self._on_cancel)

    async def _execute(self, goal_handle):
        goal = goal_handle.request
        try:
            task_id, _ = self._start(goal.word.strip().lower(), int(goal.step_cap) or None,
                                     bool(goal.network_only))
        except ValueError as exc:
            goal_handle.abort()
            return Perform.Result(success=False, end_reason=str(exc)[:500])
        done = Future()
        self.active = (goal_handle, task_id, done)
        result = await done
        if self.active is not None and self.active[1] == task_id:
            self.active = None
        out = Perform.Result(success=bool(result["success"]), steps=int(result["steps"]),
                             collisions=int(result["collisions"]),
                             end_reason=str(result["end_reason"]),
                             network_only=bool(result["network_only"]))
        if result["end_reason"] == "canceled" and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif result["end_reason"].startswith(
            ("new instruction", "mode change", "bad instruction", NOT_APPLIED)
        ):
            goal_handle.abort()
        else:
            goal_handle.succeed()
        return out

    def _on_cancel(self, goal_handle):
        if self.active is not None and self.active[0] is goal_handle:
            self.finish(self._cancel())
        return CancelResponse.ACCEPT

    def finish(self, results):
        """Results of ended tasks: the one of the running goal completes it."""
        for result in results:
            if self.active is not None and result.get("task") == self.active[1]:
                _, _, done = self.active
                self.active = None
                if not done.done():
                    done.set_result(result)

    def feedback(self, task_id, step, pose, action):
        """One feedback per answered pose of the running goal's task."""
        if self.active is None or self.active[1] != task_id:
            return
        fb = Perform.Feedback(step=int(step), action=NO_ACTION if action is None else int(action))
        fb.pose = conv.pose_to_msg(pose, 0).pose
        self.active[0].publish_feedback(fb)
