"""The node skeleton of ros2/demos (Jazzy): init, spin, clean shutdown, exit code 2 on bad config."""
from __future__ import annotations

import faulthandler
import os
import signal
import sys
import threading
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from ..configio import ConfigError
from .params import ParameterError


#: wall time allowed for tearing the node down once it has been asked to stop (s)
TEARDOWN_DEADLINE_S = 3.0


def run(make_node: Callable[[], Node], args: list[str] | None = None) -> int:
    # `kill -USR1 <pid>` prints every thread's stack to stderr (the node's log): a hung node
    # can be diagnosed without a debugger; bringup does it before it resorts to SIGKILL.
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    # Record a stop request. rclpy's own handler (installed by init) chains to this one.
    stopping = threading.Event()

    def on_stop(signum, frame):
        stopping.set()
        raise KeyboardInterrupt

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_stop)
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = make_node()
        rclpy.spin(node)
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
        # SIGUSR1: rclpy Node.destroy_node -> destroy_when_not_in_use). The node has stopped
        # working by now; do not let the library's teardown keep the process alive.
        def abandon():
            print(f"warning: node teardown did not finish within {TEARDOWN_DEADLINE_S} s; exiting",
                  file=sys.stderr, flush=True)
            os._exit(code)

        deadline = threading.Timer(TEARDOWN_DEADLINE_S, abandon)
        deadline.daemon = True
        deadline.start()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        deadline.cancel()
    return code
