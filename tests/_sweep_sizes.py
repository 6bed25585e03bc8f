"""A sweep that an interrupt always catches running, for the signal tests.

The tests stop a sweep once it has stored a first episode or two, so the sweep must
still be running when the signal arrives, however long a loaded machine keeps the
polling test from running. The episodes of the paper arm's 0.5 s line take about
15 ms each, so the 80 episodes these tests used could all finish inside a stall of
a second or two. This sweep has 2000 episodes, about half a minute of work on one
worker, and each test stops it after its first few. (A fresh-clone failure of the
SIGINT test that this was first written for had another cause: a background job's
ignored SIGINT, tests/test_sweep_faults.py's ``_sigint_as_in_a_terminal``.)
"""

#: [sweep] body (the spec's base task is given by each test): 1000 replicates of a 0.5 s
#: episode, each replicate once per controller
LONG_SWEEP = 'replicates = 1000\n[set]\n"task.duration" = 0.5\n'
#: the episodes it holds: replicates × the two controllers
LONG_SWEEP_EPISODES = 2000
