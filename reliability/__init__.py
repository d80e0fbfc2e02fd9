"""The reliability campaigns: the fuzzing campaign (:mod:`reliability.fuzz`), mission
transfers over lossy links (:mod:`reliability.links`) and the lossy UDP relay they go
through (:mod:`reliability.relay`).

Run from a checkout, like ``tests/``, not installed with uavtp: the campaigns read the test
suite's files (``tests/data/qgc``) and draw their inputs with hypothesis, which comes with
the test extra (``pip install -e '.[test]'``)::

    python -m reliability.fuzz --cases 10000 --seed 1
    python -m reliability.links --trials 20
    python -m reliability.relay --to 127.0.0.1:14540 --listen 127.0.0.1:14541 --drop 0.1

They import nothing of ``uavtp`` (the command line): they drive the library the commands
are built on.
"""
