"""The tour of a route: re-ordering its hotspots with the kernels' local search, and the rules of that
search (:mod:`.tour`)."""
