"""run_nodes, the runtime of a composed process: each node's own arguments, a node that
finishes alone, a node that fails, the order of the shutdowns. Stand-in nodes, in-process."""

from __future__ import annotations

import threading

from hydraulic_common.node_runtime import StoppableNode, run_nodes


class StandIn(StoppableNode):
    """Finishes with ``code`` after ``ticks`` timer ticks (None: never); logs to ``log``."""

    def __init__(self, name: str, log: list, ticks: int | None, code: int = 0, **kwargs):
        super().__init__(name, **kwargs)
        self.log, self.code, self.ticks = log, code, ticks
        self.declare_parameter('gain', 1.0)
        self.create_timer(0.01, self._tick)

    def _tick(self) -> None:
        if self.ticks is None or self.finished.is_set():
            return
        self.ticks -= 1
        if self.ticks <= 0:
            self.log.append(('finished', self.get_fully_qualified_name()))
            self.finish(self.code)

    def on_shutdown(self) -> None:
        self.log.append(('shutdown', self.get_fully_qualified_name(),
                         self.get_parameter('gain').value))


def factory(name, log, ticks, code=0, ros_args=()):
    return lambda: StandIn(name, log, ticks, code, cli_args=list(ros_args),
                           use_global_arguments=False)


def test_a_node_that_finishes_alone_is_shut_down_alone_and_the_others_run_on():
    log: list = []
    code = run_nodes([factory('first', log, 3, ros_args=['--ros-args', '-p', 'gain:=2.0']),
                      factory('second', log, 20, ros_args=['--ros-args', '-r', '__ns:=/b'])],
                     args=['test'])
    assert code == 0
    # Each node saw only its own arguments; the first was shut down before the second ended.
    assert log == [('finished', '/first'), ('shutdown', '/first', 2.0),
                   ('finished', '/b/second'), ('shutdown', '/b/second', 1.0)]


def test_a_node_that_fails_takes_the_others_with_it_last_created_first():
    log: list = []
    code = run_nodes([factory('steady', log, None), factory('failing', log, 3, code=3),
                      factory('later', log, None)], args=['test'])
    assert code == 3
    assert log == [('finished', '/failing'), ('shutdown', '/later', 1.0),
                   ('shutdown', '/failing', 1.0), ('shutdown', '/steady', 1.0)]


def test_a_bad_start_up_value_stops_before_spinning(capsys):
    def bad():
        raise ValueError('gain: must be finite')
    log: list = []
    assert run_nodes([factory('fine', log, None), bad], args=['test']) == 2
    assert '[FATAL] gain: must be finite' in capsys.readouterr().err
    assert log == []


class Apart(StandIn):
    """A stand-in off the control loop (as the identifier): its own executor and thread."""

    own_thread = True

    def __init__(self, *args, threads: set, **kwargs):
        self.threads = threads
        super().__init__(*args, **kwargs)

    def _tick(self) -> None:
        self.threads.add(threading.get_ident())
        super()._tick()


class OnLoop(StandIn):
    def __init__(self, *args, threads: set, **kwargs):
        self.threads = threads
        super().__init__(*args, **kwargs)

    def _tick(self) -> None:
        self.threads.add(threading.get_ident())
        super()._tick()


def test_a_node_off_the_loop_spins_in_a_thread_of_its_own_and_is_shut_down_in_order():
    log: list = []
    apart_threads: set = set()
    loop_threads: set = set()
    code = run_nodes([
        lambda: Apart('identifier', log, 40, threads=apart_threads),
        lambda: Apart('early', log, 3, threads=apart_threads),      # finishes alone
        lambda: OnLoop('loop', log, 20, threads=loop_threads)], args=['test'])
    assert code == 0
    assert loop_threads == {threading.get_ident()}       # the loop's callbacks: this thread
    # Theirs in another (and in this one only while a node's shutdown holds that thread).
    assert apart_threads - {threading.get_ident()}
    # The one off the loop that finished alone went alone, the other ran on after the loop.
    assert log == [('finished', '/early'), ('shutdown', '/early', 1.0),
                   ('finished', '/loop'), ('shutdown', '/loop', 1.0),
                   ('finished', '/identifier'), ('shutdown', '/identifier', 1.0)]


def test_alone_a_node_off_the_loop_spins_in_the_main_thread():
    log: list = []
    threads: set = set()
    assert run_nodes([lambda: Apart('identifier', log, 3, threads=threads)], args=['test']) == 0
    assert threads == {threading.get_ident()}


class Failing(Apart):
    def _tick(self) -> None:
        raise RuntimeError('write failed')


def test_a_failure_in_the_thread_off_the_loop_ends_the_process(capfd):
    log: list = []
    code = run_nodes([lambda: Failing('identifier', log, None, threads=set()),
                      factory('loop', log, None)], args=['test'])
    assert code == 1
    assert 'RuntimeError: write failed' in capfd.readouterr().err
    assert ('shutdown', '/loop', 1.0) in log
