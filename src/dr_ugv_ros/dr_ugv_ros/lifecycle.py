"""Managed nodes: the ROS 2 node lifecycle (unconfigured, inactive, active, finalized) on rclpy.lifecycle.

A lifecycle manager (nav2_lifecycle_manager, ``ros2 lifecycle set``) drives a :class:`ManagedNode` through
its ``~/change_state`` and ``~/get_state`` services:

* **configure** reads and checks the parameters and builds the node's work (:meth:`ManagedNode.configure`:
  the loop, its publishers, subscriptions, timers, action servers). A bad parameter fails the transition
  with the one line that names it; the node stays unconfigured.
* **activate** starts the work: from then on the callbacks of what configure made run
  (:meth:`ManagedNode.on_active` first resets what a restart must not carry over).
* **deactivate** sends one zero command (:meth:`ManagedNode.stand_still`) and stops: the callbacks of what
  configure made do nothing while the node is inactive (a message that comes then is dropped).
* **cleanup** releases everything configure made; **shutdown** (from any state) stands still if active and
  releases. A finalized node stays up (its ``~/get_state`` says so, as the ROS 2 node-lifecycle design has
  it, and nav2_lifecycle_manager checks) until its process is ended (SIGINT, SIGTERM).

With ``autostart`` (the default) the node configures and activates itself when it is built, so that a
lockstep graph, or ``ros2 run``, runs as before; a bad parameter then stops it at start-up. The services are
there either way, so that an autostarted node can still be deactivated.
"""
from __future__ import annotations

import traceback
from dataclasses import dataclass, field

from rclpy.event_handler import EventHandler
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from .params import ConfigError, Params

__all__ = ['ManagedNode', 'SUCCESS', 'FAILURE']

SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE


@dataclass
class _Made:
    """What a configure made, to be released by cleanup."""
    publishers: list = field(default_factory=list)
    subscriptions: list = field(default_factory=list)
    timers: list = field(default_factory=list)
    waitables: list = field(default_factory=list)
    callbacks: list = field(default_factory=list)   # on-set-parameters callbacks


class ManagedNode(LifecycleNode):
    """A lifecycle node whose work is made by :meth:`configure` (see the module doc). A subclass implements
    :meth:`configure`, and where it has them :meth:`on_active` and :meth:`stand_still`."""

    _building = False       # class-level: rclpy's Node.__init__ makes endpoints before ours runs

    def __init__(self, node_name: str, **kwargs):
        super().__init__(node_name, **kwargs)
        self.active = False
        self.publish_counts = None      # set by dr_ugv_ros.node.build_node: publishers to count
        self._made: _Made | None = None
        self._config_error: Exception | None = None
        self.autostart = Params(self).boolean(
            'autostart', True, 'configure and activate when started (the lockstep graph, ros2 run); false: '
            'wait for a lifecycle manager (nav2_lifecycle_manager with bond_timeout 0, ros2 lifecycle set)')
        if self.autostart:
            if self.trigger_configure() != SUCCESS:
                raise self._config_error       # stops the node at start-up (dr_ugv_ros.node.build_node)
            self.trigger_activate()

    # -- what a subclass gives ----------------------------------------------------------------------
    def configure(self, p: Params) -> None:
        """Read and check the parameters, build the work; a :class:`ConfigError` names the parameter."""
        raise NotImplementedError

    def on_active(self) -> None:
        """At each activation, before any callback: reset what a restart must not carry over."""

    def stand_still(self) -> None:
        """At deactivation (and shutdown while active): one zero command."""

    # -- the transitions ----------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._made, self._building = _Made(), True
        try:
            self.configure(Params(self))
        except Exception as err:       # rclpy would swallow it: said here, or raised by the start-up
            self._release()
            self._config_error = err
            if not self.autostart:
                if isinstance(err, ConfigError):
                    self.get_logger().fatal(str(err))
                else:
                    self.get_logger().error(''.join(traceback.format_exception(err)))
            return FAILURE
        finally:
            self._building = False
        if self.publish_counts is not None:
            self.publish_counts.adopt(self)
        return SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.on_active()
        self.active = True
        return SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.stand_still()
        self.active = False
        return SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.active:
            self.on_deactivate(state)
        self._release()
        return SUCCESS

    def _release(self) -> None:
        made, self._made = self._made, None
        if made is None:
            return
        for waitable in made.waitables:
            waitable.destroy()
        for timer in made.timers:
            self.destroy_timer(timer)
        for sub in made.subscriptions:
            self.destroy_subscription(sub)
        for pub in made.publishers:
            self.destroy_publisher(pub)
        for callback in made.callbacks:
            self.remove_on_set_parameters_callback(callback)

    # -- what configure makes is recorded, and its callbacks run only while active --------------------
    def _gated(self, callback):
        def when_active(*args):
            if self.active:
                callback(*args)
        return when_active

    def create_publisher(self, *args, **kwargs):
        pub = super().create_publisher(*args, **kwargs)
        if self._building:
            self._made.publishers.append(pub)
        return pub

    def create_subscription(self, msg_type, topic, callback, *args, **kwargs):
        if not self._building:
            return super().create_subscription(msg_type, topic, callback, *args, **kwargs)
        sub = super().create_subscription(msg_type, topic, self._gated(callback), *args, **kwargs)
        self._made.subscriptions.append(sub)
        return sub

    def create_timer(self, timer_period_sec, callback, *args, **kwargs):
        if not self._building:
            return super().create_timer(timer_period_sec, callback, *args, **kwargs)
        timer = super().create_timer(timer_period_sec, self._gated(callback), *args, **kwargs)
        self._made.timers.append(timer)
        return timer

    def add_waitable(self, waitable) -> None:
        super().add_waitable(waitable)
        if self._building and not isinstance(waitable, EventHandler):   # those go with their endpoint
            self._made.waitables.append(waitable)

    def add_on_set_parameters_callback(self, callback) -> None:
        super().add_on_set_parameters_callback(callback)
        if self._building:
            self._made.callbacks.append(callback)
