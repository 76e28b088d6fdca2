"""The planner's ``follow_path`` action: nav2_msgs/action/FollowPath, as Nav2's controller_server serves it.

Nav2's bt_navigator (or a script) sends a goal with a path; the planner follows it from its next position
sample, sends feedback (``distance_to_goal``: the path length left, m; ``speed``: the body speed v, m/s) at
each sample, and ends the goal when the robot is at the goal (succeeded, ``error_code`` NONE). As in Nav2's
SimpleActionServer, a new goal preempts the one being followed (which is aborted with an empty result), and a
cancel request is accepted: the robot stops at the next sample and the goal ends canceled. A path that cannot
be followed (fewer than two distinct points, another frame) is aborted with ``INVALID_PATH`` and the reason in
``error_msg``. ``controller_id``, ``goal_checker_id`` and ``progress_checker_id`` are not used: the planner is
one controller with one goal check (dr_ugv_pursuit.pursuit).

The action's callbacks and the planner's pose callback run on one executor thread, so the goal's state is
read and changed without locks; the goal's execute coroutine only waits for the result the planner gives it.
"""
from __future__ import annotations

from collections.abc import Callable

from nav2_msgs.action import FollowPath
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.node import Node
from rclpy.task import Future

from dr_ugv_ros.interfaces import FOLLOW_PATH

__all__ = ['FollowPathServer']


class FollowPathServer:
    """``follow_path`` on ``node``; ``take(goal_path)`` gives the node a goal's path (nav_msgs/Path): it
    raises ValueError for a path it cannot follow, else the path is followed from the next sample."""

    def __init__(self, node: Node, take: Callable[[object], None]):
        self.take, self.node = take, node
        self.active: ServerGoalHandle | None = None      # the goal whose path is followed
        self.results: dict[bytes, Future] = {}           # each goal's result, given when it ends
        self.server = ActionServer(node, FollowPath, FOLLOW_PATH.name.lstrip('/'),
                                   execute_callback=self._execute,
                                   goal_callback=self._goal,
                                   handle_accepted_callback=self._accepted,
                                   cancel_callback=lambda _: CancelResponse.ACCEPT)

    def _goal(self, _) -> GoalResponse:
        """Accepted while the node is active (a managed node's inactive server rejects, as Nav2's)."""
        return GoalResponse.ACCEPT if getattr(self.node, 'active', True) else GoalResponse.REJECT

    def _accepted(self, goal: ServerGoalHandle) -> None:
        self.results[bytes(goal.goal_id.uuid)] = Future()
        goal.execute()
        self.abort('preempted by a new goal')
        self.active = goal
        try:
            self.take(goal.request.path)
        except ValueError as err:
            self._end('abort', FollowPath.Result(error_code=FollowPath.Result.INVALID_PATH,
                                                 error_msg=str(err)))

    async def _execute(self, goal: ServerGoalHandle):
        key = bytes(goal.goal_id.uuid)
        try:
            return await self.results[key]
        finally:
            del self.results[key]

    def _end(self, how: str, result) -> None:
        if self.active is None:
            return
        getattr(self.active, how)()
        self.results[bytes(self.active.goal_id.uuid)].set_result(result)
        self.active = None

    @property
    def following(self) -> bool:
        return self.active is not None

    def cancel_requested(self) -> bool:
        return self.active is not None and self.active.is_cancel_requested

    def feedback(self, distance_to_goal: float, speed: float) -> None:
        self.active.publish_feedback(FollowPath.Feedback(distance_to_goal=float(distance_to_goal),
                                                         speed=float(speed)))

    def succeed(self) -> None:
        self._end('succeed', FollowPath.Result(error_code=FollowPath.Result.NONE))

    def canceled(self) -> None:
        self._end('canceled', FollowPath.Result())

    def replaced(self) -> None:
        """A path from /plan replaced the goal's: the goal is aborted, as by a new goal."""
        self.abort('replaced by a path on /plan')

    def abort(self, why: str) -> None:
        """The goal being followed (if any) ends aborted, ``why`` its error message."""
        self._end('abort', FollowPath.Result(error_msg=why))
