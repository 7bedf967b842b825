"""graph.lifecycle_calls (supervisor.bring_up's transitions) against a lifecycle server that loses requests and answers.

Fresh clones lost the sim's first configure and the GetState sent after it (the node answered
only the teardown's new clients). The server here is a plain node with ``change_state`` and
``get_state``; a request it "loses" is taken and never answered (its callback awaits forever),
which is what the client sees of a request or a response lost in DDS.
"""
import pytest
import rclpy
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.task import Future

from uav_fuzzy_sim.graph import lifecycle_calls as supervisor  # what bring_up and bring_down call

NEXT = {(State.PRIMARY_STATE_UNCONFIGURED, Transition.TRANSITION_CONFIGURE): State.PRIMARY_STATE_INACTIVE,
        (State.PRIMARY_STATE_INACTIVE, Transition.TRANSITION_ACTIVATE): State.PRIMARY_STATE_ACTIVE}


class LossyLifecycle(Node):
    """A lifecycle server that never answers its first ``lose_change`` ChangeState and first
    ``lose_probe`` GetState requests; ``act_then_lose``: the lost ChangeState requests are carried
    out all the same (a lost response); ``refuse``: every transition is refused."""

    def __init__(self, lose_change=0, lose_probe=0, act_then_lose=False, refuse=False, busy_s=0.0, fail_to=None):
        super().__init__("lossy")
        self.busy_s = busy_s  # a transition takes this long; a GetState meanwhile waits for it (as rclpy's)
        self.fail_to = fail_to  # the transition fails into this state
        self.busy: Future | None = None
        self.received = 0  # ChangeState requests taken
        self.state, self.applied = State.PRIMARY_STATE_UNCONFIGURED, []
        self.lose = {"change": lose_change, "probe": lose_probe}
        self.act_then_lose, self.refuse = act_then_lose, refuse
        group = ReentrantCallbackGroup()  # a request left unanswered blocks no other
        self.create_service(ChangeState, "/lossy/change_state", self._change, callback_group=group)
        self.create_service(GetState, "/lossy/get_state", self._probe, callback_group=group)

    async def _never(self):
        await Future()  # taken, never answered

    async def _change(self, request, response):
        self.received += 1
        lost = self.lose["change"] > 0
        self.lose["change"] -= 1
        key = (self.state, request.transition.id)
        if lost and not self.act_then_lose:
            await self._never()
        if self.busy_s:
            self.state, self.busy = State.TRANSITION_STATE_CONFIGURING, Future()
            timer = self.create_timer(self.busy_s, lambda: self.busy.set_result(True))
            await self.busy
            timer.cancel()
            self.state = key[0]
        response.success = key in NEXT and not self.refuse and self.fail_to is None
        if response.success:
            self.state = NEXT[key]
            self.applied.append(request.transition.id)
        elif self.fail_to is not None:
            self.state = self.fail_to
        if lost:
            await self._never()
        return response

    async def _probe(self, request, response):
        if self.busy is not None and not self.busy.done():
            await self.busy  # one mutually exclusive group: the check waits for the transition
        if self.lose["probe"] > 0:
            self.lose["probe"] -= 1
            await self._never()
        response.current_state.id = self.state
        return response


@pytest.fixture
def graph(monkeypatch):
    monkeypatch.setattr(supervisor, "RESEND_S", 0.5)  # the suite's time; the rule is the same
    rclpy.init()
    executor = SingleThreadedExecutor()
    client = Node("supervisor_under_test")
    executor.add_node(client)
    servers = []

    def serve(**kwargs) -> LossyLifecycle:
        server = LossyLifecycle(**kwargs)
        executor.add_node(server)
        servers.append(server)
        return server

    def call(transition, timeout_s=20.0, proc=None):
        return supervisor.lifecycle_calls(client, executor, {"lossy": ("/lossy/change_state", transition, proc)},
                                          timeout_s)["lossy"]

    yield serve, call
    for node in (client, *servers):
        node.destroy_node()
    executor.shutdown()
    rclpy.try_shutdown()


def test_a_lost_request_and_a_lost_state_query_are_asked_again(graph, capfd):
    serve, call = graph
    server = serve(lose_change=1, lose_probe=1)
    assert call(Transition.TRANSITION_CONFIGURE) is True
    assert server.applied == [Transition.TRANSITION_CONFIGURE] and server.state == State.PRIMARY_STATE_INACTIVE
    err = capfd.readouterr().err
    assert "/lossy/get_state: no answer" in err and "/lossy/change_state: the node never received the request" in err
    assert server.received == 2  # the lost one, and the one sent again
    assert call(Transition.TRANSITION_ACTIVATE) is True and server.state == State.PRIMARY_STATE_ACTIVE


def test_a_lost_answer_is_not_sent_again_the_state_shows_it_done(graph):
    serve, call = graph
    server = serve(lose_change=1, act_then_lose=True)
    assert call(Transition.TRANSITION_CONFIGURE) is True
    assert server.applied == [Transition.TRANSITION_CONFIGURE] and server.received == 1  # once, not twice


def test_a_failure_whose_answer_is_lost_is_a_failure_not_sent_again(graph):
    serve, call = graph
    server = serve(lose_change=1, act_then_lose=True, fail_to=State.PRIMARY_STATE_FINALIZED)
    assert call(Transition.TRANSITION_CONFIGURE) is False
    assert server.received == 1


def test_a_resent_request_refused_is_a_refusal(graph):
    serve, call = graph
    server = serve(lose_change=1, refuse=True)  # the first lost, the second refused
    assert call(Transition.TRANSITION_CONFIGURE) is False
    assert server.received == 2 and server.state == State.PRIMARY_STATE_UNCONFIGURED


def test_a_dead_process_ends_the_call(graph):
    class Dead:
        returncode = 3

        def poll(self):
            return 3
    _, call = graph  # no server at all: the process is found dead first
    result = call(Transition.TRANSITION_CONFIGURE, timeout_s=5.0, proc=Dead())
    assert isinstance(result, supervisor.NodeDied) and result.code == 3 and result.name == "lossy"


def test_a_slow_transition_is_waited_for_not_sent_again(graph, capfd):
    serve, call = graph
    server = serve(busy_s=1.2)  # its check waits behind it, and is not given up
    assert call(Transition.TRANSITION_CONFIGURE) is True
    assert server.applied == [Transition.TRANSITION_CONFIGURE] and server.received == 1
    assert "warning" not in capfd.readouterr().err


def test_a_refusal_is_a_refusal_at_once(graph, capfd):
    serve, call = graph
    serve(refuse=True)
    assert call(Transition.TRANSITION_CONFIGURE) is False
    assert "no answer" not in capfd.readouterr().err


def test_a_node_that_never_answers_times_out_naming_its_service(graph):
    serve, call = graph
    serve(lose_change=100, lose_probe=100)
    with pytest.raises(TimeoutError, match="/lossy/change_state did not answer within 3 s"):
        call(Transition.TRANSITION_CONFIGURE, timeout_s=3.0)
