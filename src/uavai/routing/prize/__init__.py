"""Prize collecting (paper eq. 2): which hotspots a route visits - the step shared by the heuristic
solvers (:mod:`.step`), its compiled greedy moves (:mod:`.moves`), the iterated search under a
completion-time budget (:mod:`.search`) and the same on neighbour lists at large N (:mod:`.large`)."""
