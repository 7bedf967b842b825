"""The node skeleton of ros2/demos (Jazzy): init, spin, clean shutdown, exit code 2 on bad config."""
from __future__ import annotations

import faulthandler
import signal
import sys
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from ..configio import ConfigError
from .params import ParameterError


def run(make_node: Callable[[], Node], args: list[str] | None = None) -> int:
    # `kill -USR1 <pid>` prints every thread's stack to stderr (the node's log): a hung node
    # can be diagnosed without a debugger; bringup does it before it resorts to SIGKILL.
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    rclpy.init(args=args)
    node = None
    try:
        node = make_node()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterError, ConfigError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except RuntimeError:
        # rclpy can raise from a take() that races the shutdown of a SIGINT; that is a clean stop.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
