# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Waiting on a ROS graph by what it reports (matched endpoints, ready services, messages).

Discovery takes seconds; these helpers spin an executor until a condition holds or a deadline
passes, so no caller ever sleeps and hopes.
"""
from __future__ import annotations

from contextlib import contextmanager
import time
from typing import Any, Callable, Iterator

import rclpy
from rclpy.client import Client
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.publisher import Publisher


class GraphTimeout(TimeoutError):
    """A condition on the ROS graph did not hold before its deadline."""


@contextmanager
def private_node(name: str) -> Iterator[tuple[Node, SingleThreadedExecutor]]:
    """A node on a Context of its own, with its own executor, torn down on exit.

    A private Context keeps clients, tests and benchmarks from sharing rclpy's global one.
    """
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node(name, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()


def spin_until(executor: Executor, condition: Callable[[], bool], timeout_s: float,
               what: str) -> None:
    """Spin ``executor`` until ``condition()`` is true.

    :raises GraphTimeout: naming ``what`` if it is still false after ``timeout_s``.
    """
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise GraphTimeout(f'timed out after {timeout_s:.1f} s waiting for {what}')
        executor.spin_once(timeout_sec=0.02)


def wait_for_subscribers(executor: Executor, publisher: Publisher, timeout_s: float = 15.0,
                         count: int = 1) -> None:
    spin_until(executor, lambda: publisher.get_subscription_count() >= count, timeout_s,
               f'{count} subscriber(s) on {publisher.topic_name}')


def wait_for_service(executor: Executor, client: Client, timeout_s: float = 15.0) -> None:
    spin_until(executor, client.service_is_ready, timeout_s, f'service {client.srv_name}')


def call_service(executor: Executor, client: Client, request: Any,
                 timeout_s: float = 10.0, attempts: int = 3) -> Any:
    """Call a service that is ready and return its response.

    A request can be lost: right after discovery (service_is_ready can turn true before the
    reply path is matched) and, rarely, under load; its future then never completes. So the
    request is sent again after each ``timeout_s`` without a response, ``attempts`` times in
    all: only for idempotent services (set parameters, reset, enable), as every caller here is.

    :raises GraphTimeout: if no attempt got a response.
    """
    for attempt in range(1, attempts + 1):
        future = client.call_async(request)
        try:
            spin_until(executor, future.done, timeout_s, f'a response from {client.srv_name}')
        except GraphTimeout:
            client.remove_pending_request(future)
            if attempt == attempts:
                raise GraphTimeout(f'no response from {client.srv_name} to {attempts} '
                                   f'requests, {timeout_s:.1f} s each') from None
            continue
        return future.result()
