"""planner.cores: the colony walks with whichever mode (one core or all) has walked faster."""

from planner.cores import EXPLORE, EXPLORE_MAX, CoreChooser


def _run(chooser: CoreChooser, serial_s: float, parallel_s: float, n: int) -> list[bool]:
    modes = []
    for _ in range(n):
        par = chooser.parallel()
        modes.append(par)
        chooser.record(par, parallel_s if par else serial_s, 1000)
    return modes


def _tries(n: int) -> list[int]:
    """The iterations at which a confirmed loser is tried again: 16, 16 + 32, + 64, + 128 ..."""
    out, at, wait = [], EXPLORE, EXPLORE
    while at < n:
        out.append(at)
        wait = min(EXPLORE_MAX, 2 * wait)
        at += wait
    return out


def test_one_thread_never_walks_in_parallel():
    c = CoreChooser(1)
    assert _run(c, 1.0, 0.1, 40) == [False] * 40 and c.used == {False: 40, True: 0}


def test_the_faster_mode_wins_and_the_slower_is_retried_less_and_less_often():
    n = 600
    fast_par = _run(CoreChooser(2), serial_s=2e-3, parallel_s=1e-3, n=n)
    assert fast_par[:2] == [False, True]  # each mode measured once
    assert [i for i, p in enumerate(fast_par) if not p and i > 1] == _tries(n)
    fast_ser = _run(CoreChooser(2), serial_s=1e-3, parallel_s=9e-3, n=n)
    assert [i for i, p in enumerate(fast_ser) if p and i > 1] == _tries(n)
    assert _tries(n) == [16, 48, 112, 240, 368, 496]


def test_a_change_of_load_moves_the_choice():
    c = CoreChooser(2)
    _run(c, serial_s=1e-3, parallel_s=9e-3, n=EXPLORE)
    assert c.cost[True] > c.cost[False]
    # the second core becomes cheap: a few tries make parallel the faster mean
    modes = _run(c, serial_s=1e-3, parallel_s=1e-5, n=400)
    assert c.cost[True] < c.cost[False]
    assert modes[-EXPLORE + 1:].count(True) == EXPLORE - 1
    assert c.wait < EXPLORE_MAX or modes[-100:].count(True) >= 99


def test_an_iteration_without_steps_keeps_the_tries_going():
    c = CoreChooser(2)
    for _ in range(EXPLORE + 1):  # the try at iteration 16 walks no step (nothing measured)
        par = c.parallel()
        c.record(par, 1e-3, 0 if c.count == EXPLORE else 1000)
    assert c.next_try > EXPLORE  # a later try is still scheduled
