"""planner.cores: the colony walks with whichever mode (one core or all) has walked faster."""

from planner.cores import EXPLORE, CoreChooser


def _run(chooser: CoreChooser, serial_s: float, parallel_s: float, n: int) -> list[bool]:
    modes = []
    for _ in range(n):
        par = chooser.parallel()
        modes.append(par)
        chooser.record(par, parallel_s if par else serial_s, 1000)
    return modes


def test_one_thread_never_walks_in_parallel():
    c = CoreChooser(1)
    assert _run(c, 1.0, 0.1, 40) == [False] * 40 and c.used == {False: 40, True: 0}


def test_the_faster_mode_wins_and_the_other_is_retried():
    fast_par = _run(CoreChooser(2), serial_s=2e-3, parallel_s=1e-3, n=4 * EXPLORE)
    assert fast_par[:2] == [False, True]  # each mode measured once
    serial_after = [i for i, p in enumerate(fast_par) if not p and i > 1]
    assert serial_after == [i for i in range(2, 4 * EXPLORE) if i % EXPLORE == 0]
    fast_ser = _run(CoreChooser(2), serial_s=1e-3, parallel_s=9e-3, n=4 * EXPLORE)
    par_after = [i for i, p in enumerate(fast_ser) if p and i > 1]
    assert par_after == [i for i in range(2, 4 * EXPLORE) if i % EXPLORE == 0]


def test_a_change_of_load_moves_the_choice():
    c = CoreChooser(2)
    _run(c, serial_s=1e-3, parallel_s=9e-3, n=EXPLORE)
    assert not c.parallel() or c.count % EXPLORE == 0
    # the second core becomes cheap: a few retries make parallel the faster mean
    modes = _run(c, serial_s=1e-3, parallel_s=1e-4, n=6 * EXPLORE)
    assert modes[-EXPLORE + 1:].count(True) == EXPLORE - 1
