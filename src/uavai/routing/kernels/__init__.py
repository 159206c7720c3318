"""The kernels every routing problem shares, on arrays only (no problem object): tours as arrays
(:mod:`.tour_arrays`), candidate lists by alpha-nearness (:mod:`.candidates`), the LK step (:mod:`.lk`),
the iterated local search of a tour or path (:mod:`.local_search`) and Held-Karp over subsets
(:mod:`.held_karp`)."""
