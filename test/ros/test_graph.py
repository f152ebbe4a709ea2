# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""call_service sends a lost request again (CI lost one: a set_parameters reply that never
came) and names the service when no attempt gets a response."""
import pytest

from remem_vla_ros.ros.graph import call_service, GraphTimeout


class _Future:
    def __init__(self, answered: bool) -> None:
        self.answered = answered

    def done(self) -> bool:
        return self.answered

    def result(self) -> str:
        return 'response'


class _Client:
    """A client whose first ``lost`` requests never get a response."""
    srv_name = '/sim_scene_node/set_parameters'

    def __init__(self, lost: int) -> None:
        self.lost = lost
        self.sent = 0
        self.dropped: list[_Future] = []

    def call_async(self, request: object) -> _Future:
        self.sent += 1
        return _Future(self.sent > self.lost)

    def remove_pending_request(self, future: _Future) -> None:
        self.dropped.append(future)


class _Executor:
    def spin_once(self, timeout_sec: float) -> None:
        pass


def test_a_lost_request_is_sent_again_and_its_future_dropped():
    client = _Client(lost=2)
    assert call_service(_Executor(), client, object(), timeout_s=0.05) == 'response'
    assert client.sent == 3 and len(client.dropped) == 2


def test_no_response_to_any_attempt_is_a_timeout_naming_the_service():
    client = _Client(lost=10)
    with pytest.raises(GraphTimeout, match='no response from /sim_scene_node/set_parameters '
                                           'to 3 requests, 0.1 s each'):
        call_service(_Executor(), client, object(), timeout_s=0.1)
    assert client.sent == 3
