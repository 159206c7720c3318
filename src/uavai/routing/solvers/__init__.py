"""The solvers, composing the problems below them: the TSPWP's registry and
:func:`~uavai.routing.solvers.registry.solve` (:mod:`.registry`), its heuristics (a tour by
:mod:`uavai.routing.tsp`, then the prize step of :mod:`uavai.routing.prize`; :mod:`.heuristics`), the
exact solver (:mod:`.exact`) and the references (:mod:`.references`); the fleet's registry,
:func:`~uavai.routing.solvers.fleet.solve_fleet` and its per-UAV prize step (:mod:`.fleet`) and the
fleet references (:mod:`.fleet_references`)."""
