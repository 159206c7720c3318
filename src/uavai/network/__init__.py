"""The world: hotspot maps and ground users (:mod:`.scenario`), the air-to-ground channel and OFDMA
sum-rate (:mod:`.channel`, paper eq. 1), events in flight (:mod:`.events`) and scenario files
(:mod:`.scenario_io`, with the JSON Schema in ``schemas/``)."""
