"""PX4's mission control flow: which item a vehicle flies next.

PX4's navigator keeps a current index into the stored items. After an item is reached it
moves to the next index and, while the item there is a DO_JUMP, follows it: a jump whose
counter is below its repeat count (param2) increments the counter and continues at its
target (param1); one whose repeats are used up is passed over. Counters start at 0 when the
mission is stored and are not reset by MISSION_SET_CURRENT. So the loop body of a jump with
repeat count n is flown n + 1 times in all, and a jump to itself only uses up its repeats.

PX4 follows at most ``MAX_JUMP_CHAIN`` jumps in a row without meeting an item to fly, and
stores the repeat count as an unsigned 16-bit number; a target outside the mission makes the
mission invalid. :class:`Sequencer` is that state machine (the simulator's guidance steps it
as the vehicle reaches items); :func:`flight_order` runs it to the end for the feasibility
check, bounded by ``MAX_VISITS``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from flight.mission import MissionItem

DO_JUMP = mavlink.MAV_CMD_DO_JUMP
MAX_JUMP_CHAIN = 10  # PX4's MAX_JUMP_ITERATION
MAX_REPEATS = 65535  # do_jump_repeat_count is a uint16_t in PX4
MAX_VISITS = 100_000  # items flown in all, loops unrolled: beyond this a mission is refused


@dataclass(frozen=True)
class SequenceError(ValueError):
    """Why the mission's control flow cannot be flown; ``item`` is the seq it is about."""

    item: int
    code: str
    message: str

    def __str__(self) -> str:
        return self.message


def jump_problem(item: MissionItem, count: int) -> str:
    """Why a DO_JUMP cannot be followed ("" when it can): its target (param1) must be an item
    of the mission, its repeat count (param2) a whole number in 0..65535."""
    target, repeats = float(item.param1), float(item.param2)
    if not (math.isfinite(target) and target == int(target) and 0 <= target < count):
        return (f"DO_JUMP target {target:g} is not an item of the mission (0..{count - 1})")
    if not math.isfinite(repeats) or repeats < 0:
        return (f"DO_JUMP repeat count {repeats:g} would loop for ever (PX4 counts repeats "
                f"0..{MAX_REPEATS}; -1 means 'for ever' only in ArduPilot)")
    if repeats != int(repeats) or repeats > MAX_REPEATS:
        return f"DO_JUMP repeat count {repeats:g} is not a whole number in 0..{MAX_REPEATS}"
    return ""


class Sequencer:
    """The navigator's index and jump counters over a mission's items (seq 0..n-1)."""

    def __init__(self, items: tuple[MissionItem, ...] | list[MissionItem]) -> None:
        self.items = tuple(sorted(items, key=lambda it: it.seq))
        for k, it in enumerate(self.items):
            if it.seq != k:
                raise SequenceError(it.seq, "sequence", f"item {it.seq}: the items are not "
                                    f"numbered 0..{len(self.items) - 1} in order")
        self.counts: dict[int, int] = {}  # DO_JUMP seq -> jumps taken

    def copy(self) -> Sequencer:
        out = Sequencer.__new__(Sequencer)
        out.items, out.counts = self.items, dict(self.counts)
        return out

    def resolve(self, seq: int) -> int | None:
        """The seq of the item flown when the index moves to ``seq``: ``seq`` itself unless
        it is a DO_JUMP, which is followed (its counter counts the jump). None past the end.
        Raises :class:`SequenceError` for a jump PX4 cannot follow."""
        n = len(self.items)
        for _ in range(MAX_JUMP_CHAIN + 1):
            if not 0 <= seq < n:
                return None
            it = self.items[seq]
            if it.command != DO_JUMP:
                return seq
            why = jump_problem(it, n)
            if why:
                raise SequenceError(seq, "do-jump", f"item {seq}: {why}")
            taken = self.counts.get(seq, 0)
            if taken < int(it.param2):
                self.counts[seq] = taken + 1
                seq = int(it.param1)
            else:
                seq += 1
        raise SequenceError(seq, "do-jump", f"item {seq}: more than {MAX_JUMP_CHAIN} DO_JUMPs "
                            "in a row without an item to fly between them (PX4 gives up there)")


def flight_order(items: tuple[MissionItem, ...] | list[MissionItem], start: int = 0,
                 sequencer: Sequencer | None = None,
                 max_visits: int = MAX_VISITS) -> list[MissionItem]:
    """Every item in the order it is flown from index ``start`` (DO_JUMPs followed, not
    listed), with fresh counters unless a ``sequencer`` in some state is given (it is not
    changed). Raises :class:`SequenceError`, also when the loops unroll to more than
    ``max_visits`` items."""
    seqr = (sequencer or Sequencer(items)).copy()
    out: list[MissionItem] = []
    seq = seqr.resolve(start)
    while seq is not None:
        if len(out) >= max_visits:
            raise SequenceError(seq, "do-jump", f"item {seq}: the mission's DO_JUMP loops "
                                f"make more than {max_visits} items to fly")
        out.append(seqr.items[seq])
        seq = seqr.resolve(seq + 1)
    return out
