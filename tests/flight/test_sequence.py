"""PX4's DO_JUMP semantics against hand-computed item orders."""

import pytest

from flight.mission import FRAME_MISSION, NAV_WAYPOINT, MissionItem
from flight.sequence import DO_JUMP, SequenceError, Sequencer, flight_order


def wp(seq: int) -> MissionItem:
    return MissionItem(seq, 6, NAV_WAYPOINT, x=seq, y=seq, z=10.0)


def jump(seq: int, target: float, repeats: float) -> MissionItem:
    return MissionItem(seq, FRAME_MISSION, DO_JUMP, param1=target, param2=repeats)


def order(items) -> list[int]:
    return [it.seq for it in flight_order(items)]


def test_no_jumps_flies_in_order():
    assert order([wp(0), wp(1), wp(2)]) == [0, 1, 2]


def test_jump_back_repeats_the_loop_body_n_more_times():
    # 0 1 2 J(1, x2) 4: the body 1-2 is flown 1 + 2 times
    items = [wp(0), wp(1), wp(2), jump(3, 1, 2), wp(4)]
    assert order(items) == [0, 1, 2, 1, 2, 1, 2, 4]


def test_repeat_zero_is_passed_over():
    assert order([wp(0), jump(1, 0, 0), wp(2)]) == [0, 2]


def test_jump_forward_skips_items_once_then_falls_through_later():
    # J(2, x1) at item 0 skips item 1 the first time; nothing returns to it
    assert order([jump(0, 2, 1), wp(1), wp(2)]) == [2]


def test_nested_loops():
    # 0 [1 [2 J(2,x1)] J(1,x1)] 5
    items = [wp(0), wp(1), wp(2), jump(3, 2, 1), jump(4, 1, 1), wp(5)]
    # inner counter is not reset when the outer loop comes round again (PX4 keeps counters)
    assert order(items) == [0, 1, 2, 2, 1, 2, 5]


def test_jump_to_itself_uses_up_its_repeats_in_place():
    assert order([wp(0), jump(1, 1, 3), wp(2)]) == [0, 2]


def test_jump_to_itself_beyond_pxs_chain_limit_is_refused():
    with pytest.raises(SequenceError, match="DO_JUMPs in a row"):
        order([wp(0), jump(1, 1, 20), wp(2)])


@pytest.mark.parametrize("target", [999, -1, 1.5, float("nan")])
def test_target_outside_the_mission_is_refused(target):
    with pytest.raises(SequenceError) as e:
        order([wp(0), jump(1, target, 1), wp(2)])
    assert e.value.item == 1 and "not an item of the mission" in str(e.value)


@pytest.mark.parametrize("repeats, why", [(-1, "for ever"), (2.5, "whole number"),
                                          (70000, "whole number")])
def test_bad_repeat_counts_are_refused(repeats, why):
    with pytest.raises(SequenceError, match=why):
        order([wp(0), jump(1, 0, repeats)])


def test_loops_that_unroll_too_far_are_refused():
    with pytest.raises(SequenceError, match="more than 100 items"):
        flight_order([wp(0), wp(1), jump(2, 0, 65535)], max_visits=100)


def test_sequencer_state_carries_over_like_pxs_counters():
    items = [wp(0), wp(1), jump(2, 0, 1), wp(3)]
    s = Sequencer(items)
    assert s.resolve(2) == 0  # first pass: jump taken
    assert s.resolve(2) == 3  # used up
    assert [it.seq for it in flight_order(items, 0, s)] == [0, 1, 3]
    assert s.counts == {2: 1}  # flight_order works on a copy


def test_items_must_be_numbered_in_order():
    with pytest.raises(SequenceError, match="numbered"):
        Sequencer([wp(0), wp(2)])
