"""A sweep that an interrupt always catches running, for the signal tests.

The tests stop a sweep once it has stored a first episode or two. The sweep must
therefore still be running when the signal arrives, however long a loaded machine
keeps the polling test from running. The episodes of the paper arm's 0.5 s line take
about 15 ms each, so 40 replicates (80 episodes) could finish inside one such stall,
and a test then failed with the sweep ended (exit 0). This sweep has 2000 episodes,
about half a minute of work on one worker, and each test stops it after its first few.
"""

#: [sweep] body (the spec's base task is given by each test): 1000 replicates of a 0.5 s
#: episode, each replicate once per controller
LONG_SWEEP = 'replicates = 1000\n[set]\n"task.duration" = 0.5\n'
#: the episodes it holds: replicates × the two controllers
LONG_SWEEP_EPISODES = 2000
