"""The sensor-noise seeds: the ones the robust laws were tuned on, and the held-out ones.

Every gain of the robust laws (docs/robust-laws.md) was chosen on runs with ``sensors.seed`` in
:data:`TUNING_SEEDS`. A claim measured on those seeds says how well the tuning fits them; a
claim is only evidence on :data:`EVALUATION_SEEDS`, which no tuning used. The claim tests run
:data:`EVALUATION_SEEDS` (on short runs); ``benchmarks/real_hand_heldout.py`` prints the table.
"""

from __future__ import annotations

# The seeds the robust laws' gains were tuned on (and the docs' tables measured on).
TUNING_SEEDS = range(0, 10)
# Held-out seeds: no tuning used them. Keep them apart from TUNING_SEEDS (and from 0-259, which
# the reviews of the robust laws measured on).
EVALUATION_SEEDS = range(1000, 1020)
