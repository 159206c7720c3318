"""Experiments: the runner on any executor (:mod:`.runner`), metrics (:mod:`.metrics`), dynamic
missions (:mod:`.dynamic`), the paper's whole evaluation (:mod:`.reproduce`), its figures
(:mod:`.figures`) and report (:mod:`.report`)."""
