"""
The e-stop sources (control/stops.py): per-publisher latches, any source holds, heartbeats.

Plain Python: the clock is an argument, publishers are the ids the node would give.
"""

import pytest

from a_star_mpc_planner.control.cycle_output import NavState
from a_star_mpc_planner.control.mpc_node_config import MPCNodeConfig
from a_star_mpc_planner.control.stops import parse_stop_sources, StopLatch, StopSource
from test_navigator import feed, make_navigator

LEGACY = 'mpc/estop'
A = '01.0f.aa.00.00.00.00.00.00.00.00.00.00.00.11.03'      # publisher ids (their gids)
B = '01.0f.bb.00.00.00.00.00.00.00.00.00.00.00.12.03'


def latch(*sources):
    return StopLatch((StopSource(LEGACY, LEGACY),) + sources)


def test_each_publisher_latches_on_its_own_and_a_release_clears_only_its_own():
    stops = latch()
    assert stops.on_message(LEGACY, True, 0.0, [A]) and stops.estop
    assert not stops.on_message(LEGACY, False, 0.1, [B])       # B's false: A still holds
    assert stops.estop and stops.holders(0.1) == [f'{LEGACY} publisher {A}']
    assert not stops.on_message(LEGACY, False, 0.2, [B])
    assert stops.on_message(LEGACY, False, 0.3, [A]) and not stops.estop
    assert stops.holders(0.3) == []


def test_any_source_holds_and_release_needs_every_source():
    stops = latch(StopSource('ui', 'ui/estop'), StopSource('bumper', 'bumper/estop'))
    stops.on_message(LEGACY, True, 0.0, [A])
    stops.on_message('ui', True, 0.1, [B])
    stops.on_message('bumper', False, 0.2, [B])             # never asserted: changes nothing
    assert stops.holders(0.2) == [f'{LEGACY} publisher {A}', f'ui publisher {B}']
    assert not stops.on_message(LEGACY, False, 0.3, [A]) and stops.estop
    assert stops.holders(0.3) == [f'ui publisher {B}']
    assert stops.on_message('ui', False, 0.4, [B]) and not stops.estop


def test_a_heartbeat_never_heard_or_silent_past_its_timeout_holds_until_its_next_message():
    stops = latch(StopSource('ui', 'ui/heartbeat', timeout_s=0.5))
    assert stops.estop and stops.holders(0.0) == ['ui (never heard)']
    assert stops.on_message('ui', False, 1.0, [A]) and not stops.estop
    generation = stops.generation
    assert not stops.check(1.5) and not stops.estop          # within its timeout
    assert stops.check(1.8) and stops.estop                  # silent 0.8 s > 0.5 s
    assert stops.generation == generation + 1                 # a cycle planned before: void
    assert stops.holders(1.8) == ['ui (silent 0.8 s)']
    assert not stops.check(1.9)                               # one stop, not one per check
    assert stops.on_message('ui', False, 2.0, [A]) and not stops.estop    # counts as usual
    assert not stops.check(2.4) and not stops.estop
    assert stops.check(2.6)
    assert not stops.on_message('ui', True, 2.7, [A])         # back, but asserting: held
    assert stops.estop and stops.holders(2.7) == [f'ui publisher {A}']


def test_a_heartbeat_holds_with_the_other_sources_released():
    stops = latch(StopSource('ui', 'ui/heartbeat', timeout_s=0.5))
    stops.on_message('ui', False, 0.0, [A])
    stops.on_message(LEGACY, True, 0.1, [B])
    stops.check(1.0)
    assert not stops.on_message(LEGACY, False, 1.0, [B])
    assert stops.estop and stops.holders(1.0) == ['ui (silent 1.0 s)']


def test_generation_goes_up_with_every_assertion_not_with_a_release():
    stops = latch()
    before = stops.generation
    stops.on_message(LEGACY, True, 0.0, [A])
    stops.on_message(LEGACY, True, 0.1, [A])
    assert stops.generation == before + 2
    stops.on_message(LEGACY, False, 0.2, [A])
    assert stops.generation == before + 2


def test_a_release_not_told_to_one_publisher_clears_nothing():
    stops = latch()
    stops.on_message(LEGACY, True, 0.0, [A, B])               # sent by A or B
    assert not stops.on_message(LEGACY, False, 0.1, [A, B])   # by A or B: holds
    assert not stops.on_message(LEGACY, False, 0.2, [A])      # A's: maybe B asserted
    assert stops.estop
    assert stops.holders(0.2) == [f'{LEGACY} publisher {A} or {B} (not told apart)']


def test_reset_clears_latches_of_publishers_gone_or_not_told_apart_only():
    stops = latch(StopSource('ui', 'ui/estop'))
    stops.on_message(LEGACY, True, 0.0, [A])                  # A: gone since
    stops.on_message(LEGACY, True, 0.1, [A, B])               # A or B
    stops.on_message('ui', True, 0.2, [B])                    # B: still there
    cleared = stops.reset({LEGACY: [B], 'ui': [B]})
    assert cleared == [f'{LEGACY} publisher {A}', f'{LEGACY} publisher {A} or {B} '
                       '(not told apart)']
    assert stops.estop and stops.holders(0.3) == [f'ui publisher {B}']
    assert stops.reset({LEGACY: [B], 'ui': [B]}) == []
    assert stops.on_message('ui', False, 0.4, [B]) and not stops.estop


def test_reset_leaves_a_silent_heartbeat_held():
    stops = latch(StopSource('ui', 'ui/heartbeat', timeout_s=0.5))
    assert stops.reset({}) == [] and stops.holders(0.0) == ['ui (never heard)']


def test_parse_stop_sources():
    assert parse_stop_sources('', LEGACY) == (StopSource(LEGACY, LEGACY),)
    assert parse_stop_sources(' ui_heartbeat : ui/heartbeat : 0.5 , bumper:/robot/bumper',
                              LEGACY) == (StopSource(LEGACY, LEGACY),
                                          StopSource('ui_heartbeat', 'ui/heartbeat', 0.5),
                                          StopSource('bumper', '/robot/bumper'))
    for spec, words in (('ui', 'name:topic'), ('ui:a:b:c', 'name:topic'),
                        ('9ui:ui', 'letter'), ('ui:ui topic', 'topic name'),
                        ('ui:ui//x', 'topic name'), ('ui:ui:0', 'timeout'),
                        ('ui:ui:fast', 'timeout'), ('ui:ui:nan', 'timeout'),
                        ('ui:a, ui:b', 'twice'), ('ui:mpc/estop', 'already'),
                        ('ui:a, pad:a', 'already')):
        with pytest.raises(ValueError, match=words):
            parse_stop_sources(spec, LEGACY)


def test_the_node_config_refuses_a_bad_source_list():
    assert MPCNodeConfig(estop_sources='ui:ui/heartbeat:0.5').validate() == []
    problems = MPCNodeConfig(estop_sources='ui:ui/heartbeat:-1').validate()
    assert len(problems) == 1 and 'timeout' in problems[0]


def test_the_navigator_stops_on_a_silent_heartbeat_and_names_it():
    nav, _ = make_navigator(estop_sources='ui:ui/heartbeat:0.5')
    assert [s.name for s in nav.stop_sources] == [LEGACY, 'ui']
    feed(nav, 0.0)
    out = nav.cycle(0.0)
    assert out.state is NavState.STOPPED and not out.command.any()
    assert out.reason == 'e-stop active: ui (never heard)'
    assert out.diagnostics['estop_held_by'] == 'ui (never heard)'
    nav.on_estop(False, 0.05, 'ui', [A])
    feed(nav, 0.1)
    out = nav.cycle(0.1)
    assert out.state is NavState.NAVIGATING and out.command[0] > 0.0
    assert out.diagnostics['estop_held_by'] == ''
    feed(nav, 0.9)                                  # the heartbeat silent since 0.05 s
    out = nav.cycle(0.9)
    assert out.state is NavState.STOPPED and not out.command.any()
    assert out.reason == 'e-stop active: ui (silent 0.8 s)'
    nav.on_estop(False, 1.0, 'ui', [A])
    feed(nav, 1.0)
    assert nav.cycle(1.0).state is NavState.NAVIGATING


def test_the_navigator_holds_for_one_publisher_while_another_releases():
    nav, _ = make_navigator()
    feed(nav, 0.0)
    assert nav.on_estop(True, 0.0, publishers=[A])
    assert not nav.on_estop(False, 0.05, publishers=[B])
    feed(nav, 0.1)
    out = nav.cycle(0.1)
    assert out.state is NavState.STOPPED and not out.command.any()
    assert out.reason == f'e-stop active: {LEGACY} publisher {A}'
    assert out.diagnostics['estop_held_by'] == f'{LEGACY} publisher {A}'
    assert nav.on_estop(False, 0.15, publishers=[A])
    feed(nav, 0.2)
    assert nav.cycle(0.2).command[0] > 0.0
