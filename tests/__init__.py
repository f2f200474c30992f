"""The test suite. Its processes run with one torch (and OpenBLAS) thread each: pytest's two workers share the
cores with the processes many tests start, and with the default of a thread a core, threads wait at barriers
for threads that have no core (docs/architecture.md, under "Where a change goes"). Set before anything loads
torch; a value already in the environment is kept."""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
