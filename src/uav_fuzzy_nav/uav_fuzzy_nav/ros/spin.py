"""The node skeleton of ros2/demos (Jazzy): init, spin, clean shutdown, exit code 2 on bad config.

Executor: ``rclpy.experimental.EventsExecutor`` by default (about half the per-message overhead
of the single-threaded executor here), driven by ``while rclpy.ok(): executor.spin_once(0.1)``
because its ``spin()`` in this rclpy (7.1.6) runs no timer, takes no message and ignores
SIGINT/SIGTERM (platform notes). A node's read-only ``executor`` parameter (``EXECUTORS``)
falls back to the ``SingleThreadedExecutor`` with the same loop; a node without that parameter
(the bench's trivial chain) takes ``$UAV_FUZZY_EXECUTOR`` or the default.
"""
from __future__ import annotations

import faulthandler
import os
import signal
import sys
import threading
from typing import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from ..configio import ConfigError
from . import domain
from .params import ParameterError, ParamSpec

#: executors a node can be spun with (its ``executor`` parameter)
EXECUTORS = ("events", "single_threaded")
DEFAULT_EXECUTOR = "events"
#: how long one spin_once waits for work; also the worst-case reaction to a stop request (s)
SPIN_TIMEOUT_S = 0.1


def executor_spec() -> ParamSpec:
    """The ``executor`` parameter every node declares (read-only: it is chosen before spinning)."""
    return ParamSpec("executor", DEFAULT_EXECUTOR, "executor: events (rclpy.experimental.EventsExecutor, "
                     "the default) or single_threaded (the fallback)", read_only=True, choices=EXECUTORS)


def make_executor(name: str):
    """An executor by ``EXECUTORS`` name."""
    if name == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    if name == "single_threaded":
        return SingleThreadedExecutor()
    raise ParameterError(f"executor: {name!r} is not one of {', '.join(EXECUTORS)}")


def executor_choice(node: Node) -> str:
    if not node.has_parameter("executor") and hasattr(node, "autostart"):
        from .params import declare  # a managed node not configured yet: its executor is chosen now
        declare(node, [executor_spec()])
    if node.has_parameter("executor"):
        return str(node.get_parameter("executor").value)
    return os.environ.get("UAV_FUZZY_EXECUTOR", DEFAULT_EXECUTOR)


#: wall time allowed for tearing the node down once it has been asked to stop (s)
TEARDOWN_DEADLINE_S = 3.0


def run(make_node: Callable[[], Node], args: list[str] | None = None) -> int:
    """One node in its process (``python -m uav_fuzzy_nav.<node>``)."""
    return run_nodes([make_node], args)


def run_nodes(makers: Sequence[Callable[[], Node]], args: list[str] | None = None) -> int:
    """Several nodes in one process under one executor (``uav_fuzzy_nav.container``), or one:
    each made, autostarted if it asks to be, spun until the context stops or every node has been
    shut down through its lifecycle; exit code 0, 2 on a bad parameter of any node, 1 on an error.
    The executor is the first node's choice (its ``executor`` parameter)."""
    # `kill -USR1 <pid>` prints every thread's stack to stderr (the node's log): a hung node
    # can be diagnosed without a debugger; bringup does it before it resorts to SIGKILL.
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    # Record a stop request. rclpy's own handler (installed by init) chains to this one. While
    # the nodes are being made (a kernel compile can take seconds) the request interrupts that
    # work; once spinning it only sets the flag the loop checks within SPIN_TIMEOUT_S. Raising
    # there could land in an except clause below (a take() interrupted by the same signal raises
    # RuntimeError first, seen under load) and escape as an uncaught KeyboardInterrupt, exit -2.
    stopping = threading.Event()
    spinning = threading.Event()

    def on_stop(signum, frame):
        stopping.set()
        if not spinning.is_set():
            raise KeyboardInterrupt

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_stop)
    try:  # an id Fast DDS cannot use would end the process with status 1 and no word at the first node
        domain.check_environment()
    except domain.DomainIdError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    rclpy.init(args=args)
    nodes: list[Node] = []
    executor = None
    code = 0
    profile_dir = os.environ.get("UAV_FUZZY_PROFILE")  # developer aid: cProfile (CPU time) of the spin loop
    profiler = None
    try:
        for make_node in makers:
            node = make_node()
            nodes.append(node)
            if getattr(node, "autostart", False):
                node.start()  # a managed node without a supervisor: configure + activate now
        executor = make_executor(executor_choice(nodes[0]))
        for node in nodes:
            executor.add_node(node)
        if profile_dir:
            import cProfile
            import time
            profiler = cProfile.Profile(time.thread_time)  # CPU time: the wall time of a spin is mostly waiting
            profiler.enable()
        spinning.set()
        # a stop request, or lifecycle shutdown of every node, ends the process
        while (rclpy.ok() and not stopping.is_set()
               and not all(getattr(node, "finalized", False) for node in nodes)):
            executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterError, ConfigError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        code = 2
    except RuntimeError:
        # A take() interrupted by the stop signal raises RuntimeError from pybind11 (seen under
        # load, with rclpy.ok() still true): after a stop request that is a clean stop.
        if not stopping.is_set() and rclpy.ok():
            code = 1
            raise
    finally:
        # DDS teardown (destroy_node) has been seen to hang under load (stack in the log from
        # SIGUSR1: rclpy Node.destroy_node -> destroy_when_not_in_use). The nodes have stopped
        # working by now; do not let the library's teardown keep the process alive.
        spinning.set()  # a stop request during the teardown only sets the flag (an exception in a C++ destructor aborts)

        def abandon():
            print(f"warning: node teardown did not finish within {TEARDOWN_DEADLINE_S} s; exiting",
                  file=sys.stderr, flush=True)
            os._exit(code)

        if profiler is not None:
            profiler.disable()
            name = nodes[0].get_name() + (f"+{len(nodes) - 1}" if len(nodes) > 1 else "")  # a short file name
            try:  # a developer aid must not stand in the way of the teardown
                profiler.dump_stats(os.path.join(profile_dir, f"{name}.{os.getpid()}.prof"))
            except OSError as exc:
                print(f"warning: UAV_FUZZY_PROFILE: {exc}", file=sys.stderr)
        deadline = threading.Timer(TEARDOWN_DEADLINE_S, abandon)
        deadline.daemon = True
        deadline.start()
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        for node in nodes:
            node.destroy_node()
        try:
            rclpy.try_shutdown()
        except RuntimeError:
            # RCLError "rcl_shutdown already called": rclpy's own signal handler shut the context
            # down between try_shutdown's check and its call (seen once, stopping under load);
            # the context is down, which is all this asks for
            pass
        deadline.cancel()
    return code
