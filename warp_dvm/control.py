"""The slots of the two small int arrays that the device and the host share.

``Control`` is what lets groups of steps follow one another with no host read in between: the
steps and the list builds read and write it on the device, and the host reads it once per span
of steps (``stepping``). ``Flag`` holds what the device reports to the host after an advance.
"""

from enum import IntEnum

import warp as wp


class Control(IntEnum):
    STEP = 0  # the step of the next group's first step
    STOP = 1  # the offset of the step of this group that used up a swimmer's budget
    END = 2  # steps from this one on do nothing (the end of the host's span of steps)
    REBUILD = 3  # 1 when the lists are due to be rebuilt after this group
    BUILT_AT = 4  # the step of the last list build
    INTERVAL = 5  # steps from a list build to the stop that called for the next (0: none yet)
    FAST = 6  # how many fast swimmers (budget above the split) the last list build found


class Flag(IntEnum):
    OVERFLOW = 0  # a neighbour list overflowed its capacity (the grid fallback kept forces exact)
    FAULT = 1  # a non-finite state or a step longer than the fault distance
    LIST_BUILDS = 2  # how many neighbour-list builds there have been (a statistic)


N_CONTROL = len(Control)
N_FLAGS = len(Flag)

# the same slots as Warp constants, for the kernels
STEP = wp.constant(int(Control.STEP))
STOP = wp.constant(int(Control.STOP))
END = wp.constant(int(Control.END))
REBUILD = wp.constant(int(Control.REBUILD))
BUILT_AT = wp.constant(int(Control.BUILT_AT))
INTERVAL = wp.constant(int(Control.INTERVAL))
FAST = wp.constant(int(Control.FAST))
OVERFLOW = wp.constant(int(Flag.OVERFLOW))
FAULT = wp.constant(int(Flag.FAULT))
LIST_BUILDS = wp.constant(int(Flag.LIST_BUILDS))

#: ``Control.STOP`` of a group that no step has stopped, and an ``END`` never reached.
NO_STOP = wp.constant(2147483647)
