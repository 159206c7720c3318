"""The fleet TSPWP, K UAVs (docs/fleet.md): the problem, validator and metrics (:mod:`.problem`), our
least-makespan search (:mod:`.search`) and the exact subset DP for small cases (:mod:`.exact`)."""
