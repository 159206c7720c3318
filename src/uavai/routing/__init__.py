"""The TSPWP (paper eq. 2) and its solvers: the problem, route validator and metrics (:mod:`.tspwp`),
the solver registry and :func:`~uavai.routing.solvers.solve` (:mod:`.solvers`), exact Held-Karp
(:mod:`.exact`), 2-opt and iterated local search (:mod:`.heuristics`, :mod:`.local_search`), prize
collecting (:mod:`.prize`) and the optional reference solvers (:mod:`.references`)."""
