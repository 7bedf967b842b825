"""Managed (lifecycle) shell of our three nodes, the nav2 way (REP-2002 / ``rclpy.lifecycle``).

A node subclasses :class:`ManagedNode` and splits its start into two methods:

* ``configure()``: declare and validate the parameters, build the core, create the
  publishers (lifecycle publishers: they send only while the node is active). A bad parameter
  (``ParameterError``/``ConfigError``/``ValueError``) fails the transition with the reason
  logged (any other exception with its traceback); the node stays *unconfigured* and can be
  configured again (a read-only parameter is fixed for the process's life: a bad one needs a
  restart).
* ``activate()``: create the subscriptions and timers and publish the latched state. They are
  destroyed on deactivate, so an inactive node takes no input and sends nothing; on the next
  activate the latched topics (mission) are received again.

``cleanup`` drops the publishers and the parameter callback (the parameters stay declared and
are re-read by the next configure); ``shutdown`` finalizes the node and its process exits 0.
The standard services (``<node>/change_state``, ``get_state``, ``get_available_transitions``...)
let any supervisor drive this. With the read-only ``autostart`` parameter (default true, like
nav2's lifecycle manager) the node configures and activates itself at start, so a node started
alone or by a foreign stack works without a supervisor; a configure that fails then ends the
process with exit code 2 naming the parameter.
"""
from __future__ import annotations

import traceback

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rcl_interfaces.msg import ParameterDescriptor

from ..configio import ConfigError
from .convert import MessageError
from .params import ParameterError, declare, on_set

#: errors of configuration that fail ``configure`` (anything else is a bug: rclpy's on_error)
CONFIG_ERRORS = (ParameterError, ConfigError, ValueError)
#: what a message that cannot be used raises in a handler wrapped by ``guard``
MESSAGE_ERRORS = (MessageError, ValueError, TypeError, OverflowError)


class ManagedNode(LifecycleNode):
    """Lifecycle node whose entities are owned by the transition that created them."""

    def __init__(self, node_name: str, **kwargs):
        self._phase: str | None = None
        self._owned: dict[str, list] = {"configure": [], "activate": []}
        self._param_callback = None
        super().__init__(node_name, **kwargs)
        self._guard_change_state()
        self.autostart = bool(self.declare_parameter(
            "autostart", True, ParameterDescriptor(
                description="configure and activate at start (false: wait for a lifecycle supervisor)",
                read_only=True)).value)
        self.config_error: Exception | None = None
        self.finalized = False
        self.rejected_by_input: dict[str, int] = {}  # messages rejected per input (``guard``)

    def _guard_change_state(self) -> None:
        """A ``change_state`` request for a transition the current state does not have (activate
        while unconfigured, configure twice, an unknown id) is refused with ``success: false`` and
        a warning, as rclcpp answers it. rclpy 7.1.6 raises RCLError out of the service callback
        there instead, which the executor re-raises: any supervisor's mistake would end the node."""
        service = getattr(self, "_service_change_state", None)
        if service is None:  # no communication interface: nothing to guard
            return
        serve = service.callback

        def guarded(request, response):
            try:
                return serve(request, response)
            except _rclpy.RCLError as exc:
                label = self._state_machine.current_state[1]
                self.get_logger().warn(f"lifecycle transition {request.transition.id} "
                                       f"{request.transition.label!r} refused in state {label}: {exc}")
                response.success = False
                return response
        service.callback = guarded

    # --- what a node provides ---------------------------------------------------------------
    def configure(self) -> None:  # pragma: no cover - every node overrides it
        raise NotImplementedError

    def activate(self) -> None:  # pragma: no cover - every node overrides it
        raise NotImplementedError

    # --- what a node may use --------------------------------------------------------------------
    def declare_config(self, specs, make_config) -> None:
        """In ``configure``: declare ``specs``, gather their values into ``self.config`` with
        ``make_config`` (a value it refuses fails the transition, naming it), and take updates at
        run time the same way (refused with the reason, else applied and ``config_changed``)."""
        self._values = declare(self, specs)
        try:
            self.config = make_config(self._values)
        except ValueError as exc:
            raise ParameterError(f"parameter {exc}") from exc
        self._make_config = make_config
        self.add_on_set_parameters_callback(on_set(specs, self._apply_updates))

    def _apply_updates(self, updates: dict) -> None:
        values = {**self._values, **updates}
        self.config = self._make_config(values)  # a ValueError refuses the update (on_set)
        self._values = values
        self.config_changed()

    def config_changed(self) -> None:
        """Called after a parameter update gave a new ``self.config``; a node whose core holds
        parts of it passes them on here."""

    def guard(self, name: str, handler):
        """``handler`` for input ``name`` as a subscription callback: a message it cannot use
        (``MESSAGE_ERRORS``) is counted in ``rejected_by_input[name]`` and said, never raised."""
        self.rejected_by_input.setdefault(name, 0)

        def guarded(msg) -> None:
            try:
                handler(msg)
            except MESSAGE_ERRORS as exc:
                self.rejected_by_input[name] += 1
                self.get_logger().warn(f"{name} message rejected: {exc}", throttle_duration_sec=2.0)
        return guarded

    # --- entity ownership -------------------------------------------------------------------
    def create_publisher(self, *args, **kwargs):
        if self._phase is None:  # rclpy's own publishers (rosout, parameter events)
            return super().create_publisher(*args, **kwargs)
        pub = self.create_lifecycle_publisher(*args, **kwargs)
        self._owned[self._phase].append(pub)
        return pub

    def create_subscription(self, *args, **kwargs):
        sub = super().create_subscription(*args, **kwargs)
        if self._phase is not None:
            self._owned[self._phase].append(sub)
        return sub

    def create_timer(self, *args, **kwargs):
        timer = super().create_timer(*args, **kwargs)
        if self._phase is not None:
            self._owned[self._phase].append(timer)
        return timer

    def add_on_set_parameters_callback(self, callback):
        self._param_callback = callback
        return super().add_on_set_parameters_callback(callback)

    def _release(self, phase: str) -> None:
        for entity in reversed(self._owned[phase]):
            if hasattr(entity, "cancel"):
                entity.cancel()
                self.destroy_timer(entity)
            elif hasattr(entity, "publish"):
                self.destroy_lifecycle_publisher(entity)
            else:
                self.destroy_subscription(entity)
        self._owned[phase] = []
        if phase == "configure" and self._param_callback is not None:
            self.remove_on_set_parameters_callback(self._param_callback)
            self._param_callback = None

    def _run(self, phase: str, body) -> TransitionCallbackReturn:
        self._phase = phase
        try:
            body()
        except Exception as exc:  # noqa: BLE001 - a failed transition is reported, never swallowed
            self._phase = None
            self._release(phase)
            self.config_error = exc
            if isinstance(exc, CONFIG_ERRORS):
                self.get_logger().error(f"{phase} failed: {exc}")
            else:  # a bug, not a bad value: the whole traceback
                self.get_logger().error(f"{phase} failed:\n{traceback.format_exc()}")
            return TransitionCallbackReturn.FAILURE
        finally:
            self._phase = None
        return TransitionCallbackReturn.SUCCESS

    # --- transitions ------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.config_error = None
        return self._run("configure", self.configure)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        result = super().on_activate(state)  # enables the lifecycle publishers: activate() may publish
        if result != TransitionCallbackReturn.SUCCESS:
            return result
        result = self._run("activate", self.activate)
        if result != TransitionCallbackReturn.SUCCESS:
            super().on_deactivate(state)
        else:
            # Also pays, now, for the first log call of the process: rclpy finds each call's caller
            # through inspect, whose first use maps every loaded module to its file (20-55 ms of CPU
            # with numpy, scipy and numba loaded). Paid in a callback instead, a fault's first
            # warning held the detector's conflicts past the controller's deadline under load.
            self.get_logger().info("active")
        return result

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release("activate")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release("configure")
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release("activate")
        self._release("configure")
        self.finalized = True
        return super().on_shutdown(state)

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.get_logger().error(f"error in a transition from {state.label}: entities released, back to unconfigured")
        self._release("activate")
        self._release("configure")
        return TransitionCallbackReturn.SUCCESS

    def start(self) -> None:
        """``autostart``: configure, then activate; a transition that fails raises its error
        (a node that cannot start must end its process, not live on unconfigured and silent)."""
        for trigger, label in ((self.trigger_configure, "configure"), (self.trigger_activate, "activate")):
            result = trigger()
            if self.config_error is not None:
                raise self.config_error
            if result != TransitionCallbackReturn.SUCCESS:
                raise RuntimeError(f"{self.get_name()}: {label} returned {result.name}")

    def started(self):
        """``start()`` and return the node (in-process use: ``ConflictDetector().started()``)."""
        self.start()
        return self
